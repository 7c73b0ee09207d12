//! What keeps walkers of adjacent patches apart although each patch is made alone: held
//! crossings, a body radius inside every face, and clearance from the ghosts (the
//! neighbours' walkers held across the faces).
//!
//! **Cross-border clearance.** Neighbouring patches are generated independently, yet their
//! walkers never overlap across a shared edge, because of two per-patch guarantees checked
//! here: (1) every walker keeps `r − 5 mm` from the *line* of every polygon face at all times
//! (exact along segments), except while held, for `(r + 5 cm) / speed` after its input (before
//! its output): then it is exempt on that crossing's face only; (2) every walker keeps
//! `2r − 1 cm` from every **ghost**: for each crossing of a polygon face, the crossing
//! walker's held stretch on the *other* side of the edge (`(r + 5 cm) / speed` before an
//! input, after an output, along the crossing velocity, every period), except the walker
//! whose own crossing it is.
//!
//! Why it suffices (each check within `r − 5 mm`, each pair within `2r − 1 cm`): a *free*
//! walker's disk of radius r lies inside its own patch, since it keeps r from every face
//! line of a convex polygon; the disks of two free walkers of different patches lie in
//! disjoint interiors. A walker of A *held* at face `e` keeps r from A's other face lines
//! too, so its disk leaves A only across `e`, and only within the disk of radius r around
//! the crossing point `c` (the walker is on `c`'s normal). B, across `e`, checks the same
//! crossing against *its* other face lines at `c` itself (`crossings` in generation), so that
//! part lies in B: the held walker can meet walkers of A and B only. B's walkers keep clear of
//! it by (2): it is B's ghost of `c` (or the same person); a walker of A, held at another
//! face, by assembly (held crossings never meet each other nor a ghost, across corners
//! too); two walkers held at `e`, by the pattern (two crossings of one pattern keep
//! 2r + 10 cm while held on the normal, ±1 s). This closes the old gap of a walker held next
//! to a flat vertex where three patches meet: it was only kept from the other faces'
//! *segments*, and a segment's end may be far while its line passes close. The property
//! test over random convex partitions (`tests/city_clearance.rs`) checks the whole claim with
//! an oracle of its own: every pair of walkers of different cells, sampled every 5 ms.
//! Portals have no neighbour: no ghosts, no face clearance.
//!
//! The held stretches are recomputed as `(r + 5 cm) / speed` from the pattern: beyond that
//! depth the face rule holds anyway, so the generator's rounding to the grid needs no slack.
//! **Held crossings** must be exact: during that window the walker stays on the crossing's
//! line within 1 mm, checked at every knot of the window and at its end, so a shortened or
//! bent hold fails — the guarantee above rests on it.

use glam::DVec2;

use super::crossing::{crossing_geometry, held_for};
use super::report::{End, Violation};
use super::tolerance::{CLEARANCE_SLACK, FACE_SLACK, HELD_TOLERANCE};
use crate::geom::{Motion, closest_approach};
use crate::patch::patch::Patch;
use crate::patch::trajectory::{IoRef, MAX_PERIODS, OwnedMotion, Trajectory};

/// Held crossings: at each end of trajectory `i` on a polygon face, the walker moves on the
/// crossing's line, position + velocity · (t − t_cross), for [`held_for`] after its input
/// (before its output), to within [`HELD_TOLERANCE`]. The boundary velocity alone only
/// fixes the first (last) segment's direction: a knot inside the held stretch could still
/// bend or end it, and the neighbour's ghost is that stretch. The deviation from a linear
/// motion is linear on each segment, so its worst is at a knot inside the window or at the
/// window's inner end: both are evaluated exactly (the end by interpolation). Crossings of
/// portals have no neighbour patch and are not checked. `times` are increasing.
pub(super) fn held_crossings(patch: &Patch, i: usize, tr: &Trajectory, times: &[f64], v: &mut Vec<Violation>) {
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
/// before `t_end`) it is exempt. From the other faces' *lines* it keeps that distance even
/// then: next to a flat vertex a held walker may be far from the next face's segment yet
/// within r of its line, beyond which the neighbour's walkers keep only r. The distance to
/// a line is linear along a segment, its ends are exact. Portals (doors inside the patch) are
/// no faces of the polygon and are not checked here.
pub(super) fn face_clearance(patch: &Patch, motions: &[OwnedMotion], v: &mut Vec<Violation>) {
    let r = f64::from(patch.limits.radius);
    let need = r - FACE_SLACK;
    // Each face as (start, inward unit normal), from the polygon itself.
    let faces: Vec<Option<(DVec2, DVec2)>> = (0..patch.polygon.len())
        .map(|f| {
            let (a, b) = patch.polygon.face(f);
            let (a, b) = (a.as_dvec2(), b.as_dvec2());
            let len = a.distance(b);
            (len > 0.0).then(|| {
                let along = (b - a) / len;
                (a, DVec2::new(-along.y, along.x))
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
            let Some((a, inward)) = *face else { continue };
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
                    note(inward.dot(q0 - a), u0);
                    note(inward.dot(q1 - a), u1);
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
pub(super) fn ghost_clearance(patch: &Patch, motions: &[OwnedMotion], v: &mut Vec<Violation>) {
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
