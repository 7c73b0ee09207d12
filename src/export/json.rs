//! The `crowdpatch-export` JSON schema, version 1 (documented in the README).
//!
//! Samples are the runtime's own interpolation ([`Trajectory::sample`]) evaluated at every
//! multiple of `sample_dt` inside a trajectory's span, plus both ends. Trajectory knots lie
//! on the phase grid (multiples of its step h), so when `sample_dt` divides h every knot is a
//! sample and straight lines between samples are the motion exactly.

use std::io::Write;

use serde::Serialize;

use crate::limits::WalkerLimits;
use crate::patch::{Outline, Patch, Trajectory};

/// The largest export document written, bytes (16 GiB). The document is streamed one patch at
/// a time, so memory stays at one patch whatever its size; this bounds the disk it takes
/// (`--sample-dt 0.001` makes about 4 MB per street patch).
pub const MAX_EXPORT_BYTES: u64 = 16 << 30;

/// An export held in memory whole; [`ExportStream`] writes the same text one patch at a time.
#[derive(Serialize)]
pub struct ExportDocument {
    /// Always `"crowdpatch-export"`: names the schema to a reader.
    pub format: &'static str,
    /// Schema version, always 1.
    pub version: u32,
    /// The period π in seconds, the same for every patch.
    pub period: f64,
    /// Walker body radius in metres.
    pub walker_radius: f32,
    /// Slowest and fastest walking speeds, m/s.
    pub limits: ExportLimits,
    /// The patches, in the order given (in a world export a patch's index is its `id`).
    pub patches: Vec<ExportPatch>,
    /// Trajectory hand-overs between patches of a world; empty for a library export.
    pub links: Vec<ExportLink>,
}

/// A link of a world: trajectory `from = [patch, exo]` ends where `to = [patch, exo]` starts
/// (patch = index in `patches`, which is also its `id` in a world export).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct ExportLink {
    /// `[patch, exo]` of the trajectory that ends at the shared edge.
    pub from: [usize; 2],
    /// `[patch, exo]` of the trajectory that starts there: the same walker, handed over.
    pub to: [usize; 2],
}

#[derive(Serialize)]
pub struct ExportLimits {
    pub v_min: f32,
    pub v_max: f32,
}

#[derive(Serialize)]
pub struct ExportPatch {
    pub id: u64,
    pub template: String,
    pub origin: [f64; 2],
    pub polygon: Vec<[f32; 2]>,
    pub faces: Vec<ExportFace>,
    #[serde(rename = "static")]
    pub statics: Vec<ExportStatic>,
    pub endogenous: Vec<ExportEndogenous>,
    pub exogenous: Vec<ExportExogenous>,
}

#[derive(Serialize)]
pub struct ExportFace {
    pub pattern: String,
    pub points: Vec<ExportPoint>,
}

#[derive(Serialize)]
pub struct ExportPoint {
    pub p: [f32; 2],
    pub t: f64,
    pub dir: &'static str,
    pub speed: f32,
}

#[derive(Serialize)]
pub struct ExportCircle {
    pub c: [f32; 2],
    pub r: f32,
}

#[derive(Serialize)]
pub struct ExportStatic {
    pub kind: String,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub circle: Option<ExportCircle>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub polygon: Option<Vec<[f32; 2]>>,
}

#[derive(Serialize)]
pub struct ExportEndogenous {
    pub kind: String,
    pub radius: f32,
    pub samples: Vec<[f64; 3]>,
}

#[derive(Serialize)]
pub struct ExportExogenous {
    pub id: usize,
    pub input: [u16; 2],
    pub output: [u16; 2],
    pub samples: Vec<[f64; 3]>,
}

fn xy(p: glam::Vec2) -> [f32; 2] {
    [p.x, p.y]
}

/// Sample times of a span: `start`, every multiple of `dt` strictly inside, `end`.
fn sample_times(start: f64, end: f64, dt: f64) -> Vec<f64> {
    let mut times = vec![start];
    let mut j = (start / dt).floor() as i64 + 1;
    loop {
        let t = j as f64 * dt;
        if t >= end - 1e-9 {
            break;
        }
        if t > start + 1e-9 {
            times.push(t);
        }
        j += 1;
    }
    times.push(end);
    times
}

fn exogenous(i: usize, tr: &Trajectory, patch: &Patch, dt: f64) -> ExportExogenous {
    // Every knot is a sample too, so straight lines between samples are the motion exactly
    // whatever `dt` (with a `dt` that divides the grid step the knots are samples already).
    let mut times = sample_times(tr.t_start, tr.t_end, dt);
    times.extend(tr.times(&patch.grid));
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    let samples = times
        .into_iter()
        .map(|t| {
            let (p, _) = tr.sample(t, &patch.grid);
            [t, f64::from(p.x), f64::from(p.y)]
        })
        .collect();
    ExportExogenous {
        id: i,
        input: [tr.input.face, tr.input.point],
        output: [tr.output.face, tr.output.point],
        samples,
    }
}

fn one_patch(id: u64, patch: &Patch, origin: [f64; 2], dt: f64) -> ExportPatch {
    let period = patch.period();
    ExportPatch {
        id,
        template: patch.template.clone(),
        origin,
        polygon: patch.polygon.vertices().iter().map(|v| xy(*v)).collect(),
        faces: patch
            .faces
            .iter()
            .map(|f| ExportFace {
                pattern: f.pattern.name.clone(),
                points: f
                    .pattern
                    .points
                    .iter()
                    .map(|p| ExportPoint {
                        p: xy(f.position(p)),
                        t: p.t,
                        dir: if f.is_input(p) { "in" } else { "out" },
                        speed: p.speed,
                    })
                    .collect(),
            })
            .collect(),
        statics: patch
            .statics
            .iter()
            .map(|s| match &s.shape {
                Outline::Circle { centre, radius } => ExportStatic {
                    kind: s.kind.clone(),
                    circle: Some(ExportCircle { c: xy(*centre), r: *radius }),
                    polygon: None,
                },
                Outline::Polygon(v) => ExportStatic {
                    kind: s.kind.clone(),
                    circle: None,
                    polygon: Some(v.iter().map(|p| xy(*p)).collect()),
                },
            })
            .collect(),
        endogenous: patch
            .endogenous
            .iter()
            .map(|o| ExportEndogenous {
                kind: o.kind.clone(),
                radius: o.radius,
                samples: sample_times(0.0, period, dt)
                    .into_iter()
                    .map(|t| {
                        // Phase π is phase 0: the closing sample equals the first.
                        let p = o.position(if t >= period { 0.0 } else { t }, period);
                        [t, f64::from(p.x), f64::from(p.y)]
                    })
                    .collect(),
            })
            .collect(),
        exogenous: patch.trajectories.iter().enumerate().map(|(i, tr)| exogenous(i, tr, patch, dt)).collect(),
    }
}

/// Builds the export document for `patches` (id, patch) of a library of `period` and
/// `limits`, sampled every `sample_dt` seconds (origins zero, no links).
/// Precondition: `sample_dt` is at least a millisecond (the CLI checks it) and the patches
/// passed `verify()`.
#[must_use]
pub fn export_document(period: f64, limits: &WalkerLimits, patches: &[(u64, Patch)], sample_dt: f64) -> ExportDocument {
    let placed: Vec<(u64, &Patch, [f64; 2])> = patches.iter().map(|(id, p)| (*id, p, [0.0, 0.0])).collect();
    export_world(period, limits, &placed, Vec::new(), sample_dt)
}

/// Builds the export document of a world: patches (id, patch, world origin) and the links
/// between them. Same preconditions as [`export_document`].
#[must_use]
pub fn export_world(
    period: f64,
    limits: &WalkerLimits,
    patches: &[(u64, &Patch, [f64; 2])],
    links: Vec<ExportLink>,
    sample_dt: f64,
) -> ExportDocument {
    ExportDocument {
        format: "crowdpatch-export",
        version: 1,
        period,
        walker_radius: limits.radius,
        limits: ExportLimits { v_min: limits.v_min, v_max: limits.v_max },
        patches: patches.iter().map(|(id, p, o)| one_patch(*id, p, *o, sample_dt)).collect(),
        links,
    }
}

/// Why a streamed export stopped.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The writer failed (disk full, closed pipe, …); the document written so far is cut short.
    #[error("writing the export: {0}")]
    Io(#[from] std::io::Error),
    /// The next write would pass [`MAX_EXPORT_BYTES`]; nothing past the limit is written.
    /// Raise `--sample-dt` or export fewer patches.
    #[error(
        "the export would be larger than {} GiB (the limit, MAX_EXPORT_BYTES); raise --sample-dt or export fewer patches (--patch)",
        MAX_EXPORT_BYTES >> 30
    )]
    TooLarge,
}

/// The fields of [`ExportDocument`] before its patches, in its order.
#[derive(Serialize)]
struct Header<'a> {
    format: &'static str,
    version: u32,
    period: f64,
    walker_radius: f32,
    limits: &'a ExportLimits,
}

/// Writes an export document to `W` one patch at a time: the text is exactly
/// `serde_json::to_string` of the [`ExportDocument`] with the same patches and links (tested),
/// but only one patch is in memory at once, and the document stops at [`MAX_EXPORT_BYTES`].
pub struct ExportStream<W: Write> {
    out: W,
    written: u64,
    patches: usize,
}

impl<W: Write> ExportStream<W> {
    /// Writes the header of a document of `period` and `limits` and opens its patch list.
    pub fn begin(out: W, period: f64, limits: &WalkerLimits) -> Result<Self, ExportError> {
        let header = Header {
            format: "crowdpatch-export",
            version: 1,
            period,
            walker_radius: limits.radius,
            limits: &ExportLimits { v_min: limits.v_min, v_max: limits.v_max },
        };
        let mut text = serde_json::to_string(&header).map_err(std::io::Error::from)?;
        // Reopen the object: its patches and links follow.
        text.pop();
        text.push_str(",\"patches\":[");
        let mut stream = Self { out, written: 0, patches: 0 };
        stream.put(text.as_bytes())?;
        Ok(stream)
    }

    fn put(&mut self, bytes: &[u8]) -> Result<(), ExportError> {
        self.written += bytes.len() as u64;
        if self.written > MAX_EXPORT_BYTES {
            return Err(ExportError::TooLarge);
        }
        self.out.write_all(bytes)?;
        Ok(())
    }

    /// Appends patch `id` at world `origin`, sampled every `sample_dt` seconds (same
    /// preconditions as [`export_document`]).
    pub fn patch(&mut self, id: u64, patch: &Patch, origin: [f64; 2], sample_dt: f64) -> Result<(), ExportError> {
        let text = serde_json::to_vec(&one_patch(id, patch, origin, sample_dt)).map_err(std::io::Error::from)?;
        if self.patches > 0 {
            self.put(b",")?;
        }
        self.put(&text)?;
        self.patches += 1;
        Ok(())
    }

    /// Closes the patch list, writes `links` and returns the writer (not flushed).
    pub fn finish(mut self, links: &[ExportLink]) -> Result<W, ExportError> {
        let links = serde_json::to_vec(links).map_err(std::io::Error::from)?;
        self.put(b"],\"links\":")?;
        self.put(&links)?;
        self.put(b"}")?;
        Ok(self.out)
    }

    /// Patches written so far.
    #[must_use]
    pub fn patches(&self) -> usize {
        self.patches
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two real street patches, generated once.
    fn two_patches() -> Vec<(u64, Patch)> {
        let data = crate::template::DataSet::embedded().unwrap();
        let config = crate::patch::GenerationConfig::default();
        let template = &data.templates["street"];
        (0..40u64)
            .filter_map(|seed| {
                let input = crate::library::random_input(template, &data, 3, seed, 10.0, &config).ok()?;
                crate::patch::generate(&input, template, &data, &config).ok()
            })
            .take(2)
            .enumerate()
            .map(|(id, p)| (id as u64, p))
            .collect()
    }

    #[test]
    fn a_streamed_export_is_the_document_written_whole() {
        let patches = two_patches();
        let limits = WalkerLimits::default();
        let links = vec![ExportLink { from: [0, 1], to: [1, 0] }];
        let placed: Vec<_> = patches.iter().map(|(id, p)| (*id, p, [*id as f64 * 8.0, -2.5])).collect();
        let whole = serde_json::to_string(&export_world(10.0, &limits, &placed, links.clone(), 0.05)).unwrap();
        let mut stream = ExportStream::begin(Vec::new(), 10.0, &limits).unwrap();
        for (id, p, origin) in &placed {
            stream.patch(*id, p, *origin, 0.05).unwrap();
        }
        assert_eq!(stream.patches(), 2);
        let text = String::from_utf8(stream.finish(&links).unwrap()).unwrap();
        assert_eq!(text, whole);
        // An empty document too.
        let empty = ExportStream::begin(Vec::new(), 10.0, &limits).unwrap().finish(&[]).unwrap();
        assert_eq!(
            String::from_utf8(empty).unwrap(),
            serde_json::to_string(&export_world(10.0, &limits, &[], vec![], 0.05)).unwrap()
        );
    }

    #[test]
    fn sample_times_cover_span_on_multiples() {
        let t = sample_times(0.33, 1.0, 0.25);
        assert_eq!(t, vec![0.33, 0.5, 0.75, 1.0]);
        let t = sample_times(0.5, 1.0, 0.25);
        assert_eq!(t, vec![0.5, 0.75, 1.0]);
    }
}
