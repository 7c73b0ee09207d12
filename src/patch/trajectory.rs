//! Exogenous trajectories as stored and played: the crossings they join, their knots, and
//! the segments and motions they are evaluated by.
//!
//! A trajectory is piecewise linear in patch time `s`: knot 0 at the input crossing
//! (`t_start ∈ [0, π)`), then one knot per phase-grid step (grid index `first_knot`, …), then
//! the output crossing at `t_end` (≡ the output's `t` mod π; `t_end − t_start` may exceed π,
//! up to [`MAX_PERIODS`]). Interior knots sit on the phase grid so that every walker present
//! at a phase sample, whatever its lap, has a knot there: that is what lets the solver's
//! periodic space-time work with plain arrays, and what makes τ(0) = τ(π) hold by
//! construction.

use glam::Vec2;
use serde::{Deserialize, Serialize};

use crate::geom::Motion;
use crate::time::PhaseGrid;

/// Longest trajectory accepted, in periods (generation uses at most 4 extra periods).
pub const MAX_PERIODS: f64 = 5.0;

/// Which crossing: face index and point index in that face's pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct IoRef {
    /// Index into [`Patch::faces`](super::Patch::faces) (portals follow the polygon's faces).
    pub face: u16,
    /// Index into that face's pattern's crossings.
    pub point: u16,
}

/// One exogenous trajectory, from an input crossing to an output crossing, in patch time.
///
/// Knots: `points[0]` at `t_start` (the input crossing), then one knot per phase-grid step
/// from grid index `first_knot`, then `points[last]` at `t_end` (the output crossing).
/// `t_start ∈ [0, π)`; `t_end − t_start` may exceed π: the walker is then present more than
/// once at a phase (the book's split into two humans at a waypoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    /// The input crossing it starts at.
    pub input: IoRef,
    /// The output crossing it ends at, on another face.
    pub output: IoRef,
    /// Patch time of the input crossing, seconds, in `[0, π)`.
    pub t_start: f64,
    /// Patch time of the output crossing, seconds: after `t_start`, at most `MAX_PERIODS`
    /// periods later, ≡ the output's `t` mod π.
    pub t_end: f64,
    /// Phase-grid index of the first interior knot (`points[1]`); later knots follow one step
    /// apart.
    pub first_knot: i64,
    /// Knot positions, patch-local metres: the input crossing, the interior knots, then the
    /// output crossing.
    pub points: Vec<Vec2>,
}

impl Trajectory {
    /// Time of knot `i`.
    #[must_use]
    pub fn knot_time(&self, i: usize, grid: &PhaseGrid) -> f64 {
        if i == 0 {
            self.t_start
        } else if i + 1 >= self.points.len() {
            self.t_end
        } else {
            grid.time(self.first_knot + i as i64 - 1)
        }
    }

    /// Times of all knots.
    #[must_use]
    pub fn times(&self, grid: &PhaseGrid) -> Vec<f64> {
        (0..self.points.len()).map(|i| self.knot_time(i, grid)).collect()
    }

    /// Position and velocity at patch time `s ∈ [t_start, t_end]` (clamped), by linear
    /// interpolation between knots: the runtime's interpolation (one segment, as the
    /// world's population evaluates it).
    #[must_use]
    pub fn sample(&self, s: f64, grid: &PhaseGrid) -> (Vec2, Vec2) {
        let n = self.points.len();
        if n < 2 {
            return (self.points.first().copied().unwrap_or(Vec2::NAN), Vec2::ZERO);
        }
        let s = s.clamp(self.t_start, self.t_end);
        // Segment index i: between knot i and i + 1.
        let i = if s < grid.time(self.first_knot) {
            0
        } else {
            let g = grid.floor_index(s) - self.first_knot + 1;
            (g.max(0) as usize).min(n - 2)
        };
        Segment::new(self.knot_time(i, grid), self.knot_time(i + 1, grid), self.points[i], self.points[i + 1]).at(s)
    }

    /// Duration in seconds.
    #[must_use]
    pub fn duration(&self) -> f64 {
        self.t_end - self.t_start
    }

    /// Path length in metres.
    #[must_use]
    pub fn length(&self) -> f32 {
        self.points.windows(2).map(|w| w[0].distance(w[1])).sum()
    }
}

/// One piece of a trajectory between two knots, as the runtime plays it: its start time and
/// position and its constant velocity (computed once, so playing it is a multiply-add).
/// [`Trajectory::sample`] and the world's population both play segments made by
/// [`Segment::new`], so they give the same bits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Segment {
    pub t0: f64,
    pub p0: Vec2,
    pub velocity: Vec2,
}

impl Segment {
    /// The segment from knot `(t0, p0)` to knot `(t1, p1)`. A segment of no duration (two
    /// knots at one time) stands still at `p1`.
    #[inline]
    #[must_use]
    pub fn new(t0: f64, t1: f64, p0: Vec2, p1: Vec2) -> Self {
        let dt = t1 - t0;
        if dt > 0.0 { Self { t0, p0, velocity: (p1 - p0) / dt as f32 } } else { Self::still(t0, p1) }
    }

    /// Standing at `p` from `t0` on.
    #[inline]
    #[must_use]
    pub fn still(t0: f64, p: Vec2) -> Self {
        Self { t0, p0: p, velocity: Vec2::ZERO }
    }

    /// Position and velocity at time `s` (no clamping: the caller chose the segment).
    #[inline]
    #[must_use]
    pub fn at(&self, s: f64) -> (Vec2, Vec2) {
        (self.p0 + self.velocity * (s - self.t0) as f32, self.velocity)
    }
}

/// A trajectory's knots as a motion for exact distance queries, with its times kept alive.
pub(crate) struct OwnedMotion {
    pub times: Vec<f64>,
    pub points: Vec<Vec2>,
}

impl OwnedMotion {
    pub fn motion(&self, shift: f64) -> Motion<'_> {
        Motion { times: &self.times, points: &self.points, shift }
    }
}
