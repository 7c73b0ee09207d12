//! Step 3 of the exogenous trajectories: particle-based collision avoidance in periodic
//! space-time (position-based projection).
//!
//! Every trajectory is a chain of particles, one per phase-grid step, plus one virtual
//! particle a step outside each end so that the crossing velocity is part of the chain. The
//! held crossings are pinned: every particle of the hold on the edge normal, and the virtual
//! one (position and crossing velocity stay exact, and the others see the whole hold). Each
//! iteration projects the constraints in turn: optional springs (off by default), walker–walker
//! clearance between samples (the closest approach of two linearly moving particles),
//! clearance to endogenous and static obstacles and to the *ghosts* (the neighbours' walkers
//! held just across the faces), staying a body radius inside the patch (a hard limit),
//! acceleration and speed limits. Because phase sample `j` holds the particles of every walker active at
//! `j`, whatever lap it is on, τ(0) = τ(π) holds by construction.
//!
//! **Convergence in h.** Everything that shapes a path is written in seconds, not in
//! particles, so that a finer phase step samples the same continuous answer more densely
//! instead of solving a different problem: a push is a smooth displacement field of
//! [`PUSH_WIDTH`] seconds whose peak moves the contact point by exactly the penetration
//! (its *mobility* is computed, not assumed), it fades in smoothly over [`FADE_TIME`]
//! seconds from the pinned ends (a linear fade in particles was a kink of δ/(fade·h)), the
//! smoothing spreads turns over a fixed time, and progress is measured as violation
//! integrated over time, so a stall means the same at every step.

use glam::Vec2;

use super::{EndogenousObject, GenerationConfig, Shape};
use crate::geom::ConvexPolygon;
use crate::limits::WalkerLimits;
use crate::time::PhaseGrid;

/// Rounds without a 2 % fall of the remaining violation after which an attempt is given up.
/// Measured on the street template at h = 0.1 s: 8 rounds gave 31/40 patches valid after one
/// attempt, 20 rounds 34/40 (slow, not stalled, convergence in crowded patches).
pub const STALL_ROUNDS: u32 = 20;

/// Pushes are spread over this many seconds of a walker's path on each side.
const PUSH_WIDTH: f64 = 1.2;

/// Pushes fade in over this many seconds after a chain's pinned ends (a raised cosine, so
/// that the fade itself adds no kink next to the pin).
const FADE_TIME: f64 = 0.8;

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

/// Over-relaxation of contact pushes (measured: 2.0 resolves crowded patches in fewer rounds
/// than 1.0 or 1.5 at every step; the stall rule catches an oscillation).
const OVER_RELAXATION: f32 = 2.0;

/// Gauss–Seidel sweeps of the acceleration projection per round at h = 0.1 s; scaled by
/// 0.1 / h for finer steps, so that a sweep set spreads a turn over the same time.
const ACCELERATION_SWEEPS: f64 = 3.0;

/// The raised-cosine window a push is spread with, sampled at whole particles:
/// `weights[j]` for the particle `j` steps away from the pushed one (`weights[0] = 1`).
struct PushWindow {
    half: usize,
    weights: Vec<f32>,
}

impl PushWindow {
    /// A window of `width` seconds on each side, sampled every `h` seconds.
    fn new(width: f64, h: f64) -> Self {
        let half = ((width / h).ceil() as usize).max(1);
        let weights = (0..=half)
            .map(|j| {
                let s = (j as f64 * h / width).min(1.0);
                (0.5 * (1.0 + (std::f64::consts::PI * s).cos())) as f32
            })
            .collect();
        Self { half, weights }
    }
}

/// One trajectory's particle chain: `x[k]` at grid index `first + k`. The first `pinned[0]`
/// and the last `pinned[1]` particles (at least two each) are the held crossings: on the
/// edge normal for the whole hold, plus the virtual particle a step outside, never moved
/// but seen by everyone else's contacts.
#[derive(Clone, Debug)]
pub(crate) struct Chain {
    pub first: i64,
    pub x: Vec<Vec2>,
    pinned: [usize; 2],
    base: Vec<Vec2>,
    /// How much of a push each particle takes, 0 at the pinned ends rising smoothly to 1
    /// over [`FADE_TIME`] (set by [`Chain::prepare`]).
    fade: Vec<f32>,
}

impl Chain {
    /// A chain whose two particles at each end are pinned.
    #[cfg(test)]
    pub fn new(first: i64, x: Vec<Vec2>) -> Self {
        Self::held(first, x, [2, 2])
    }

    /// A chain whose first `pinned[0]` and last `pinned[1]` particles are pinned (each
    /// clamped to at least 2).
    pub fn held(first: i64, x: Vec<Vec2>, pinned: [usize; 2]) -> Self {
        Self { first, base: x.clone(), fade: Vec::new(), pinned: pinned.map(|p| p.max(2)), x }
    }

    /// Whether particle `i` is free to move.
    fn free(&self, i: usize) -> bool {
        i >= self.pinned[0] && i + self.pinned[1] < self.x.len()
    }

    /// The free particles, `lo..=hi` (empty when `hi < lo`).
    fn free_range(&self) -> (usize, usize) {
        (self.pinned[0], self.x.len() - 1 - self.pinned[1])
    }

    /// The free particles and the last pinned one at each end, whose segments a re-timing
    /// may change.
    fn movable_range(&self) -> (usize, usize) {
        let (lo, hi) = self.free_range();
        (lo - 1, hi + 1)
    }

    /// Computes the push fade for a phase step of `h` seconds.
    fn prepare(&mut self, h: f64) {
        let n = self.x.len();
        let [lo, hi] = self.pinned;
        // Free particles lo..n-hi are measured from the last pinned ones; a short chain
        // fades over half its free span at most, so its middle still moves.
        let free_span = (n.saturating_sub(lo + hi - 1)) as f64 * h;
        let ramp = FADE_TIME.min(0.5 * free_span).max(h);
        self.fade = (0..n)
            .map(|i| {
                if !self.free(i) {
                    return 0.0;
                }
                let t = (i + 1 - lo).min(n - hi - i) as f64 * h;
                let s = (t / ramp).min(1.0);
                (0.5 * (1.0 - (std::f64::consts::PI * s).cos())) as f32
            })
            .collect();
    }

    /// Moves particle `k` by `delta` times its fade, and its neighbours by the window times
    /// theirs, so that a push bends the path instead of kinking it (a kink of one particle
    /// is an acceleration of |delta| / h²).
    fn push(&mut self, k: usize, delta: Vec2, window: &PushWindow) {
        let n = self.x.len();
        if n < 5 || delta == Vec2::ZERO {
            return;
        }
        let w = window.half;
        let (first, last) = self.free_range();
        let lo = k.saturating_sub(w).max(first);
        let hi = (k + w).min(last);
        for i in lo..=hi {
            let weight = window.weights[i.abs_diff(k)] * self.fade[i];
            self.x[i] += delta * weight;
        }
    }

    /// How far the point at `u` along segment `k` moves per unit of [`Chain::push_segment`].
    fn mobility(&self, k: usize, u: f32, window: &PushWindow) -> f32 {
        let f = |i: usize| self.fade.get(i).copied().unwrap_or(0.0);
        let (g0, g1) = (1.0 - u, u);
        let w1 = window.weights.get(1).copied().unwrap_or(0.0);
        g0 * g0 * f(k) + g1 * g1 * f(k + 1) + g0 * g1 * w1 * (f(k) + f(k + 1))
    }

    /// Pushes segment `k` so that its point at `u` moves by `delta · mobility(k, u)`.
    fn push_segment(&mut self, k: usize, u: f32, delta: Vec2, window: &PushWindow) {
        self.push(k, delta * (1.0 - u), window);
        self.push(k + 1, delta * u, window);
    }

    /// Whether a segment between free particles is shorter than `lo` or longer than `hi`.
    fn speed_out_of(&self, lo: f32, hi: f32) -> bool {
        let (first, last) = self.movable_range();
        (first..last).any(|i| !(lo..=hi).contains(&self.x[i].distance(self.x[i + 1])))
    }

    /// Timing projection: keeps the chain's path but re-times it so that every segment's
    /// length lies in `[lo, hi]` (speed limits × h), with the change of pace spread over
    /// `width` segments. A local squeeze (a walker held back by another) becomes a smooth,
    /// slightly slower walk instead of a stop. Returns whether anything was out of range.
    fn retime(&mut self, lo: f32, hi: f32, width: usize) -> bool {
        let (first, last) = self.movable_range();
        if last < first + 4 {
            return false;
        }
        let pts = &self.x[first..=last];
        let seg: Vec<f32> = pts.windows(2).map(|w| w[0].distance(w[1])).collect();
        if seg.iter().all(|&l| (lo..=hi).contains(&l)) {
            return false;
        }
        let total: f32 = seg.iter().sum();
        let m = seg.len();
        let mut want: Vec<f32> = seg.iter().map(|l| l.clamp(lo, hi)).collect();
        // Box filter twice (a triangle), the end segments held: they meet the crossing.
        let mut tmp = want.clone();
        for _ in 0..2 {
            let mut prefix = vec![0.0f32; m + 1];
            for i in 0..m {
                prefix[i + 1] = prefix[i] + want[i];
            }
            for (i, out) in tmp.iter_mut().enumerate().take(m.saturating_sub(1)).skip(1) {
                let a = i.saturating_sub(width).max(1);
                let b = (i + width + 1).min(m - 1);
                *out = (prefix[b] - prefix[a]) / (b - a) as f32;
            }
            want.clone_from(&tmp);
        }
        for _ in 0..3 {
            let sum: f32 = want.iter().sum();
            if sum <= 0.0 {
                return true;
            }
            let scale = total / sum;
            for w in want.iter_mut() {
                *w = (*w * scale).clamp(lo, hi);
            }
        }
        let sum: f32 = want.iter().sum();
        let scale = if sum > 0.0 { total / sum } else { 1.0 };
        // Place particles at the new arc lengths along the old polyline.
        let old: Vec<Vec2> = pts.to_vec();
        let mut arc = vec![0.0f32; m + 1];
        for i in 0..m {
            arc[i + 1] = arc[i] + seg[i];
        }
        let mut s = 0.0f32;
        let mut j = 0usize;
        for i in 1..m {
            s += want[i - 1] * scale;
            while j + 1 < m && arc[j + 1] < s {
                j += 1;
            }
            let l = (arc[j + 1] - arc[j]).max(1e-9);
            self.x[first + i] = old[j].lerp(old[j + 1], ((s - arc[j]) / l).clamp(0.0, 1.0));
        }
        true
    }

    /// Global smoothing: the chain closest to its current self (least squares) whose second
    /// differences (accelerations × h²) are penalised with weight `mu`, the pinned particles
    /// held. One banded (pentadiagonal) solve per axis; spreads every sharp turn
    /// over about `mu^(1/4)` particles, which local projections only do over many rounds.
    fn smooth_globally(&mut self, mu: f32) {
        let (lo, hi) = self.free_range();
        if hi < lo + 2 {
            return;
        }
        let m = hi - lo + 1;
        let mut band = vec![[0.0f64; 5]; m]; // band[r][2 + d] = A[r][r + d]
        let mut rhs = vec![glam::DVec2::ZERO; m];
        for r in 0..m {
            band[r][2] = 1.0;
            rhs[r] = self.x[lo + r].as_dvec2();
        }
        let mu = f64::from(mu);
        // Each second difference d_c = x[c-1] - 2 x[c] + x[c+1] that meets a free particle.
        for c in lo - 1..=hi + 1 {
            let idx = [c - 1, c, c + 1];
            let coef = [1.0, -2.0, 1.0];
            for a in 0..3 {
                let ia = idx[a];
                if ia < lo || ia > hi {
                    continue;
                }
                let ra = ia - lo;
                for b in 0..3 {
                    let ib = idx[b];
                    let v = mu * coef[a] * coef[b];
                    if ib < lo || ib > hi {
                        rhs[ra] -= self.x[ib].as_dvec2() * v;
                    } else {
                        let d = ib as isize - ia as isize;
                        band[ra][(2 + d) as usize] += v;
                    }
                }
            }
        }
        // Banded Gaussian elimination (symmetric positive definite: no pivoting needed).
        // A[i][c] lives at band[i][2 + c - i].
        for r in 0..m {
            let piv = band[r][2];
            for i in r + 1..(r + 3).min(m) {
                let f = band[i][2 + r - i] / piv;
                let f = if f.is_finite() { f } else { 0.0 };
                for c in r..(r + 3).min(m) {
                    band[i][2 + c - i] -= f * band[r][2 + c - r];
                }
                let sub = rhs[r] * f;
                rhs[i] -= sub;
            }
        }
        for r in (0..m).rev() {
            let mut v = rhs[r];
            for d in 1..=2 {
                if r + d < m {
                    v -= rhs[r + d] * band[r][2 + d];
                }
            }
            rhs[r] = v / band[r][2];
        }
        for (x, v) in self.x[lo..=hi].iter_mut().zip(&rhs) {
            *x = v.as_vec2();
        }
    }

    /// Inverse mass: 0 for the pinned particles at each end.
    fn w(&self, k: usize) -> f32 {
        if self.free(k) { 1.0 } else { 0.0 }
    }
}

/// Everything the walkers avoid, prepared once per patch.
pub(crate) struct Environment<'a> {
    polygon: &'a ConvexPolygon,
    obstacles: &'a [Shape],
    obstacle_bounds: Vec<(Vec2, f32)>,
    /// Endogenous objects' positions at every phase sample 0..=N, and their radii.
    endogenous: Vec<(f32, Vec<Vec2>)>,
    /// The neighbours' walkers held just across the faces (see [`Ghost`]).
    ghosts: Vec<Ghost>,
    grid: PhaseGrid,
    limits: WalkerLimits,
    margin: f32,
    smoothing: f32,
}

/// A *ghost*: the part of a crossing walker that lies on the other side of a polygon face
/// (the neighbour patch's walker, held on the edge normal), a moving obstacle present only
/// during `[t0, t1]` and its shifts by whole periods. Times are those of the owner's own
/// crossing (absolute, like the owner's chain): the owner's instance is shift 0, and there
/// it is the owner itself, not an obstacle.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Ghost {
    pub t0: f64,
    pub t1: f64,
    /// Position at `t0` and the (constant) velocity.
    pub p0: Vec2,
    pub velocity: Vec2,
    /// Index of the chain whose input or output this crossing is.
    pub owner: usize,
}

impl<'a> Environment<'a> {
    pub fn new(
        polygon: &'a ConvexPolygon,
        obstacles: &'a [Shape],
        endogenous: &[EndogenousObject],
        ghosts: Vec<Ghost>,
        grid: &PhaseGrid,
        limits: &WalkerLimits,
        config: &GenerationConfig,
    ) -> Self {
        let n = grid.steps as i64;
        let endogenous = endogenous
            .iter()
            .map(|o| (o.radius, (0..=n).map(|j| o.position(grid.time(j), grid.period)).collect()))
            .collect();
        Self {
            polygon,
            obstacles,
            obstacle_bounds: obstacles.iter().map(Shape::bounding_circle).collect(),
            endogenous,
            ghosts,
            grid: *grid,
            limits: *limits,
            margin: config.clearance_margin,
            smoothing: config.smoothing,
        }
    }
}

/// What one projection round found: hard-limit violations by kind, how much violation is
/// left integrated over time (for the stall rule), and which chains still turn too sharply.
#[derive(Debug, Default)]
struct Round {
    contacts: u32,
    sharp: u32,
    /// Σ excess · h: contacts in units of 1 cm below the hard limit, turns in units of
    /// 10 % of `a_max` above it. The same violation counts the same at every step.
    excess: f64,
    rough: Vec<bool>,
}

impl Round {
    fn new(chains: usize) -> Self {
        Self { contacts: 0, sharp: 0, excess: 0.0, rough: vec![false; chains] }
    }
}

/// The closest approach of two linearly moving points over the part `span` (fractions of
/// the step, `0 ≤ span[0] ≤ span[1] ≤ 1`) of one step: distance, the fraction `u` where it
/// is reached, and the unit normal from `b` to `a` there.
fn closest(a: [Vec2; 2], b: [Vec2; 2], span: [f32; 2]) -> (f32, f32, Vec2) {
    let d0 = a[0] - b[0];
    let e = (a[1] - b[1]) - d0;
    let len2 = e.length_squared();
    let u = if len2 > 1e-12 { (-d0.dot(e) / len2).clamp(span[0], span[1]) } else { span[0] };
    let d = d0 + e * u;
    let dist = d.length();
    let n = if dist > 1e-6 { d / dist } else { (a[1] - a[0]).perp().try_normalize().unwrap_or(Vec2::X) };
    (dist, u, n)
}

/// Index of the segments (chain, k: particles k → k+1) active in each phase interval.
fn buckets(chains: &[Chain], grid: &PhaseGrid) -> Vec<Vec<(u32, u32)>> {
    let mut b = vec![Vec::new(); grid.steps as usize];
    for (c, ch) in chains.iter().enumerate() {
        for k in 0..ch.x.len().saturating_sub(1) {
            b[grid.phase_index(ch.first + k as i64)].push((c as u32, k as u32));
        }
    }
    b
}

/// One phase interval of a ghost: the interval's absolute grid index in the ghost's own
/// instance, the ghost's line through the interval (at its two ends) and the part of the
/// interval (fractions of the step) during which it is present.
#[derive(Clone, Copy, Debug)]
struct GhostStep {
    owner: usize,
    g: i64,
    b: [Vec2; 2],
    span: [f32; 2],
}

/// For each phase interval, the ghosts present during part of it.
fn ghost_buckets(ghosts: &[Ghost], grid: &PhaseGrid) -> Vec<Vec<GhostStep>> {
    let mut b = vec![Vec::new(); grid.steps as usize];
    let h = grid.step();
    for g in ghosts {
        if !(g.t0.is_finite() && g.t1.is_finite() && g.t1 >= g.t0) {
            continue;
        }
        // Intervals [time(j), time(j + 1)] that meet [t0, t1] (a ghost is short: a few steps).
        let lo = grid.floor_index(g.t0);
        let hi = grid.ceil_index(g.t1).max(lo + 1);
        for j in lo..hi.min(lo + i64::from(grid.steps)) {
            let tau = grid.time(j);
            let at = |t: f64| g.p0 + g.velocity * (t - g.t0) as f32;
            let span = [((g.t0 - tau) / h).clamp(0.0, 1.0) as f32, ((g.t1 - tau) / h).clamp(0.0, 1.0) as f32];
            b[grid.phase_index(j)].push(GhostStep { owner: g.owner, g: j, b: [at(tau), at(tau + h)], span });
        }
    }
    b
}

/// Weight of the global smoothing that spreads a turn over `time` seconds at step `h`.
fn smoothing_weight(time: f64, h: f64) -> f32 {
    ((time / h) as f32).max(1.0).powi(4)
}

/// Below this mobility a contact point is taken to move no more than this would (a push at
/// a nearly pinned point would otherwise throw the rest of the chain far away).
const MIN_MOBILITY: f32 = 0.25;

/// The constraint projections, with every limit prepared once per patch.
struct Solver<'e, 'a> {
    env: &'e Environment<'a>,
    buckets: Vec<Vec<(u32, u32)>>,
    h: f64,
    r: f32,
    /// Walker–walker distance the projection aims for (contact plus margin).
    ww_target: f32,
    /// A contact counts as a violation below its target by more than the margin and this
    /// (5 mm short of contact; verify allows 1 cm).
    slack: f32,
    /// Segment length bounds (speed limits × h, slightly inside).
    v_lo: f32,
    v_hi: f32,
    /// The speed limits themselves × h: a segment beyond them is a violation.
    v_min_hard: f32,
    v_max_hard: f32,
    /// Second-difference bounds: the projection aims at `a_aim`, `a_hard` is a violation.
    a_aim: f32,
    a_hard: f32,
    /// How a push is spread along a chain.
    window: PushWindow,
    /// The ghosts present in each phase interval, prepared once.
    ghost_buckets: Vec<Vec<GhostStep>>,
    /// A face clearance counts as a violation below `r` by more than this (verify allows
    /// half the walker–walker slack there).
    face_slack: f32,
    /// Over-relaxation of contact pushes.
    omega: f32,
    /// Gauss–Seidel sweeps of the acceleration projection per round.
    sweeps: u32,
    /// Set while [`Solver::clean`] checks the state: contacts are counted, not pushed.
    dry: std::cell::Cell<bool>,
}

impl<'e, 'a> Solver<'e, 'a> {
    fn new(chains: &[Chain], env: &'e Environment<'a>) -> Self {
        let h = env.grid.step();
        let hf = h as f32;
        let r = env.limits.radius;
        Self {
            env,
            buckets: buckets(chains, &env.grid),
            h,
            r,
            ww_target: 2.0 * r + env.margin,
            slack: 0.005,
            v_lo: env.limits.v_min * hf * 1.02,
            v_hi: env.limits.v_max * hf * 0.98,
            v_min_hard: env.limits.v_min * hf * 1.01,
            v_max_hard: env.limits.v_max * hf * 0.99,
            a_aim: env.limits.a_max * 0.7 * hf * hf,
            a_hard: env.limits.a_max * 0.9 * hf * hf,
            window: PushWindow::new(PUSH_WIDTH, h),
            ghost_buckets: ghost_buckets(&env.ghosts, &env.grid),
            face_slack: 0.0025,
            sweeps: ((ACCELERATION_SWEEPS * (0.1 / h).max(1.0)).ceil() as u32).clamp(1, 100),
            omega: OVER_RELAXATION,
            dry: std::cell::Cell::new(false),
        }
    }

    /// Notes a contact of penetration `pen` (below its target): a violation when it breaks
    /// the hard limit by more than the slack.
    fn note_contact(&self, round: &mut Round, pen: f32, hard_slack: f32) {
        let over = pen - self.env.margin - hard_slack;
        if over > 0.0 {
            round.contacts += 1;
            round.excess += f64::from(over / 0.01) * self.h;
        }
    }

    /// Springs: smooth each chain's displacement from its initial layout.
    fn springs(&self, chains: &mut [Chain]) {
        let s = self.env.smoothing;
        if s <= 0.0 {
            return;
        }
        for ch in chains.iter_mut() {
            for k in 2..ch.x.len().saturating_sub(2) {
                let dm = ch.x[k - 1] - ch.base[k - 1];
                let dp = ch.x[k + 1] - ch.base[k + 1];
                let d = ch.x[k] - ch.base[k];
                ch.x[k] += ((dm + dp) * 0.5 - d) * s;
            }
        }
    }

    /// Pushes segment `k` of `ch` along `n` so that its point at `u` moves by `pen` (as far
    /// as its mobility allows): for an obstacle that does not move.
    fn push_off(&self, ch: &mut Chain, k: usize, u: f32, n: Vec2, pen: f32) {
        if self.dry.get() {
            return;
        }
        let m = ch.mobility(k, u, &self.window);
        if m > 0.0 {
            ch.push_segment(k, u, n * (self.omega * pen / m.max(MIN_MOBILITY)), &self.window);
        }
    }

    /// Walker–walker clearance in every phase interval, between samples too.
    fn walkers(&self, chains: &mut [Chain], round: &mut Round, starts: &mut Vec<Vec2>) {
        let reach = (self.ww_target + 2.0 * self.v_hi + 0.1).powi(2);
        for bucket in &self.buckets {
            // Segment starts gathered once per bucket for the quick reject (kept up to date
            // below when a push moves them).
            starts.clear();
            starts.extend(bucket.iter().map(|&(c, k)| chains[c as usize].x[k as usize]));
            for i in 0..bucket.len() {
                for j in i + 1..bucket.len() {
                    if (starts[i] - starts[j]).length_squared() > reach {
                        continue;
                    }
                    let (ca, ka) = (bucket[i].0 as usize, bucket[i].1 as usize);
                    let (cb, kb) = (bucket[j].0 as usize, bucket[j].1 as usize);
                    let a = [chains[ca].x[ka], chains[ca].x[ka + 1]];
                    let b = [chains[cb].x[kb], chains[cb].x[kb + 1]];
                    let (dist, u, n) = closest(a, b, [0.0, 1.0]);
                    let pen = self.ww_target - dist;
                    if pen <= 0.0 {
                        continue;
                    }
                    let (ma, mb) = (chains[ca].mobility(ka, u, &self.window), chains[cb].mobility(kb, u, &self.window));
                    // Both held: outside the patch that is the neighbour's business, inside
                    // it the patterns keep held walkers apart.
                    if ma + mb == 0.0 {
                        continue;
                    }
                    self.note_contact(round, pen, self.slack);
                    if self.dry.get() {
                        continue;
                    }
                    let lambda = self.omega * pen / (ma + mb).max(MIN_MOBILITY);
                    chains[ca].push_segment(ka, u, n * lambda, &self.window);
                    chains[cb].push_segment(kb, u, -n * lambda, &self.window);
                    starts[i] = chains[ca].x[ka];
                    starts[j] = chains[cb].x[kb];
                }
            }
        }
    }

    /// Endogenous objects: moving, and never moved.
    fn endogenous(&self, chains: &mut [Chain], round: &mut Round) {
        for (ph, bucket) in self.buckets.iter().enumerate() {
            for &(c, k) in bucket {
                let (c, k) = (c as usize, k as usize);
                if chains[c].w(k) + chains[c].w(k + 1) == 0.0 {
                    continue;
                }
                for (radius, track) in &self.env.endogenous {
                    let b = [track[ph], track[ph + 1]];
                    let a = [chains[c].x[k], chains[c].x[k + 1]];
                    let reach = self.r + radius + self.env.margin + 2.0 * self.v_hi + 0.1;
                    if a[0].distance_squared(b[0]) > reach * reach {
                        continue;
                    }
                    let (dist, u, n) = closest(a, b, [0.0, 1.0]);
                    let pen = self.r + radius + self.env.margin - dist;
                    if pen > 0.0 {
                        self.note_contact(round, pen, self.slack);
                        self.push_off(&mut chains[c], k, u, n, pen);
                    }
                }
            }
        }
    }

    /// Static obstacles: circles exactly along each segment, polygons at particles and
    /// segment midpoints.
    fn statics(&self, ch: &mut Chain, round: &mut Round) {
        let env = self.env;
        for k in 0..ch.x.len() - 1 {
            if ch.w(k) + ch.w(k + 1) == 0.0 {
                continue;
            }
            let seg2 = ch.x[k].distance_squared(ch.x[k + 1]);
            for (shape, (bc, br)) in env.obstacles.iter().zip(&env.obstacle_bounds) {
                // Quick reject: the segment is far from the obstacle's bounding circle
                // (compared squared: |start − centre| > reach + length).
                let reach = br + self.r + env.margin;
                let d2 = ch.x[k].distance_squared(*bc);
                if d2 > reach * reach && d2 > (reach + seg2.sqrt()).powi(2) {
                    continue;
                }
                match shape {
                    Shape::Circle { centre, radius } => {
                        let (dist, u, n) = closest([ch.x[k], ch.x[k + 1]], [*centre, *centre], [0.0, 1.0]);
                        let pen = self.r + radius + env.margin - dist;
                        if pen > 0.0 {
                            self.note_contact(round, pen, self.slack);
                            self.push_off(ch, k, u, n, pen);
                        }
                    }
                    Shape::Polygon(_) => {
                        for u in [0.0f32, 0.5, 1.0] {
                            self.polygon_push(ch, k, u, shape, *bc, round);
                        }
                    }
                }
            }
        }
    }

    /// Pushes the point at `u` along segment `k` out of a polygon obstacle, sideways to the
    /// walker's motion (a push along it would only squeeze and stretch the chain).
    fn polygon_push(&self, ch: &mut Chain, k: usize, u: f32, shape: &Shape, centre: Vec2, round: &mut Round) {
        let p = ch.x[k].lerp(ch.x[k + 1], u);
        let (q, inside) = shape.closest_boundary_point(p);
        let dist = if inside { -p.distance(q) } else { p.distance(q) };
        let target = self.r + self.env.margin;
        if dist >= target {
            return;
        }
        self.note_contact(round, target - dist, self.slack);
        if self.dry.get() {
            return;
        }
        let out = if inside { (q - p).try_normalize() } else { (p - q).try_normalize() };
        let out = out.unwrap_or(Vec2::Y);
        let along = (ch.x[k + 1] - ch.x[k]).try_normalize().unwrap_or(Vec2::ZERO);
        let lateral = out - along * along.dot(out);
        let delta = if lateral.length() > 0.3 {
            lateral.normalize() * ((target - dist) / lateral.length()).min(1.0)
        } else {
            // Heading straight at it: go round on the side the walker already is.
            let side = along.perp();
            let sign = if side.dot(p - centre) >= 0.0 { 1.0 } else { -1.0 };
            side * sign * (target - dist).max(0.05)
        };
        let m = ch.mobility(k, u, &self.window);
        if m > 0.0 {
            ch.push_segment(k, u, delta / m.max(MIN_MOBILITY), &self.window);
        }
    }

    /// Ghosts: the neighbours' walkers held across the faces, moving obstacles present only
    /// in their time window (the owner's own instance is the owner, not an obstacle).
    fn ghosts(&self, chains: &mut [Chain], round: &mut Round) {
        let target = self.ww_target;
        let reach = (target + 2.0 * self.v_hi + 0.1).powi(2);
        for (bucket, here) in self.buckets.iter().zip(&self.ghost_buckets) {
            for gs in here {
                for &(c, k) in bucket {
                    let (c, k) = (c as usize, k as usize);
                    let a = [chains[c].x[k], chains[c].x[k + 1]];
                    if a[0].distance_squared(gs.b[0]) > reach {
                        continue;
                    }
                    // Same phase interval: the instances differ by whole periods, and the
                    // owner's own instance is the owner itself.
                    if gs.owner == c && chains[c].first + k as i64 == gs.g {
                        continue;
                    }
                    if chains[c].w(k) + chains[c].w(k + 1) == 0.0 {
                        continue;
                    }
                    let (dist, u, n) = closest(a, gs.b, gs.span);
                    let pen = target - dist;
                    if pen > 0.0 {
                        self.note_contact(round, pen, self.slack);
                        self.push_off(&mut chains[c], k, u, n, pen);
                    }
                }
            }
        }
    }

    /// A body radius (plus the margin) inside every face, a hard limit for the free
    /// particles: past its held crossing a walker is deeper than that already, and a walker
    /// of the next patch keeps as far on its side, so the two never meet across the edge.
    /// The distance to a face's line is linear along a segment: the particles are exact.
    /// Pushed smoothly, like every push (a particle projected alone is a kink).
    fn inside(&self, ch: &mut Chain, round: &mut Round) {
        let target = self.r;
        let (lo, hi) = ch.free_range();
        for k in lo..=hi {
            let d = self.env.polygon.inside_distance(ch.x[k]);
            if d < target {
                let over = self.r - self.face_slack - d;
                if over > 0.0 {
                    round.contacts += 1;
                    round.excess += f64::from(over / 0.01) * self.h;
                }
                if self.dry.get() {
                    continue;
                }
                let mut goal = ch.x[k];
                self.env.polygon.project_inside(&mut goal, target);
                let delta = goal - ch.x[k];
                let m = ch.fade[k];
                if m > 0.0 {
                    ch.push(k, delta / m.max(MIN_MOBILITY), &self.window);
                }
            }
        }
    }

    /// Whether the chains as they stand break no hard limit: every speed, turn and contact
    /// checked, nothing moved. A round's own count proves nothing about the state it leaves:
    /// each contact is judged when its phase interval is reached, and a later push (whose
    /// window spans 2·[`PUSH_WIDTH`] seconds, many intervals at a fine step) can undo what an
    /// earlier one fixed — a round that "found none" left walkers 9 cm too close on street
    /// inputs at h = 0.025 s.
    fn clean(&self, chains: &mut [Chain]) -> bool {
        for ch in chains.iter() {
            if ch.speed_out_of(self.v_min_hard, self.v_max_hard) {
                return false;
            }
            for k in 1..ch.x.len() - 1 {
                if ch.w(k - 1) + ch.w(k) + ch.w(k + 1) > 0.0
                    && (ch.x[k - 1] - ch.x[k] * 2.0 + ch.x[k + 1]).length_squared() > self.a_hard * self.a_hard
                {
                    return false;
                }
            }
        }
        let mut round = Round::new(chains.len());
        self.dry.set(true);
        self.walkers(chains, &mut round, &mut Vec::new());
        self.endogenous(chains, &mut round);
        self.ghosts(chains, &mut round);
        for ch in chains.iter_mut() {
            self.statics(ch, &mut round);
            self.inside(ch, &mut round);
        }
        self.dry.set(false);
        round.contacts == 0
    }

    /// Acceleration: second differences bounded, a few Gauss–Seidel sweeps. Returns
    /// whether a hard violation was found.
    fn acceleration(&self, ch: &mut Chain, round: &mut Round) -> bool {
        let n = ch.x.len();
        let mut rough = false;
        let a_unit = 0.1 * self.env.limits.a_max * (self.h * self.h) as f32;
        let sweeps = self.sweeps;
        for sweep in 0..sweeps {
            let mut moved = false;
            for k in 1..n - 1 {
                // Away from the pinned ends all three particles move (the common case).
                let (wm, w0, wp) = if ch.free(k - 1) && ch.free(k + 1) {
                    (1.0, 1.0, 1.0)
                } else {
                    (ch.w(k - 1), ch.w(k), ch.w(k + 1))
                };
                let denom = wm + 4.0 * w0 + wp;
                if denom == 0.0 {
                    continue;
                }
                let s = ch.x[k - 1] - ch.x[k] * 2.0 + ch.x[k + 1];
                let len2 = s.length_squared();
                if len2 > self.a_aim * self.a_aim {
                    let len = len2.sqrt();
                    if len > self.a_hard && sweep == 0 {
                        round.sharp += 1;
                        round.excess += f64::from((len - self.a_hard) / a_unit) * self.h;
                        rough = true;
                    }
                    let dir = s / len;
                    let lambda = (len - self.a_aim) / denom;
                    ch.x[k - 1] -= dir * (lambda * wm);
                    ch.x[k] += dir * (2.0 * lambda * w0);
                    ch.x[k + 1] -= dir * (lambda * wp);
                    moved = true;
                }
            }
            // A sweep that changed nothing leaves nothing for the next one.
            if !moved {
                break;
            }
        }
        rough
    }
}

/// Runs at most `max_iterations` projection rounds; stops early (after at least three) when
/// the state a round leaves breaks no hard limit ([`Solver::clean`]), or when the violation
/// left (integrated over time) has not fallen by 2 % in [`STALL_ROUNDS`] rounds.
pub(crate) fn solve(chains: &mut [Chain], env: &Environment<'_>, max_iterations: u32) {
    let h = env.grid.step();
    for ch in chains.iter_mut() {
        ch.prepare(h);
    }
    let solver = Solver::new(chains, env);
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
            let fast_or_slow = ch.speed_out_of(solver.v_min_hard, solver.v_max_hard);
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
        // Contacts last; the state they leave is checked whole before the attempt ends.
        solver.springs(chains);
        solver.walkers(chains, &mut round, &mut starts);
        solver.endogenous(chains, &mut round);
        solver.ghosts(chains, &mut round);
        for ch in chains.iter_mut() {
            solver.statics(ch, &mut round);
            solver.inside(ch, &mut round);
        }
        if it >= 2 && solver.clean(chains) {
            break;
        }
        // No progress for a while: stop, the caller tries another pairing.
        if round.excess < fewest * 0.98 {
            (fewest, stalled) = (round.excess, 0);
        } else {
            stalled += 1;
            if stalled >= STALL_ROUNDS {
                break;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    //! The solver alone, on hand-made scenes, at several phase steps: a finer step must
    //! approach one continuous answer, not a different one.

    use super::*;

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
    fn solve_scene(h: f64, walks: &[(Vec2, Vec2)], obstacles: &[Shape]) -> (PhaseGrid, Vec<Chain>) {
        let grid = PhaseGrid::with_step(PERIOD, h);
        let polygon = ConvexPolygon::rectangle(10.0, 10.0);
        let config = GenerationConfig { step: h, ..GenerationConfig::default() };
        let mut chains: Vec<Chain> = walks.iter().map(|&(a, b)| straight(a, b, &grid)).collect();
        let env = Environment::new(&polygon, obstacles, &[], Vec::new(), &grid, &config.limits, &config);
        solve(&mut chains, &env, config.max_iterations);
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
    fn check_limits(grid: &PhaseGrid, chains: &[Chain], obstacles: &[Shape], what: &str) {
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
                    if let Shape::Circle { centre, radius } = o {
                        let d = p.distance(*centre) - radius;
                        assert!(d >= limits.radius - 0.01, "{what} h = {h}: {d} m from the obstacle at t = {t}");
                    }
                }
            }
        }
    }

    /// Solves the scene at every step; each solution keeps the limits, and the distance to
    /// the finest solution (max over time and walkers) shrinks as h does.
    fn converges(what: &str, walks: &[(Vec2, Vec2)], obstacles: &[Shape]) -> Vec<f32> {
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
        let obstacles = [Shape::Circle { centre: Vec2::new(5.0, 5.3), radius: 0.5 }];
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
