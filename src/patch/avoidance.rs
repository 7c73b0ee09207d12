//! Step 3 of the exogenous trajectories: particle-based collision avoidance in periodic
//! space-time (position-based projection).
//!
//! Every trajectory is a chain of particles, one per phase-grid step, plus one virtual
//! particle a step outside each end so that the crossing velocity is part of the chain. The
//! two particles at each end are pinned (position and crossing velocity stay exact). Each
//! iteration projects the constraints in turn: optional springs (off by default), walker–walker
//! clearance between samples (the closest approach of two linearly moving particles),
//! clearance to endogenous and static obstacles and to the *ghosts* (the neighbours' walkers
//! held just across the faces), staying a body radius inside the patch (a hard limit),
//! acceleration and speed limits. Because phase sample `j` holds the particles of every walker active at
//! `j`, whatever lap it is on, τ(0) = τ(π) holds by construction.

use glam::Vec2;

use super::{EndogenousObject, GenerationConfig, Shape};
use crate::geom::ConvexPolygon;
use crate::limits::WalkerLimits;
use crate::time::PhaseGrid;

/// Rounds without fewer violations after which an attempt is given up.
const STALL_ROUNDS: u32 = 8;

/// Pushes are spread over this many seconds of a walker's path on each side.
const PUSH_WIDTH: f64 = 1.2;

/// The raised-cosine window a push is spread with: `weights[half + j]` for particle `k + j`.
struct PushWindow {
    half: usize,
    weights: Vec<f32>,
}

impl PushWindow {
    fn new(half: usize) -> Self {
        let w = half as isize;
        let weights =
            (-w..=w).map(|j| 0.5 * (1.0 + (std::f32::consts::PI * j as f32 / (w + 1) as f32).cos())).collect();
        Self { half, weights }
    }
}

/// One trajectory's particle chain: `x[k]` at grid index `first + k`.
#[derive(Clone, Debug)]
pub(crate) struct Chain {
    pub first: i64,
    pub x: Vec<Vec2>,
    base: Vec<Vec2>,
}

impl Chain {
    pub fn new(first: i64, x: Vec<Vec2>) -> Self {
        Self { first, base: x.clone(), x }
    }

    /// Moves particle `k` by `delta`, and its neighbours by a smooth window of half-width
    /// `width` particles, so that a push bends the path instead of kinking it (a kink of one
    /// particle is an acceleration of |delta| / h²). Near the pinned ends the push fades out:
    /// there the patterns keep walkers apart.
    fn push(&mut self, k: usize, delta: Vec2, window: &PushWindow) {
        let n = self.x.len();
        if n < 5 {
            return;
        }
        let w = window.half;
        // Free particles 2..=n-3 within the window around k.
        let lo = k.saturating_sub(w).max(2);
        let hi = (k + w).min(n - 3);
        let ramp = (w as f32 * 0.5).max(1.0);
        for i in lo..=hi {
            let weight = window.weights[i + w - k];
            // Fade toward the pinned ends so the push never kinks the held crossing.
            let to_end = (i - 1).min(n - 2 - i) as f32;
            let fade = if to_end >= ramp { 1.0 } else { to_end / ramp };
            self.x[i] += delta * (weight * fade);
        }
    }

    /// Timing projection: keeps the chain's path but re-times it so that every segment's
    /// length lies in `[lo, hi]` (speed limits × h), with the change of pace spread over
    /// `width` segments. A local squeeze (a walker held back by another) becomes a smooth,
    /// slightly slower walk instead of a stop. Returns whether anything was out of range.
    fn retime(&mut self, lo: f32, hi: f32, width: usize) -> bool {
        let n = self.x.len();
        if n < 6 {
            return false;
        }
        // Movable part: particles 1..=n-2 (1 and n-2 pinned), segments between them.
        let pts = &self.x[1..n - 1];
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
            self.x[1 + i] = old[j].lerp(old[j + 1], ((s - arc[j]) / l).clamp(0.0, 1.0));
        }
        true
    }

    /// Global smoothing: the chain closest to its current self (least squares) whose second
    /// differences (accelerations × h²) are penalised with weight `mu`, the two particles at
    /// each end held. One banded (pentadiagonal) solve per axis; spreads every sharp turn
    /// over about `mu^(1/4)` particles, which local projections only do over many rounds.
    fn smooth_globally(&mut self, mu: f32) {
        let n = self.x.len();
        if n < 7 {
            return;
        }
        let (lo, hi) = (2usize, n - 3); // free particles lo..=hi
        let m = hi - lo + 1;
        let mut band = vec![[0.0f64; 5]; m]; // band[r][2 + d] = A[r][r + d]
        let mut rhs = vec![glam::DVec2::ZERO; m];
        for r in 0..m {
            band[r][2] = 1.0;
            rhs[r] = self.x[lo + r].as_dvec2();
        }
        let mu = f64::from(mu);
        // Each second difference d_c = x[c-1] - 2 x[c] + x[c+1], c = 1..=n-2.
        for c in 1..=n - 2 {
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

    /// Inverse mass: 0 for the two pinned particles at each end.
    fn w(&self, k: usize) -> f32 {
        if k < 2 || k + 2 >= self.x.len() { 0.0 } else { 1.0 }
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

/// What one projection round found: hard-limit violations by kind, and which chains still
/// turn too sharply.
#[derive(Debug, Default)]
struct Round {
    contacts: u32,
    sharp: u32,
    rough: Vec<bool>,
}

impl Round {
    fn new(chains: usize) -> Self {
        Self { contacts: 0, sharp: 0, rough: vec![false; chains] }
    }
}

/// Pushes two moving particles' segments apart at their closest approach.
/// Returns the penetration below `target` (≤ 0: no contact).
fn separate(a0: &mut Vec2, a1: &mut Vec2, b0: &mut Vec2, b1: &mut Vec2, w: [f32; 4], target: f32) -> f32 {
    separate_during(a0, a1, b0, b1, w, target, [0.0, 1.0])
}

/// [`separate`] over the part `span` (fractions of the step, `0 ≤ span[0] ≤ span[1] ≤ 1`)
/// of the step only: for an obstacle present during part of it.
fn separate_during(
    a0: &mut Vec2,
    a1: &mut Vec2,
    b0: &mut Vec2,
    b1: &mut Vec2,
    w: [f32; 4],
    target: f32,
    span: [f32; 2],
) -> f32 {
    let d0 = *a0 - *b0;
    let e = (*a1 - *b1) - d0;
    let len2 = e.length_squared();
    let u = if len2 > 1e-12 { (-d0.dot(e) / len2).clamp(span[0], span[1]) } else { span[0] };
    let d = d0 + e * u;
    let dist = d.length();
    if dist >= target {
        return target - dist;
    }
    let n = if dist > 1e-6 { d / dist } else { (*a1 - *a0).perp().try_normalize().unwrap_or(Vec2::X) };
    let (g0, g1) = (1.0 - u, u);
    let denom = (w[0] + w[2]) * g0 * g0 + (w[1] + w[3]) * g1 * g1;
    if denom > 1e-9 {
        let lambda = (target - dist) / denom;
        *a0 += n * (lambda * w[0] * g0);
        *a1 += n * (lambda * w[1] * g1);
        *b0 -= n * (lambda * w[2] * g0);
        *b1 -= n * (lambda * w[3] * g1);
    }
    target - dist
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

/// The constraint projections, with every limit prepared once per patch.
struct Solver<'e, 'a> {
    env: &'e Environment<'a>,
    buckets: Vec<Vec<(u32, u32)>>,
    r: f32,
    /// Walker–walker distance the projection aims for (contact plus margin).
    ww_target: f32,
    /// A contact counts as a violation below its target by more than the margin and this
    /// (5 mm short of contact; verify allows 1 cm).
    slack: f32,
    /// Segment length bounds (speed limits × h, slightly inside).
    v_lo: f32,
    v_hi: f32,
    /// Second-difference bounds: the projection aims at `a_aim`, `a_hard` is a violation.
    a_aim: f32,
    a_hard: f32,
    /// How a push is spread along a chain.
    window: PushWindow,
    /// Weight of the global smoothing.
    mu: f32,
    /// The ghosts present in each phase interval, prepared once.
    ghost_buckets: Vec<Vec<GhostStep>>,
    /// A face clearance counts as a violation below `r` by more than this (verify allows
    /// half the walker–walker slack there).
    face_slack: f32,
}

impl<'e, 'a> Solver<'e, 'a> {
    fn new(chains: &[Chain], env: &'e Environment<'a>) -> Self {
        let h = env.grid.step() as f32;
        let r = env.limits.radius;
        Self {
            env,
            buckets: buckets(chains, &env.grid),
            r,
            ww_target: 2.0 * r + env.margin,
            slack: 0.005,
            v_lo: env.limits.v_min * h * 1.005,
            v_hi: env.limits.v_max * h * 0.995,
            a_aim: env.limits.a_max * 0.7 * h * h,
            a_hard: env.limits.a_max * 0.97 * h * h,
            window: PushWindow::new(((PUSH_WIDTH / env.grid.step()).round() as usize).clamp(1, 80)),
            // Sharp turns are spread over about 0.4 s.
            mu: ((0.4 / env.grid.step()) as f32).max(1.0).powi(4),
            ghost_buckets: ghost_buckets(&env.ghosts, &env.grid),
            face_slack: 0.0025,
        }
    }

    /// Whether a contact of penetration `pen` (below its target) breaks the hard limit.
    fn violates(&self, pen: f32) -> bool {
        pen - self.env.margin - self.slack > 0.0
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
                    let w = [chains[ca].w(ka), chains[ca].w(ka + 1), chains[cb].w(kb), chains[cb].w(kb + 1)];
                    // Both held: outside the patch that is the neighbour's business, inside
                    // it the patterns keep held walkers apart.
                    if w == [0.0; 4] {
                        continue;
                    }
                    let old = [chains[ca].x[ka], chains[ca].x[ka + 1], chains[cb].x[kb], chains[cb].x[kb + 1]];
                    let [mut a0, mut a1, mut b0, mut b1] = old;
                    let pen = separate(&mut a0, &mut a1, &mut b0, &mut b1, w, self.ww_target);
                    round.contacts += u32::from(self.violates(pen));
                    if pen > 0.0 {
                        let window = &self.window;
                        chains[ca].push(ka, a0 - old[0], window);
                        chains[ca].push(ka + 1, a1 - old[1], window);
                        chains[cb].push(kb, b0 - old[2], window);
                        chains[cb].push(kb + 1, b1 - old[3], window);
                        starts[i] = chains[ca].x[ka];
                        starts[j] = chains[cb].x[kb];
                    }
                }
            }
        }
    }

    /// Endogenous objects: moving, and never moved.
    fn endogenous(&self, chains: &mut [Chain], round: &mut Round) {
        for (ph, bucket) in self.buckets.iter().enumerate() {
            for &(c, k) in bucket {
                let (c, k) = (c as usize, k as usize);
                let w = [chains[c].w(k), chains[c].w(k + 1), 0.0, 0.0];
                if w[0] + w[1] == 0.0 {
                    continue;
                }
                for (radius, track) in &self.env.endogenous {
                    let (mut b0, mut b1) = (track[ph], track[ph + 1]);
                    let old = [chains[c].x[k], chains[c].x[k + 1]];
                    let reach = self.r + radius + self.env.margin + 2.0 * self.v_hi + 0.1;
                    if old[0].distance_squared(b0) > reach * reach {
                        continue;
                    }
                    let [mut a0, mut a1] = old;
                    let pen = separate(&mut a0, &mut a1, &mut b0, &mut b1, w, self.r + radius + self.env.margin);
                    round.contacts += u32::from(self.violates(pen));
                    if pen > 0.0 {
                        chains[c].push(k, a0 - old[0], &self.window);
                        chains[c].push(k + 1, a1 - old[1], &self.window);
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
            let (w0, w1) = (ch.w(k), ch.w(k + 1));
            if w0 + w1 == 0.0 {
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
                        let old = [ch.x[k], ch.x[k + 1]];
                        let [mut a0, mut a1] = old;
                        let (mut c0, mut c1) = (*centre, *centre);
                        let target = self.r + radius + env.margin;
                        let pen = separate(&mut a0, &mut a1, &mut c0, &mut c1, [w0, w1, 0.0, 0.0], target);
                        round.contacts += u32::from(self.violates(pen));
                        if pen > 0.0 {
                            ch.push(k, a0 - old[0], &self.window);
                            ch.push(k + 1, a1 - old[1], &self.window);
                        }
                    }
                    Shape::Polygon(_) => {
                        for (u, weight) in [(0.0f32, [w0, 0.0]), (0.5, [w0, w1]), (1.0, [0.0, w1])] {
                            if weight[0] + weight[1] > 0.0 {
                                self.polygon_push(ch, k, u, weight, shape, *bc, round);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Pushes the point at `u` along segment `k` out of a polygon obstacle, sideways to the
    /// walker's motion (a push along it would only squeeze and stretch the chain).
    #[allow(clippy::too_many_arguments)]
    fn polygon_push(
        &self,
        ch: &mut Chain,
        k: usize,
        u: f32,
        weight: [f32; 2],
        shape: &Shape,
        centre: Vec2,
        round: &mut Round,
    ) {
        let p = ch.x[k].lerp(ch.x[k + 1], u);
        let (q, inside) = shape.closest_boundary_point(p);
        let dist = if inside { -p.distance(q) } else { p.distance(q) };
        let target = self.r + self.env.margin;
        round.contacts += u32::from(self.violates(target - dist));
        if dist >= target {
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
        let (g0, g1) = (1.0 - u, u);
        let denom = weight[0] * g0 * g0 + weight[1] * g1 * g1;
        if denom > 1e-9 {
            ch.push(k, delta * (weight[0] * g0 / denom), &self.window);
            ch.push(k + 1, delta * (weight[1] * g1 / denom), &self.window);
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
                    let old = [chains[c].x[k], chains[c].x[k + 1]];
                    if old[0].distance_squared(gs.b[0]) > reach {
                        continue;
                    }
                    // Same phase interval: the instances differ by whole periods, and the
                    // owner's own instance is the owner itself.
                    if gs.owner == c && chains[c].first + k as i64 == gs.g {
                        continue;
                    }
                    let w = [chains[c].w(k), chains[c].w(k + 1), 0.0, 0.0];
                    if w[0] + w[1] == 0.0 {
                        continue;
                    }
                    let [mut a0, mut a1] = old;
                    let [mut b0, mut b1] = gs.b;
                    let pen = separate_during(&mut a0, &mut a1, &mut b0, &mut b1, w, target, gs.span);
                    round.contacts += u32::from(self.violates(pen));
                    if pen > 0.0 {
                        chains[c].push(k, a0 - old[0], &self.window);
                        chains[c].push(k + 1, a1 - old[1], &self.window);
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
        for k in 2..ch.x.len().saturating_sub(2) {
            let d = self.env.polygon.inside_distance(ch.x[k]);
            round.contacts += u32::from(d < self.r - self.face_slack);
            if d < target {
                let mut goal = ch.x[k];
                self.env.polygon.project_inside(&mut goal, target);
                let delta = goal - ch.x[k];
                ch.push(k, delta, &self.window);
            }
        }
    }

    /// Acceleration: second differences bounded, a few Gauss–Seidel sweeps. Returns
    /// whether a hard violation was found.
    fn acceleration(&self, ch: &mut Chain, round: &mut Round) -> bool {
        let n = ch.x.len();
        let mut rough = false;
        for _sweep in 0..3 {
            let mut moved = false;
            for k in 1..n - 1 {
                // Away from the pinned ends all three particles move (the common case).
                let (wm, w0, wp) =
                    if k >= 3 && k + 4 <= n { (1.0, 1.0, 1.0) } else { (ch.w(k - 1), ch.w(k), ch.w(k + 1)) };
                let denom = wm + 4.0 * w0 + wp;
                if denom == 0.0 {
                    continue;
                }
                let s = ch.x[k - 1] - ch.x[k] * 2.0 + ch.x[k + 1];
                let len2 = s.length_squared();
                if len2 > self.a_aim * self.a_aim {
                    let len = len2.sqrt();
                    if len > self.a_hard {
                        round.sharp += 1;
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
/// a round finds no violated hard limit.
pub(crate) fn solve(chains: &mut [Chain], env: &Environment<'_>, max_iterations: u32) {
    let solver = Solver::new(chains, env);
    let mut starts = Vec::new();
    let (mut fewest, mut stalled) = (u32::MAX, 0u32);
    for it in 0..max_iterations {
        let mut round = Round::new(chains.len());
        solver.springs(chains);
        solver.walkers(chains, &mut round, &mut starts);
        solver.endogenous(chains, &mut round);
        solver.ghosts(chains, &mut round);
        for (c, ch) in chains.iter_mut().enumerate() {
            solver.statics(ch, &mut round);
            solver.inside(ch, &mut round);
            // Speed limits: re-time the chain where a segment is out of range.
            ch.retime(solver.v_lo, solver.v_hi, solver.window.half);
            round.rough[c] = solver.acceleration(ch, &mut round);
            // The acceleration sweeps may have shortened a segment below v_min: re-time last.
            ch.retime(solver.v_lo, solver.v_hi, solver.window.half);
        }
        // Contacts gone but turns still too sharp: smooth those chains globally.
        if round.contacts == 0 && round.sharp > 0 {
            for (ch, rough) in chains.iter_mut().zip(&round.rough) {
                if *rough {
                    ch.smooth_globally(solver.mu);
                }
            }
        }
        if round.contacts == 0 && round.sharp == 0 && it >= 2 {
            break;
        }
        // No progress for a while: stop, the caller tries another pairing.
        let left = round.contacts + round.sharp;
        if left < fewest {
            (fewest, stalled) = (left, 0);
        } else {
            stalled += 1;
            if stalled >= STALL_ROUNDS {
                break;
            }
        }
    }
}
