//! The periodicity conditions, checked on generated patches of every shipped template:
//! τ(0) = τ(π) for what is played, boundary conditions met, and the export reproducing the
//! runtime's motion.

mod common;

use common::*;
use crowdpatch::export::export_document;
use crowdpatch::library::random_input;
use crowdpatch::patch::{GenerationConfig, Patch, WalkerState, generate, verify};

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
