//! One trajectory's particle chain for the collision avoidance: its pinned (held) ends, the
//! push fade, and what moves it — smooth pushes, re-timing within the speed limits, and the
//! global smoothing of sharp turns.

use glam::Vec2;

/// Pushes are spread over this many seconds of a walker's path on each side.
pub(super) const PUSH_WIDTH: f64 = 1.2;

/// Pushes fade in over this many seconds after a chain's pinned ends (a raised cosine, so
/// that the fade itself adds no kink next to the pin).
pub(super) const FADE_TIME: f64 = 0.8;

/// The raised-cosine window a push is spread with, sampled at whole particles:
/// `weights[j]` for the particle `j` steps away from the pushed one (`weights[0] = 1`).
pub(super) struct PushWindow {
    pub(super) half: usize,
    pub(super) weights: Vec<f32>,
}

impl PushWindow {
    /// A window of `width` seconds on each side, sampled every `h` seconds.
    pub(super) fn new(width: f64, h: f64) -> Self {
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
    pub(super) base: Vec<Vec2>,
    /// How much of a push each particle takes, 0 at the pinned ends rising smoothly to 1
    /// over [`FADE_TIME`] (set by [`Chain::prepare`]).
    pub(super) fade: Vec<f32>,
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
    pub(super) fn free(&self, i: usize) -> bool {
        i >= self.pinned[0] && i + self.pinned[1] < self.x.len()
    }

    /// The free particles, `lo..=hi` (empty when `hi < lo`).
    pub(super) fn free_range(&self) -> (usize, usize) {
        (self.pinned[0], self.x.len() - 1 - self.pinned[1])
    }

    /// The free particles and the last pinned one at each end, whose segments a re-timing
    /// may change.
    pub(super) fn movable_range(&self) -> (usize, usize) {
        let (lo, hi) = self.free_range();
        (lo - 1, hi + 1)
    }

    /// Computes the push fade for a phase step of `h` seconds.
    pub(super) fn prepare(&mut self, h: f64) {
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
    pub(super) fn push(&mut self, k: usize, delta: Vec2, window: &PushWindow) {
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
    pub(super) fn mobility(&self, k: usize, u: f32, window: &PushWindow) -> f32 {
        let f = |i: usize| self.fade.get(i).copied().unwrap_or(0.0);
        let (g0, g1) = (1.0 - u, u);
        let w1 = window.weights.get(1).copied().unwrap_or(0.0);
        g0 * g0 * f(k) + g1 * g1 * f(k + 1) + g0 * g1 * w1 * (f(k) + f(k + 1))
    }

    /// Pushes segment `k` so that its point at `u` moves by `delta · mobility(k, u)`.
    pub(super) fn push_segment(&mut self, k: usize, u: f32, delta: Vec2, window: &PushWindow) {
        self.push(k, delta * (1.0 - u), window);
        self.push(k + 1, delta * u, window);
    }

    /// Whether a segment between free particles is shorter than `lo` or longer than `hi`.
    pub(super) fn speed_out_of(&self, lo: f32, hi: f32) -> bool {
        let (first, last) = self.movable_range();
        (first..last).any(|i| !(lo..=hi).contains(&self.x[i].distance(self.x[i + 1])))
    }

    /// Timing projection: keeps the chain's path but re-times it so that every segment's
    /// length lies in `[lo, hi]` (speed limits × h), with the change of pace spread over
    /// `width` segments. A local squeeze (a walker held back by another) becomes a smooth,
    /// slightly slower walk instead of a stop. Returns whether anything was out of range.
    pub(super) fn retime(&mut self, lo: f32, hi: f32, width: usize) -> bool {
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
    pub(super) fn smooth_globally(&mut self, mu: f32) {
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
    pub(super) fn w(&self, k: usize) -> f32 {
        if self.free(k) { 1.0 } else { 0.0 }
    }
}
