//! The offline build: every cell of a partition made into a patch, with progress reports
//! and, optionally, a journal to resume from.

use std::sync::Arc;
use std::time::Instant;

use super::generator::{CityGenerator, count_flows, place_cells};
use super::options::{City, CityOptions};
use crate::template::DataSet;
use crate::world::city::{CityError, MAX_CELLS, Partition};
use crate::world::city_journal::CityJournal;
use crate::world::error::WorldError;

/// Builds a patch for every cell of `partition`; [`build_city_with_progress`] without the
/// progress reports.
pub fn build_city(partition: &Partition, data: &DataSet, opts: &CityOptions) -> Result<City, WorldError> {
    build_city_with_progress(partition, data, opts, &|_, _| {})
}

/// Builds a patch for every cell of `partition`, calling `progress(done, total)` as cells
/// are generated (from the worker threads, so it must be `Sync`): `total` is the number of
/// cells, `done` how many hold a patch. `done` never decreases — while a failed cell's
/// neighbours are regenerated it pauses — and the last call is `(total, total)`, made once
/// every cell holds its patch. Generation is the long stage of a city (≈ 12 ms a cell on 2 cores).
///
/// Refused before any patch is generated, with the message of a [`CityError`]: more than
/// [`crate::world::city::MAX_CELLS`] cells (a partition not made by [`crate::world::city::partition`],
/// which refuses them), no cell a walker fits in ([`CityError::NoFreeSpace`]), or a map
/// whose buildings all lie outside its boundary ([`CityError::NoBuildingInside`]).
pub fn build_city_with_progress(
    partition: &Partition,
    data: &DataSet,
    opts: &CityOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<City, WorldError> {
    build_city_journaled(partition, data, opts, progress, None).map(|(city, _)| city)
}

/// [`build_city_with_progress`], keeping what it has done in the journal at `journal`
/// (inputs named by `identity`): a build killed before it ends resumes from there, and
/// makes the city the build that was not killed makes. Returns the city, and the journal with
/// how many cells it took from it; the journal's file stays until the city is written.
///
/// # Errors
/// As [`build_city_with_progress`], and the journal's file errors.
pub fn build_city_journaled(
    partition: &Partition,
    data: &DataSet,
    opts: &CityOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
    journal: Option<(&std::path::Path, &str)>,
) -> Result<(City, Option<(CityJournal, usize)>), WorldError> {
    let started = Instant::now();
    if partition.cells.len() > MAX_CELLS {
        return Err(CityError::TooManyCells {
            cells: partition.cells.len(),
            limit: MAX_CELLS,
            free_area: partition.free_area,
        }
        .into());
    }
    let mut generator = CityGenerator::new(Arc::new(partition.clone()), Arc::new(data.clone()), opts.clone())?;
    let mut resumed = 0;
    if let Some((path, identity)) = journal {
        resumed = generator.keep_journal(path, identity)?;
    }
    let total = partition.cells.len();
    generator.generate_with_progress(0..total, progress)?;
    // Every cell holds its patch now; the final report, whatever was reported before (an
    // empty partition included).
    let last = generator.reported;
    if last < total || total == 0 {
        progress(total, total);
    }
    let mut stats = generator.stats.clone();
    stats.bare_cells = generator.rounds.bare_cells.len() + stats.thin_cells;
    let cells = &generator.partition.cells;
    let placed = place_cells(cells, &mut generator.rounds.patches, &generator.locals, &mut stats)?;
    count_flows(&generator, &placed, &mut stats);
    stats.patches = placed.len();
    stats.generation_ms = started.elapsed().as_secs_f64() * 1e3;
    let journal = generator.journal.take().map(|j| (j, resumed));
    Ok((City { patches: placed, stats }, journal))
}
