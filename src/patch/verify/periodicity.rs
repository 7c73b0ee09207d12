//! The periodicity check: what the runtime plays at T and at T + π against the data
//! evaluated directly, without reducing time to a phase.
//!
//! Periodicity by a second path: at seven instants (both sides of the wrap, and ~10⁶ periods
//! out) and at each + π, what `walkers_at` plays is compared with the knots evaluated at
//! T − kπ for every whole k. No reduction of time to a phase: a crossing exactly at a checked
//! instant once made the old self-comparison report `inf`.

use super::report::Violation;
use crate::patch::patch::{Patch, WalkerState};
use crate::patch::trajectory::OwnedMotion;

/// Absolute times at which periodicity is checked: the start, inside the period, both sides
/// of the wrap, and far from the origin (where a reduction to a phase loses digits).
const PERIODICITY_TIMES: [f64; 7] = [0.0, 0.37, 1.0 - 1e-3, 1.0 - 1e-7, 1.0 + 1e-7, 1e6 + 0.05, 1e6 - 1e-4];

/// Periodicity of what is played: at each sampled absolute time T (fractions of the period in
/// [`PERIODICITY_TIMES`]) and at T + π, what `play` (the runtime's `walkers_at`, which
/// reduces T to a phase) gives must be what the data give evaluated directly at patch time
/// T − kπ for every whole k (no reduction): the same walkers, each within 0.1 mm. A walker
/// within rounding of its own start or end at that instant may be on either side of it.
pub(super) fn periodicity(
    patch: &Patch,
    motions: &[OwnedMotion],
    play: &dyn Fn(f64, &mut Vec<WalkerState>),
    v: &mut Vec<Violation>,
) {
    let period = patch.grid.period;
    let mut played: Vec<WalkerState> = Vec::new();
    for &f in &PERIODICITY_TIMES {
        for t in [f * period, f * period + period] {
            play(t, &mut played);
            // How far rounding of T − kπ (or of the phase) may move an instance in time.
            let eps = 1e-9 + 8.0 * f64::EPSILON * t.abs();
            let mut error: f64 = 0.0;
            // Trajectories without a usable layout are reported as such, not here.
            let mut used: Vec<bool> =
                played.iter().map(|w| motions.get(w.trajectory as usize).is_none_or(|m| m.times.len() < 2)).collect();
            for (i, m) in motions.iter().enumerate() {
                let n = m.times.len();
                if n < 2 {
                    continue;
                }
                let (t0, t1) = (m.times[0], m.times[n - 1]);
                let kmin = ((t - t1) / period).floor() as i64;
                let kmax = ((t - t0) / period).ceil() as i64;
                for k in kmin..=kmax {
                    let s = t - k as f64 * period;
                    let near_end = (s - t0).abs() <= eps || (s - t1).abs() <= eps;
                    if !(t0..t1).contains(&s) && !near_end {
                        continue;
                    }
                    let want = m.motion(0.0).at(s);
                    let best = played
                        .iter()
                        .enumerate()
                        .filter(|(j, w)| !used[*j] && w.trajectory as usize == i)
                        .map(|(j, w)| (j, w.position.as_dvec2().distance(want)))
                        .min_by(|a, b| a.1.total_cmp(&b.1));
                    match best {
                        Some((j, d)) if d <= 1e-4 || !near_end => {
                            used[j] = true;
                            error = error.max(d);
                        }
                        _ if near_end => {}
                        _ => error = f64::INFINITY,
                    }
                }
            }
            // Played walkers the data do not have.
            if used.iter().any(|u| !u) {
                error = f64::INFINITY;
            }
            if error > 1e-4 {
                v.push(Violation::Periodicity { time: t, error });
            }
        }
    }
}
