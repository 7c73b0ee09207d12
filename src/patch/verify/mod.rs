//! `verify()`: checks a finished patch independently of how it was made. It only reads the
//! patch's data (faces, objects, knots) and the runtime's own evaluation, and reports every
//! violation with its numbers.
//!
//! Independent of the generator: each crossing's position, velocity and direction is
//! recomputed from the polygon and the pattern itself ([`crossing`]), not with the `Face`
//! helpers the generator uses, so a bug there cannot hide itself; verify shares with the
//! solver only the geometry module. Distances are exact (closest approach between knots, every
//! period shift), never sampled.
//!
//! * [`structure`](mod@structure): the data is self-consistent and finite (checked first; if
//!   it fails nothing else runs, so no NaN reaches a comparison and no huge span a loop).
//! * [`paths`]: each trajectory alone (layout, boundary conditions, limits).
//! * [`clearance`]: walkers, static and endogenous obstacles kept apart at all times.
//! * [`borders`]: held crossings, face and ghost clearance (adjacent patches), with
//!   [`crossing`]: a crossing as verify computes it.
//! * [`periodicity`](mod@periodicity): what the runtime plays, against the data.
//! * [`report`] and [`tolerance`]: what is reported, and what is allowed.
//!
//! [`check_playing`] runs them in that order.
//!
//! Guarded twice: each violation kind has a mutation test of its own in `tests/mutation.rs`
//! that asserts *its* kind (deleting the check fails that test; periodicity, which no public
//! data can break, by a unit test that feeds the check a broken evaluator), and
//! `tests/oracle.rs` checks verify against a brute-force oracle written in the test (1 ms
//! sampling, its own geometry) on generated and on randomly damaged patches.

mod borders;
mod clearance;
mod crossing;
mod paths;
mod periodicity;
mod report;
mod structure;
mod tolerance;

pub use report::{End, VerifyReport, VerifyStats, Violation};
pub(super) use structure::MAX_STEPS;
pub use tolerance::CLEARANCE_SLACK;

use crate::patch::patch::{Patch, WalkerState};
use borders::{face_clearance, ghost_clearance};
use periodicity::periodicity;
use structure::structure;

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

    // Structure and finite numbers first: nothing else is meaningful without them.
    let broken = structure(patch);
    if !broken.is_empty() {
        return VerifyReport { violations: broken, stats };
    }

    // Layout and boundary conditions.
    let motions = paths::trajectories(patch, &mut stats, &mut v);
    if stop_at_first && !v.is_empty() {
        return VerifyReport { violations: v, stats };
    }

    clearance::walkers(patch, &motions, stop_at_first, &mut stats, &mut v);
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

    clearance::obstacles(patch, &motions, &mut stats, &mut v);
    clearance::endogenous(patch, &motions, &mut stats, &mut v);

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
