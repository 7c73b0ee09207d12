//! Walker limits shared by patterns, patch generation and verification.

use serde::{Deserialize, Serialize};

/// Physical limits of walking humans (exogenous objects).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WalkerLimits {
    /// Body radius in metres (default 0.3).
    pub radius: f32,
    /// Slowest walking speed, m/s (default 0.5).
    pub v_min: f32,
    /// Fastest walking speed, m/s (default 2.0).
    pub v_max: f32,
    /// Preferred speed, m/s (default 1.3); each walker draws its own around it.
    pub v_pref: f32,
    /// Largest acceleration between two trajectory segments, m/s² (default 4).
    pub a_max: f32,
}

impl WalkerLimits {
    /// The limits every command bakes with; a constant so that data files can be range-checked
    /// against them at load (a pattern's crossing speeds, see `pattern::SPEED_RANGE`).
    pub const DEFAULT: Self = Self { radius: 0.3, v_min: 0.5, v_max: 2.0, v_pref: 1.3, a_max: 4.0 };
}

impl Default for WalkerLimits {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// How long before and after a border crossing a walker is held on the edge normal, s.
/// Patterns keep their points apart over this horizon; patches pin the crossing this long.
pub const CROSSING_HORIZON: f64 = 1.0;

/// Shortest period π a library or a world may have, seconds: a crossing is held on the edge
/// normal [`CROSSING_HORIZON`] before and after it, so shorter periods leave walkers no
/// time to cross a patch (every draw is rejected).
pub const PERIOD_MIN: f64 = 2.0;
/// Longest period π, seconds (the book's is 10 s): beyond about half a minute the walkers of
/// an 8 m patch must dawdle below the slowest walking speed and most draws are rejected.
pub const PERIOD_MAX: f64 = 60.0;
/// Phase-grid steps h the command line accepts, seconds: the grid has at most
/// `PERIOD_MAX / STEP_MIN` steps, and the rounded step plus the crossing hold stays within
/// [`CROSSING_HORIZON`] for every period in range.
pub const STEP_MIN: f64 = 0.01;
pub const STEP_MAX: f64 = 0.5;
/// Most worker threads any command starts.
pub const MAX_THREADS: usize = 256;
