//! `verify()`: checks a finished patch independently of how it was made. It only reads the
//! patch's data (faces, objects, knots) and the runtime's own evaluation, and reports every
//! violation with its numbers.

use std::fmt;

use glam::DVec2;

use super::objects::ENDOGENOUS_MAX_SPEED;
use super::trajectory::OwnedMotion;
use super::{IoRef, Patch, WalkerState};
use crate::geom::{Chunks, Motion, closest_approach, closest_approach_below};
use crate::time::circular_difference;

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

/// Result of [`verify`].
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

/// Longest trajectory accepted, in periods (generation uses at most 4 extra periods).
pub const MAX_PERIODS: f64 = 5.0;
/// Most phase-grid steps per period accepted.
pub const MAX_STEPS: u32 = 100_000;

/// A crossing as verify computes it, from the polygon and the pattern alone (deliberately
/// not with `Face::position`: a bug shared with the generator would hide itself).
struct CrossingGeometry {
    position: DVec2,
    velocity: DVec2,
    is_input: bool,
}

fn crossing_geometry(
    patch: &Patch,
    face_index: usize,
    face: &super::Face,
    p: &crate::pattern::IoPoint,
) -> CrossingGeometry {
    let (a, b) = if face_index < patch.polygon.len() { patch.polygon.face(face_index) } else { (face.a, face.b) };
    let (a, b) = (a.as_dvec2(), b.as_dvec2());
    let len = a.distance(b);
    let along = if len > 0.0 { (b - a) / len } else { DVec2::ZERO };
    let u = if face.reversed { len - f64::from(p.u) } else { f64::from(p.u) };
    let inward = DVec2::new(-along.y, along.x);
    let is_input = (p.toward == crate::pattern::Side::Left) != face.reversed;
    let speed = f64::from(p.speed);
    CrossingGeometry {
        position: a + along * u,
        velocity: if is_input { inward * speed } else { -inward * speed },
        is_input,
    }
}

/// Everything the other checks rely on: finite numbers, sane limits, faces that are the
/// polygon's, patterns of the patch's period and of their face's length, crossings inside
/// their face and period, objects with a size, trajectories of bounded span.
fn structure(patch: &Patch) -> Vec<Violation> {
    let mut v = Vec::new();
    let mut bad = |what: String| v.push(Violation::Structure { what });
    let grid = &patch.grid;
    let period = grid.period;
    if !(period.is_finite() && period > 0.0 && (1..=MAX_STEPS).contains(&grid.steps)) {
        bad(format!("phase grid {grid:?}: the period must be positive and 1..={MAX_STEPS} steps"));
        return v;
    }
    let l = &patch.limits;
    let finite_pos = |x: f32| x.is_finite() && x > 0.0;
    if !(finite_pos(l.radius) && finite_pos(l.v_min) && l.v_max.is_finite() && l.v_min < l.v_max && finite_pos(l.a_max))
    {
        bad(format!("walker limits {l:?} need a radius, 0 < v_min < v_max and a_max > 0"));
    }
    let n = patch.polygon.len();
    if patch.faces.len() < n {
        bad(format!("{} faces for a polygon of {n}", patch.faces.len()));
    }
    for (i, f) in patch.faces.iter().enumerate() {
        if !(f.a.is_finite() && f.b.is_finite()) {
            bad(format!("face {i}: end points are not finite"));
            continue;
        }
        if i < n && (f.a, f.b) != patch.polygon.face(i) {
            bad(format!("face {i} is not the polygon's face {i}"));
        }
        let len = f.a.distance(f.b);
        let pat = &f.pattern;
        if (pat.period - period).abs() > TIME_TOLERANCE {
            bad(format!("face {i}: pattern period {} s, patch period {period} s", pat.period));
        }
        // Written so that a NaN length counts as a mismatch.
        if (pat.length - len).abs().partial_cmp(&(1e-3 * len.max(1.0))).is_none_or(|o| o.is_gt()) {
            bad(format!("face {i}: pattern is {} m long, the face {len} m", pat.length));
        }
        for (k, p) in pat.points.iter().enumerate() {
            let ok = p.u.is_finite()
                && (0.0..=len).contains(&p.u)
                && p.t.is_finite()
                && (0.0..period).contains(&p.t)
                && finite_pos(p.speed);
            if !ok {
                bad(format!("face {i}, crossing {k}: {p:?} is outside its face, its period or has no speed"));
            }
        }
    }
    for (i, s) in patch.statics.iter().enumerate() {
        let ok = match &s.shape {
            super::Shape::Circle { centre, radius } => centre.is_finite() && finite_pos(*radius),
            super::Shape::Polygon(p) => p.len() >= 3 && p.iter().all(|q| q.is_finite()),
        };
        if !ok {
            bad(format!("static object {i} ({}) has no valid shape", s.kind));
        }
    }
    for (i, o) in patch.endogenous.iter().enumerate() {
        if !(finite_pos(o.radius) && !o.samples.is_empty() && o.samples.iter().all(|p| p.is_finite()) && o.laps >= 1) {
            bad(format!("endogenous object {i} ({}) needs a radius, samples and finite positions", o.kind));
        }
    }
    let max_index = i64::from(grid.steps) * (MAX_PERIODS as i64 + 2);
    for (i, t) in patch.trajectories.iter().enumerate() {
        let finite = t.t_start.is_finite() && t.t_end.is_finite() && t.points.iter().all(|p| p.is_finite());
        if !finite {
            bad(format!("trajectory {i} holds a number that is not finite"));
        } else if t.t_end - t.t_start > MAX_PERIODS * period || t.first_knot.abs() > max_index {
            bad(format!("trajectory {i} spans more than {MAX_PERIODS} periods"));
        }
    }
    v
}

/// How long a crossing at `speed` is held on the edge normal at least: until the walker is a
/// body radius and [`HOLD_DEPTH`] deep (generation rounds this up to the phase grid; beyond
/// this depth the face clearance holds anyway, so no slack is needed for the rounding).
fn held_for(r: f64, speed: f32) -> f64 {
    let speed = f64::from(speed);
    if speed > 0.0 { (r + HOLD_DEPTH) / speed } else { 0.0 }
}

/// Held crossings: at each end of trajectory `i` on a polygon face, the walker moves on the
/// crossing's line, position + velocity · (t − t_cross), for [`held_for`] after its input
/// (before its output), to within [`HELD_TOLERANCE`]. The boundary velocity alone only
/// fixes the first (last) segment's direction: a knot inside the held stretch could still
/// bend or end it, and the neighbour's ghost is that stretch. The deviation from a linear
/// motion is linear on each segment, so its worst is at a knot inside the window or at the
/// window's inner end: both are evaluated exactly (the end by interpolation). Crossings of
/// portals have no neighbour patch and are not checked. `times` are increasing.
fn held_crossings(patch: &Patch, i: usize, tr: &super::Trajectory, times: &[f64], v: &mut Vec<Violation>) {
    let r = f64::from(patch.limits.radius);
    let period = patch.grid.period;
    let n = times.len();
    for (end, io, t_cross) in [(End::Input, tr.input, tr.t_start), (End::Output, tr.output, tr.t_end)] {
        let f = usize::from(io.face);
        let Some((face, point)) = patch.io(io) else { continue };
        if f >= patch.polygon.len() {
            continue;
        }
        let c = crossing_geometry(patch, f, face, point);
        // Capped so that damaged data (a crossing speed near 0) stays bounded.
        let g = held_for(r, point.speed).min(MAX_PERIODS * period);
        let (lo, hi, inner) = match end {
            End::Input => {
                let hi = (t_cross + g).min(tr.t_end);
                (t_cross, hi, hi)
            }
            End::Output => {
                let lo = (t_cross - g).max(tr.t_start);
                (lo, t_cross, lo)
            }
        };
        let expected = |t: f64| c.position + c.velocity * (t - t_cross);
        let mut worst: Option<(f64, f64)> = None;
        let mut note = |d: f64, t: f64| {
            if worst.is_none_or(|(wd, _)| d > wd) {
                worst = Some((d, t));
            }
        };
        for (k, &t) in times.iter().enumerate() {
            if (lo..=hi).contains(&t) {
                note(tr.points[k].as_dvec2().distance(expected(t)), t);
            }
        }
        // The window's inner end, on the segment that holds it.
        let j = times.partition_point(|&x| x <= inner).clamp(1, n - 1);
        let (t0, t1) = (times[j - 1], times[j]);
        let (p0, p1) = (tr.points[j - 1].as_dvec2(), tr.points[j].as_dvec2());
        let at = p0 + (p1 - p0) * ((inner - t0) / (t1 - t0)).clamp(0.0, 1.0);
        note(at.distance(expected(inner)), inner);
        if let Some((deviation, time)) = worst
            && deviation > HELD_TOLERANCE
        {
            v.push(Violation::HeldCrossing { trajectory: i, end, time, deviation });
        }
    }
}

/// Every walker keeps `r − FACE_SLACK` from the line of every polygon face (signed: a walker
/// outside is a negative distance), along every segment, except while held: on the face of
/// its own input during the held stretch after `t_start` (on its output face during the one
/// before `t_end`) it is exempt, and from the other faces it then keeps that distance to the
/// face *segment* (next to an obtuse corner the next face's line passes closer than its
/// segment). The distance to a line is linear along a segment, its ends are exact; the
/// distance between segments is exact. Portals (doors inside the patch) are no faces of the
/// polygon and are not checked here.
fn face_clearance(patch: &Patch, motions: &[OwnedMotion], v: &mut Vec<Violation>) {
    let r = f64::from(patch.limits.radius);
    let need = r - FACE_SLACK;
    // Each face as (start, end, inward unit normal), from the polygon itself.
    let faces: Vec<Option<(DVec2, DVec2, DVec2)>> = (0..patch.polygon.len())
        .map(|f| {
            let (a, b) = patch.polygon.face(f);
            let (a, b) = (a.as_dvec2(), b.as_dvec2());
            let len = a.distance(b);
            (len > 0.0).then(|| {
                let along = (b - a) / len;
                (a, b, DVec2::new(-along.y, along.x))
            })
        })
        .collect();
    for (i, (tr, m)) in patch.trajectories.iter().zip(motions).enumerate() {
        let n = m.times.len();
        if n < 2 {
            continue;
        }
        // A reference to no crossing is reported elsewhere: it is held nowhere.
        let hold = |end: IoRef| patch.io(end).map_or(0.0, |(_, p)| held_for(r, p.speed));
        let free_from = m.times[0] + hold(tr.input);
        let free_until = m.times[n - 1] - hold(tr.output);
        for (f, face) in faces.iter().enumerate() {
            let Some((a, b, inward)) = *face else { continue };
            let own_in = usize::from(tr.input.face) == f;
            let own_out = usize::from(tr.output.face) == f;
            let mut worst: Option<(f64, f64)> = None;
            let mut note = |d: f64, t: f64| {
                if worst.is_none_or(|(wd, _)| d < wd) {
                    worst = Some((d, t));
                }
            };
            for k in 0..n - 1 {
                let (t0, t1) = (m.times[k], m.times[k + 1]);
                let (p0, p1) = (m.points[k].as_dvec2(), m.points[k + 1].as_dvec2());
                let dt = t1 - t0;
                let at = |t: f64| if dt > 0.0 { p0 + (p1 - p0) * ((t - t0) / dt) } else { p1 };
                // Pieces between the held stretches' ends; each wholly held or free.
                let mut cuts = [t0, free_from.clamp(t0, t1), free_until.clamp(t0, t1), t1];
                cuts.sort_by(f64::total_cmp);
                for w in cuts.windows(2) {
                    let (u0, u1) = (w[0], w[1]);
                    if u1 <= u0 {
                        continue;
                    }
                    let mid = 0.5 * (u0 + u1);
                    let (held_in, held_out) = (mid <= free_from, mid >= free_until);
                    if (own_in && held_in) || (own_out && held_out) {
                        continue;
                    }
                    let (q0, q1) = (at(u0), at(u1));
                    let (s0, s1) = (inward.dot(q0 - a), inward.dot(q1 - a));
                    if held_in || held_out {
                        // Outside the line is outside the patch: a negative distance.
                        let d = if s0.min(s1) < 0.0 {
                            s0.min(s1)
                        } else {
                            crate::geom::segment_segment_distance(q0, q1, a, b)
                        };
                        note(d, u0);
                    } else {
                        note(s0, u0);
                        note(s1, u1);
                    }
                }
            }
            if let Some((distance, time)) = worst
                && distance < need
            {
                v.push(Violation::FaceClearance { trajectory: i, face: f, time, distance, required: need });
            }
        }
    }
}

/// Ghosts: for every crossing of a polygon face, the crossing walker's held stretch on the
/// *other* side of the edge (the neighbour patch's walker), `(r + HOLD_DEPTH) / speed` long
/// before an input or after an output, recurring every period. Every walker instance keeps
/// `2r − CLEARANCE_SLACK` from it at all times (exact closest approach), except the walker
/// whose own crossing that instance is: it is the same person.
fn ghost_clearance(patch: &Patch, motions: &[OwnedMotion], v: &mut Vec<Violation>) {
    let period = patch.grid.period;
    let r = f64::from(patch.limits.radius);
    let need = 2.0 * r - CLEARANCE_SLACK;
    for (fi, face) in patch.faces.iter().enumerate().take(patch.polygon.len()) {
        for (pi, p) in face.pattern.points.iter().enumerate() {
            let c = crossing_geometry(patch, fi, face, p);
            // Capped so that damaged data (a crossing speed near 0) cannot make a huge loop.
            let g = held_for(r, p.speed).min(MAX_PERIODS * period);
            let (times, points) = if c.is_input {
                ([p.t - g, p.t], [(c.position - c.velocity * g).as_vec2(), c.position.as_vec2()])
            } else {
                ([p.t, p.t + g], [c.position.as_vec2(), (c.position + c.velocity * g).as_vec2()])
            };
            let me = IoRef { face: fi as u16, point: pi as u16 };
            for (i, (tr, m)) in patch.trajectories.iter().zip(motions).enumerate() {
                let n = m.times.len();
                if n < 2 {
                    continue;
                }
                // Ghost instances (shifted by k periods) that overlap the walker's span.
                let kmin = ((m.times[0] - times[1]) / period).ceil() as i64;
                let kmax = ((m.times[n - 1] - times[0]) / period).floor() as i64;
                for k in kmin..=kmax {
                    let shift = k as f64 * period;
                    let own = (tr.input == me && (p.t + shift - tr.t_start).abs() < 0.5 * period)
                        || (tr.output == me && (p.t + shift - tr.t_end).abs() < 0.5 * period);
                    if own {
                        continue;
                    }
                    let ghost = Motion { times: &times, points: &points, shift };
                    if let Some((distance, time)) = closest_approach(m.motion(0.0), ghost)
                        && distance < need
                    {
                        v.push(Violation::GhostClearance {
                            trajectory: i,
                            face: me.face,
                            point: me.point,
                            time,
                            distance,
                            required: need,
                        });
                    }
                }
            }
        }
    }
}

/// Whether an endogenous loop closes: the step from its last sample back to its first (the
/// object at phase π continuing to phase 0) against the longest of its other steps, as
/// (gap, allowed). The samples cover one period (`laps` laps) and the track closes by
/// appending the first sample at π, so "open" in this data model means a seam that jumps:
/// a step no other step of the loop comes near. Loops of fewer than 3 samples have no seam
/// to tell apart (a standing object, or a back-and-forth pair).
fn loop_closure(obj: &super::EndogenousObject) -> Option<(f64, f64)> {
    let s = &obj.samples;
    let n = s.len();
    if n < 3 {
        return None;
    }
    let longest = s.windows(2).map(|w| f64::from(w[0].distance(w[1]))).fold(0.0, f64::max);
    let gap = f64::from(s[n - 1].distance(s[0]));
    Some((gap, longest * (1.0 + LOOP_CLOSURE_RELATIVE) + LOOP_CLOSURE_ABSOLUTE))
}

/// Absolute times at which periodicity is checked: the start, inside the period, both sides
/// of the wrap, and far from the origin (where a reduction to a phase loses digits).
const PERIODICITY_TIMES: [f64; 7] = [0.0, 0.37, 1.0 - 1e-3, 1.0 - 1e-7, 1.0 + 1e-7, 1e6 + 0.05, 1e6 - 1e-4];

/// Periodicity of what is played: at each sampled absolute time T (fractions of the period in
/// [`PERIODICITY_TIMES`]) and at T + π, what `play` (the runtime's `walkers_at`, which
/// reduces T to a phase) gives must be what the data give evaluated directly at patch time
/// T − kπ for every whole k (no reduction): the same walkers, each within 0.1 mm. A walker
/// within rounding of its own start or end at that instant may be on either side of it.
fn periodicity(
    patch: &Patch,
    motions: &[OwnedMotion],
    play: &dyn Fn(f64, &mut Vec<WalkerState>),
    v: &mut Vec<Violation>,
) {
    let period = patch.grid.period;
    let mut played: Vec<WalkerState> = Vec::new();
    for &f in &PERIODICITY_TIMES {
        for t in [f * period, f * period + period] {
            play(t, &mut played);
            // How far rounding of T − kπ (or of the phase) may move an instance in time.
            let eps = 1e-9 + 8.0 * f64::EPSILON * t.abs();
            let mut error: f64 = 0.0;
            // Trajectories without a usable layout are reported as such, not here.
            let mut used: Vec<bool> =
                played.iter().map(|w| motions.get(w.trajectory as usize).is_none_or(|m| m.times.len() < 2)).collect();
            for (i, m) in motions.iter().enumerate() {
                let n = m.times.len();
                if n < 2 {
                    continue;
                }
                let (t0, t1) = (m.times[0], m.times[n - 1]);
                let kmin = ((t - t1) / period).floor() as i64;
                let kmax = ((t - t0) / period).ceil() as i64;
                for k in kmin..=kmax {
                    let s = t - k as f64 * period;
                    let near_end = (s - t0).abs() <= eps || (s - t1).abs() <= eps;
                    if !(t0..t1).contains(&s) && !near_end {
                        continue;
                    }
                    let want = m.motion(0.0).at(s);
                    let best = played
                        .iter()
                        .enumerate()
                        .filter(|(j, w)| !used[*j] && w.trajectory as usize == i)
                        .map(|(j, w)| (j, w.position.as_dvec2().distance(want)))
                        .min_by(|a, b| a.1.total_cmp(&b.1));
                    match best {
                        Some((j, d)) if d <= 1e-4 || !near_end => {
                            used[j] = true;
                            error = error.max(d);
                        }
                        _ if near_end => {}
                        _ => error = f64::INFINITY,
                    }
                }
            }
            // Played walkers the data do not have.
            if used.iter().any(|u| !u) {
                error = f64::INFINITY;
            }
            if error > 1e-4 {
                v.push(Violation::Periodicity { time: t, error });
            }
        }
    }
}

/// Checks every condition of a finished patch. Never panics, whatever the data.
#[must_use]
pub fn verify(patch: &Patch) -> VerifyReport {
    check(patch, false)
}

/// Like [`verify`], but stops at the first violation found (its report holds that one and
/// partial stats): generation only needs to know whether an attempt failed.
#[must_use]
pub(crate) fn verify_first(patch: &Patch) -> VerifyReport {
    check(patch, true)
}

fn check(patch: &Patch, stop_at_first: bool) -> VerifyReport {
    check_playing(patch, stop_at_first, &|t, out| patch.walkers_at(t, out))
}

/// The checks, with `play` standing for the runtime's evaluation (`Patch::walkers_at`) in
/// the periodicity check: the tests hand it a broken one.
fn check_playing(patch: &Patch, stop_at_first: bool, play: &dyn Fn(f64, &mut Vec<WalkerState>)) -> VerifyReport {
    let mut v = Vec::new();
    let mut stats = VerifyStats {
        min_walker_distance: f64::INFINITY,
        min_obstacle_clearance: f64::INFINITY,
        min_speed: f64::INFINITY,
        ..VerifyStats::default()
    };
    let grid = &patch.grid;
    let period = grid.period;
    let lim = &patch.limits;
    let r = f64::from(lim.radius);

    // Structure and finite numbers first: nothing else is meaningful without them.
    let broken = structure(patch);
    if !broken.is_empty() {
        return VerifyReport { violations: broken, stats };
    }

    // Layout and boundary conditions.
    let mut uses: std::collections::BTreeMap<IoRef, usize> = patch.crossings().map(|(r, _)| (r, 0)).collect();
    let mut motions: Vec<OwnedMotion> = Vec::with_capacity(patch.trajectories.len());
    for (i, tr) in patch.trajectories.iter().enumerate() {
        let times = tr.times(grid);
        let layout_ok = tr.points.len() >= 3
            && times.windows(2).all(|w| w[1] > w[0])
            && (0.0..period).contains(&tr.t_start)
            && tr.t_end > tr.t_start;
        if !layout_ok {
            v.push(Violation::KnotLayout {
                trajectory: i,
                why: "knot times are not increasing from a start in [0, π)".into(),
            });
            motions.push(OwnedMotion { times: Vec::new(), points: Vec::new() });
            continue;
        }
        for (end, r_io, knot, t) in
            [(End::Input, tr.input, 0, tr.t_start), (End::Output, tr.output, tr.points.len() - 1, tr.t_end)]
        {
            let Some((face, point)) = patch.io(r_io) else {
                v.push(Violation::BadReference { trajectory: i, end });
                continue;
            };
            *uses.entry(r_io).or_default() += 1;
            let crossing = crossing_geometry(patch, usize::from(r_io.face), face, point);
            if crossing.is_input != (end == End::Input) {
                v.push(Violation::WrongDirection { trajectory: i, end });
            }
            let pos_err = tr.points[knot].as_dvec2().distance(crossing.position);
            if pos_err > POSITION_TOLERANCE {
                v.push(Violation::BoundaryPosition { trajectory: i, end, error: pos_err });
            }
            let t_err = circular_difference(t, point.t, period).abs();
            if t_err > TIME_TOLERANCE {
                v.push(Violation::BoundaryTime { trajectory: i, end, error: t_err });
            }
            let (a, b) = if end == End::Input { (0, 1) } else { (knot - 1, knot) };
            let dt = times[b] - times[a];
            let vel = (tr.points[b].as_dvec2() - tr.points[a].as_dvec2()) / dt;
            let vel_err = vel.distance(crossing.velocity);
            if vel_err > VELOCITY_TOLERANCE {
                v.push(Violation::BoundaryVelocity { trajectory: i, end, error: vel_err });
            }
        }
        if tr.input.face == tr.output.face {
            v.push(Violation::SameFace { trajectory: i, face: tr.input.face });
        }
        held_crossings(patch, i, tr, &times, &mut v);
        // Speeds, accelerations, inside the polygon.
        let mut prev_vel: Option<(DVec2, f64)> = None;
        for k in 0..tr.points.len() - 1 {
            let dt = times[k + 1] - times[k];
            let vel = (tr.points[k + 1].as_dvec2() - tr.points[k].as_dvec2()) / dt;
            let speed = vel.length();
            stats.min_speed = stats.min_speed.min(speed);
            stats.max_speed = stats.max_speed.max(speed);
            if speed < f64::from(lim.v_min) - SPEED_TOLERANCE || speed > f64::from(lim.v_max) + SPEED_TOLERANCE {
                v.push(Violation::Speed { trajectory: i, segment: k, speed });
            }
            if let Some((pv, pdt)) = prev_vel {
                let acc = (vel - pv).length() / (0.5 * (dt + pdt));
                stats.max_acceleration = stats.max_acceleration.max(acc);
                if acc > f64::from(lim.a_max) * (1.0 + 1e-3) {
                    v.push(Violation::Acceleration { trajectory: i, knot: k, acceleration: acc });
                }
            }
            prev_vel = Some((vel, dt));
        }
        for (k, p) in tr.points.iter().enumerate() {
            let d = patch.polygon.inside_distance(*p);
            if d < -1e-4 {
                v.push(Violation::Outside { trajectory: i, knot: k, distance: -f64::from(d) });
            }
        }
        motions.push(OwnedMotion { times, points: tr.points.clone() });
    }
    for (io, n) in &uses {
        if *n != 1 {
            v.push(Violation::CrossingUse { face: io.face, point: io.point, uses: *n });
        }
    }

    if stop_at_first && !v.is_empty() {
        return VerifyReport { violations: v, stats };
    }

    // Walker–walker clearance at all times: every pair of walker instances that can be
    // present at the same phase (trajectory b shifted by whole periods).
    let need_ww = 2.0 * r - CLEARANCE_SLACK;
    let chunks: Vec<Chunks> = motions.iter().map(|m| Chunks::new(&m.motion(0.0))).collect();
    for a in 0..motions.len() {
        if stop_at_first && !v.is_empty() {
            return VerifyReport { violations: v, stats };
        }
        let ma = &motions[a];
        if ma.times.is_empty() {
            continue;
        }
        for (b, mb) in motions.iter().enumerate().skip(a) {
            if mb.times.is_empty() {
                continue;
            }
            let kmin = ((ma.times[0] - mb.times[mb.times.len() - 1]) / period).floor() as i64;
            let kmax = ((ma.times[ma.times.len() - 1] - mb.times[0]) / period).ceil() as i64;
            for k in kmin..=kmax {
                if a == b && k == 0 {
                    continue;
                }
                // Stretches farther apart than both the clearance and the closest pair so
                // far can change neither the violations nor the statistics: skipped.
                let below = need_ww.max(stats.min_walker_distance);
                let found =
                    closest_approach_below(ma.motion(0.0), &chunks[a], mb.motion(k as f64 * period), &chunks[b], below);
                if let Some((d, t)) = found {
                    stats.min_walker_distance = stats.min_walker_distance.min(d);
                    if d < need_ww {
                        v.push(Violation::WalkerClearance { a, b, time: t, distance: d, required: need_ww });
                    }
                }
            }
        }
    }

    if stop_at_first && !v.is_empty() {
        return VerifyReport { violations: v, stats };
    }

    // A body radius inside, and clear of the neighbours' walkers held at the borders: what
    // makes walkers of adjacent patches keep apart although each patch is made alone.
    face_clearance(patch, &motions, &mut v);
    if stop_at_first && !v.is_empty() {
        return VerifyReport { violations: v, stats };
    }
    ghost_clearance(patch, &motions, &mut v);
    if stop_at_first && !v.is_empty() {
        return VerifyReport { violations: v, stats };
    }

    // Static obstacles.
    let need_obstacle = r - CLEARANCE_SLACK;
    for (i, m) in motions.iter().enumerate() {
        for (o, s) in patch.statics.iter().enumerate() {
            let d = m
                .points
                .windows(2)
                .map(|w| s.shape.segment_distance(w[0].as_dvec2(), w[1].as_dvec2()))
                .fold(f64::INFINITY, f64::min);
            stats.min_obstacle_clearance = stats.min_obstacle_clearance.min(d);
            if d < need_obstacle {
                v.push(Violation::ObstacleClearance {
                    trajectory: i,
                    obstacle: o,
                    distance: d,
                    required: need_obstacle,
                });
            }
        }
    }

    // Endogenous objects: closed, inside, and avoided at all times.
    for (o, obj) in patch.endogenous.iter().enumerate() {
        let (times, points) = obj.closed_track(period);
        for w in points.windows(2).zip(times.windows(2)) {
            let speed = f64::from(w.0[0].distance(w.0[1])) / (w.1[1] - w.1[0]);
            if speed > f64::from(ENDOGENOUS_MAX_SPEED) * 1.001 {
                v.push(Violation::EndogenousSpeed { object: o, speed });
                break;
            }
        }
        if let Some(d) = points.iter().map(|p| patch.polygon.inside_distance(*p)).reduce(f32::min)
            && d < 0.0
        {
            v.push(Violation::EndogenousOutside { object: o, distance: -f64::from(d) });
        }
        if let Some((gap, allowed)) = loop_closure(obj)
            && gap > allowed
        {
            v.push(Violation::EndogenousOpen { object: o, gap, allowed });
        }
        let track = OwnedMotion { times, points };
        let need = r + f64::from(obj.radius) - CLEARANCE_SLACK;
        for (i, m) in motions.iter().enumerate() {
            if m.times.is_empty() {
                continue;
            }
            let kmin = (m.times[0] / period).floor() as i64 - 1;
            let kmax = (m.times[m.times.len() - 1] / period).ceil() as i64;
            for k in kmin..=kmax {
                if let Some((d, t)) = closest_approach(m.motion(0.0), track.motion(k as f64 * period)) {
                    stats.min_obstacle_clearance = stats.min_obstacle_clearance.min(d - f64::from(obj.radius));
                    if d < need {
                        v.push(Violation::EndogenousClearance {
                            trajectory: i,
                            object: o,
                            time: t,
                            distance: d,
                            required: need,
                        });
                    }
                }
            }
        }
    }

    // Periodicity of what is played, against the data evaluated without reducing time.
    periodicity(patch, &motions, play, &mut v);
    stats.trajectories = patch.trajectories.len();
    stats.mean_present = patch.mean_walkers_present();
    if stats.min_walker_distance == f64::INFINITY {
        stats.min_walker_distance = f64::NAN;
    }
    VerifyReport { violations: v, stats }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::library::random_input;
    use crate::patch::{GenerationConfig, generate};
    use crate::template::DataSet;

    /// The fail-fast check generation uses agrees with the full one on valid and damaged
    /// patches, and finds a violation the full check also reports.
    #[test]
    fn fail_fast_agrees_with_the_full_check() {
        let data = DataSet::embedded().unwrap();
        let t = data.template("street").unwrap();
        let config = GenerationConfig::default();
        let mut checked = 0;
        for seed in 0..6 {
            let Ok(input) = random_input(t, &data, 1, seed, 10.0, &config) else { continue };
            let Ok(patch) = generate(&input, t, &data, &config) else { continue };
            let mut damaged = patch.clone();
            damaged.trajectories[0].points[4].x += 0.3;
            let mut overlapping = patch.clone();
            overlapping.trajectories[1] = overlapping.trajectories[0].clone();
            for p in [&patch, &damaged, &overlapping] {
                let (full, fast) = (verify(p), verify_first(p));
                assert_eq!(full.is_ok(), fast.is_ok());
                if let Some(first) = fast.violations.first() {
                    assert!(full.violations.contains(first));
                }
            }
            checked += 1;
        }
        assert!(checked >= 3);
    }

    /// The periodicity check compares the runtime's evaluation with the data: a `walkers_at`
    /// that forgets walkers on later laps (a lap cap), one that drifts with the number of
    /// whole periods (a lossy reduction to a phase), or one that loses walkers just before
    /// the wrap, is reported by the full check. No damage to a patch's public data can break
    /// periodicity (`walkers_at` plays the same data at every phase), so this is where the
    /// check itself is guarded.
    #[test]
    fn periodicity_catches_a_broken_runtime_evaluation() {
        let data = DataSet::embedded().unwrap();
        let t = data.template("street").unwrap();
        let config = GenerationConfig::default();
        let mut checked = 0;
        for seed in 0..12 {
            let Ok(input) = random_input(t, &data, 1, seed, 10.0, &config) else { continue };
            let Ok(patch) = generate(&input, t, &data, &config) else { continue };
            let found = |play: &dyn Fn(f64, &mut Vec<WalkerState>)| {
                let report = check_playing(&patch, false, play);
                assert!(report.violations.iter().all(|x| matches!(x, Violation::Periodicity { .. })));
                !report.is_ok()
            };
            assert!(!found(&|t, out| patch.walkers_at(t, out)), "a valid patch is periodic");
            let period = patch.period();
            let lap_cap = |t: f64, out: &mut Vec<WalkerState>| {
                patch.walkers_at(t, out);
                out.retain(|w| w.lap == 0);
            };
            let drift = |t: f64, out: &mut Vec<WalkerState>| {
                patch.walkers_at(t, out);
                let laps = (t / period).floor() as f32;
                for w in out.iter_mut() {
                    w.position.x += 1e-3 * laps;
                }
            };
            let lost_at_wrap = |t: f64, out: &mut Vec<WalkerState>| {
                patch.walkers_at(t, out);
                if crate::time::phase(t, period) > period - 1e-3 {
                    out.clear();
                }
            };
            // Later laps exist whenever a walker crosses the wrap or stays longer than π.
            let crosses_wrap = patch.trajectories.iter().any(|tr| tr.t_end > period);
            if crosses_wrap {
                assert!(found(&lap_cap), "a lap cap went unnoticed");
            }
            assert!(found(&drift), "a drift of 1 mm per period went unnoticed");
            assert!(found(&lost_at_wrap), "walkers lost just before the wrap went unnoticed");
            checked += 1;
        }
        assert!(checked >= 3);
    }
}
