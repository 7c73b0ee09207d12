//! Step 3 of the exogenous trajectories: particle-based collision avoidance in periodic
//! space-time (position-based projection).
//!
//! Every trajectory is a chain of particles, one per phase-grid step, plus one virtual
//! particle a step outside each end so that the crossing velocity is part of the chain. The
//! two particles at each end are pinned (position and crossing velocity stay exact). Each
//! iteration projects the constraints in turn: smooth displacement (springs), walker–walker
//! clearance between samples (the closest approach of two linearly moving particles),
//! clearance to endogenous and static obstacles, staying inside the patch, acceleration and
//! speed limits. Because phase sample `j` holds the particles of every walker active at
//! `j`, whatever lap it is on, τ(0) = τ(π) holds by construction.

use glam::Vec2;

use super::{EndogenousObject, GenerationConfig, Shape};
use crate::geom::ConvexPolygon;
use crate::limits::WalkerLimits;
use crate::time::PhaseGrid;

/// Pushes are spread over this many seconds of a walker's path on each side.
const PUSH_WIDTH: f64 = 1.2;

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
    fn push(&mut self, k: usize, delta: Vec2, width: usize) {
        let n = self.x.len();
        if n < 5 {
            return;
        }
        let w = width as isize;
        for j in -w..=w {
            let i = k as isize + j;
            if i < 2 || i as usize + 2 >= n {
                continue;
            }
            let c = (std::f32::consts::PI * j as f32 / (w + 1) as f32).cos();
            // Fade toward the pinned ends so the push never kinks the held crossing.
            let to_end = (i as usize - 1).min(n - 2 - i as usize) as f32;
            let fade = (to_end / (w as f32 * 0.5).max(1.0)).min(1.0);
            self.x[i as usize] += delta * (0.5 * (1.0 + c) * fade);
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
    grid: PhaseGrid,
    limits: WalkerLimits,
    margin: f32,
    smoothing: f32,
    push_width: f64,
}

impl<'a> Environment<'a> {
    pub fn new(
        polygon: &'a ConvexPolygon,
        obstacles: &'a [Shape],
        endogenous: &[EndogenousObject],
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
            grid: *grid,
            limits: *limits,
            margin: config.clearance_margin,
            smoothing: config.smoothing,
            push_width: PUSH_WIDTH,
        }
    }
}

#[derive(Debug, Default)]
struct Tally {
    ww: u32,
    endo: u32,
    circle: u32,
    poly: u32,
    inside: u32,
    accel: u32,
}

/// Pushes two moving particles' segments apart at their closest approach.
/// Returns the penetration below `target` (≤ 0: no contact).
#[allow(clippy::too_many_arguments)]
fn separate(a0: &mut Vec2, a1: &mut Vec2, b0: &mut Vec2, b1: &mut Vec2, w: [f32; 4], target: f32) -> f32 {
    let d0 = *a0 - *b0;
    let e = (*a1 - *b1) - d0;
    let len2 = e.length_squared();
    let u = if len2 > 1e-12 { (-d0.dot(e) / len2).clamp(0.0, 1.0) } else { 0.0 };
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

/// Runs at most `max_iterations` projection rounds; stops early when a round finds no
/// violated hard limit.
pub(crate) fn solve(chains: &mut [Chain], env: &Environment<'_>, max_iterations: u32) {
    let r = env.limits.radius;
    let h = env.grid.step() as f32;
    // A round "violates" when it finds less than contact minus 5 mm (verify allows 1 cm).
    let strict = -0.005;
    let buckets = buckets(chains, &env.grid);
    let ww_target = 2.0 * r + env.margin;
    let v_hi = env.limits.v_max * h * 0.995;
    let v_lo = env.limits.v_min * h * 1.005;
    let a_lim = env.limits.a_max * 0.7 * h * h;
    let a_lim_hard = env.limits.a_max * 0.97 * h * h;
    // Pushes spread over about ±0.5 s of the path.
    let width = ((env.push_width / env.grid.step()).round() as usize).clamp(1, 80);
    let mu = ((0.4 / env.grid.step()) as f32).max(1.0).powi(4);
    for it in 0..max_iterations {
        let mut worst = f32::NEG_INFINITY;
        let mut tally = Tally::default();
        let mut rough = vec![false; chains.len()];
        // Springs: smooth the displacement from the initial layout.
        if env.smoothing > 0.0 {
            for ch in chains.iter_mut() {
                for k in 2..ch.x.len().saturating_sub(2) {
                    let dm = ch.x[k - 1] - ch.base[k - 1];
                    let dp = ch.x[k + 1] - ch.base[k + 1];
                    let d = ch.x[k] - ch.base[k];
                    ch.x[k] += ((dm + dp) * 0.5 - d) * env.smoothing;
                }
            }
        }
        // Walker–walker, in every phase interval, between samples too.
        for bucket in &buckets {
            for i in 0..bucket.len() {
                for j in i + 1..bucket.len() {
                    let (ca, ka) = (bucket[i].0 as usize, bucket[i].1 as usize);
                    let (cb, kb) = (bucket[j].0 as usize, bucket[j].1 as usize);
                    let w = [chains[ca].w(ka), chains[ca].w(ka + 1), chains[cb].w(kb), chains[cb].w(kb + 1)];
                    let (mut a0, mut a1) = (chains[ca].x[ka], chains[ca].x[ka + 1]);
                    let (mut b0, mut b1) = (chains[cb].x[kb], chains[cb].x[kb + 1]);
                    // Quick reject: segments farther apart than the target plus their lengths.
                    if (a0 - b0).length_squared() > (ww_target + 2.0 * v_hi + 0.1).powi(2) {
                        continue;
                    }
                    if w == [0.0; 4] {
                        // Both fixed: nothing to move; outside the patch it is the
                        // neighbours' business, inside it the patterns keep them apart.
                        continue;
                    }
                    let old = [a0, a1, b0, b1];
                    let pen = separate(&mut a0, &mut a1, &mut b0, &mut b1, w, ww_target);
                    {
                        let v = pen - env.margin + strict;
                        if v > 0.0 {
                            tally.ww += 1;
                        }
                        worst = worst.max(v);
                    }
                    if pen > 0.0 {
                        chains[ca].push(ka, a0 - old[0], width);
                        chains[ca].push(ka + 1, a1 - old[1], width);
                        chains[cb].push(kb, b0 - old[2], width);
                        chains[cb].push(kb + 1, b1 - old[3], width);
                    }
                }
            }
        }
        // Endogenous objects: moving, unmovable.
        for (ph, bucket) in buckets.iter().enumerate() {
            for &(c, k) in bucket {
                let (c, k) = (c as usize, k as usize);
                let w = [chains[c].w(k), chains[c].w(k + 1), 0.0, 0.0];
                if w[0] + w[1] == 0.0 {
                    continue;
                }
                for (radius, track) in &env.endogenous {
                    let (mut b0, mut b1) = (track[ph], track[ph + 1]);
                    let (mut a0, mut a1) = (chains[c].x[k], chains[c].x[k + 1]);
                    let reach = r + radius + env.margin + 2.0 * v_hi + 0.1;
                    if a0.distance_squared(b0) > reach * reach {
                        continue;
                    }
                    let old = [a0, a1];
                    let target = r + radius + env.margin;
                    let pen = separate(&mut a0, &mut a1, &mut b0, &mut b1, w, target);
                    {
                        let v = pen - env.margin + strict;
                        if v > 0.0 {
                            tally.endo += 1;
                        }
                        worst = worst.max(v);
                    }
                    if pen > 0.0 {
                        chains[c].push(k, a0 - old[0], width);
                        chains[c].push(k + 1, a1 - old[1], width);
                    }
                }
            }
        }
        for (c, ch) in chains.iter_mut().enumerate() {
            let n = ch.x.len();
            // Static obstacles: circles exactly along each segment, polygons at particles
            // and segment midpoints.
            for k in 0..n - 1 {
                let w0 = ch.w(k);
                let w1 = ch.w(k + 1);
                if w0 + w1 == 0.0 {
                    continue;
                }
                for (shape, (bc, br)) in env.obstacles.iter().zip(&env.obstacle_bounds) {
                    // Quick reject: the segment is far from the obstacle's bounding circle.
                    let reach = br + r + env.margin + ch.x[k].distance(ch.x[k + 1]);
                    if ch.x[k].distance_squared(*bc) > reach * reach {
                        continue;
                    }
                    match shape {
                        Shape::Circle { centre, radius } => {
                            let (mut a0, mut a1) = (ch.x[k], ch.x[k + 1]);
                            let old = [a0, a1];
                            let (mut c0, mut c1) = (*centre, *centre);
                            let pen = separate(
                                &mut a0,
                                &mut a1,
                                &mut c0,
                                &mut c1,
                                [w0, w1, 0.0, 0.0],
                                r + radius + env.margin,
                            );
                            {
                                let v = pen - env.margin + strict;
                                if v > 0.0 {
                                    tally.circle += 1;
                                }
                                worst = worst.max(v);
                            }
                            if pen > 0.0 {
                                ch.push(k, a0 - old[0], width);
                                ch.push(k + 1, a1 - old[1], width);
                            }
                        }
                        Shape::Polygon(_) => {
                            for (u, weight) in [(0.0f32, [w0, 0.0]), (0.5, [w0, w1]), (1.0, [0.0, w1])] {
                                if weight[0] + weight[1] == 0.0 {
                                    continue;
                                }
                                let p = ch.x[k].lerp(ch.x[k + 1], u);
                                let (q, inside) = shape.closest_boundary_point(p);
                                let dist = if inside { -p.distance(q) } else { p.distance(q) };
                                let target = r + env.margin;
                                {
                                    let v = target - dist - env.margin + strict;
                                    if v > 0.0 {
                                        tally.poly += 1;
                                    }
                                    worst = worst.max(v);
                                }
                                if dist < target {
                                    let out = if inside { (q - p).try_normalize() } else { (p - q).try_normalize() };
                                    let out = out.unwrap_or(Vec2::Y);
                                    // Push sideways to the walker's motion: a push along it
                                    // would only squeeze and stretch the chain.
                                    let along = (ch.x[k + 1] - ch.x[k]).try_normalize().unwrap_or(Vec2::ZERO);
                                    let lateral = out - along * along.dot(out);
                                    let delta = if lateral.length() > 0.3 {
                                        lateral.normalize() * ((target - dist) / lateral.length()).min(1.0)
                                    } else {
                                        let side = along.perp();
                                        let centre = match shape {
                                            Shape::Polygon(v) => {
                                                v.iter().copied().sum::<Vec2>() / v.len().max(1) as f32
                                            }
                                            Shape::Circle { centre, .. } => *centre,
                                        };
                                        let sign = if side.dot(p - centre) >= 0.0 { 1.0 } else { -1.0 };
                                        side * sign * (target - dist).max(0.05)
                                    };
                                    let (g0, g1) = (1.0 - u, u);
                                    let denom = weight[0] * g0 * g0 + weight[1] * g1 * g1;
                                    if denom > 1e-9 {
                                        ch.push(k, delta * (weight[0] * g0 / denom), width);
                                        ch.push(k + 1, delta * (weight[1] * g1 / denom), width);
                                    }
                                }
                            }
                        }
                    }
                }
            }
            // Inside the patch, a body radius from its faces.
            for k in 2..n.saturating_sub(2) {
                let d = env.polygon.inside_distance(ch.x[k]);
                {
                    let v = -d + strict * 0.1;
                    if v > 0.0 {
                        tally.inside += 1;
                    }
                    worst = worst.max(v);
                }
                if d < r {
                    // Smoothly, like every push: a projected particle alone is a kink.
                    let mut target = ch.x[k];
                    env.polygon.project_inside(&mut target, r);
                    let delta = target - ch.x[k];
                    ch.push(k, delta, width);
                }
            }
            // Speed limits: re-time the chain where a segment is out of range.
            if ch.retime(v_lo, v_hi, width) {
                worst = worst.max(strict);
            }
            // Acceleration: second differences bounded (a few Gauss–Seidel sweeps).
            for k in (1..n - 1).chain(1..n - 1).chain(1..n - 1) {
                let (wm, w0, wp) = (ch.w(k - 1), ch.w(k), ch.w(k + 1));
                let denom = wm + 4.0 * w0 + wp;
                if denom == 0.0 {
                    continue;
                }
                let s = ch.x[k - 1] - ch.x[k] * 2.0 + ch.x[k + 1];
                let len = s.length();
                if len > a_lim {
                    {
                        let v = (len - a_lim_hard) / (h * h) * 0.01;
                        if v > 0.0 {
                            tally.accel += 1;
                            rough[c] = true;
                        }
                        worst = worst.max(v);
                    }
                    let dir = s / len;
                    let lambda = (len - a_lim) / denom;
                    ch.x[k - 1] -= dir * (lambda * wm);
                    ch.x[k] += dir * (2.0 * lambda * w0);
                    ch.x[k + 1] -= dir * (lambda * wp);
                }
            }
        }
        let contacts = tally.ww + tally.endo + tally.circle + tally.poly + tally.inside;
        if contacts == 0 && tally.accel > 0 {
            for (c, ch) in chains.iter_mut().enumerate() {
                if rough[c] {
                    ch.smooth_globally(mu);
                }
            }
        }
        if worst <= 0.0 && it >= 2 {
            break;
        }
    }
}
