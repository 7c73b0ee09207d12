//! Clearance from everything else in the patch at all times: between walkers (every pair of
//! walker instances), from static obstacles, and from endogenous objects (whose loops must
//! also close, stay inside and move at a sane speed).
//!
//! Walker–walker clearance ≥ 2r − 1 cm at **all** times: the exact closest approach between
//! knots of every pair of walker instances, all period shifts. Stretches farther apart than
//! both the clearance and the closest pair found so far are skipped, which changes no result.
//! Static obstacles ≥ r − 1 cm along every segment; endogenous objects at all times. An
//! endogenous loop must be closed on its data: the seam's step no longer than the loop's
//! longest other step, and the speed across it sane.

use super::report::{VerifyStats, Violation};
use super::tolerance::{CLEARANCE_SLACK, LOOP_CLOSURE_ABSOLUTE, LOOP_CLOSURE_RELATIVE};
use crate::geom::{Chunks, closest_approach, closest_approach_below};
use crate::patch::objects::ENDOGENOUS_MAX_SPEED;
use crate::patch::patch::{EndogenousObject, Patch};
use crate::patch::trajectory::OwnedMotion;

/// Walker–walker clearance at all times: every pair of walker instances that can be
/// present at the same phase (trajectory b shifted by whole periods). With `stop_at_first`,
/// returns at the first trajectory after a violation has been found.
pub(super) fn walkers(
    patch: &Patch,
    motions: &[OwnedMotion],
    stop_at_first: bool,
    stats: &mut VerifyStats,
    v: &mut Vec<Violation>,
) {
    let period = patch.grid.period;
    let r = f64::from(patch.limits.radius);
    let need_ww = 2.0 * r - CLEARANCE_SLACK;
    let chunks: Vec<Chunks> = motions.iter().map(|m| Chunks::new(&m.motion(0.0))).collect();
    for a in 0..motions.len() {
        if stop_at_first && !v.is_empty() {
            return;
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
}

/// Static obstacles: every walker keeps a body radius from each along every segment.
pub(super) fn obstacles(patch: &Patch, motions: &[OwnedMotion], stats: &mut VerifyStats, v: &mut Vec<Violation>) {
    let r = f64::from(patch.limits.radius);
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
}

/// Endogenous objects: closed, inside, and avoided at all times.
pub(super) fn endogenous(patch: &Patch, motions: &[OwnedMotion], stats: &mut VerifyStats, v: &mut Vec<Violation>) {
    let period = patch.grid.period;
    let r = f64::from(patch.limits.radius);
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
}

/// Whether an endogenous loop closes: the step from its last sample back to its first (the
/// object at phase π continuing to phase 0) against the longest of its other steps, as
/// (gap, allowed). The samples cover one period (`laps` laps) and the track closes by
/// appending the first sample at π, so "open" in this data model means a seam that jumps:
/// a step no other step of the loop comes near. Loops of fewer than 3 samples have no seam
/// to tell apart (a standing object, or a back-and-forth pair).
fn loop_closure(obj: &EndogenousObject) -> Option<(f64, f64)> {
    let s = &obj.samples;
    let n = s.len();
    if n < 3 {
        return None;
    }
    let longest = s.windows(2).map(|w| f64::from(w[0].distance(w[1]))).fold(0.0, f64::max);
    let gap = f64::from(s[n - 1].distance(s[0]));
    Some((gap, longest * (1.0 + LOOP_CLOSURE_RELATIVE) + LOOP_CLOSURE_ABSOLUTE))
}
