//! What [`verify`](super::verify) reports: the broken conditions with their numbers
//! ([`Violation`], and how each reads), and the patch's measured extremes.

use std::fmt;

/// Which end of a trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum End {
    Input,
    Output,
}

/// One broken condition, with the numbers that break it.
#[derive(Clone, Debug, PartialEq)]
pub enum Violation {
    /// The patch's data is not self-consistent (or not finite): nothing else was checked.
    Structure {
        what: String,
    },
    BadReference {
        trajectory: usize,
        end: End,
    },
    WrongDirection {
        trajectory: usize,
        end: End,
    },
    SameFace {
        trajectory: usize,
        face: u16,
    },
    CrossingUse {
        face: u16,
        point: u16,
        uses: usize,
    },
    BoundaryPosition {
        trajectory: usize,
        end: End,
        error: f64,
    },
    BoundaryTime {
        trajectory: usize,
        end: End,
        error: f64,
    },
    BoundaryVelocity {
        trajectory: usize,
        end: End,
        error: f64,
    },
    KnotLayout {
        trajectory: usize,
        why: String,
    },
    Periodicity {
        time: f64,
        error: f64,
    },
    WalkerClearance {
        a: usize,
        b: usize,
        time: f64,
        distance: f64,
        required: f64,
    },
    ObstacleClearance {
        trajectory: usize,
        obstacle: usize,
        distance: f64,
        required: f64,
    },
    EndogenousClearance {
        trajectory: usize,
        object: usize,
        time: f64,
        distance: f64,
        required: f64,
    },
    Speed {
        trajectory: usize,
        segment: usize,
        speed: f64,
    },
    Acceleration {
        trajectory: usize,
        knot: usize,
        acceleration: f64,
    },
    Outside {
        trajectory: usize,
        knot: usize,
        distance: f64,
    },
    EndogenousOutside {
        object: usize,
        distance: f64,
    },
    EndogenousSpeed {
        object: usize,
        speed: f64,
    },
    /// An endogenous loop does not close: the step from its last sample back to its first
    /// (phase π to phase 0) is longer than any other step of the loop allows.
    EndogenousOpen {
        object: usize,
        gap: f64,
        allowed: f64,
    },
    /// A crossing on a polygon face is not held on the edge normal for `(r + HOLD_DEPTH) /
    /// speed` after the input (before the output): at `time` the walker is `deviation` metres
    /// from position + velocity · (t − t_cross). The neighbour patch relies on that stretch
    /// (it is its ghost).
    HeldCrossing {
        trajectory: usize,
        end: End,
        time: f64,
        deviation: f64,
    },
    /// A walker comes closer than a body radius to a face of the polygon (the line through
    /// it) outside its own held crossings: the closest such moment on that face.
    FaceClearance {
        trajectory: usize,
        face: usize,
        time: f64,
        distance: f64,
        required: f64,
    },
    /// A walker comes too close to the ghost of crossing `face`/`point`: the neighbour's
    /// walker held on the edge normal on the other side of the edge.
    GhostClearance {
        trajectory: usize,
        face: u16,
        point: u16,
        time: f64,
        distance: f64,
        required: f64,
    },
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use Violation::*;
        match self {
            Structure { what } => write!(f, "broken patch data: {what}"),
            BadReference { trajectory, end } => {
                write!(f, "trajectory {trajectory}: {end:?} refers to no crossing")
            }
            WrongDirection { trajectory, end } => {
                write!(f, "trajectory {trajectory}: {end:?} crossing goes the other way")
            }
            SameFace { trajectory, face } => {
                write!(f, "trajectory {trajectory}: enters and leaves through face {face}")
            }
            CrossingUse { face, point, uses } => {
                write!(f, "crossing {face}/{point} is used by {uses} trajectories, not 1")
            }
            BoundaryPosition { trajectory, end, error } => {
                write!(f, "trajectory {trajectory}: {end:?} position off by {error:.3e} m")
            }
            BoundaryTime { trajectory, end, error } => {
                write!(f, "trajectory {trajectory}: {end:?} time off by {error:.3e} s")
            }
            BoundaryVelocity { trajectory, end, error } => {
                write!(f, "trajectory {trajectory}: {end:?} velocity off by {error:.3e} m/s")
            }
            KnotLayout { trajectory, why } => write!(f, "trajectory {trajectory}: {why}"),
            Periodicity { time, error } => {
                write!(f, "state at T = {time} differs from T + π by {error:.3e} m")
            }
            WalkerClearance { a, b, time, distance, required } => {
                write!(f, "walkers {a} and {b} are {distance:.3} m apart at t = {time:.3} s (need {required:.3})")
            }
            ObstacleClearance { trajectory, obstacle, distance, required } => {
                write!(
                    f,
                    "trajectory {trajectory} passes {distance:.3} m from obstacle {obstacle} (need {required:.3})"
                )
            }
            EndogenousClearance { trajectory, object, time, distance, required } => write!(
                f,
                "trajectory {trajectory} passes {distance:.3} m from endogenous object {object} at t = {time:.3} (need {required:.3})"
            ),
            Speed { trajectory, segment, speed } => {
                write!(f, "trajectory {trajectory}, segment {segment}: speed {speed:.3} m/s")
            }
            Acceleration { trajectory, knot, acceleration } => {
                write!(f, "trajectory {trajectory}, knot {knot}: acceleration {acceleration:.2} m/s²")
            }
            Outside { trajectory, knot, distance } => {
                write!(f, "trajectory {trajectory}, knot {knot}: {distance:.3} m outside the patch")
            }
            EndogenousOutside { object, distance } => {
                write!(f, "endogenous object {object}: {distance:.3} m outside the patch")
            }
            EndogenousSpeed { object, speed } => {
                write!(f, "endogenous object {object} moves at {speed:.2} m/s (loop not closed?)")
            }
            EndogenousOpen { object, gap, allowed } => write!(
                f,
                "endogenous object {object}: its loop jumps {gap:.4} m from its last sample back to its first (its steps allow {allowed:.4})"
            ),
            HeldCrossing { trajectory, end, time, deviation } => write!(
                f,
                "trajectory {trajectory}: {end:?} crossing not held on the edge normal, {deviation:.4} m off it at t = {time:.3} s"
            ),
            FaceClearance { trajectory, face, time, distance, required } => write!(
                f,
                "trajectory {trajectory} is {distance:.3} m from face {face} at t = {time:.3} s, outside its held crossings (need {required:.3})"
            ),
            GhostClearance { trajectory, face, point, time, distance, required } => write!(
                f,
                "trajectory {trajectory} passes {distance:.3} m from the ghost of crossing {face}/{point} (the neighbour's walker) at t = {time:.3} s (need {required:.3})"
            ),
        }
    }
}

/// Measured extremes of a patch, for reports.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VerifyStats {
    pub min_walker_distance: f64,
    pub min_obstacle_clearance: f64,
    pub min_speed: f64,
    pub max_speed: f64,
    pub max_acceleration: f64,
    pub trajectories: usize,
    pub mean_present: f64,
}

/// Result of [`verify`](super::verify).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VerifyReport {
    pub violations: Vec<Violation>,
    pub stats: VerifyStats,
}

impl VerifyReport {
    #[must_use]
    pub fn is_ok(&self) -> bool {
        self.violations.is_empty()
    }

    /// Deepest overlap between walkers below contact (2r), metres; 0 if none.
    #[must_use]
    pub fn deepest_overlap(&self, radius: f32) -> f64 {
        (2.0 * f64::from(radius) - self.stats.min_walker_distance).max(0.0)
    }
}
