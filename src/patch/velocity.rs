//! Step 2 of the exogenous trajectories (book 7.7.3, velocity adaptation): for an input →
//! output pair, how many extra periods the walk takes, which waypoints lengthen a walk that
//! would be too slow, and the initial particle chain along that path.
//!
//! The walk takes the smallest number of extra periods `k` such that the straight path is not
//! faster than 0.9 v_max; a curved path that turns out too fast takes one more period. A walk
//! that would be slower than the slowest cruise (`slowest_cruise`: the preferred speed − 0.5,
//! at least 0.8 m/s) gets waypoints that lengthen the path: one on the ellipse of the right
//! string length, else two scaled toward the corners. Real pedestrians walk slowly rather
//! than in loops, so the bar is low; pairing (`pairing_cost`) avoids detours where it can.
//! An extra period is the book's "two humans meeting at a waypoint at t = π and t = 0". The path is a clamped cubic spline (least acceleration, see `spline`) leaving and
//! arriving along the held normals, walked with a speed profile that ramps from the crossing
//! speeds to a cruise speed.

use glam::Vec2;
use rand::RngExt;
use rand::rngs::ChaCha8Rng;

use super::crossings::Crossing;
use super::pairing::shuffle;
use super::patch::Outline;
use super::spline::clamped_spline;
use crate::geom::ConvexPolygon;
use crate::limits::WalkerLimits;
use crate::time::PhaseGrid;

/// Velocity adaptation's answer for one input→output pair.
#[derive(Clone, Debug)]
pub(super) struct Plan {
    pub t_end: f64,
    pub g_a: i64,
    pub g_b: i64,
    pub p_a: Vec2,
    pub p_b: Vec2,
    /// Speed of the straight path between the held ends.
    pub chord_speed: f32,
    /// Extra periods.
    pub k: u32,
}

pub(super) fn plan(cin: &Crossing, cout: &Crossing, grid: &PhaseGrid, v_cap: f32, k_min: u32) -> Option<Plan> {
    let period = grid.period;
    let base = (cout.t - cin.t).rem_euclid(period);
    for k in k_min..4 {
        let t_end = cin.t + base + f64::from(k) * period;
        let g_a = grid.ceil_index(cin.t + cin.hold);
        let g_b = grid.floor_index(t_end - cout.hold);
        if g_b - g_a < 3 {
            continue;
        }
        let p_a = cin.position + cin.velocity * (grid.time(g_a) - cin.t) as f32;
        let p_b = cout.position - cout.velocity * (t_end - grid.time(g_b)) as f32;
        let span = (grid.time(g_b) - grid.time(g_a)) as f32;
        let chord_speed = p_a.distance(p_b) / span.max(1e-6);
        if chord_speed <= v_cap {
            return Some(Plan { t_end, g_a, g_b, p_a, p_b, chord_speed, k });
        }
    }
    None
}

/// The slowest cruise a walker of preferred speed `pref` keeps on a straight path: a walk
/// that would be slower gets detour waypoints (0.8 m/s for the default limits' 1.1–1.5 m/s
/// preferences). Measured on this project's street draws: with −0.3 (the former bar) about
/// 40 % of walkers got detours; −0.6 brought the street's median speed (`report realism`)
/// under the real pedestrians' lowest median, 1.05 m/s.
pub(super) fn slowest_cruise(pref: f32, limits: &WalkerLimits) -> f32 {
    (pref - 0.5).max(limits.v_min * 1.6)
}

/// Weight of a path's excess length (length over chord, minus one) in [`pairing_cost`].
const DETOUR_WEIGHT: f32 = 2.0;
/// Weight of each extra period a walk takes (a walker present longer crowds the patch).
const PERIOD_WEIGHT: f32 = 1.0;
/// Weight of a turn (0 going straight on, 1 turning back) in [`pairing_cost`].
const TURN_WEIGHT: f32 = 3.0;

/// How unlike a pedestrian's walk input `ci` → output `co` would be, for pairing (0: straight
/// on at the preferred speed `pref`). The sum of
///
/// * the squared difference between the speed it will walk and `pref` (m²/s²);
/// * [`DETOUR_WEIGHT`] × how much longer than the straight line its path will be: the smooth
///   curve leaving along the input's normal and arriving along the output's, lengthened by
///   velocity adaptation to the slowest cruise ([`slowest_cruise`]) when the crossings leave
///   too much time;
/// * [`TURN_WEIGHT`] × the turn between entering and leaving, (1 − cos θ) / 2;
/// * [`PERIOD_WEIGHT`] × the extra periods the walk takes;
/// * 4 when even the straight line is slower than `v_min`.
///
/// Scored on the held ends before they are rounded to the grid (`plan`'s ends are), so that
/// the same input is paired the same way at every phase step.
pub(super) fn pairing_cost(ci: &Crossing, co: &Crossing, p: &Plan, pref: f32, limits: &WalkerLimits) -> f32 {
    let a = ci.position + ci.velocity * ci.hold as f32;
    let b = co.position - co.velocity * co.hold as f32;
    let span = (p.t_end - co.hold - ci.t - ci.hold) as f32;
    if span <= 1e-3 {
        return 1e3;
    }
    let chord = a.distance(b);
    let (d_in, d_out) = (ci.velocity.normalize_or_zero(), co.velocity.normalize_or_zero());
    const AT: [f64; 9] = [0.0, 0.125, 0.25, 0.375, 0.5, 0.625, 0.75, 0.875, 1.0];
    let curve = clamped_spline(&[0.0, 1.0], &[a, b], d_in * chord, d_out * chord, &AT);
    let curve_length: f32 = curve.windows(2).map(|w| w[0].distance(w[1])).sum();
    let length = curve_length.max(slowest_cruise(pref, limits) * span);
    let dv = length / span - pref;
    let detour = (length / chord.max(0.1) - 1.0).min(20.0);
    let turn = 0.5 * (1.0 - d_in.dot(d_out));
    let too_slow = if chord / span < limits.v_min { 4.0 } else { 0.0 };
    dv * dv + DETOUR_WEIGHT * detour + TURN_WEIGHT * turn + PERIOD_WEIGHT * p.k as f32 + too_slow
}

/// Clearance score of a waypoint: how far it is from the walls and obstacles beyond what a
/// walker needs (negative: unusable).
pub(super) fn waypoint_score(w: Vec2, polygon: &ConvexPolygon, obstacles: &[Outline], r: f32) -> f32 {
    let wall = polygon.inside_distance(w) - (r + 0.3);
    let obstacle = obstacles.iter().map(|s| s.point_distance(w)).fold(f32::INFINITY, f32::min) - (r + 0.2);
    wall.min(obstacle)
}

/// Waypoints that lengthen the path `a → b` to `target` metres (book: velocity adaptation).
pub(super) fn detour(
    a: Vec2,
    b: Vec2,
    target: f32,
    polygon: &ConvexPolygon,
    obstacles: &[Outline],
    r: f32,
    rng: &mut ChaCha8Rng,
) -> Option<Vec<Vec2>> {
    let chord = a.distance(b);
    if target <= chord {
        return Some(Vec::new());
    }
    // One waypoint on the ellipse with foci a, b whose string is `target`.
    let (ha, c) = (target * 0.5, chord * 0.5);
    let hb = (ha * ha - c * c).max(0.0).sqrt();
    let e1 = (b - a).try_normalize().unwrap_or(Vec2::X);
    let e2 = e1.perp();
    let mid = (a + b) * 0.5;
    let offset = rng.random_range(0.0..std::f32::consts::TAU);
    let mut best: Option<(f32, Vec2)> = None;
    for i in 0..24 {
        let th = offset + std::f32::consts::TAU * i as f32 / 24.0;
        let w = mid + e1 * (ha * th.cos()) + e2 * (hb * th.sin());
        // Prefer the flanks of the ellipse: its tips make hairpin turns.
        let s = waypoint_score(w, polygon, obstacles, r);
        let s = if s >= 0.0 { s + 2.0 * th.sin().abs() } else { s };
        if s >= 0.0 && best.is_none_or(|(bs, _)| s > bs) {
            best = Some((s, w));
        }
    }
    if let Some((_, w)) = best {
        return Some(vec![w]);
    }
    // Two waypoints pulled toward anchors near the corners, scaled to the length wanted.
    let centre = polygon.centroid();
    let mut anchors: Vec<Vec2> = polygon
        .vertices()
        .iter()
        .filter_map(|&v| {
            (0..20).map(|k| v.lerp(centre, k as f32 / 20.0)).find(|&p| waypoint_score(p, polygon, obstacles, r) >= 0.0)
        })
        .collect();
    anchors.push(centre);
    let q1 = a.lerp(b, 1.0 / 3.0);
    let q2 = a.lerp(b, 2.0 / 3.0);
    let mut pairs: Vec<(Vec2, Vec2)> = Vec::new();
    for &p in &anchors {
        for &q in &anchors {
            if p != q {
                pairs.push((p, q));
            }
        }
    }
    shuffle(&mut pairs, rng);
    let path_len = |w1: Vec2, w2: Vec2| a.distance(w1) + w1.distance(w2) + w2.distance(b);
    for (p, q) in pairs {
        if path_len(p, q) < target {
            continue;
        }
        let (mut lo, mut hi) = (0.0f32, 1.0f32);
        for _ in 0..30 {
            let m = 0.5 * (lo + hi);
            if path_len(q1.lerp(p, m), q2.lerp(q, m)) < target { lo = m } else { hi = m }
        }
        let (w1, w2) = (q1.lerp(p, hi), q2.lerp(q, hi));
        if waypoint_score(w1, polygon, obstacles, r) >= -0.2 && waypoint_score(w2, polygon, obstacles, r) >= -0.2 {
            return Some(vec![w1, w2]);
        }
    }
    None
}

/// Lays out the particle chain of one walker: a smooth path through `pts` (leaving along
/// `v_in`, arriving along `v_out`), walked with a speed profile that ramps from the crossing
/// speed to a cruising speed and back, so that speed and acceleration start within limits.
/// Returns `steps + 1` positions, one per grid step, and the cruising speed.
pub(super) fn lay_out(pts: &[Vec2], v_in: Vec2, v_out: Vec2, steps: i64, h: f64, v_min: f32) -> (Vec<Vec2>, f32) {
    // Geometry: clamped spline in a pseudo-time proportional to chord length, sampled densely.
    let lens: Vec<f32> = pts.windows(2).map(|w| w[0].distance(w[1])).collect();
    let total: f32 = lens.iter().sum::<f32>().max(1e-4);
    let (s_in, s_out) = (v_in.length().max(1e-3), v_out.length().max(1e-3));
    let mean_speed = 0.5 * (s_in + s_out);
    let tau_total = f64::from(total / mean_speed);
    let mut times = vec![0.0];
    let mut acc = 0.0;
    for l in &lens[..lens.len() - 1] {
        acc += l;
        times.push(tau_total * f64::from(acc / total));
    }
    times.push(tau_total);
    let dense_n = (steps as usize * 8).max(16);
    let at: Vec<f64> = (0..=dense_n).map(|i| tau_total * i as f64 / dense_n as f64).collect();
    let dir_in = v_in / s_in * mean_speed;
    let dir_out = v_out / s_out * mean_speed;
    let curve = clamped_spline(&times, pts, dir_in, dir_out, &at);
    let mut arc = Vec::with_capacity(curve.len());
    let mut l = 0.0f32;
    arc.push(0.0);
    for w in curve.windows(2) {
        l += w[0].distance(w[1]);
        arc.push(l);
    }
    let length = l.max(1e-4);
    // Timing: ramps of acceleration `a` from the crossing speeds to a cruise speed `vc`
    // chosen (by bisection) so that the distance walked is the path length.
    let duration = steps as f64 * h;
    let walked = |vc: f64, a: f64| -> f64 {
        let (vi, vo) = (f64::from(s_in), f64::from(s_out));
        let t1 = ((vc - vi).abs() / a).min(duration * 0.5);
        let t2 = ((vc - vo).abs() / a).min(duration * 0.5);
        let v1 = vi + (vc - vi).signum() * a * t1;
        let v2 = vo + (vc - vo).signum() * a * t2;
        0.5 * (vi + v1) * t1 + 0.5 * (v2 + vo) * t2 + vc * (duration - t1 - t2).max(0.0)
    };
    let a = 0.8;
    let (mut lo, mut hi) = (f64::from(v_min) * 0.5, 4.0f64);
    for _ in 0..50 {
        let m = 0.5 * (lo + hi);
        if walked(m, a) < f64::from(length) { lo = m } else { hi = m }
    }
    let vc = 0.5 * (lo + hi);
    let distance_at = |t: f64| -> f64 {
        let (vi, vo) = (f64::from(s_in), f64::from(s_out));
        let t1 = ((vc - vi).abs() / a).min(duration * 0.5);
        let t2 = ((vc - vo).abs() / a).min(duration * 0.5);
        let ai = (vc - vi).signum() * a;
        let ao = (vc - vo).signum() * a;
        let v1 = vi + ai * t1;
        let mut d = if t < t1 {
            vi * t + 0.5 * ai * t * t
        } else {
            0.5 * (vi + v1) * t1 + vc * (t - t1).min((duration - t1 - t2).max(0.0))
        };
        let t_cruise_end = duration - t2;
        if t > t_cruise_end && t1 <= t_cruise_end {
            let u = t - t_cruise_end;
            d = 0.5 * (vi + v1) * t1 + vc * (t_cruise_end - t1).max(0.0) + vc * u - 0.5 * ao * u * u;
        }
        d
    };
    let scale = f64::from(length) / distance_at(duration).max(1e-6);
    let knots = (0..=steps)
        .map(|k| {
            let d = (distance_at(k as f64 * h) * scale).clamp(0.0, f64::from(length)) as f32;
            let i = arc.partition_point(|&x| x <= d).clamp(1, arc.len() - 1);
            let seg = (arc[i] - arc[i - 1]).max(1e-9);
            curve[i - 1].lerp(curve[i], ((d - arc[i - 1]) / seg).clamp(0.0, 1.0))
        })
        .collect();
    (knots, (vc * scale) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::patch::trajectory::IoRef;

    /// A crossing of face `face` at `position`, walking `velocity` into (or out of) the
    /// patch at `t`, held 0.3 s.
    fn crossing(face: u16, position: Vec2, velocity: Vec2, t: f64) -> Crossing {
        Crossing { at: IoRef { face, point: 0 }, position, velocity, t, hold: 0.3 }
    }

    /// The cost of walking from the left face's middle (at t = 0, 1.3 m/s east) to `out`.
    fn cost_to(out: &Crossing) -> f32 {
        let grid = PhaseGrid::with_step(20.0, 0.1);
        let cin = crossing(3, Vec2::new(0.0, 4.0), Vec2::new(1.3, 0.0), 0.0);
        let p = plan(&cin, out, &grid, 1.8, 0).expect("a plan within v_max");
        pairing_cost(&cin, out, &p, 1.3, &WalkerLimits::DEFAULT)
    }

    #[test]
    fn going_straight_on_in_time_costs_least_and_a_turn_or_a_detour_more() {
        // Straight on across 8 m in 6.2 s: about the preferred speed, no turn, no detour.
        let straight = cost_to(&crossing(1, Vec2::new(8.0, 4.0), Vec2::new(1.3, 0.0), 6.2));
        // A quarter turn to the bottom face's middle, in the time a smooth turn takes.
        let turn = cost_to(&crossing(0, Vec2::new(4.0, 0.0), Vec2::new(0.0, -1.3), 5.0));
        // Straight on, but with 16 s for 8 m: slower than the slowest cruise, so a detour.
        let detour = cost_to(&crossing(1, Vec2::new(8.0, 4.0), Vec2::new(1.3, 0.0), 16.0));
        assert!(straight < 0.05, "straight {straight}");
        assert!(turn > straight + 0.5, "turn {turn} vs straight {straight}");
        assert!(detour > straight + 1.0, "detour {detour} vs straight {straight}");
        // Worked by hand: the detour's excess length is what velocity adaptation will lay
        // out, (slowest cruise × time between the holds) / chord − 1, weighted.
        let span = 16.0 - 0.6;
        let chord = 8.0 - 2.0 * 0.3 * 1.3;
        let excess = slowest_cruise(1.3, &WalkerLimits::DEFAULT) * span / chord - 1.0;
        assert!(detour >= DETOUR_WEIGHT * excess, "detour {detour} < weighted excess {}", DETOUR_WEIGHT * excess);
    }

    #[test]
    fn a_walk_with_no_time_costs_a_bounded_amount() {
        let grid = PhaseGrid::with_step(20.0, 0.1);
        let cin = crossing(3, Vec2::new(0.0, 4.0), Vec2::new(1.3, 0.0), 0.0);
        let out = crossing(1, Vec2::new(8.0, 4.0), Vec2::new(1.3, 0.0), 6.2);
        let mut p = plan(&cin, &out, &grid, 1.8, 0).unwrap();
        p.t_end = cin.t + cin.hold + out.hold; // no time between the holds
        let c = pairing_cost(&cin, &out, &p, 1.3, &WalkerLimits::DEFAULT);
        assert!(c.is_finite() && c >= 1e3, "{c}");
    }
}
