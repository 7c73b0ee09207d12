//! Ring geometry in f64 metres: snapping and cleaning a ring, areas and distances, and
//! conversions to and from geo's types.

use geo::{BooleanOps, Coord, LineString, MultiPolygon, Polygon};
use glam::DVec2;

use crate::geom::signed_area;

use super::model::CityMap;

/// Rounds to the snap grid and cleans (see [`clean_ring`]); the ring may still cross itself.
pub(super) fn snap_ring(ring: &[DVec2], snap: f64, removed: &mut usize) -> Option<Vec<DVec2>> {
    let snapped: Vec<DVec2> = ring.iter().map(|p| (*p / snap).round() * snap).collect();
    clean_ring(&snapped, snap, 0.5 * snap, &|_| false, removed)
}

/// Cleans one ring: drops the closing vertex, merges vertices at most `min_len` apart,
/// drops vertices within `max_dev` of the segment joining their neighbours, and returns the
/// ring counter-clockwise — or `None` when fewer than 3 vertices or less than `min_len²` of
/// area remain. Vertices for which `protect` holds (those on the boundary) are never
/// dropped, so a building touching the boundary keeps touching it.
pub(crate) fn clean_ring(
    ring: &[DVec2],
    min_len: f64,
    max_dev: f64,
    protect: &dyn Fn(DVec2) -> bool,
    removed: &mut usize,
) -> Option<Vec<DVec2>> {
    let mut pts: Vec<DVec2> = ring.iter().copied().filter(|p| p.is_finite()).collect();
    *removed += ring.len() - pts.len();
    if pts.len() > 1 && pts.first() == pts.last() {
        pts.pop();
    }
    let mut keep: Vec<bool> = pts.iter().map(|p| protect(*p)).collect();
    let limit = min_len * (1.0 + 1e-9);
    let mut changed = true;
    while changed && pts.len() >= 3 {
        changed = false;
        let n = pts.len();
        // Near-duplicates: drop the unprotected one of the pair.
        if let Some(i) = (0..n).find(|&i| pts[i].distance(pts[(i + 1) % n]) <= limit && !(keep[i] && keep[(i + 1) % n]))
        {
            let j = if keep[(i + 1) % n] { i } else { (i + 1) % n };
            pts.remove(j);
            keep.remove(j);
            *removed += 1;
            changed = true;
            continue;
        }
        // Nearly collinear (or a zero-width spike folding back on its neighbours' segment).
        if let Some(i) = (0..n).find(|&i| {
            let (a, b, c) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
            !keep[i] && segment_distance(b, a, c) <= max_dev
        }) {
            pts.remove(i);
            keep.remove(i);
            *removed += 1;
            changed = true;
        }
    }
    let area = signed_area(&pts);
    // A bow tie has a signed area near zero but is no sliver: judge by the absolute
    // (non-zero rule) area, which its lobes' areas bound from below.
    let lobes: f64 = (0..pts.len())
        .map(|i| {
            let n = pts.len();
            0.5 * (pts[(i + n - 1) % n] - pts[i]).perp_dot(pts[(i + 1) % n] - pts[i]).abs()
        })
        .sum();
    if pts.len() < 3 || (area.abs() < min_len * min_len && lobes < min_len * min_len) {
        return None;
    }
    if area < 0.0 {
        pts.reverse();
    }
    Some(pts)
}

/// Distance from `p` to the segment `a`–`b`.
#[must_use]
pub(crate) fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 { ((p - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    p.distance(a + ab * t)
}

/// The point of a closed ring nearest to `p`: a ring vertex when one lies within 1 µm.
#[must_use]
pub(super) fn onto_ring(ring: &[DVec2], p: DVec2) -> DVec2 {
    if let Some(v) = ring.iter().find(|v| v.distance(p) < 1e-6) {
        return *v;
    }
    let n = ring.len();
    let mut best = (f64::INFINITY, p);
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        let ab = b - a;
        let len2 = ab.length_squared();
        let t = if len2 > 0.0 { ((p - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
        // Axis-aligned edges keep their constant coordinate exactly.
        let mut q = a + ab * t;
        if ab.x == 0.0 {
            q.x = a.x;
        }
        if ab.y == 0.0 {
            q.y = a.y;
        }
        let d = q.distance(p);
        if d < best.0 {
            best = (d, q);
        }
    }
    best.1
}

/// Distance from `p` to a closed ring's edges.
#[must_use]
pub(crate) fn ring_distance(ring: &[DVec2], p: DVec2) -> f64 {
    let n = ring.len();
    (0..n).map(|i| segment_distance(p, ring[i], ring[(i + 1) % n])).fold(f64::INFINITY, f64::min)
}

pub(crate) fn line_string(ring: &[DVec2]) -> LineString {
    let mut coords: Vec<Coord> = ring.iter().map(|p| Coord { x: p.x, y: p.y }).collect();
    if let Some(first) = coords.first().copied() {
        coords.push(first);
    }
    LineString(coords)
}

pub(crate) fn to_polygon(ring: &[DVec2]) -> Polygon {
    Polygon::new(line_string(ring), vec![])
}

/// A geo ring as points, without the closing repeat.
pub(crate) fn from_line_string(ls: &LineString) -> Vec<DVec2> {
    let mut v: Vec<DVec2> = ls.coords().map(|c| DVec2::new(c.x, c.y)).collect();
    if v.len() > 1 && v.first() == v.last() {
        v.pop();
    }
    v
}

/// Area of the boundary minus the buildings, computed by geo's boolean operations.
#[must_use]
pub fn free_space(map: &CityMap) -> MultiPolygon {
    let buildings = MultiPolygon(map.buildings.iter().map(|b| to_polygon(b)).collect());
    to_polygon(&map.boundary).difference(&buildings)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clean_ring_merges_duplicates_and_collinear_vertices() {
        let ring = [
            DVec2::new(0.0, 0.0),
            DVec2::new(0.0, 0.0),
            DVec2::new(5.0, 0.01),
            DVec2::new(10.0, 0.0),
            DVec2::new(10.0, 10.0),
            DVec2::new(10.0, 10.03),
            DVec2::new(0.0, 10.0),
            DVec2::new(0.0, 0.0),
        ];
        let mut removed = 0;
        let out = clean_ring(&ring, 0.05, 0.025, &|_| false, &mut removed).unwrap();
        assert_eq!(out.len(), 4, "{out:?}");
        assert!(signed_area(&out) > 0.0);
        assert_eq!(removed, 3); // the duplicate, the collinear vertex and the near-duplicate; the closing vertex is no vertex
    }

    #[test]
    fn clean_ring_orients_ccw_and_drops_slivers() {
        let cw = [DVec2::new(0.0, 0.0), DVec2::new(0.0, 1.0), DVec2::new(1.0, 1.0), DVec2::new(1.0, 0.0)];
        let mut removed = 0;
        let out = clean_ring(&cw, 0.05, 0.025, &|_| false, &mut removed).unwrap();
        assert!(signed_area(&out) > 0.0);
        let sliver = [DVec2::new(0.0, 0.0), DVec2::new(10.0, 0.0), DVec2::new(5.0, 0.02)];
        assert!(clean_ring(&sliver, 0.05, 0.025, &|_| false, &mut removed).is_none());
    }

    #[test]
    fn protected_vertices_stay() {
        let ring = [DVec2::new(0.0, 0.0), DVec2::new(5.0, 0.0), DVec2::new(10.0, 0.0), DVec2::new(5.0, 5.0)];
        let mut removed = 0;
        let out = clean_ring(&ring, 0.05, 0.025, &|p| p == DVec2::new(5.0, 0.0), &mut removed).unwrap();
        assert_eq!(out.len(), 4);
    }
}
