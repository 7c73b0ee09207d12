//! Each trajectory alone: its knot layout, its boundary conditions at both crossings, its
//! held crossings, speeds, accelerations and knots inside the patch, and that every crossing
//! is used exactly once.
//!
//! References valid and directions right (input ≠ output face); each crossing used exactly
//! once; at both crossings position within 1e-6 m, time within 1e-9 s and velocity within
//! 1e-3 m/s of what the pattern says (see `tolerance`); speeds in [v_min, v_max] (± 1e-3);
//! accelerations ≤ a_max; knots inside the polygon. The held crossings (the check lives in `borders`) are checked
//! here, per trajectory.

use glam::DVec2;

use super::borders::held_crossings;
use super::crossing::crossing_geometry;
use super::report::{End, VerifyStats, Violation};
use super::tolerance::{POSITION_TOLERANCE, SPEED_TOLERANCE, TIME_TOLERANCE, VELOCITY_TOLERANCE};
use crate::patch::patch::Patch;
use crate::patch::trajectory::{IoRef, OwnedMotion, Trajectory};
use crate::time::circular_difference;

/// Layout and boundary conditions of every trajectory, then the use count of every crossing.
/// Returns each trajectory's knots as a motion for the checks that follow (empty where the
/// layout is unusable: those are reported here, and skipped there).
pub(super) fn trajectories(patch: &Patch, stats: &mut VerifyStats, v: &mut Vec<Violation>) -> Vec<OwnedMotion> {
    let grid = &patch.grid;
    let period = grid.period;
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
        boundary_conditions(patch, i, tr, &times, &mut uses, v);
        if tr.input.face == tr.output.face {
            v.push(Violation::SameFace { trajectory: i, face: tr.input.face });
        }
        held_crossings(patch, i, tr, &times, v);
        kinematics(patch, i, tr, &times, stats, v);
        motions.push(OwnedMotion { times, points: tr.points.clone() });
    }
    for (io, n) in &uses {
        if *n != 1 {
            v.push(Violation::CrossingUse { face: io.face, point: io.point, uses: *n });
        }
    }
    motions
}

/// Boundary conditions at both ends of trajectory `i` (knot times `times`): a crossing it
/// refers to, in the right direction, met in position, time and velocity; counts the use of
/// each crossing in `uses`.
fn boundary_conditions(
    patch: &Patch,
    i: usize,
    tr: &Trajectory,
    times: &[f64],
    uses: &mut std::collections::BTreeMap<IoRef, usize>,
    v: &mut Vec<Violation>,
) {
    let period = patch.grid.period;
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
}

/// Speeds and accelerations of trajectory `i` within the walker limits (noting the extremes
/// in `stats`), and its knots inside the polygon.
fn kinematics(
    patch: &Patch,
    i: usize,
    tr: &Trajectory,
    times: &[f64],
    stats: &mut VerifyStats,
    v: &mut Vec<Violation>,
) {
    let lim = &patch.limits;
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
}
