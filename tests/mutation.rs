//! Mutation tests: `verify()` must catch each kind of damage to a valid patch.

mod common;

use common::*;
use crowdpatch::library::random_input;
use crowdpatch::patch::{GenerationConfig, Patch, Violation, generate, verify};
use glam::Vec2;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

fn valid_patches() -> Vec<Patch> {
    let data = data();
    let config = GenerationConfig::default();
    let mut out = Vec::new();
    for template in ["street", "plaza", "crossing"] {
        let t = data.template(template).unwrap();
        let mut seed = 0;
        while out.len() < 2 * (1 + ["street", "plaza", "crossing"].iter().position(|x| *x == template).unwrap()) {
            if let Ok(input) = random_input(t, &data, 1, seed, PERIOD, &config)
                && let Ok(p) = generate(&input, t, &data, &config)
            {
                assert!(verify(&p).is_ok());
                out.push(p);
            }
            seed += 1;
        }
    }
    out
}

#[test]
fn a_sample_moved_by_5_cm_is_caught() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for patch in valid_patches() {
        for _ in 0..40 {
            let mut p = patch.clone();
            let t = rng.random_range(0..p.trajectories.len());
            let k = rng.random_range(0..p.trajectories[t].points.len());
            let a = rng.random_range(0.0..std::f32::consts::TAU);
            p.trajectories[t].points[k] += Vec2::new(a.cos(), a.sin()) * 0.05;
            let report = verify(&p);
            assert!(!report.is_ok(), "moving knot {k} of trajectory {t} by 5 cm went unnoticed");
        }
    }
}

#[test]
fn a_shifted_end_time_is_caught() {
    for patch in valid_patches() {
        for shift in [1e-6, -1e-6, 0.01, 0.5] {
            let mut p = patch.clone();
            p.trajectories[0].t_end += shift;
            let report = verify(&p);
            assert!(
                report.violations.iter().any(|v| matches!(v, Violation::BoundaryTime { .. })),
                "shift {shift}: {:?}",
                report.violations
            );
        }
    }
}

#[test]
fn an_overlap_is_caught() {
    let mut tested = 0;
    for patch in valid_patches() {
        // Find two walkers present together and pull one onto the other over a stretch.
        let mut p = patch.clone();
        let grid = p.grid;
        let mut done = false;
        'search: for a in 0..p.trajectories.len() {
            for b in 0..p.trajectories.len() {
                if a == b {
                    continue;
                }
                let (ta, tb) = (&p.trajectories[a], &p.trajectories[b]);
                let lo = ta.t_start.max(tb.t_start) + 1.5;
                let hi = ta.t_end.min(tb.t_end) - 1.5;
                if lo < hi {
                    let t_mid = 0.5 * (lo + hi);
                    let times = tb.times(&grid);
                    let target: Vec<Vec2> = times.iter().map(|&t| ta.sample(t, &grid).0).collect();
                    let tb = &mut p.trajectories[b];
                    for (k, &t) in times.iter().enumerate() {
                        let w = (1.0 - ((t - t_mid).abs() / 1.0)).max(0.0) as f32;
                        tb.points[k] = tb.points[k].lerp(target[k], w);
                    }
                    done = true;
                    break 'search;
                }
            }
        }
        if !done {
            continue;
        }
        let report = verify(&p);
        assert!(
            report.violations.iter().any(|v| matches!(v, Violation::WalkerClearance { .. })),
            "{:?}",
            report.violations
        );
        tested += 1;
    }
    assert!(tested >= 3, "only {tested} patches had two walkers present together");
}

#[test]
fn a_nan_is_caught() {
    for patch in valid_patches() {
        let mut p = patch.clone();
        p.trajectories[0].points[3].x = f32::NAN;
        let report = verify(&p);
        assert!(matches!(report.violations.as_slice(), [Violation::Structure { .. }]));
        let mut p = patch.clone();
        p.trajectories[0].t_end = f64::NAN;
        assert!(!verify(&p).is_ok());
        if !patch.endogenous.is_empty() {
            let mut p = patch.clone();
            p.endogenous[0].samples[0].y = f32::INFINITY;
            assert!(!verify(&p).is_ok());
        }
    }
}

#[test]
fn a_broken_endogenous_loop_is_caught() {
    let mut tested = 0;
    for patch in valid_patches() {
        let Some(i) = patch.endogenous.iter().position(|o| o.samples.len() > 1) else { continue };
        let mut p = patch.clone();
        // Open the loop: the last sample jumps away from the first.
        let last = p.endogenous[i].samples.len() - 1;
        p.endogenous[i].samples[last] += Vec2::new(1.0, 0.0);
        let report = verify(&p);
        assert!(
            report.violations.iter().any(|v| matches!(v, Violation::EndogenousSpeed { .. })),
            "{:?}",
            report.violations
        );
        tested += 1;
    }
    assert!(tested >= 1, "no patch had a moving endogenous object");
}

/// Damage to what verify relies on — limits, faces, patterns, objects, spans — is reported
/// as broken structure, never accepted and never a panic or a hang.
#[test]
fn broken_structure_is_caught() {
    type Damage = fn(&mut Patch);
    let damages: Vec<(&str, Damage)> = vec![
        ("NaN radius", |p| p.limits.radius = f32::NAN),
        ("NaN v_max", |p| p.limits.v_max = f32::NAN),
        ("v_min above v_max", |p| p.limits.v_min = 3.0),
        ("NaN a_max", |p| p.limits.a_max = f32::NAN),
        ("pattern of another period", |p| p.faces[0].pattern.period = 20.0),
        ("pattern of another length", |p| p.faces[1].pattern.length = 1.0),
        ("face moved off the polygon", |p| p.faces[2].a.x += 0.5),
        ("faces missing", |p| p.faces.truncate(1)),
        ("NaN crossing time", |p| {
            let f = p.faces.iter_mut().find(|f| !f.pattern.points.is_empty()).unwrap();
            f.pattern.points[0].t = f64::NAN;
        }),
        ("crossing beyond its face", |p| {
            let f = p.faces.iter_mut().find(|f| !f.pattern.points.is_empty()).unwrap();
            f.pattern.points[0].u = 100.0;
        }),
        ("negative crossing speed", |p| {
            let f = p.faces.iter_mut().find(|f| !f.pattern.points.is_empty()).unwrap();
            f.pattern.points[0].speed = -1.0;
        }),
        ("trajectory spanning a million periods", |p| p.trajectories[0].t_end += 1.0e6 * PERIOD),
        ("grid of no steps", |p| p.grid.steps = 0),
    ];
    for patch in valid_patches() {
        for (name, damage) in &damages {
            let mut p = patch.clone();
            damage(&mut p);
            let report = verify(&p);
            assert!(
                report.violations.iter().any(|v| matches!(v, Violation::Structure { .. })),
                "{name}: {:?}",
                report.violations
            );
        }
        if !patch.endogenous.is_empty() {
            for (name, damage) in [
                ("no samples", (|p: &mut Patch| p.endogenous[0].samples.clear()) as Damage),
                ("NaN endogenous radius", |p: &mut Patch| p.endogenous[0].radius = f32::NAN),
            ] {
                let mut p = patch.clone();
                damage(&mut p);
                assert!(!verify(&p).is_ok(), "{name}");
            }
        }
    }
}
