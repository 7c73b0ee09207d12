use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::IoRef;
use crate::geom::Motion;
use crate::time::PhaseGrid;

/// One exogenous trajectory, from an input crossing to an output crossing, in patch time.
///
/// Knots: `points[0]` at `t_start` (the input crossing), then one knot per phase-grid step
/// from grid index `first_knot`, then `points[last]` at `t_end` (the output crossing).
/// `t_start ∈ [0, π)`; `t_end − t_start` may exceed π: the walker is then present more than
/// once at a phase (the book's split into two humans at a waypoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trajectory {
    pub input: IoRef,
    pub output: IoRef,
    pub t_start: f64,
    pub t_end: f64,
    pub first_knot: i64,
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
    /// interpolation between knots: the runtime's interpolation.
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
        let (t0, t1) = (self.knot_time(i, grid), self.knot_time(i + 1, grid));
        let (p0, p1) = (self.points[i], self.points[i + 1]);
        let dt = t1 - t0;
        if dt <= 0.0 {
            return (p1, Vec2::ZERO);
        }
        let v = (p1 - p0) / dt as f32;
        let a = ((s - t0) / dt) as f32;
        (p0 + (p1 - p0) * a, v)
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
