//! The tolerances of [`verify`](super::verify): how far a finished patch may be off each
//! condition it must meet.

/// Tolerances of the boundary conditions (the numbers).
pub const POSITION_TOLERANCE: f64 = 1e-6;
pub const TIME_TOLERANCE: f64 = 1e-9;
pub const VELOCITY_TOLERANCE: f64 = 1e-3;
/// Clearances may fall short of contact by at most this, metres.
pub const CLEARANCE_SLACK: f64 = 0.01;
/// Speed limits hold to within this, m/s.
pub const SPEED_TOLERANCE: f64 = 1e-3;
/// Distance to a face may fall short of a body radius by at most this, metres: half the
/// walker–walker slack, so that two walkers on either side of a shared edge, each
/// `r − FACE_SLACK` from it, are still `2r − CLEARANCE_SLACK` apart.
pub const FACE_SLACK: f64 = 0.5 * CLEARANCE_SLACK;
/// Depth beyond a body radius to which a crossing is held on the edge normal, metres: a
/// walker is exempt from its own face's clearance for `(r + HOLD_DEPTH) / speed` after
/// (before) its crossing, and that stretch of a neighbour's walker is this patch's ghost.
pub const HOLD_DEPTH: f64 = 0.05;
/// How far a walker may stray from its crossing's held line (position + velocity · (t −
/// t_cross)) during the held stretch, metres. Positions are f32 (a few µm at 20 m) and the
/// boundary velocity may be off by [`VELOCITY_TOLERANCE`], which over a hold of about 0.3 s
/// is 0.3 mm; 1 mm admits both and is a tenth of [`CLEARANCE_SLACK`], so a neighbour's real
/// walker is within 1 mm of the ghost this patch was checked against.
pub const HELD_TOLERANCE: f64 = 1e-3;
/// How much longer than its longest other step the step that closes an endogenous loop (last
/// sample back to the first) may be: relative, and absolute in metres (f32 rounding).
pub const LOOP_CLOSURE_RELATIVE: f64 = 0.01;
pub const LOOP_CLOSURE_ABSOLUTE: f64 = 1e-4;
