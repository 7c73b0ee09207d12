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

impl Default for WalkerLimits {
    fn default() -> Self {
        Self { radius: 0.3, v_min: 0.5, v_max: 2.0, v_pref: 1.3, a_max: 4.0 }
    }
}

/// How long before and after a border crossing a walker is held on the edge normal, s.
/// Patterns keep their points apart over this horizon; patches pin the crossing this long.
pub const CROSSING_HORIZON: f64 = 1.0;
