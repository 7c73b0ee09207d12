//! What [`verify`](super::verify) reports: the broken conditions with their numbers
//! ([`Violation`], and how each reads), and the patch's measured extremes.

use std::fmt;

/// Which end of a trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum End {
    /// Its first knot, at the input crossing (`t_start`).
    Input,
    /// Its last knot, at the output crossing (`t_end`).
    Output,
}

/// One broken condition, with the numbers that break it.
#[derive(Clone, Debug, PartialEq)]
pub enum Violation {
    /// The patch's data is not self-consistent (or not finite): nothing else was checked.
    Structure {
        /// What is wrong, naming the face, crossing, object or trajectory.
        what: String,
    },
    /// An end of a trajectory refers to no crossing of the patch (no such face or point).
    BadReference {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// Which end.
        end: End,
    },
    /// The crossing at an end of a trajectory goes the other way: its input is an output of
    /// the patch, or its output an input.
    WrongDirection {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// Which end.
        end: End,
    },
    /// A trajectory enters and leaves the patch by the same face.
    SameFace {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// That face's index.
        face: u16,
    },
    /// A crossing is used by no trajectory or by several, not by exactly one.
    CrossingUse {
        /// Index of the crossing's face.
        face: u16,
        /// Index of the crossing in that face's pattern.
        point: u16,
        /// Trajectory ends that refer to it.
        uses: usize,
    },
    /// An end knot of a trajectory is more than 1e-6 m from its crossing's position.
    BoundaryPosition {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// Which end.
        end: End,
        /// Distance from the crossing's position, metres.
        error: f64,
    },
    /// An end time of a trajectory differs from its crossing's `t` (mod π) by more than 1e-9 s.
    BoundaryTime {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// Which end.
        end: End,
        /// Difference from the crossing's time, seconds.
        error: f64,
    },
    /// The velocity of a trajectory's first (last) segment differs from its crossing's (along
    /// the edge normal at the pattern's speed) by more than 1e-3 m/s.
    BoundaryVelocity {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// Which end.
        end: End,
        /// Size of the velocity difference, m/s.
        error: f64,
    },
    /// A trajectory's knots are unusable: fewer than 3, times not strictly increasing, or a
    /// start outside `[0, π)`. The checks that follow skip it.
    KnotLayout {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// What is wrong with the layout.
        why: String,
    },
    /// What the runtime plays at an absolute time is not what the data give there, evaluated
    /// without reducing time to a phase: a walker more than 0.1 mm off, missing or extra.
    Periodicity {
        /// The absolute time checked, seconds.
        time: f64,
        /// Largest distance between played and expected walkers, metres; infinite where a
        /// walker is missing or extra.
        error: f64,
    },
    /// Two walker instances come closer than 2r − [`CLEARANCE_SLACK`](super::CLEARANCE_SLACK).
    WalkerClearance {
        /// Index of the first trajectory.
        a: usize,
        /// Index of the second (may equal `a`: the same trajectory whole periods apart).
        b: usize,
        /// Patch time of `a` at the closest approach, seconds.
        time: f64,
        /// Their closest distance between centres, metres.
        distance: f64,
        /// The distance they must keep, metres.
        required: f64,
    },
    /// A trajectory passes closer than r − [`CLEARANCE_SLACK`](super::CLEARANCE_SLACK) to a
    /// static obstacle.
    ObstacleClearance {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// Index into [`Patch::statics`](crate::patch::Patch::statics).
        obstacle: usize,
        /// Closest distance from its segments to the obstacle's footprint, metres.
        distance: f64,
        /// The distance it must keep, metres.
        required: f64,
    },
    /// A walker comes closer to an endogenous object than its radius plus the object's, less
    /// [`CLEARANCE_SLACK`](super::CLEARANCE_SLACK).
    EndogenousClearance {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// Index into [`Patch::endogenous`](crate::patch::Patch::endogenous).
        object: usize,
        /// Patch time of the trajectory at the closest approach, seconds.
        time: f64,
        /// Closest distance between their centres, metres.
        distance: f64,
        /// The distance they must keep, metres.
        required: f64,
    },
    /// A segment's speed lies outside `[v_min, v_max]` by more than 1e-3 m/s.
    Speed {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// The segment, from knot `segment` to knot `segment + 1`.
        segment: usize,
        /// Its speed, m/s.
        speed: f64,
    },
    /// The change of velocity at a knot, over the mean duration of its two segments, exceeds
    /// `a_max` (by more than 0.1 %).
    Acceleration {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// The knot between the two segments.
        knot: usize,
        /// The acceleration there, m/s².
        acceleration: f64,
    },
    /// A knot of a trajectory lies more than 0.1 mm outside the polygon.
    Outside {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// Index of the knot.
        knot: usize,
        /// How far outside, metres.
        distance: f64,
    },
    /// A sample of an endogenous object lies outside the polygon.
    EndogenousOutside {
        /// Index into [`Patch::endogenous`](crate::patch::Patch::endogenous).
        object: usize,
        /// How far outside its farthest sample is, metres.
        distance: f64,
    },
    /// An endogenous object moves faster than 3 m/s between two samples (seam included).
    EndogenousSpeed {
        /// Index into [`Patch::endogenous`](crate::patch::Patch::endogenous).
        object: usize,
        /// Speed of the first step too fast, m/s.
        speed: f64,
    },
    /// An endogenous loop does not close: the step from its last sample back to its first
    /// (phase π to phase 0) is longer than any other step of the loop allows.
    EndogenousOpen {
        /// Index into [`Patch::endogenous`](crate::patch::Patch::endogenous).
        object: usize,
        /// Length of the step from the last sample back to the first, metres.
        gap: f64,
        /// Longest it may be: the loop's longest other step plus 1 % and 0.1 mm, metres.
        allowed: f64,
    },
    /// A crossing on a polygon face is not held on the edge normal for `(r + HOLD_DEPTH) /
    /// speed` after the input (before the output): at `time` the walker is `deviation` metres
    /// from position + velocity · (t − t_cross). The neighbour patch relies on that stretch
    /// (it is its ghost).
    HeldCrossing {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// Which end's crossing.
        end: End,
        /// Patch time of the largest deviation, seconds.
        time: f64,
        /// Distance from the held line there, metres (more than 1 mm).
        deviation: f64,
    },
    /// A walker comes closer than a body radius to a face of the polygon (the line through
    /// it) outside its own held crossings: the closest such moment on that face.
    FaceClearance {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// Index of the polygon face.
        face: usize,
        /// Patch time of the closest moment, seconds.
        time: f64,
        /// Signed distance to the face there, metres: negative outside the patch.
        distance: f64,
        /// The distance it must keep: a body radius less half the clearance slack, metres.
        required: f64,
    },
    /// A walker comes too close to the ghost of crossing `face`/`point`: the neighbour's
    /// walker held on the edge normal on the other side of the edge.
    GhostClearance {
        /// Index into [`Patch::trajectories`](crate::patch::Patch::trajectories).
        trajectory: usize,
        /// Index of the ghost's crossing's face.
        face: u16,
        /// Index of the ghost's crossing in that face's pattern.
        point: u16,
        /// Patch time of the trajectory at the closest approach, seconds.
        time: f64,
        /// Closest distance between the walker's and the ghost's centres, metres.
        distance: f64,
        /// The distance it must keep: 2r − [`CLEARANCE_SLACK`](super::CLEARANCE_SLACK), metres.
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
    /// Closest approach between any two walker instances, metres; NaN if no two are ever
    /// present at once.
    pub min_walker_distance: f64,
    /// Smallest distance from a walker's centre to a static obstacle's footprint or an
    /// endogenous object's edge, metres; infinite if the patch has none.
    pub min_obstacle_clearance: f64,
    /// Slowest segment speed of any trajectory, m/s.
    pub min_speed: f64,
    /// Fastest segment speed of any trajectory, m/s.
    pub max_speed: f64,
    /// Largest acceleration at any knot, m/s².
    pub max_acceleration: f64,
    /// Number of trajectories.
    pub trajectories: usize,
    /// Mean number of walkers present (Σ durations / π).
    pub mean_present: f64,
}

/// Result of [`verify`](super::verify).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct VerifyReport {
    /// Every broken condition found; empty for a valid patch.
    pub violations: Vec<Violation>,
    /// The patch's measured extremes (partial when the checks stopped early).
    pub stats: VerifyStats,
}

impl Violation {
    /// The trajectories the violation names (indices into
    /// [`Patch::trajectories`](crate::patch::Patch::trajectories)): none, one, or the two of a
    /// walker clearance (the same one twice when a trajectory meets itself a period apart).
    #[must_use]
    pub fn trajectories(&self) -> [Option<usize>; 2] {
        match *self {
            Self::WalkerClearance { a, b, .. } => [Some(a), Some(b)],
            Self::BadReference { trajectory, .. }
            | Self::WrongDirection { trajectory, .. }
            | Self::SameFace { trajectory, .. }
            | Self::BoundaryPosition { trajectory, .. }
            | Self::BoundaryTime { trajectory, .. }
            | Self::BoundaryVelocity { trajectory, .. }
            | Self::KnotLayout { trajectory, .. }
            | Self::ObstacleClearance { trajectory, .. }
            | Self::EndogenousClearance { trajectory, .. }
            | Self::Speed { trajectory, .. }
            | Self::Acceleration { trajectory, .. }
            | Self::Outside { trajectory, .. }
            | Self::HeldCrossing { trajectory, .. }
            | Self::FaceClearance { trajectory, .. }
            | Self::GhostClearance { trajectory, .. } => [Some(trajectory), None],
            Self::Structure { .. }
            | Self::CrossingUse { .. }
            | Self::Periodicity { .. }
            | Self::EndogenousOutside { .. }
            | Self::EndogenousSpeed { .. }
            | Self::EndogenousOpen { .. } => [None, None],
        }
    }
}

impl VerifyReport {
    /// Whether the patch passed: no violations.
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
