//! Distances between points, segments and polygons, in f64 for verification accuracy.

use glam::{DVec2, Vec2};

/// Distance from `p` to the segment `a`–`b` (a degenerate segment is a point).
#[must_use]
pub fn point_segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 { ((p - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    (a + ab * t).distance(p)
}

fn orient(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

/// Distance between segments `a0`–`a1` and `b0`–`b1`; 0 where they cross.
#[must_use]
pub fn segment_segment_distance(a0: DVec2, a1: DVec2, b0: DVec2, b1: DVec2) -> f64 {
    let d1 = orient(a0, a1, b0);
    let d2 = orient(a0, a1, b1);
    let d3 = orient(b0, b1, a0);
    let d4 = orient(b0, b1, a1);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return 0.0;
    }
    point_segment_distance(a0, b0, b1)
        .min(point_segment_distance(a1, b0, b1))
        .min(point_segment_distance(b0, a0, a1))
        .min(point_segment_distance(b1, a0, a1))
}

/// Distance from segment `a`–`b` to a closed polygon of patch-local vertices (any
/// orientation, convex or not); 0 where the segment touches or lies inside it. Arithmetic in
/// f64, no allocation.
#[must_use]
pub fn segment_polygon_distance(a: DVec2, b: DVec2, polygon: &[Vec2]) -> f64 {
    if polygon.is_empty() {
        return f64::INFINITY;
    }
    if point_in_polygon(a, polygon) {
        return 0.0;
    }
    let n = polygon.len();
    (0..n)
        .map(|i| segment_segment_distance(a, b, polygon[i].as_dvec2(), polygon[(i + 1) % n].as_dvec2()))
        .fold(f64::INFINITY, f64::min)
}

/// Even-odd point-in-polygon test on patch-local vertices, in f64.
#[must_use]
pub fn point_in_polygon(p: DVec2, polygon: &[Vec2]) -> bool {
    let n = polygon.len();
    let mut inside = false;
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let (pi, pj) = (polygon[i].as_dvec2(), polygon[j].as_dvec2());
        if (pi.y > p.y) != (pj.y > p.y) {
            let x = pj.x + (p.y - pj.y) * (pi.x - pj.x) / (pi.y - pj.y);
            if p.x < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Whether `p` lies inside `ring` (f64, either orientation, unclosed) by the even–odd rule;
/// points on the ring may go either way.
#[must_use]
pub fn ring_contains(ring: &[DVec2], p: DVec2) -> bool {
    let mut inside = false;
    let mut j = ring.len().wrapping_sub(1);
    for i in 0..ring.len() {
        let (a, b) = (ring[i], ring[j]);
        // Divides by (a.y − b.y) only when the edge straddles p.y, so never by 0.
        if (a.y > p.y) != (b.y > p.y) && p.x < b.x + (p.y - b.y) * (a.x - b.x) / (a.y - b.y) {
            inside = !inside;
        }
        j = i;
    }
    inside
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A concave ring (a U) in both orientations against points found by hand.
    #[test]
    fn ring_contains_follows_even_odd_in_a_concave_ring() {
        let mut u: Vec<DVec2> =
            [(0.0, 0.0), (9.0, 0.0), (9.0, 9.0), (6.0, 9.0), (6.0, 3.0), (3.0, 3.0), (3.0, 9.0), (0.0, 9.0)]
                .iter()
                .map(|&(x, y)| DVec2::new(x, y))
                .collect();
        for _ in 0..2 {
            assert!(ring_contains(&u, DVec2::new(1.5, 8.0)));
            assert!(ring_contains(&u, DVec2::new(4.5, 1.5)));
            assert!(!ring_contains(&u, DVec2::new(4.5, 6.0)), "inside the U's notch");
            assert!(!ring_contains(&u, DVec2::new(10.0, 1.0)));
            assert!(!ring_contains(&[], DVec2::ZERO));
            u.reverse();
        }
    }

    #[test]
    fn crossing_segments_touch() {
        let d = segment_segment_distance(
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 2.0),
            DVec2::new(0.0, 2.0),
            DVec2::new(2.0, 0.0),
        );
        assert_eq!(d, 0.0);
    }

    #[test]
    fn parallel_segments_distance() {
        let d = segment_segment_distance(
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(0.5, 1.5),
            DVec2::new(1.5, 1.5),
        );
        assert!((d - 1.5).abs() < 1e-12);
    }

    #[test]
    fn segment_inside_polygon_is_zero() {
        let sq = [Vec2::ZERO, Vec2::X, Vec2::ONE, Vec2::Y];
        let d = segment_polygon_distance(DVec2::splat(0.4), DVec2::splat(0.6), &sq);
        assert_eq!(d, 0.0);
        let d = segment_polygon_distance(DVec2::new(2.0, 0.5), DVec2::new(3.0, 0.5), &sq);
        assert!((d - 1.0).abs() < 1e-12);
    }
}
