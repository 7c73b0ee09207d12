//! Gait parameters (see the folder's model): cycle frequency, stride and stance fraction of
//! walks and runs at a speed, scaled for the template's leg length, and the library's speeds.

use crate::crowd::assets::skeleton::Proportions;

/// Keyframe rate of the skeletal clips, Hz.
pub const KEYFRAME_RATE: f32 = 30.0;
/// Speed range [`walk`](super::walk) accepts (clamped), m/s.
pub const WALK_RANGE: (f32, f32) = (0.2, 2.6);
/// Speed range [`run`](super::run) accepts (clamped), m/s.
pub const RUN_RANGE: (f32, f32) = (1.8, 7.0);
/// Hip height of the reference (man) template the gait formulas were fitted for, m.
pub(super) const REFERENCE_LEG: f32 = 0.52 * 1.78;
/// Legs never fully straighten: IK targets are kept within this fraction of the leg's length
/// (walks; runs keep a little more knee bend, which also keeps the keyframe interpolation of
/// the fast-swinging stance leg from dipping the foot into the ground).
pub(super) const REACH: f32 = 0.99;
pub(super) const RUN_REACH: f32 = 0.985;

/// Walk speeds of the library: every 0.1 m/s from 0.5 to 2.0.
#[must_use]
pub fn walk_speeds() -> Vec<f32> {
    (5..=20).map(|k| k as f32 / 10.0).collect()
}

/// Run speeds of the library: every 0.25 m/s from 2.5 to 4.0.
#[must_use]
pub fn run_speeds() -> Vec<f32> {
    (10..=16).map(|k| k as f32 / 4.0).collect()
}

/// Parameters of a gait cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gait {
    /// m/s.
    pub speed: f32,
    /// Gait cycles (strides) per second.
    pub frequency: f32,
    /// Distance travelled per cycle, m (`speed / frequency`).
    pub stride: f32,
    /// Fraction of the cycle a foot is on the ground.
    pub stance: f32,
    /// `true` for a run (a flight phase: stance under half the cycle), `false` for a walk (double support).
    pub running: bool,
}

fn leg_scale(p: &Proportions) -> f32 {
    let leg = (p.leg_fraction * p.height).max(0.1);
    (REFERENCE_LEG / leg).sqrt()
}

fn clamp_speed(v: f32, range: (f32, f32)) -> f32 {
    if v.is_finite() { v.clamp(range.0, range.1) } else { range.0 }
}

/// The walking gait at `speed` (clamped to [`WALK_RANGE`]).
#[must_use]
pub fn walk_gait(p: &Proportions, speed: f32) -> Gait {
    let v = clamp_speed(speed, WALK_RANGE);
    let frequency = 0.80 * v.powf(0.5) * leg_scale(p);
    Gait {
        speed: v,
        frequency,
        stride: v / frequency,
        stance: (0.67 - 0.06 * v * leg_scale(p)).clamp(0.53, 0.7),
        running: false,
    }
}

/// The running gait at `speed` (clamped to [`RUN_RANGE`]).
#[must_use]
pub fn run_gait(p: &Proportions, speed: f32) -> Gait {
    let v = clamp_speed(speed, RUN_RANGE);
    let frequency = 1.25 * v.powf(0.15) * leg_scale(p);
    Gait {
        speed: v,
        frequency,
        stride: v / frequency,
        stance: (0.44 - 0.06 * (v * leg_scale(p) - 2.5)).clamp(0.28, 0.46),
        running: true,
    }
}
