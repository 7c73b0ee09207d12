//! The structure check: everything the other checks rely on (finite numbers, sane limits,
//! consistent faces and patterns, bounded spans) before any of them runs.
//!
//! Every number finite; limits sane (r > 0, 0 < v_min < v_max, a_max > 0); the grid
//! 1..=[`MAX_STEPS`] steps; faces that are the polygon's; patterns of the patch's period and
//! their face's length; crossings inside their face and period with a positive speed; objects
//! with a size and samples; trajectories spanning at most `MAX_PERIODS` periods. If any of that
//! fails, nothing else runs: no NaN reaches a comparison, no huge span reaches a loop.

use super::report::Violation;
use super::tolerance::TIME_TOLERANCE;
use crate::patch::patch::{Outline, Patch};
use crate::patch::trajectory::MAX_PERIODS;

/// Most phase-grid steps per period accepted.
pub const MAX_STEPS: u32 = 100_000;

/// Everything the other checks rely on: finite numbers, sane limits, faces that are the
/// polygon's, patterns of the patch's period and of their face's length, crossings inside
/// their face and period, objects with a size, trajectories of bounded span.
pub(super) fn structure(patch: &Patch) -> Vec<Violation> {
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
            Outline::Circle { centre, radius } => centre.is_finite() && finite_pos(*radius),
            Outline::Polygon(p) => p.len() >= 3 && p.iter().all(|q| q.is_finite()),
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
