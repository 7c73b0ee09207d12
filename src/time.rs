//! Periodic time. Absolute time is f64 seconds; a phase is its remainder modulo the period π.
//! Patch trajectories live on a phase grid of `N` steps of `h = π / N`, so every trajectory
//! active at a phase sample has a knot exactly there.

use serde::{Deserialize, Serialize};

/// Phase of absolute time `t` in `[0, period)`.
#[must_use]
pub fn phase(t: f64, period: f64) -> f64 {
    let p = t.rem_euclid(period);
    // rem_euclid can round up to `period` itself for tiny negative t.
    if p >= period { 0.0 } else { p }
}

/// Signed circular difference `a − b` folded into `[-period/2, period/2)`.
#[must_use]
pub fn circular_difference(a: f64, b: f64, period: f64) -> f64 {
    (a - b + 0.5 * period).rem_euclid(period) - 0.5 * period
}

/// The phase grid: `steps` samples per period.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseGrid {
    /// The period π, seconds (> 0).
    pub period: f64,
    /// Phase samples per period, `N` ≥ 1; the step is `h = π / N`.
    pub steps: u32,
}

impl PhaseGrid {
    /// The grid whose step is closest to `step` and divides `period` exactly.
    /// Precondition: `period > 0` and `step > 0` (checked by the caller's config validation).
    #[must_use]
    pub fn with_step(period: f64, step: f64) -> Self {
        let steps = (period / step).round().max(1.0) as u32;
        Self { period, steps }
    }

    /// The grid step `h = π / N`, seconds.
    #[must_use]
    pub fn step(&self) -> f64 {
        self.period / f64::from(self.steps)
    }

    /// Time of grid index `g` (any integer, also beyond one period).
    #[must_use]
    pub fn time(&self, g: i64) -> f64 {
        g as f64 * self.period / f64::from(self.steps)
    }

    /// Smallest grid index whose time is ≥ `t`.
    #[must_use]
    pub fn ceil_index(&self, t: f64) -> i64 {
        let mut g = (t / self.step()).ceil() as i64;
        while self.time(g) < t {
            g += 1;
        }
        while self.time(g - 1) >= t {
            g -= 1;
        }
        g
    }

    /// Largest grid index whose time is ≤ `t`.
    #[must_use]
    pub fn floor_index(&self, t: f64) -> i64 {
        let mut g = (t / self.step()).floor() as i64;
        while self.time(g) > t {
            g -= 1;
        }
        while self.time(g + 1) <= t {
            g += 1;
        }
        g
    }

    /// Phase sample index (0..steps) of grid index `g`.
    #[must_use]
    pub fn phase_index(&self, g: i64) -> usize {
        g.rem_euclid(i64::from(self.steps)) as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn phase_is_in_range_for_huge_and_negative_times() {
        for t in [0.0, 9.999_999_999, 10.0, -1e-18, -3.0, 1e9, 1e9 + 10.0] {
            let p = phase(t, 10.0);
            assert!((0.0..10.0).contains(&p), "{t} -> {p}");
        }
        assert_eq!(phase(1e9 + 3.25, 10.0), 3.25);
    }

    #[test]
    fn grid_indices_bracket_time() {
        let g = PhaseGrid::with_step(10.0, 0.1);
        assert_eq!(g.steps, 100);
        for t in [0.0, 0.05, 0.1, 3.3, 9.99, 10.0, 17.31] {
            assert!(g.time(g.ceil_index(t)) >= t);
            assert!(g.time(g.ceil_index(t) - 1) < t);
            assert!(g.time(g.floor_index(t)) <= t);
            assert!(g.time(g.floor_index(t) + 1) > t);
        }
        assert!((circular_difference(0.5, 9.5, 10.0) - 1.0).abs() < 1e-12);
    }
}
