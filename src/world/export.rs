//! World exports: placed patches with their origins and links, in the export schema.

use std::collections::BTreeMap;
use std::io::Write;
use std::sync::Arc;

use super::error::WorldError;
use super::layout::{CellId, StreetLayout};
use super::library::PatchLibrary;
use super::links::links;
use super::population::Placed;
use super::street::{StreetConfig, StreetWorld};
use crate::export::{ExportDocument, ExportError, ExportLink, ExportStream, export_world};

/// The export document of `placed` (in the given order; a patch's `id` is its index).
///
/// # Panics
/// If `placed` is empty (there is no period to write); callers check.
#[must_use]
pub fn export_placed(placed: &[Placed], sample_dt: f64) -> ExportDocument {
    let first = &placed[0].patch;
    let patches: Vec<_> =
        placed.iter().enumerate().map(|(i, p)| (i as u64, p.patch.as_ref(), [p.origin.x, p.origin.y])).collect();
    export_world(first.period(), &first.limits, &patches, export_links(placed), sample_dt)
}

/// Writes the export document of `placed` to `out` one patch at a time: the same text as
/// `serde_json::to_string(&export_placed(placed, sample_dt))`, with one patch's samples in
/// memory at once.
///
/// # Panics
/// If `placed` is empty, as [`export_placed`].
pub fn write_placed<W: Write>(placed: &[Placed], sample_dt: f64, out: W) -> Result<W, ExportError> {
    let first = &placed[0].patch;
    let mut stream = ExportStream::begin(out, first.period(), &first.limits)?;
    for (i, p) in placed.iter().enumerate() {
        stream.patch(i as u64, &p.patch, [p.origin.x, p.origin.y], sample_dt)?;
    }
    stream.finish(&export_links(placed))
}

/// The links of `placed` in the export's terms (patch index, exogenous trajectory index).
fn export_links(placed: &[Placed]) -> Vec<ExportLink> {
    links(placed)
        .into_iter()
        .map(|l| ExportLink { from: [l.from.0, l.from.1 as usize], to: [l.to.0, l.to.1 as usize] })
        .collect()
}

/// Longest stretch of street one export holds, metres.
pub const MAX_STRETCH: f64 = 20_000.0;

/// How the camera travels while a stretch is streamed (the result must not depend on it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraPath {
    /// West to east (the camera moves towards +x).
    Forward,
    /// East to west (the camera moves towards −x).
    Backward,
}

/// Whether `x0 .. x1` is a stretch [`street_stretch`] takes: finite, west to east, at most
/// [`MAX_STRETCH`] m long (and within ±1e15 m, where f64 still resolves a cell).
///
/// # Errors
/// [`WorldError::Stretch`] otherwise.
pub fn check_stretch(x0: f64, x1: f64) -> Result<(), WorldError> {
    if x0.is_finite() && x1.is_finite() && x0 < x1 && x1 - x0 <= MAX_STRETCH && x0.abs().max(x1.abs()) <= 1e15 {
        Ok(())
    } else {
        Err(WorldError::Stretch { x0, x1, most: MAX_STRETCH })
    }
}

/// The patches of the street between `x0` and `x1` (every row), streamed by a
/// [`StreetWorld`] whose camera travels the stretch along `path`, in cell order.
pub fn street_stretch(
    layout: Arc<StreetLayout>,
    x0: f64,
    x1: f64,
    threads: usize,
    path: CameraPath,
) -> Result<Vec<Placed>, WorldError> {
    check_stretch(x0, x1)?;
    let size = layout.cell_size();
    // The last column starting before x1.
    let (c0, c1) = (layout.column_at(x0), ((x1 / size).ceil() as i64 - 1).max(layout.column_at(x0)));
    let config = StreetConfig { view_ahead: 2.0 * size, view_behind: size, threads, ..StreetConfig::default() };
    let mut world = StreetWorld::new(Arc::clone(&layout), Arc::new(PatchLibrary::new()), config, 0.0)?;
    let mut found = BTreeMap::new();
    let columns: Vec<i64> = match path {
        CameraPath::Forward => (c0..=c1).collect(),
        CameraPath::Backward => (c0..=c1).rev().collect(),
    };
    let speed = if path == CameraPath::Forward { 1.5 } else { -1.5 };
    for (step, col) in columns.into_iter().enumerate() {
        world.update((col as f64 + 0.5) * size, speed, step as f64)?;
        world.settle()?;
        for (cell, plan, patch) in world.ready_cells() {
            if (c0..=c1).contains(&cell.col) {
                found.entry(cell).or_insert_with(|| Placed {
                    id: cell.key(),
                    patch: Arc::clone(patch),
                    origin: plan.origin,
                    neighbours: plan.neighbours.iter().map(|n| n.map(|(c, f): (CellId, u16)| (c.key(), f))).collect(),
                });
            }
        }
    }
    Ok(found.into_values().collect())
}
