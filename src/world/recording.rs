//! Trajectory files: what the walkers of a placed world do, frame by frame, in the layout of
//! the ETH and UCY pedestrian recordings (`frame, id, x, y, vx, vy`) as CSV, or one JSON
//! object per frame (JSON Lines), for analysis tools and other engines.
//!
//! The walkers are those of the runtime [`Population`]: ids are stable across links (a
//! walker handed to the neighbouring patch keeps its id), new ids appear only at the
//! region's boundary. Positions are world metres (f64, `origin + local`), velocities m/s,
//! written in Rust's shortest round-trip form: reading a file back gives the bits
//! [`Population::evaluate`] gave.

use std::collections::HashSet;
use std::io::Write;
use std::sync::Arc;

use glam::DVec2;

use super::population::{Placed, Population, WalkerView};
use crate::patch::Patch;

/// The header line of a CSV trajectory file.
pub const CSV_HEADER: &str = "frame,id,x,y,vx,vy";

/// Frame steps a recording accepts, s (the export's sampling step range).
pub const FRAME_DT_RANGE: (f64, f64) = (0.001, 60.0);
/// Durations a recording accepts, s.
pub const DURATION_RANGE: (f64, f64) = (0.0, 3600.0);
/// Most frames one recording writes (a bound on the work, not on memory: frames stream).
pub const MAX_FRAMES: u64 = 1_000_000;
/// Space between patches laid side by side ([`gallery`]), m: more than any walker reach, so
/// no nearest neighbour crosses from one patch to the next.
pub const GALLERY_GAP: f32 = 5.0;

/// How a trajectory file is written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RecordingFormat {
    /// `frame,id,x,y,vx,vy`, one walker per line, a header line first.
    Csv,
    /// One JSON object per frame: `{"frame", "t", "walkers": [{"id", "patch", "x", "y", "vx", "vy"}]}`.
    Jsonl,
}

/// What to record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RecordingOptions {
    /// Time between frames, s (in [`FRAME_DT_RANGE`]).
    pub frame_dt: f64,
    /// Recorded time, s (in [`DURATION_RANGE`]): frames `0..=floor(duration / frame_dt)`.
    pub duration: f64,
    /// Absolute time of frame 0, s (finite).
    pub start: f64,
}

/// What a recording wrote.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct RecordingSummary {
    /// Frames written.
    pub frames: u64,
    /// Walker rows (walkers summed over frames).
    pub rows: u64,
    /// Distinct walker ids.
    pub walkers: u64,
}

/// Why a recording could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    /// A [`RecordingOptions`] value is not finite or outside its range.
    #[error("{field} {value} is outside {lo}..={hi} {unit}")]
    Range {
        /// Which option: "the frame step", "the duration" or "the start time".
        field: &'static str,
        /// The value given.
        value: f64,
        /// Smallest accepted value, inclusive.
        lo: f64,
        /// Largest accepted value, inclusive.
        hi: f64,
        /// The unit of the value and its range.
        unit: &'static str,
    },
    /// More than [`MAX_FRAMES`] frames; raise the frame step or shorten the duration.
    #[error(
        "the recording would hold {frames} frames, more than {MAX_FRAMES}; raise the frame step or shorten the duration"
    )]
    TooManyFrames {
        /// Frames the options ask for.
        frames: u64,
    },
    /// No placed patch was given.
    #[error("nothing to record: no patch was given")]
    Empty,
    /// The patches do not all share one period π (one population plays one period).
    #[error("patch {id} has period {period} s where the first has {first} s: one recording plays one period")]
    Period {
        /// Id of the first patch whose period differs.
        id: u64,
        /// Its period, seconds.
        period: f64,
        /// The first patch's period, seconds.
        first: f64,
    },
    /// Writing a frame to the output failed.
    #[error("writing the recording: {0}")]
    Io(#[from] std::io::Error),
}

impl RecordingOptions {
    /// The number of frames, checked against the ranges.
    ///
    /// # Errors
    /// [`RecordingError::Range`] naming the field out of its range, or
    /// [`RecordingError::TooManyFrames`].
    pub fn frames(&self) -> Result<u64, RecordingError> {
        let check = |field, value: f64, (lo, hi): (f64, f64), unit| {
            if value.is_finite() && (lo..=hi).contains(&value) {
                Ok(())
            } else {
                Err(RecordingError::Range { field, value, lo, hi, unit })
            }
        };
        check("the frame step", self.frame_dt, FRAME_DT_RANGE, "s")?;
        check("the duration", self.duration, DURATION_RANGE, "s")?;
        check("the start time", self.start, (-1e12, 1e12), "s")?;
        // The ranges bound the quotient (≤ 3.6e6): the cast is exact.
        let frames = (self.duration / self.frame_dt + 1e-9).floor() as u64 + 1;
        if frames > MAX_FRAMES {
            return Err(RecordingError::TooManyFrames { frames });
        }
        Ok(frames)
    }

    /// Absolute time of frame `k`: `start + k·frame_dt`, multiplied, not accumulated.
    #[must_use]
    pub fn time(&self, k: u64) -> f64 {
        self.start + k as f64 * self.frame_dt
    }
}

/// Library patches laid side by side along x, `GALLERY_GAP` apart, each its own scene (no
/// links): patch `id` keeps its id. A single patch stays at the origin.
#[must_use]
pub fn gallery(patches: Vec<(u64, Arc<Patch>)>) -> Vec<Placed> {
    let mut x = 0.0f64;
    patches
        .into_iter()
        .map(|(id, patch)| {
            let (lo, hi) = patch.polygon.bounds();
            let origin = DVec2::new(x - f64::from(lo.x), 0.0);
            x += f64::from(hi.x - lo.x + GALLERY_GAP);
            let faces = patch.polygon.len();
            Placed { id, patch, origin, neighbours: vec![None; faces] }
        })
        .collect()
}

/// Plays the walkers of `placed` frame by frame: `frame(k, t, views)` for every frame `k` of
/// `opts` at absolute time `t`, the views sorted by id (one frame in memory). Returns the
/// number of frames. What [`write_recording`] and the glTF export both record.
///
/// # Errors
/// Ranges of `opts` ([`RecordingOptions::frames`]), an empty `placed`, patches of different
/// periods, or what `frame` returns.
pub fn play_frames(
    placed: &[Placed],
    opts: &RecordingOptions,
    mut frame: impl FnMut(u64, f64, &[WalkerView]) -> std::io::Result<()>,
) -> Result<u64, RecordingError> {
    let frames = opts.frames()?;
    let first = placed.first().ok_or(RecordingError::Empty)?.patch.period();
    if let Some(p) = placed.iter().find(|p| p.patch.period() != first) {
        return Err(RecordingError::Period { id: p.id, period: p.patch.period(), first });
    }
    let mut population = Population::new(first, opts.start);
    for p in placed {
        population.load(p.clone());
    }
    let mut views = Vec::new();
    for k in 0..frames {
        population.advance(opts.time(k));
        population.evaluate(&mut views);
        // Population order moves as walkers come and go; a file reads better by id.
        views.sort_unstable_by_key(|v| v.id);
        frame(k, opts.time(k), &views)?;
    }
    Ok(frames)
}

/// Records the walkers of `placed` (streamed frame by frame: one frame in memory) to `out`.
///
/// # Errors
/// Those of [`play_frames`], or a write error.
pub fn write_recording<W: Write>(
    placed: &[Placed],
    opts: &RecordingOptions,
    format: RecordingFormat,
    mut out: W,
) -> Result<(W, RecordingSummary), RecordingError> {
    // Checked before the header is written.
    opts.frames()?;
    if format == RecordingFormat::Csv {
        writeln!(out, "{CSV_HEADER}")?;
    }
    let mut summary = RecordingSummary::default();
    let mut ids = HashSet::new();
    summary.frames = play_frames(placed, opts, |k, t, views| {
        summary.rows += views.len() as u64;
        ids.extend(views.iter().map(|v| v.id));
        match format {
            RecordingFormat::Csv => write_csv_frame(&mut out, k, views),
            RecordingFormat::Jsonl => write_jsonl_frame(&mut out, k, t, views),
        }
    })?;
    summary.walkers = ids.len() as u64;
    out.flush()?;
    Ok((out, summary))
}

fn write_csv_frame(out: &mut impl Write, frame: u64, views: &[WalkerView]) -> std::io::Result<()> {
    for v in views {
        let p = v.world();
        writeln!(out, "{frame},{},{},{},{},{}", v.id, p.x, p.y, v.velocity.x, v.velocity.y)?;
    }
    Ok(())
}

#[derive(serde::Serialize)]
struct JsonFrame<'a> {
    frame: u64,
    t: f64,
    walkers: &'a [JsonWalker],
}

#[derive(serde::Serialize)]
struct JsonWalker {
    id: u64,
    /// The world-unique id of the patch the walker is in.
    patch: u64,
    x: f64,
    y: f64,
    vx: f32,
    vy: f32,
}

fn write_jsonl_frame(out: &mut impl Write, frame: u64, t: f64, views: &[WalkerView]) -> std::io::Result<()> {
    let walkers: Vec<JsonWalker> = views
        .iter()
        .map(|v| {
            let p = v.world();
            JsonWalker { id: v.id, patch: v.patch, x: p.x, y: p.y, vx: v.velocity.x, vy: v.velocity.y }
        })
        .collect();
    serde_json::to_writer(&mut *out, &JsonFrame { frame, t, walkers: &walkers })?;
    writeln!(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(frame_dt: f64, duration: f64) -> RecordingOptions {
        RecordingOptions { frame_dt, duration, start: 0.0 }
    }

    #[test]
    fn frames_cover_the_duration_and_ranges_are_named() {
        assert_eq!(opts(0.4, 10.0).frames().unwrap(), 26);
        assert_eq!(opts(0.05, 0.0).frames().unwrap(), 1);
        // 0.1 · 3 is 0.30000000000000004: the last frame is not lost to rounding.
        assert_eq!(opts(0.1, 0.3).frames().unwrap(), 4);
        for (o, field) in [
            (opts(0.0, 10.0), "frame step"),
            (opts(f64::NAN, 10.0), "frame step"),
            (opts(0.1, -1.0), "duration"),
            (opts(0.1, 1e9), "duration"),
            (RecordingOptions { start: f64::INFINITY, ..opts(0.1, 1.0) }, "start time"),
        ] {
            let e = o.frames().unwrap_err().to_string();
            assert!(e.contains(field) && e.contains("..="), "{e}");
        }
        assert!(matches!(opts(0.001, 3600.0).frames(), Err(RecordingError::TooManyFrames { .. })));
    }

    #[test]
    fn nothing_to_record_is_an_error() {
        let e = write_recording(&[], &opts(0.1, 1.0), RecordingFormat::Csv, Vec::new()).unwrap_err();
        assert!(matches!(e, RecordingError::Empty));
    }
}
