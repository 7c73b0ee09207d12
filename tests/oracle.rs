//! `verify` against an oracle of its own: a brute-force checker written here, sharing no code
//! with `verify` (nor with `geom`): knot times from the data model's definition, positions by
//! linear interpolation sampled every millisecond, walker–walker distances between every pair
//! of instances (trajectories shifted by whole periods) present at the same sampled instant,
//! distances to static obstacles (circles, and polygons by a winding-number test and edge
//! distances), segment speeds, and the distance outside the patch polygon.
//!
//! Sampling finds distances no smaller than the exact ones, and larger by at most the
//! relative motion over half a millisecond: so where the oracle finds a distance below what
//! is needed (beyond a small margin), `verify` must report it, and where `verify` reports a
//! distance the oracle must find one within that slack of it. Both directions are checked on
//! random generated patches (where the oracle must find nothing) and on randomly damaged ones
//! (a knot moved, two walkers pulled together, an obstacle put near a path).

mod common;

use common::*;
use crowdpatch::library::random_input;
use crowdpatch::patch::{GenerationConfig, Outline, Patch, StaticObject, Trajectory, Violation, generate, verify};
use glam::{DVec2, Vec2};
use proptest::prelude::*;

/// Sampling interval of the oracle, s.
const DT: f64 = 1e-3;
/// Walker–walker clearance: contact 2r less the 1 cm verify allows.
const SLACK_WW: f64 = 0.01;
/// Obstacle clearance: a body radius less 1 cm.
const SLACK_OBSTACLE: f64 = 0.01;
/// Speeds hold to within this, m/s.
const SPEED_TOL: f64 = 1e-3;
/// A knot may be this far outside the polygon, m.
const OUTSIDE_TOL: f64 = 1e-4;
/// Where the two disagree by less than this (rounding of f32 data in two computations),
/// neither direction is asserted.
const MARGIN: f64 = 1e-3;

fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

// ---- The oracle ----------------------------------------------------------------------

/// Knot times by the data model's definition: `t_start`, then grid index `first_knot + i − 1`
/// for inner knot i, then `t_end`.
fn knot_times(tr: &Trajectory, p: &Patch) -> Vec<f64> {
    let n = tr.points.len();
    let h = p.grid.period / f64::from(p.grid.steps);
    (0..n)
        .map(|i| match i {
            0 => tr.t_start,
            _ if i + 1 == n => tr.t_end,
            _ => (tr.first_knot + i as i64 - 1) as f64 * h,
        })
        .collect()
}

/// Positions of a trajectory at times `t0, t0 + DT, …` up to its end, by a moving segment
/// pointer (the times are increasing), with the knots themselves added.
fn dense(tr: &Trajectory, times: &[f64]) -> Vec<DVec2> {
    let mut out = Vec::new();
    let pts: Vec<DVec2> = tr.points.iter().map(|p| p.as_dvec2()).collect();
    for j in 1..pts.len() {
        let (t0, t1) = (times[j - 1], times[j]);
        let steps = ((t1 - t0) / DT).ceil().max(1.0) as usize;
        for s in 0..steps {
            out.push(pts[j - 1] + (pts[j] - pts[j - 1]) * (s as f64 / steps as f64));
        }
    }
    out.push(*pts.last().unwrap());
    out
}

/// Position at patch time `s` on the piecewise-linear knots, `None` outside [first, last).
fn at(times: &[f64], pts: &[Vec2], s: f64, seg: &mut usize) -> Option<DVec2> {
    if s < times[0] || s >= times[times.len() - 1] {
        return None;
    }
    while *seg + 2 < times.len() && times[*seg + 1] <= s {
        *seg += 1;
    }
    let (t0, t1) = (times[*seg], times[*seg + 1]);
    let (p0, p1) = (pts[*seg].as_dvec2(), pts[*seg + 1].as_dvec2());
    Some(p0 + (p1 - p0) * ((s - t0) / (t1 - t0)))
}

/// Distance from `q` to the segment `a`–`b`.
fn to_segment(q: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let l2 = ab.dot(ab);
    let u = if l2 > 0.0 { ((q - a).dot(ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
    (a + ab * u - q).length()
}

/// Whether `q` is inside polygon `v` (non-zero winding number; any simple polygon).
fn inside(q: DVec2, v: &[Vec2]) -> bool {
    let mut winding = 0i32;
    for i in 0..v.len() {
        let (a, b) = (v[i].as_dvec2(), v[(i + 1) % v.len()].as_dvec2());
        let cross = (b - a).perp_dot(q - a);
        if a.y <= q.y && b.y > q.y && cross > 0.0 {
            winding += 1;
        } else if a.y > q.y && b.y <= q.y && cross < 0.0 {
            winding -= 1;
        }
    }
    winding != 0
}

/// Distance from `q` to an obstacle's footprint (0 inside it).
fn obstacle_distance(q: DVec2, shape: &Outline) -> f64 {
    match shape {
        Outline::Circle { centre, radius } => ((q - centre.as_dvec2()).length() - f64::from(*radius)).max(0.0),
        Outline::Polygon(v) => {
            if inside(q, v) {
                0.0
            } else {
                (0..v.len())
                    .map(|i| to_segment(q, v[i].as_dvec2(), v[(i + 1) % v.len()].as_dvec2()))
                    .fold(f64::INFINITY, f64::min)
            }
        }
    }
}

/// How far `q` is outside the convex polygon `v` (counter-clockwise), ≤ 0 inside: the largest
/// signed distance beyond a face line.
fn outside(q: DVec2, v: &[Vec2]) -> f64 {
    (0..v.len())
        .map(|i| {
            let (a, b) = (v[i].as_dvec2(), v[(i + 1) % v.len()].as_dvec2());
            let e = b - a;
            e.perp_dot(a - q) / e.length()
        })
        .fold(f64::NEG_INFINITY, f64::max)
}

/// What the oracle finds in a patch.
#[derive(Debug, Default)]
struct Findings {
    /// Smallest walker–walker distance per pair of trajectories (a ≤ b), over all pairs of
    /// their instances present together (∞ where never).
    pair_ww: Vec<Vec<f64>>,
    /// Smallest distance per (trajectory, obstacle).
    obstacle: Vec<Vec<f64>>,
    /// Speed of every segment of every trajectory.
    speeds: Vec<Vec<f64>>,
    /// Farthest outside the polygon per trajectory.
    outside: Vec<f64>,
    /// Largest segment speed in the patch (for the sampling slack).
    fastest: f64,
}

fn oracle(p: &Patch) -> Findings {
    let period = p.grid.period;
    let times: Vec<Vec<f64>> = p.trajectories.iter().map(|tr| knot_times(tr, p)).collect();
    let mut f = Findings::default();
    for (tr, ts) in p.trajectories.iter().zip(&times) {
        let speeds: Vec<f64> = (1..ts.len())
            .map(|j| (tr.points[j].as_dvec2() - tr.points[j - 1].as_dvec2()).length() / (ts[j] - ts[j - 1]))
            .collect();
        f.fastest = speeds.iter().copied().fold(f.fastest, f64::max);
        f.speeds.push(speeds);
        let samples = dense(tr, ts);
        f.obstacle.push(
            p.statics
                .iter()
                .map(|s| samples.iter().map(|&q| obstacle_distance(q, &s.shape)).fold(f64::INFINITY, f64::min))
                .collect(),
        );
        let poly = p.polygon.vertices();
        f.outside.push(samples.iter().map(|&q| outside(q, poly)).fold(f64::NEG_INFINITY, f64::max));
    }
    // Walker instances (trajectory i shifted back by k periods) at phase samples m · DT.
    let n = (period / DT).round() as usize;
    let mut instances: Vec<(usize, Vec<Option<DVec2>>)> = Vec::new();
    for (i, (tr, ts)) in p.trajectories.iter().zip(&times).enumerate() {
        let laps = (tr.t_end / period).ceil() as usize;
        for k in 0..=laps {
            let mut seg = 0;
            let track: Vec<Option<DVec2>> =
                (0..n).map(|m| at(ts, &tr.points, m as f64 * DT + k as f64 * period, &mut seg)).collect();
            if track.iter().any(Option::is_some) {
                instances.push((i, track));
            }
        }
    }
    let count = p.trajectories.len();
    f.pair_ww = vec![vec![f64::INFINITY; count]; count];
    let mut present: Vec<(usize, DVec2)> = Vec::new();
    for m in 0..n {
        present.clear();
        present.extend(instances.iter().filter_map(|(i, t)| t[m].map(|q| (*i, q))));
        for a in 0..present.len() {
            for b in a + 1..present.len() {
                let d = (present[a].1 - present[b].1).length();
                let (x, y) = (present[a].0.min(present[b].0), present[a].0.max(present[b].0));
                let w = &mut f.pair_ww[x][y];
                *w = w.min(d);
            }
        }
    }
    f
}

// ---- Agreement -----------------------------------------------------------------------

/// Checks `verify` against the oracle on `p`, both directions; returns whether the oracle
/// found any violation.
fn agree(p: &Patch, what: &str) -> Result<bool, TestCaseError> {
    let report = verify(p);
    let v = &report.violations;
    prop_assert!(!v.iter().any(|x| matches!(x, Violation::Structure { .. })), "{what}: broken structure {v:?}");
    let f = oracle(p);
    let r = f64::from(p.limits.radius);
    // Sampling misses a closest approach by at most half a step of relative motion.
    let slack = f.fastest * DT + 1e-6;
    let mut found = false;

    // Walker–walker, pair by pair.
    let need_ww = 2.0 * r - SLACK_WW;
    let closest = f.pair_ww.iter().flatten().copied().fold(f64::INFINITY, f64::min);
    if closest.is_finite() {
        // The exact minimum is at or below every sampled distance, within the slack of one.
        let exact = report.stats.min_walker_distance;
        prop_assert!(exact <= closest + 1e-6, "{what}: verify's closest {exact} is above a sampled {closest}");
        prop_assert!(exact >= closest - slack, "{what}: verify's closest {exact}, the oracle's {closest} ({slack})");
    }
    for (a, row) in f.pair_ww.iter().enumerate() {
        for (b, &d) in row.iter().enumerate() {
            let reported: Vec<f64> = v
                .iter()
                .filter_map(|x| match x {
                    Violation::WalkerClearance { a: x, b: y, distance, .. } if (*x, *y) == (a, b) => Some(*distance),
                    _ => None,
                })
                .collect();
            if d < need_ww - MARGIN {
                found = true;
                prop_assert!(
                    !reported.is_empty(),
                    "{what}: walkers {a} and {b} are {d:.4} m apart (need {need_ww}), verify says {v:?}"
                );
            }
            if let Some(worst) = reported.iter().copied().reduce(f64::min) {
                // The closest report is the pair's exact minimum: sampled within the slack.
                prop_assert!(d <= worst + slack, "{what}: verify reports {a}, {b} at {worst}, the oracle's {d}");
                prop_assert!(d >= worst - 1e-6, "{what}: verify reports {a}, {b} at {worst}, the oracle's {d}");
            }
        }
    }

    // Static obstacles.
    let need_ob = r - SLACK_OBSTACLE;
    for (i, per) in f.obstacle.iter().enumerate() {
        for (o, &d) in per.iter().enumerate() {
            if d < need_ob - MARGIN {
                found = true;
                prop_assert!(
                    v.iter().any(|x| matches!(x, Violation::ObstacleClearance { trajectory, obstacle, .. }
                        if (*trajectory, *obstacle) == (i, o))),
                    "{what}: trajectory {i} is {d:.4} m from obstacle {o}, verify says {v:?}"
                );
            }
        }
    }
    for x in v {
        if let Violation::ObstacleClearance { trajectory, obstacle, distance, .. } = x {
            let d = f.obstacle[*trajectory][*obstacle];
            prop_assert!(d <= distance + slack, "{what}: verify reports {x:?}, the oracle finds {d}");
            prop_assert!(d >= distance - 1e-6, "{what}: verify reports {x:?}, the oracle finds closer: {d}");
        }
    }

    // Speeds.
    let (lo, hi) = (f64::from(p.limits.v_min) - SPEED_TOL, f64::from(p.limits.v_max) + SPEED_TOL);
    for (i, speeds) in f.speeds.iter().enumerate() {
        for (k, &s) in speeds.iter().enumerate() {
            let reported = v.iter().any(|x| {
                matches!(x, Violation::Speed { trajectory, segment, .. }
                if (*trajectory, *segment) == (i, k))
            });
            if s < lo - 1e-6 || s > hi + 1e-6 {
                found = true;
                prop_assert!(reported, "{what}: trajectory {i}, segment {k} at {s} m/s, verify says {v:?}");
            } else if s > lo + 1e-6 && s < hi - 1e-6 {
                prop_assert!(!reported, "{what}: trajectory {i}, segment {k} at {s} m/s reported as too fast/slow");
            }
        }
    }

    // Inside the patch.
    for (i, &d) in f.outside.iter().enumerate() {
        let reported = v.iter().any(|x| matches!(x, Violation::Outside { trajectory, .. } if *trajectory == i));
        if d > OUTSIDE_TOL + MARGIN {
            found = true;
            prop_assert!(reported, "{what}: trajectory {i} goes {d:.4} m outside, verify says {v:?}");
        } else if d < OUTSIDE_TOL - MARGIN {
            prop_assert!(!reported, "{what}: trajectory {i} stays inside ({d}), verify reports it outside");
        }
    }
    Ok(found)
}

/// Damage number `kind` with parameters in [0, 1) (`x`, `y`, `z`).
fn damage(p: &mut Patch, kind: u8, pick: usize, x: f64, y: f64, z: f64) -> String {
    let n = p.trajectories.len();
    match kind {
        // A random knot moved by up to 60 cm.
        0 => {
            let t = pick % n;
            let k = (pick / n) % p.trajectories[t].points.len();
            let a = std::f64::consts::TAU * x;
            let d = 0.6 * y;
            p.trajectories[t].points[k] += Vec2::new((a.cos() * d) as f32, (a.sin() * d) as f32);
            format!("knot {k} of trajectory {t} moved {d:.3} m")
        }
        // Two walkers present together: b pulled toward a (shifted to a's lap) over ±1 s of
        // an instant they share, by a fraction up to 1.
        1 => {
            let period = p.grid.period;
            let grid = p.grid;
            let mut pairs = Vec::new();
            for a in 0..n {
                for b in 0..n {
                    for k in -3i64..=3 {
                        if a == b && k == 0 {
                            continue;
                        }
                        let (ta, tb) = (&p.trajectories[a], &p.trajectories[b]);
                        let shift = k as f64 * period;
                        let lo = ta.t_start.max(tb.t_start + shift) + 1.2;
                        let hi = ta.t_end.min(tb.t_end + shift) - 1.2;
                        if lo < hi {
                            pairs.push((a, b, shift, lo, hi));
                        }
                    }
                }
            }
            let Some(&(a, b, shift, lo, hi)) = pairs.get(pick % pairs.len().max(1)) else {
                return "no walkers present together".into();
            };
            let t_mid = lo + (hi - lo) * x;
            let strength = y as f32;
            let tb = p.trajectories[b].clone();
            let ta = p.trajectories[a].clone();
            for (k, t) in knot_times(&tb, p).into_iter().enumerate() {
                let w = (1.0 - ((t + shift - t_mid).abs() / 1.0)).max(0.0) as f32 * strength;
                if w > 0.0 {
                    let target = ta.sample(t + shift, &grid).0;
                    p.trajectories[b].points[k] = tb.points[k].lerp(target, w);
                }
            }
            format!("walker {b} pulled toward {a} (shift {shift}) at t = {t_mid:.2} by {strength:.2}")
        }
        // A lamp or a bench block put next to a knot, its edge up to 50 cm from it.
        _ => {
            let t = pick % n;
            let tr = &p.trajectories[t];
            let q = tr.points[(pick / n) % tr.points.len()];
            let a = (std::f64::consts::TAU * x) as f32;
            let dir = Vec2::new(a.cos(), a.sin());
            let gap = (0.5 * y) as f32;
            let shape = if z < 0.5 {
                Outline::Circle { centre: q + dir * (gap + 0.15), radius: 0.15 }
            } else {
                let c = q + dir * (gap + 0.2);
                let e = dir * 0.2;
                let s = dir.perp() * 0.3;
                Outline::Polygon(vec![c - e - s, c + e - s, c + e + s, c - e + s])
            };
            p.statics.push(StaticObject { kind: "oracle".into(), shape });
            format!("obstacle {gap:.3} m from knot of trajectory {t}")
        }
    }
}

/// Random generated patches of four templates: the oracle finds nothing on those verify
/// accepts; then each is damaged three ways and verify and the oracle must agree on every
/// clearance, speed and inside violation (both directions), and on the closest distance
/// between walkers to within the sampling slack.
#[test]
fn verify_agrees_with_a_brute_force_oracle() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let data = data();
    let config = GenerationConfig::default();
    let templates = ["street", "plaza", "crossing", "street_dense"];
    let (generated, damaged_found, damaged_clean) = (AtomicUsize::new(0), AtomicUsize::new(0), AtomicUsize::new(0));
    let strategy = (
        0usize..4,
        0u64..10_000,
        any::<usize>(),
        proptest::collection::vec((0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0), 3),
    );
    let runner_config = ProptestConfig { cases: cases(64), max_shrink_iters: 16, ..ProptestConfig::default() };
    let rng = proptest::test_runner::TestRng::deterministic_rng(proptest::test_runner::RngAlgorithm::ChaCha);
    let mut runner = proptest::test_runner::TestRunner::new_with_rng(runner_config, rng);
    let result = runner.run(&strategy, |(ti, seed, pick, params)| {
        let t = data.template(templates[ti]).unwrap();
        let Ok(input) = random_input(t, &data, 1, seed, PERIOD, &config) else { return Ok(()) };
        let Ok(patch) = generate(&input, t, &data, &config) else { return Ok(()) };
        prop_assert!(verify(&patch).is_ok());
        let found = agree(&patch, "generated")?;
        prop_assert!(!found, "the oracle finds a violation in a patch verify accepts");
        generated.fetch_add(1, Ordering::Relaxed);
        for (kind, &(x, y, z)) in params.iter().enumerate() {
            let mut p = patch.clone();
            let what = damage(&mut p, kind as u8, pick, x, y, z);
            if agree(&p, &what)? {
                damaged_found.fetch_add(1, Ordering::Relaxed);
            } else {
                damaged_clean.fetch_add(1, Ordering::Relaxed);
            }
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let (g, f, c) = (generated.into_inner(), damaged_found.into_inner(), damaged_clean.into_inner());
    eprintln!("{g} generated patches; damaged: {f} with violations the oracle sees, {c} without");
    // An oracle that never meets a violation (or a valid patch) would test nothing.
    assert!(g >= 24, "only {g} of the cases generated a patch");
    assert!(f >= 20 && c >= 10, "damages: {f} found, {c} clean: both sides must be exercised");
}
