//! The periodicity conditions, checked on generated patches of every shipped template:
//! τ(0) = τ(π) for what is played, boundary conditions met, and the export reproducing the
//! runtime's motion.

mod common;

use common::*;
use crowdpatch::export::export_document;
use crowdpatch::geom::ConvexPolygon;
use crowdpatch::library::random_input;
use crowdpatch::patch::{GenerationConfig, Patch, Trajectory, WalkerState, generate, verify};
use crowdpatch::pattern::Side;
use crowdpatch::time::PhaseGrid;
use glam::DVec2;

fn patches(template: &str, wanted: usize) -> Vec<Patch> {
    let data = data();
    let t = data.template(template).unwrap();
    let config = GenerationConfig::default();
    let mut out = Vec::new();
    let mut seed = 100;
    while out.len() < wanted && seed < 100 + 20 * wanted as u64 {
        if let Ok(input) = random_input(t, &data, 1, seed, PERIOD, &config)
            && let Ok(p) = generate(&input, t, &data, &config)
        {
            out.push(p);
        }
        seed += 1;
    }
    assert_eq!(out.len(), wanted, "template {template}: too few patches generated");
    out
}

#[test]
fn every_template_generates_patches_that_verify() {
    for template in ["street", "street_dense", "crossing", "building", "plaza"] {
        for p in patches(template, 3) {
            let report = verify(&p);
            assert!(report.is_ok(), "{template}: {:?}", report.violations);
            assert!(report.stats.min_walker_distance >= 2.0 * f64::from(p.limits.radius) - 0.01);
            assert!(!p.trajectories.is_empty());
        }
    }
}

#[test]
fn what_is_played_at_t_equals_what_is_played_at_t_plus_period() {
    let (mut a, mut b) = (Vec::<WalkerState>::new(), Vec::<WalkerState>::new());
    for p in patches("street", 3).into_iter().chain(patches("plaza", 2)) {
        for k in 0..200 {
            let t = k as f64 * 0.05;
            for base in [0.0, 1.0e3 * PERIOD, 1.0e8 * PERIOD] {
                p.walkers_at(base + t, &mut a);
                p.walkers_at(base + t + PERIOD, &mut b);
                assert_eq!(a.len(), b.len());
                for (x, y) in a.iter().zip(&b) {
                    assert_eq!((x.trajectory, x.lap), (y.trajectory, y.lap));
                    assert!(x.position.distance(y.position) < 1e-4);
                }
            }
        }
        for o in &p.endogenous {
            assert!(o.position(0.0, PERIOD).distance(o.position(PERIOD, PERIOD)) < 1e-6);
        }
    }
}

// ---- An evaluation of its own ---------------------------------------------------------
//
// `walkers_at` reduces an absolute time to its phase first, so comparing `walkers_at(T)` with
// `walkers_at(T + π)` compares a computation with itself. The evaluation below shares no code
// with it: knot times from the data model's definition, a linear scan for the segment, and
// every instance of every trajectory found by shifting the *absolute* time by whole periods
// (patch time T − kπ for every integer k; no remainder is ever taken).

/// Knot times: `t_start`, then grid index `first_knot + i − 1` for inner knot i, then `t_end`.
fn knot_times(tr: &Trajectory, grid: &PhaseGrid) -> Vec<f64> {
    let n = tr.points.len();
    (0..n)
        .map(|i| match i {
            0 => tr.t_start,
            _ if i + 1 == n => tr.t_end,
            _ => (tr.first_knot + i as i64 - 1) as f64 * grid.period / f64::from(grid.steps),
        })
        .collect()
}

/// A walker instance found by the independent evaluation: where, and whether its patch
/// time is within `EDGE` of its start or end (rounding may then put it on either side).
#[derive(Clone, Copy, Debug)]
struct Instance {
    trajectory: usize,
    position: DVec2,
    at_edge: bool,
}

const EDGE: f64 = 1e-6;

/// Every walker present at absolute time `t`: trajectory `i` shifted by k whole periods is
/// present when its patch time s = t − kπ is in [t_start, t_end).
fn instances_at(p: &Patch, t: f64) -> Vec<Instance> {
    let period = p.grid.period;
    let mut out = Vec::new();
    for (i, tr) in p.trajectories.iter().enumerate() {
        let times = knot_times(tr, &p.grid);
        let k_lo = ((t - tr.t_end) / period).floor() as i64 - 1;
        let k_hi = ((t - tr.t_start) / period).ceil() as i64 + 1;
        for k in k_lo..=k_hi {
            let s = t - k as f64 * period;
            let at_edge = (s - tr.t_start).abs() < EDGE || (s - tr.t_end).abs() < EDGE;
            let present = s >= tr.t_start && s < tr.t_end;
            if !present && !at_edge {
                continue;
            }
            // Linear scan for the segment holding s (the last one if s is at the very end).
            let mut j = 1;
            while j + 1 < times.len() && times[j] <= s {
                j += 1;
            }
            let (t0, t1) = (times[j - 1], times[j]);
            let (p0, p1) = (tr.points[j - 1].as_dvec2(), tr.points[j].as_dvec2());
            let position = p0 + (p1 - p0) * ((s - t0) / (t1 - t0)).clamp(0.0, 1.0);
            out.push(Instance { trajectory: i, position, at_edge });
        }
    }
    out
}

/// Whether two multisets of instances are the same to within `tol` metres: each instance of
/// one is matched to a distinct instance of the same trajectory in the other, except those
/// at an edge, which may be missing. Returns the first unmatched instance if not.
fn same_walkers(a: &[Instance], b: &[Instance], tol: f64) -> Result<(), String> {
    let mut used = vec![false; b.len()];
    // Instances away from an edge first, so that an edge one cannot take their match.
    let mut order: Vec<usize> = (0..a.len()).collect();
    order.sort_by_key(|&i| a[i].at_edge);
    for i in order {
        let x = &a[i];
        let best = (0..b.len())
            .filter(|&j| !used[j] && b[j].trajectory == x.trajectory)
            .map(|j| (j, b[j].position.distance(x.position)))
            .min_by(|p, q| p.1.total_cmp(&q.1));
        match best {
            Some((j, d)) if d <= tol => used[j] = true,
            _ if x.at_edge => {}
            _ => return Err(format!("{x:?} has no match (closest {best:?})")),
        }
    }
    match (0..b.len()).find(|&j| !used[j] && !b[j].at_edge) {
        Some(j) => Err(format!("{:?} is extra", b[j])),
        None => Ok(()),
    }
}

/// The instants checked: a grid over the period (not on the phase grid: 0.0137 s apart),
/// both sides of the wrap, at small and huge absolute times.
fn instants() -> Vec<f64> {
    let mut offsets: Vec<f64> = (0..730).map(|k| k as f64 * 0.0137).collect();
    offsets.extend([0.0, 1e-9, 1e-6, 1e-3, PERIOD - 1e-3, PERIOD - 1e-6, PERIOD - 1e-9]);
    let mut out = Vec::new();
    for base in [0.0, 7.0 * PERIOD, 1.0e6 * PERIOD, 1.0e8 * PERIOD] {
        out.extend(offsets.iter().map(|o| base + o));
    }
    out
}

/// τ(T) = τ(T + π) with time never reduced to a phase: the walkers at T and at T + π (every
/// instance of every trajectory, shifted by whole periods) are the same to 0.1 mm, at
/// thousands of instants up to 10⁹ s.
#[test]
fn an_independent_evaluation_is_periodic() {
    let mut compared = 0;
    for p in patches("street", 3).into_iter().chain(patches("plaza", 2)).chain(patches("crossing", 1)) {
        for t in instants() {
            let (a, b) = (instances_at(&p, t), instances_at(&p, t + PERIOD));
            if let Err(e) = same_walkers(&a, &b, 1e-4).and_then(|()| same_walkers(&b, &a, 1e-4)) {
                panic!("T = {t}: {e}");
            }
            compared += a.len();
        }
    }
    assert!(compared > 10_000, "only {compared} walker instances compared");
}

/// What the runtime plays (`walkers_at`, which reduces to a phase) is what the data give by
/// the independent evaluation: the same walkers within 0.1 mm, at T and T + π, at every
/// instant of [`instants`], and the runtime's velocity is its segment's.
#[test]
fn walkers_at_agrees_with_the_independent_evaluation() {
    let mut played = Vec::<WalkerState>::new();
    let mut compared = 0;
    for p in patches("street", 3).into_iter().chain(patches("plaza", 2)).chain(patches("building", 1)) {
        for t in instants() {
            for t in [t, t + PERIOD] {
                p.walkers_at(t, &mut played);
                let runtime: Vec<Instance> = played
                    .iter()
                    .map(|w| Instance {
                        trajectory: w.trajectory as usize,
                        position: w.position.as_dvec2(),
                        at_edge: false,
                    })
                    .collect();
                let mine = instances_at(&p, t);
                // Runtime instances next to an edge of the data may be missing from `mine`
                // (and the reverse): mark them from the data's side.
                let runtime: Vec<Instance> = runtime
                    .into_iter()
                    .map(|mut w| {
                        w.at_edge = mine.iter().any(|m| {
                            m.at_edge && m.trajectory == w.trajectory && m.position.distance(w.position) < 1e-3
                        });
                        w
                    })
                    .collect();
                if let Err(e) = same_walkers(&mine, &runtime, 1e-4).and_then(|()| same_walkers(&runtime, &mine, 1e-4)) {
                    panic!("T = {t}: {e}");
                }
                compared += mine.len();
            }
        }
    }
    assert!(compared > 10_000, "only {compared} walker instances compared");
}

/// A walker that enters exactly at an instant verify samples (0.37 π), where the phase of
/// T + π rounds below the phase of T: the runtime shows it at T and not yet at T + π (by
/// 10⁻¹⁵ s). That is rounding, not a seam: verify accepts it (before it reported a
/// periodicity violation, and generation rejected every draw of such an input).
#[test]
fn a_walker_entering_exactly_at_a_checked_instant_verifies() {
    let t_in = 0.37 * PERIOD;
    let phase = |t: f64| t.rem_euclid(PERIOD);
    assert!(phase(t_in + PERIOD) < t_in, "this case exists only where the phases round apart");
    let data = data();
    let template = open_template();
    let faces = vec![
        pattern(8.0, &[(4.0, t_in, Side::Left)]),
        empty(8.0),
        pattern(8.0, &[(4.0, 0.2, Side::Right)]),
        empty(8.0),
    ];
    let p = generate_checked(&input(ConvexPolygon::rectangle(8.0, 8.0), faces, 1), &template, &data)
        .expect("one walker across an 8 m square generates");
    assert_eq!(p.trajectories[0].t_start, t_in);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    p.walkers_at(t_in, &mut a);
    p.walkers_at(t_in + PERIOD, &mut b);
    assert_ne!(a.len(), b.len(), "the runtime's phases round apart here");
    assert!(verify(&p).is_ok());
}

#[test]
fn walkers_continue_across_the_wrap_of_the_period() {
    // A walker present just before phase π is present just after phase 0 (one lap on),
    // a few millimetres further: the loop has no seam.
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for p in patches("street", 4) {
        let eps = 1e-3;
        p.walkers_at(PERIOD - eps, &mut a);
        p.walkers_at(PERIOD + eps, &mut b);
        for w in &a {
            let next = b.iter().find(|x| x.trajectory == w.trajectory && x.lap == w.lap + 1);
            let tr = &p.trajectories[w.trajectory as usize];
            if let Some(n) = next {
                assert!(w.position.distance(n.position) <= 2.0 * eps as f32 * p.limits.v_max + 1e-4);
            } else {
                // Only a walker leaving the patch right at the wrap may be missing.
                let s = PERIOD - eps + f64::from(w.lap) * PERIOD;
                assert!(tr.t_end - s <= 2.0 * eps + 1e-9, "walker {} vanished at the wrap", w.trajectory);
            }
        }
    }
}

#[test]
fn exported_samples_are_the_motion_to_within_a_millimetre() {
    let ps = patches("street", 2);
    let list: Vec<(u64, Patch)> = ps.iter().cloned().enumerate().map(|(i, p)| (i as u64, p)).collect();
    // 0.05 s divides the 0.1 s grid step; 0.07 s does not (knots are then added as samples).
    for dt in [0.05, 0.07] {
        check_export(&ps, &export_document(PERIOD, &ps[0].limits, &list, dt));
    }
}

fn check_export(ps: &[Patch], doc: &crowdpatch::export::ExportDocument) {
    let grid = ps[0].grid;
    for (ep, p) in doc.patches.iter().zip(ps) {
        for (ex, tr) in ep.exogenous.iter().zip(&p.trajectories) {
            assert!((ex.samples[0][0] - tr.t_start).abs() < 1e-12);
            assert!((ex.samples.last().unwrap()[0] - tr.t_end).abs() < 1e-12);
            for w in ex.samples.windows(2) {
                for f in [0.1, 0.37, 0.5, 0.81] {
                    let t = w[0][0] + (w[1][0] - w[0][0]) * f;
                    let x = w[0][1] + (w[1][1] - w[0][1]) * f;
                    let y = w[0][2] + (w[1][2] - w[0][2]) * f;
                    let (q, _) = tr.sample(t, &grid);
                    let err = ((f64::from(q.x) - x).powi(2) + (f64::from(q.y) - y).powi(2)).sqrt();
                    assert!(err < 1e-3, "export off by {err} m at t = {t}");
                }
            }
        }
    }
}

#[test]
fn generation_is_deterministic() {
    let data = data();
    let t = data.template("plaza").unwrap();
    let config = GenerationConfig::default();
    let input = random_input(t, &data, 1, 3, PERIOD, &config).unwrap();
    let a = generate(&input, t, &data, &config);
    let b = generate(&input, t, &data, &config);
    assert_eq!(a, b);
}
