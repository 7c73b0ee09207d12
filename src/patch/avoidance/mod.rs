//! Step 3 of the exogenous trajectories: particle-based collision avoidance in periodic
//! space-time (position-based projection).
//!
//! Every trajectory is a chain of particles, one per phase-grid step, plus one virtual
//! particle a step outside each end so that the crossing velocity is part of the chain. **The
//! whole hold of each crossing is in the chain**: every particle of the hold pinned on the edge
//! normal, and the virtual one (position and crossing velocity stay exact, and the others see
//! the whole hold; when only its last step was in the chain, the finer the step the more of
//! the hold the others could walk through unseen). Because phase sample `j` holds the
//! particles of every walker active at `j`, whatever lap it is on, τ(0) = τ(π) holds by
//! construction.
//!
//! **A round** first takes the limits of each path, then the contacts, so that a round that
//! finds no violation has checked the state it leaves:
//! * limits: a timing projection that keeps every segment's speed in [v_min, v_max] by
//!   re-timing the path, not bending it; acceleration limits by Gauss–Seidel sweeps (their
//!   number scaled by 0.1 s / h); then a pentadiagonal least-squares smoothing over 0.2 s (one
//!   banded solve per axis) of every chain that still turns too sharply. A chain still too
//!   sharp round after round is smoothed over a growing time (× 2^(1/4) per round, at most two
//!   steps), so that a bend the contacts keep re-making is flattened, not only damped;
//! * contacts: optional displacement springs (off by default), walker–walker clearance
//!   *between* samples (closest approach of two linearly moving particles in each phase
//!   interval, both laps and self-laps included), endogenous objects (moving), the ghosts
//!   (moving obstacles present only in their window, the owner's own instance skipped),
//!   statics, and staying a body radius inside the patch (a hard limit for the free
//!   particles). A push moves the contact by exactly the penetration, × 2 over-relaxation.
//!
//! The solver counts a violation with thresholds inside verify's (90 % of a_max, speeds 1 %
//! inside the limits). A pass ends when the state a round leaves is **checked whole and
//! clean** (`Solver::clean`: every speed and turn, then every contact pass with pushes switched
//! off — a round's own count proves nothing, since a later push, whose window spans many phase
//! intervals at a fine step, can undo an earlier fix), after `max_iterations` rounds (default
//! 60), or after [`STALL_ROUNDS`] rounds (10 in the later passes) in which the violation left,
//! integrated over time (not counted in knots), fell by less than 2 % — counted anew once the
//! pushes are under-relaxed, which happens after [`RELAX_AFTER`] such rounds.
//!
//! **Passes.** A pass that ends without a clean state, and whose state would not pass verify
//! either (`Solver::residual` against thresholds just inside verify's), is followed by the
//! next of up to five passes with other settings (no margin, wider or narrower pushes), each
//! from the same initial chains; the state that came closest is kept. The caller then
//! verifies, and tries another pairing if needed.
//!
//! **Convergence in h.** Everything that shapes a path is written in seconds, not in
//! particles, so that a finer phase step samples the same continuous answer more densely
//! instead of solving a different problem: a push is a raised-cosine displacement field of
//! ±[`PUSH_WIDTH`](chain::PUSH_WIDTH) seconds whose peak moves the contact point by exactly the penetration
//! (its *mobility* at the contact point is computed, not assumed), it fades in smoothly (a
//! raised cosine over [`FADE_TIME`](chain::FADE_TIME) seconds) from the pinned ends (a linear fade in particles
//! was a kink of δ/(fade·h)), the smoothing spreads turns over a fixed time, and progress is
//! measured as violation integrated over time, so a stall means the same at every step. Unit
//! tests solve a head-on pair, a crossing pair and a walker squeezed by an obstacle at
//! h = 0.2, 0.1, 0.05, 0.025 s and check that the distance to the finest solution falls.
//!
//! * [`chain`]: one trajectory's particle chain and what moves it (pushes, re-timing,
//!   global smoothing).
//! * [`environment`]: what the walkers avoid (obstacles, endogenous objects, ghosts).
//! * [`solver`]: the constraint projections of one round.
//! * [`solve`] (here): the rounds, and when to stop.

mod chain;
mod environment;
mod solver;

pub(crate) use chain::Chain;
pub(crate) use environment::{Environment, Ghost};

use glam::Vec2;
use solver::{Pass, Round, Solver};

use crate::patch::config::MAX_PASSES;

/// Rounds without a 2 % fall of the remaining violation after which the first solver pass
/// is given up.
/// Measured on the street template at h = 0.1 s: 8 rounds gave 31/40 patches valid after one
/// attempt, 20 rounds 34/40 (slow, not stalled, convergence in crowded patches).
pub const STALL_ROUNDS: u32 = 20;

/// Rounds without a 2 % fall after which the pushes are under-relaxed (× 0.5 instead of × 2)
/// and the stall count starts again. Measured on 200 street inputs, one attempt, valid at
/// h = 0.4 / 0.1 / 0.025 s: 183 / 165 / 154 without, 186 / 175 / 160 with (after 5 rounds or
/// × 0.3 the same within 1; × 1 gave 169 / 159 at 0.1 / 0.025; two stages, × 0.5 then × 0.25,
/// no better).
pub const RELAX_AFTER: u32 = 3;

/// Sharp turns are spread over about this many seconds by the global smoothing. It damps a
/// bend of period T by 1 / (1 + (2π·SMOOTHING_TIME / T)⁴): 0.2 s leaves a 1.2 s dodge at 93 %
/// and flattens kinks of a few particles (0.4 s took half of every dodge away each time).
const SMOOTHING_TIME: f64 = 0.2;

/// A chain still too sharp after the smoothing of the round before is smoothed over
/// 2^(1/4) times longer each further round, up to [`SMOOTHING_STEPS`] steps (0.28 s): a bend
/// that the contacts keep re-making is then flattened instead of only damped by a few %.
/// Measured on 400 street and 150 street_dense inputs, one attempt, against no growth:
/// street unchanged within noise, dense at h = 0.05 s 55 → 69 of 150 and at 0.025 s
/// 28 → 42; two steps more (0.4 s) took dodges away (street at 0.1 s 343 → 323 of 400).
const SMOOTHING_GROWTH: f64 = 1.189_207_115; // 2^(1/4)
const SMOOTHING_STEPS: u32 = 2;

/// Weight of the global smoothing that spreads a turn over `time` seconds at step `h`.
fn smoothing_weight(time: f64, h: f64) -> f32 {
    ((time / h) as f32).max(1.0).powi(4)
}

/// The solver's passes, tried in turn from the same initial chains until one leaves a
/// clean state or one that would pass verify (the pairing is kept; a new pairing is the
/// caller's business). The first is the configured margin with pushes spread over ±[`PUSH_WIDTH`](chain::PUSH_WIDTH) s; the
/// others are for what the first one stalled on: a contact the margin leaves no room for,
/// pushes that fight each other within their window. Measured on 200 street inputs, one
/// attempt, valid after the first pass alone / after all five, at h = 0.4, 0.2, 0.1, 0.05,
/// 0.025 s: 190 / 195, 187 / 196, 176 / 197, 170 / 189, 160 / 186. Of the 24 the first pass
/// left at h = 0.1 s, aiming at contact itself (no margin) solved 13 alone and pushes over
/// ±2 s 13 alone; the fifth pass solved none there but 4 of 40 at h = 0.025 s. Continuing
/// from the first pass's state instead of restarting solved fewer (190 at h = 0.1 s).
const PASSES: [Pass; MAX_PASSES as usize] = [
    Pass { margin: None, push_width: chain::PUSH_WIDTH, stall_rounds: STALL_ROUNDS },
    Pass { margin: Some(0.0), push_width: chain::PUSH_WIDTH, stall_rounds: RESCUE_STALL_ROUNDS },
    Pass { margin: None, push_width: 2.0, stall_rounds: RESCUE_STALL_ROUNDS },
    Pass { margin: Some(0.0), push_width: 2.0, stall_rounds: RESCUE_STALL_ROUNDS },
    Pass { margin: None, push_width: 0.8, stall_rounds: RESCUE_STALL_ROUNDS },
];

/// The stall rule of the passes after the first: they give up sooner. Measured on 200
/// street inputs against 20: valid at h = 0.1 / 0.025 s 197 / 186 (20: 198 / 186), p99 of
/// the rounds per input 158 / 199 (20: 209 / 249).
const RESCUE_STALL_ROUNDS: u32 = 10;

/// Solves the chains: runs at most `passes` of the solver's passes (clamped to
/// 1..=[`MAX_PASSES`]; `GenerationConfig::validate` refuses other values), each from the same
/// initial chains, and stops at the first whose state is clean (the rounds' strict
/// thresholds) or would pass `verify` (just inside its tolerances). When none does, the
/// chains are left as the pass that came closest left them (the earlier one on a tie).
pub(crate) fn solve(chains: &mut [Chain], env: &Environment<'_>, max_iterations: u32, passes: u32) {
    let h = env.grid.step();
    for ch in chains.iter_mut() {
        ch.prepare(h);
    }
    let count = passes.clamp(1, MAX_PASSES) as usize;
    // The initial chains every later pass starts from (none needed for one pass).
    let start: Vec<Vec<Vec2>> = if count > 1 { chains.iter().map(|c| c.x.clone()).collect() } else { Vec::new() };
    let mut closest: Option<(f64, Vec<Vec<Vec2>>)> = None;
    for (p, pass) in PASSES.iter().take(count).enumerate() {
        if p > 0 {
            for (ch, x) in chains.iter_mut().zip(&start) {
                ch.x.clone_from(x);
            }
        }
        let solver = Solver::new(chains, env, *pass);
        if run_pass(chains, &solver, max_iterations) {
            return;
        }
        let left = solver.residual(chains, solver.loose, false);
        if left == 0.0 {
            return;
        }
        let closer = closest.as_ref().is_none_or(|(c, _)| left < *c);
        if p + 1 == count {
            // The last pass: keep its state if it came closest, else go back to the one that did.
            if let Some((_, xs)) = closest.filter(|_| !closer) {
                for (ch, x) in chains.iter_mut().zip(xs) {
                    ch.x = x;
                }
            }
            return;
        }
        if closer {
            closest = Some((left, chains.iter().map(|c| c.x.clone()).collect()));
        }
    }
}

/// One pass: at most `max_iterations` projection rounds; stops early (after at least three)
/// when the state a round leaves breaks no hard limit ([`Solver::clean`], returns true), or
/// when the violation left (integrated over time) has not fallen by 2 % in the pass's stall
/// rounds ([`STALL_ROUNDS`] for the first, [`RESCUE_STALL_ROUNDS`] for the later ones).
fn run_pass(chains: &mut [Chain], solver: &Solver<'_, '_>, max_iterations: u32) -> bool {
    let h = solver.h;
    let mut starts = Vec::new();
    let (mut fewest, mut stalled) = (f64::INFINITY, 0u32);
    // Consecutive rounds each chain has been too sharp, and the smoothing weights by that.
    let mut rough_rounds = vec![0u32; chains.len()];
    let weights: Vec<f32> =
        (0..=SMOOTHING_STEPS).map(|s| smoothing_weight(SMOOTHING_TIME * SMOOTHING_GROWTH.powi(s as i32), h)).collect();
    for it in 0..max_iterations {
        let mut round = Round::new(chains.len());
        // Limits of each path first: speed (re-timing where a segment is out of range),
        // acceleration, speed again (the acceleration sweeps may shorten a segment).
        for (c, ch) in chains.iter_mut().enumerate() {
            let fast_or_slow = ch.speed_out_of(solver.strict.v_min, solver.strict.v_max);
            ch.retime(solver.v_lo, solver.v_hi, solver.window.half);
            round.rough[c] = solver.acceleration(ch, &mut round);
            ch.retime(solver.v_lo, solver.v_hi, solver.window.half);
            if fast_or_slow {
                round.sharp += 1;
                round.excess += solver.h;
            }
        }
        // Turns still too sharp: smooth those chains globally (the local sweeps spread a
        // turn by one particle per sweep, which is less time the finer the step).
        for ((ch, rough), count) in chains.iter_mut().zip(&round.rough).zip(&mut rough_rounds) {
            *count = if *rough { *count + 1 } else { 0 };
            if *rough {
                ch.smooth_globally(weights[(*count as usize - 1).min(SMOOTHING_STEPS as usize)]);
            }
        }
        // Contacts last; the state they leave is checked whole before the pass ends.
        solver.springs(chains);
        solver.walkers(chains, &mut round, &mut starts);
        solver.endogenous(chains, &mut round);
        solver.ghosts(chains, &mut round);
        for ch in chains.iter_mut() {
            solver.statics(ch, &mut round);
            solver.inside(ch, &mut round);
        }
        if it >= 2 && solver.clean(chains) {
            return true;
        }
        // No progress for a while: under-relax once, then stop (the next pass, or the caller
        // with another pairing, takes over).
        if round.excess < fewest * 0.98 {
            (fewest, stalled) = (round.excess, 0);
        } else {
            stalled += 1;
            if stalled >= RELAX_AFTER && solver.omega.get() != solver::UNDER_RELAXATION {
                solver.omega.set(solver::UNDER_RELAXATION);
                (fewest, stalled) = (f64::INFINITY, 0);
            }
            if stalled >= solver.stall_rounds {
                return false;
            }
        }
    }
    false
}

#[cfg(test)]
mod tests {
    //! The solver alone, on hand-made scenes, at several phase steps: a finer step must
    //! approach one continuous answer, not a different one.

    use glam::Vec2;

    use super::chain::{FADE_TIME, PUSH_WIDTH, PushWindow};
    use super::*;
    use crate::geom::ConvexPolygon;
    use crate::limits::WalkerLimits;
    use crate::patch::config::GenerationConfig;
    use crate::patch::patch::Outline;
    use crate::time::PhaseGrid;

    const STEPS: [f64; 4] = [0.2, 0.1, 0.05, 0.025];
    const PERIOD: f64 = 10.0;

    /// A straight walk from `a` (at t = 1 s) to `b` (at t = 9 s) on the grid of step `h`, with
    /// the virtual particle one step outside each end: what generation hands the solver.
    fn straight(a: Vec2, b: Vec2, grid: &PhaseGrid) -> Chain {
        let (g0, g1) = (grid.ceil_index(1.0), grid.floor_index(9.0));
        let (t0, t1) = (grid.time(g0), grid.time(g1));
        let v = (b - a) / (t1 - t0) as f32;
        let x = (g0 - 1..=g1 + 1).map(|g| a + v * (grid.time(g) - t0) as f32).collect();
        Chain::new(g0 - 1, x)
    }

    /// Solves `walks` (start, end) among `obstacles` in a 10 m square at step `h`.
    fn solve_scene(h: f64, walks: &[(Vec2, Vec2)], obstacles: &[Outline]) -> (PhaseGrid, Vec<Chain>) {
        let grid = PhaseGrid::with_step(PERIOD, h);
        let polygon = ConvexPolygon::rectangle(10.0, 10.0);
        // The first pass alone: the scheme's own convergence, not a later pass's rescue.
        let config = GenerationConfig { step: h, passes: 1, ..GenerationConfig::default() };
        let mut chains: Vec<Chain> = walks.iter().map(|&(a, b)| straight(a, b, &grid)).collect();
        let env = Environment::new(&polygon, obstacles, &[], Vec::new(), &grid, &config.limits, &config);
        solve(&mut chains, &env, config.max_iterations, config.passes);
        (grid, chains)
    }

    /// Position of a chain at time `t` (linear between particles), computed from the grid
    /// directly.
    fn at(ch: &Chain, grid: &PhaseGrid, t: f64) -> Vec2 {
        let s = (t / grid.step()) - ch.first as f64;
        let k = (s.floor().max(0.0) as usize).min(ch.x.len() - 2);
        let u = (s - k as f64).clamp(0.0, 1.0) as f32;
        ch.x[k].lerp(ch.x[k + 1], u)
    }

    /// Checks the hard limits on the solved chains, sampled every 5 ms: clearance between
    /// walkers and to circles, and the acceleration of every particle.
    fn check_limits(grid: &PhaseGrid, chains: &[Chain], obstacles: &[Outline], what: &str) {
        let limits = WalkerLimits::default();
        let h = grid.step();
        for (i, a) in chains.iter().enumerate() {
            for k in 1..a.x.len() - 1 {
                let acc = (a.x[k - 1] - a.x[k] * 2.0 + a.x[k + 1]).length() / (h * h) as f32;
                assert!(acc <= limits.a_max * 1.001, "{what} h = {h}: walker {i} particle {k} accelerates {acc} m/s²");
            }
            for j in 0..800 {
                let t = 1.0 + f64::from(j) * 0.01;
                let p = at(a, grid, t);
                assert!(p.is_finite(), "{what} h = {h}: NaN");
                for b in &chains[i + 1..] {
                    let d = p.distance(at(b, grid, t));
                    assert!(d >= 2.0 * limits.radius - 0.01, "{what} h = {h}: walkers {d} m apart at t = {t}");
                }
                for o in obstacles {
                    if let Outline::Circle { centre, radius } = o {
                        let d = p.distance(*centre) - radius;
                        assert!(d >= limits.radius - 0.01, "{what} h = {h}: {d} m from the obstacle at t = {t}");
                    }
                }
            }
        }
    }

    /// Solves the scene at every step; each solution keeps the limits, and the distance to
    /// the finest solution (max over time and walkers) shrinks as h does.
    fn converges(what: &str, walks: &[(Vec2, Vec2)], obstacles: &[Outline]) -> Vec<f32> {
        let solved: Vec<(PhaseGrid, Vec<Chain>)> = STEPS.iter().map(|&h| solve_scene(h, walks, obstacles)).collect();
        for (grid, chains) in &solved {
            check_limits(grid, chains, obstacles, what);
        }
        let (fine_grid, fine) = solved.last().expect("steps");
        let errors: Vec<f32> = solved
            .iter()
            .map(|(grid, chains)| {
                let mut worst = 0.0f32;
                for (c, f) in chains.iter().zip(fine) {
                    for j in 0..=80 {
                        let t = 1.0 + f64::from(j) * 0.1;
                        worst = worst.max(at(c, grid, t).distance(at(f, fine_grid, t)));
                    }
                }
                worst
            })
            .collect();
        // Each halving of the step brings the solution closer to the finest one (allowing
        // 1 cm of noise), and the next-to-finest lies within 5 cm of it.
        for w in errors.windows(2).take(errors.len() - 2) {
            assert!(w[1] <= w[0] + 0.01, "{what}: distances to the h = 0.025 s solution {errors:?} do not fall");
        }
        assert!(errors[errors.len() - 2] < 0.05, "{what}: h = 0.05 s is {errors:?} from h = 0.025 s");
        errors
    }

    #[test]
    fn head_on_pair_converges_in_h() {
        // Slightly off-axis, so that which way they dodge is decided by the geometry.
        let walks = [(Vec2::new(1.0, 5.0), Vec2::new(9.0, 5.1)), (Vec2::new(9.0, 5.0), Vec2::new(1.0, 4.9))];
        let errors = converges("head-on", &walks, &[]);
        eprintln!("head-on: distance to h = 0.025 s at h = {STEPS:?}: {errors:?}");
    }

    #[test]
    fn crossing_pair_converges_in_h() {
        let walks = [(Vec2::new(1.0, 5.0), Vec2::new(9.0, 5.0)), (Vec2::new(5.2, 1.0), Vec2::new(5.0, 9.0))];
        let errors = converges("crossing", &walks, &[]);
        eprintln!("crossing: distance to h = 0.025 s at h = {STEPS:?}: {errors:?}");
    }

    #[test]
    fn walker_squeezed_by_an_obstacle_converges_in_h() {
        let obstacles = [Outline::Circle { centre: Vec2::new(5.0, 5.3), radius: 0.5 }];
        let walks = [(Vec2::new(1.0, 5.0), Vec2::new(9.0, 5.0))];
        let errors = converges("obstacle", &walks, &obstacles);
        eprintln!("obstacle: distance to h = 0.025 s at h = {STEPS:?}: {errors:?}");
    }

    #[test]
    fn push_window_and_fade_are_in_seconds() {
        // The same physical push bends the path over the same time at any step.
        for &h in &STEPS {
            let w = PushWindow::new(PUSH_WIDTH, h);
            assert_eq!(w.weights[0], 1.0);
            let mid = (0.6 / h).round() as usize;
            assert!((w.weights[mid] - 0.5).abs() < 0.02, "h = {h}: weight at 0.6 s is {}", w.weights[mid]);
            let mut ch = Chain::new(0, vec![Vec2::ZERO; (8.0 / h) as usize]);
            ch.prepare(h);
            let k = (FADE_TIME / h).round() as usize + 1;
            assert!((ch.fade[k] - 1.0).abs() < 1e-3 && ch.fade[1] == 0.0 && ch.fade[2] < 0.05 + (h as f32));
        }
    }
}
