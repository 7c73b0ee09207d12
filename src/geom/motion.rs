//! Piecewise-linear motions in time and their exact closest approach.
//!
//! Between two consecutive breakpoints of *both* motions each point moves linearly, so their
//! difference moves linearly too and the minimum distance on that piece has a closed form.
//! This is what lets `verify()` check clearance at all times, not only at samples.

use glam::{DVec2, Vec2};

/// A piecewise-linear motion: `points[i]` at `times[i]`, times strictly increasing.
#[derive(Clone, Copy, Debug)]
pub struct Motion<'a> {
    /// Knot times, seconds, strictly increasing (before `shift` is added).
    pub times: &'a [f64],
    /// Knot positions, patch-local metres: one per entry of `times`.
    pub points: &'a [Vec2],
    /// Added to every time of this motion (periodic copies of the same motion).
    pub shift: f64,
}

impl Motion<'_> {
    /// Time of the first knot, shift included, seconds; NaN for a motion without knots.
    #[must_use]
    pub fn start(&self) -> f64 {
        self.times.first().map_or(f64::NAN, |t| t + self.shift)
    }

    /// Time of the last knot, shift included, seconds; NaN for a motion without knots.
    #[must_use]
    pub fn end(&self) -> f64 {
        self.times.last().map_or(f64::NAN, |t| t + self.shift)
    }

    /// Position at time `t` (clamped to the motion's span).
    #[must_use]
    pub fn at(&self, t: f64) -> DVec2 {
        let local = t - self.shift;
        let n = self.times.len();
        if n == 0 {
            return DVec2::NAN;
        }
        if n == 1 || local <= self.times[0] {
            return self.points[0].as_dvec2();
        }
        if local >= self.times[n - 1] {
            return self.points[n - 1].as_dvec2();
        }
        // First index with time > local; local lies in [times[i-1], times[i]).
        let i = self.times.partition_point(|&x| x <= local).clamp(1, n - 1);
        let (t0, t1) = (self.times[i - 1], self.times[i]);
        let (p0, p1) = (self.points[i - 1].as_dvec2(), self.points[i].as_dvec2());
        let dt = t1 - t0;
        if dt <= 0.0 {
            return p1;
        }
        p0 + (p1 - p0) * ((local - t0) / dt)
    }
}

/// Position of `m` at time `t` on its segment ending at knot `i` (1 ≤ i < len).
fn on_segment(m: &Motion<'_>, i: usize, t: f64) -> DVec2 {
    let (t0, t1) = (m.times[i - 1] + m.shift, m.times[i] + m.shift);
    let (p0, p1) = (m.points[i - 1].as_dvec2(), m.points[i].as_dvec2());
    let dt = t1 - t0;
    if dt <= 0.0 {
        return p1;
    }
    p0 + (p1 - p0) * ((t - t0) / dt).clamp(0.0, 1.0)
}

/// Minimum of |a(t) − b(t)| over the common span of `a` and `b`, and the time it occurs.
/// `None` where the spans do not overlap. Linear in the number of knots, no allocation.
#[must_use]
pub fn closest_approach(a: Motion<'_>, b: Motion<'_>) -> Option<(f64, f64)> {
    let lo = a.start().max(b.start());
    let hi = a.end().min(b.end());
    // Also false for NaN spans: no overlap.
    if lo.partial_cmp(&hi).is_none_or(|o| o.is_gt()) {
        return None;
    }
    if a.times.len() < 2 || b.times.len() < 2 {
        return Some(((a.at(lo) - b.at(lo)).length(), lo));
    }
    // ia, ib: index of the knot that ends the current segment of a, b.
    let first_after =
        |m: &Motion<'_>, t: f64| m.times.partition_point(|&x| x + m.shift <= t).clamp(1, m.times.len() - 1);
    let mut ia = first_after(&a, lo);
    let mut ib = first_after(&b, lo);
    let mut t_prev = lo;
    let mut d_prev = on_segment(&a, ia, lo) - on_segment(&b, ib, lo);
    let mut best = (d_prev.length(), lo);
    loop {
        let ta = a.times[ia] + a.shift;
        let tb = b.times[ib] + b.shift;
        let t = ta.min(tb).min(hi);
        let d = on_segment(&a, ia, t) - on_segment(&b, ib, t);
        let e = d - d_prev;
        let len2 = e.length_squared();
        let u = if len2 > 0.0 { (-d_prev.dot(e) / len2).clamp(0.0, 1.0) } else { 0.0 };
        let m = (d_prev + e * u).length();
        if m < best.0 {
            best = (m, t_prev + (t - t_prev) * u);
        }
        if t >= hi {
            break;
        }
        let (na, nb) = (a.times.len(), b.times.len());
        if ta <= t {
            if ia + 1 >= na {
                break;
            }
            ia += 1;
        }
        if tb <= t {
            if ib + 1 >= nb {
                break;
            }
            ib += 1;
        }
        t_prev = t;
        d_prev = on_segment(&a, ia, t) - on_segment(&b, ib, t);
    }
    Some(best)
}

/// Stretches of a motion (a few knots each, sharing their end knots) with their bounding
/// boxes, so that far-apart stretches of two motions can be skipped.
#[derive(Clone, Debug, Default)]
pub struct Chunks {
    /// (first knot, last knot, min corner, max corner) of each stretch.
    spans: Vec<(usize, usize, glam::Vec2, glam::Vec2)>,
}

/// Knots per stretch.
const CHUNK: usize = 16;

impl Chunks {
    /// Cuts `m` into stretches of at most 16 segments each and boxes them; none for a motion
    /// of fewer than 2 knots.
    #[must_use]
    pub fn new(m: &Motion<'_>) -> Self {
        let n = m.points.len();
        let mut spans = Vec::new();
        let mut lo = 0;
        while lo + 1 < n {
            let hi = (lo + CHUNK).min(n - 1);
            let pts = &m.points[lo..=hi];
            let min = pts.iter().copied().fold(glam::Vec2::INFINITY, glam::Vec2::min);
            let max = pts.iter().copied().fold(glam::Vec2::NEG_INFINITY, glam::Vec2::max);
            spans.push((lo, hi, min, max));
            lo = hi;
        }
        Self { spans }
    }
}

fn box_distance(a: (glam::Vec2, glam::Vec2), b: (glam::Vec2, glam::Vec2)) -> f64 {
    let dx = (b.0.x - a.1.x).max(a.0.x - b.1.x).max(0.0);
    let dy = (b.0.y - a.1.y).max(a.0.y - b.1.y).max(0.0);
    f64::from(dx).hypot(f64::from(dy))
}

/// [`closest_approach`] restricted to what can come closer than `below`: stretches whose
/// boxes are at least `below` apart are skipped. If the true minimum is below `below`, the
/// answer is exactly `closest_approach`'s (same distance, same first time); otherwise it is
/// `None` or a distance ≥ `below`'s lower bound. Both motions need chunks made from them.
#[must_use]
pub fn closest_approach_below(
    a: Motion<'_>,
    ca: &Chunks,
    b: Motion<'_>,
    cb: &Chunks,
    below: f64,
) -> Option<(f64, f64)> {
    if a.times.len() < 2 || b.times.len() < 2 {
        return closest_approach(a, b);
    }
    let (mut i, mut j) = (0, 0);
    let mut best: Option<(f64, f64)> = None;
    while i < ca.spans.len() && j < cb.spans.len() {
        let (alo, ahi, amin, amax) = ca.spans[i];
        let (blo, bhi, bmin, bmax) = cb.spans[j];
        let (a0, a1) = (a.times[alo] + a.shift, a.times[ahi] + a.shift);
        let (b0, b1) = (b.times[blo] + b.shift, b.times[bhi] + b.shift);
        if a1 < b0 {
            i += 1;
            continue;
        }
        if b1 < a0 {
            j += 1;
            continue;
        }
        if box_distance((amin, amax), (bmin, bmax)) < below {
            let sa = Motion { times: &a.times[alo..=ahi], points: &a.points[alo..=ahi], shift: a.shift };
            let sb = Motion { times: &b.times[blo..=bhi], points: &b.points[blo..=bhi], shift: b.shift };
            if let Some((d, t)) = closest_approach(sa, sb)
                && best.is_none_or(|(bd, _)| d < bd)
            {
                best = Some((d, t));
            }
        }
        if a1 < b1 {
            i += 1;
        } else if b1 < a1 {
            j += 1;
        } else {
            i += 1;
            j += 1;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_on_walkers_meet_between_samples() {
        // Two walkers swap places along x; samples at t = 0 and 1 are 4 m apart,
        // but they pass through each other at t = 0.5.
        let ta = [0.0, 1.0];
        let pa = [Vec2::new(-2.0, 0.0), Vec2::new(2.0, 0.0)];
        let pb = [Vec2::new(2.0, 0.1), Vec2::new(-2.0, 0.1)];
        let a = Motion { times: &ta, points: &pa, shift: 0.0 };
        let b = Motion { times: &ta, points: &pb, shift: 0.0 };
        let (d, t) = closest_approach(a, b).unwrap();
        assert!((d - 0.1).abs() < 1e-6, "{d}");
        assert!((t - 0.5).abs() < 1e-9);
    }

    #[test]
    fn disjoint_spans_do_not_meet() {
        let t = [0.0, 1.0];
        let p = [Vec2::ZERO, Vec2::X];
        let a = Motion { times: &t, points: &p, shift: 0.0 };
        let b = Motion { times: &t, points: &p, shift: 2.0 };
        assert!(closest_approach(a, b).is_none());
    }
}

#[cfg(test)]
mod brute_force {
    use super::*;
    use proptest::prelude::*;

    fn motion_strategy() -> impl Strategy<Value = (Vec<f64>, Vec<Vec2>)> {
        motion_strategy_of(2..12)
    }

    /// Long enough for several stretches of [`Chunks`].
    fn long_motion_strategy() -> impl Strategy<Value = (Vec<f64>, Vec<Vec2>)> {
        motion_strategy_of(2..70)
    }

    fn motion_strategy_of(knots: std::ops::Range<usize>) -> impl Strategy<Value = (Vec<f64>, Vec<Vec2>)> {
        (knots, 0.0f64..5.0).prop_flat_map(|(n, t0)| {
            (proptest::collection::vec(0.05f64..2.0, n), proptest::collection::vec((-5.0f32..5.0, -5.0f32..5.0), n))
                .prop_map(move |(dts, ps)| {
                    let mut t = t0;
                    let times = dts
                        .iter()
                        .map(|d| {
                            t += d;
                            t
                        })
                        .collect();
                    (times, ps.into_iter().map(|(x, y)| Vec2::new(x, y)).collect())
                })
        })
    }

    proptest! {
        #[test]
        fn pruned_search_is_exact_below_its_bound(a in long_motion_strategy(), b in long_motion_strategy(), shift in -20.0f64..20.0, below in 0.0f64..6.0) {
            let ma = Motion { times: &a.0, points: &a.1, shift: 0.0 };
            let mb = Motion { times: &b.0, points: &b.1, shift };
            let full = closest_approach(ma, mb);
            let pruned = closest_approach_below(ma, &Chunks::new(&ma), mb, &Chunks::new(&mb), below);
            match full {
                Some((d, t)) if d < below => prop_assert_eq!(pruned, Some((d, t))),
                _ => prop_assert!(pruned.is_none_or(|(d, _)| d >= full.map_or(0.0, |f| f.0))),
            }
            let unbounded = closest_approach_below(ma, &Chunks::new(&ma), mb, &Chunks::new(&mb), f64::INFINITY);
            prop_assert_eq!(unbounded.map(|x| x.0), full.map(|x| x.0));
        }

        #[test]
        fn merge_walk_matches_dense_sampling(a in motion_strategy(), b in motion_strategy(), shift in -3.0f64..3.0) {
            let ma = Motion { times: &a.0, points: &a.1, shift: 0.0 };
            let mb = Motion { times: &b.0, points: &b.1, shift };
            let got = closest_approach(ma, mb);
            let lo = ma.start().max(mb.start());
            let hi = ma.end().min(mb.end());
            if lo > hi {
                prop_assert!(got.is_none());
            } else {
                let (d, t) = got.unwrap();
                prop_assert!((lo..=hi).contains(&t));
                prop_assert!(((ma.at(t) - mb.at(t)).length() - d).abs() < 1e-6);
                let n = 4000;
                let dense = (0..=n).map(|i| lo + (hi - lo) * i as f64 / n as f64)
                    .map(|t| (ma.at(t) - mb.at(t)).length()).fold(f64::INFINITY, f64::min);
                prop_assert!(d <= dense + 1e-9, "exact {d} > sampled {dense}");
                // Sampling can miss the true minimum by at most the relative speed × half a step.
                let vmax = |m: &Motion<'_>| m.times.windows(2).zip(m.points.windows(2))
                    .map(|(t, p)| f64::from(p[0].distance(p[1])) / (t[1] - t[0])).fold(0.0, f64::max);
                let slack = (vmax(&ma) + vmax(&mb)) * (hi - lo) / n as f64;
                prop_assert!(d >= dense - slack - 1e-9, "exact {d} far below sampled {dense}");
            }
        }
    }
}
