//! The nearest façade to a point, for the partition's edge labels and the drawing's ground
//! kinds: a uniform grid over the map's boundary and buildings whose buckets list the
//! buildings whose bounding box overlaps them. A query looks at the buckets in square rings around the point's
//! bucket, nearest first, and stops once the next ring lies farther than the best distance
//! found, so it reads the few buildings around the point instead of all of them (a
//! 5,000-building town has 183,585 cells, each asking for its centre and every edge).
//!
//! Exact: it gives what the scan over every building gives — the same distance bit for bit
//! (the same `ring_distance` of the same ring) and, for [`BuildingIndex::nearest_ring`], the
//! same building on a tie (the scan's last, that is the highest index) — tested against that
//! scan.

use glam::DVec2;

use super::map::model::CityMap;
use super::map::ring::ring_distance;

/// Bucket side, metres, for maps of up to [`MAX_BUCKETS`] buckets: about a building's width.
const BUCKET: f64 = 16.0;
/// Most buckets of one index; a larger map gets larger buckets.
const MAX_BUCKETS: f64 = 1.0e6;

/// Buildings by bucket of a grid over a map (see the module doc).
pub(crate) struct BuildingIndex<'m> {
    map: &'m CityMap,
    /// Each building's bounding box (lowest, highest corner).
    boxes: Vec<(DVec2, DVec2)>,
    /// The grid's lowest corner, bucket side and size in buckets.
    origin: DVec2,
    side: f64,
    size: [usize; 2],
    /// Per bucket (row-major), the buildings whose box overlaps it, in index order.
    buckets: Vec<Vec<u32>>,
}

impl<'m> BuildingIndex<'m> {
    /// The index of `map`'s buildings, over its boundary and buildings.
    pub(crate) fn new(map: &'m CityMap) -> Self {
        let bounds = |ring: &[DVec2]| {
            ring.iter().fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
        };
        let boxes: Vec<(DVec2, DVec2)> = map.buildings.iter().map(|b| bounds(b)).collect();
        let (mut lo, mut hi) = bounds(&map.boundary);
        for (a, b) in &boxes {
            (lo, hi) = (lo.min(*a), hi.max(*b));
        }
        if !(lo.is_finite() && hi.is_finite()) {
            (lo, hi) = (DVec2::ZERO, DVec2::ZERO);
        }
        let extent = (hi - lo).max(DVec2::splat(1.0));
        let side = BUCKET.max((extent.x * extent.y / MAX_BUCKETS).sqrt());
        let size = [(extent.x / side).ceil() as usize + 1, (extent.y / side).ceil() as usize + 1];
        let mut buckets = vec![Vec::new(); size[0] * size[1]];
        let mut index = Self { map, boxes: Vec::new(), origin: lo, side, size, buckets: Vec::new() };
        for (k, (a, b)) in boxes.iter().enumerate() {
            let ([x0, y0], [x1, y1]) = (index.bucket_of(*a), index.bucket_of(*b));
            for y in y0..=y1 {
                for x in x0..=x1 {
                    buckets[y * size[0] + x].push(k as u32);
                }
            }
        }
        index.boxes = boxes;
        index.buckets = buckets;
        index
    }

    /// The bucket a point lies in (clamped to the grid).
    fn bucket_of(&self, p: DVec2) -> [usize; 2] {
        let q = ((p - self.origin) / self.side).floor();
        let clamp = |v: f64, n: usize| if v.is_nan() || v < 0.0 { 0 } else { (v as usize).min(n - 1) };
        [clamp(q.x, self.size[0]), clamp(q.y, self.size[1])]
    }

    /// Visits the buildings around `p`, nearest buckets first, while `within()` (the best
    /// distance found so far) may still be beaten: `visit(k, box distance)` for each building
    /// once, in no particular order within a ring.
    fn around(&self, p: DVec2, within: impl Fn() -> f64, mut visit: impl FnMut(usize, f64)) {
        let [cx, cy] = self.bucket_of(p);
        // A point outside the grid is this far from every bucket at least.
        let outside =
            (self.origin - p).max(p - (self.origin + self.side * DVec2::new(self.size[0] as f64, self.size[1] as f64)));
        let outside = outside.max(DVec2::ZERO).length();
        let mut seen: Vec<u32> = Vec::new();
        let rings = self.size[0].max(self.size[1]);
        for r in 0..=rings {
            // Every bucket of ring r lies at least (r − 1) buckets from p's.
            // (Less a nanometre, so that a rounding of the bucket index never skips a tie.)
            let near = (r as f64 - 1.0).max(0.0) * self.side;
            if near.max(outside) - 1e-9 > within() {
                break;
            }
            let (x0, x1) = (cx.saturating_sub(r), (cx + r).min(self.size[0] - 1));
            let (y0, y1) = (cy.saturating_sub(r), (cy + r).min(self.size[1] - 1));
            for y in y0..=y1 {
                for x in x0..=x1 {
                    // Only the ring's border: the inside was visited at smaller r.
                    if x.abs_diff(cx) != r && y.abs_diff(cy) != r {
                        continue;
                    }
                    for &k in &self.buckets[y * self.size[0] + x] {
                        if seen.contains(&k) {
                            continue;
                        }
                        seen.push(k);
                        let (lo, hi) = self.boxes[k as usize];
                        visit(k as usize, (lo - p).max(p - hi).max(DVec2::ZERO).length());
                    }
                }
            }
        }
    }

    /// Distance from `p` to the nearest building ring, at most `cap`.
    pub(crate) fn facade_distance(&self, p: DVec2, cap: f64) -> f64 {
        let best = std::cell::Cell::new(cap);
        self.around(
            p,
            || best.get(),
            |k, boxed| {
                if boxed < best.get() {
                    best.set(best.get().min(ring_distance(&self.map.buildings[k], p)));
                }
            },
        );
        best.get()
    }

    /// The ring nearest to `p`: a building's (its index) or, with `None`, the boundary (ties
    /// go to the building, of equally near buildings the highest index).
    pub(crate) fn nearest_ring(&self, p: DVec2) -> Option<usize> {
        let best = std::cell::Cell::new((ring_distance(&self.map.boundary, p), None::<usize>));
        self.around(
            p,
            || best.get().0,
            |k, boxed| {
                let (d_best, k_best) = best.get();
                if boxed > d_best {
                    return;
                }
                let d = ring_distance(&self.map.buildings[k], p);
                if d < d_best || (d == d_best && k_best.is_none_or(|b| k > b)) {
                    best.set((d, Some(k)));
                }
            },
        );
        best.get().1
    }
}

#[cfg(test)]
mod tests {
    use rand::rngs::ChaCha8Rng;
    use rand::{RngExt, SeedableRng};

    use super::*;
    use crate::world::city::{MapOptions, parse_map, synthetic_district};

    /// The scan over every building the index replaces (as the partition and the drawing
    /// made it): the oracle.
    fn scan_facade_distance(map: &CityMap, p: DVec2, cap: f64) -> f64 {
        map.buildings.iter().map(|b| ring_distance(b, p)).fold(cap, f64::min)
    }

    fn scan_nearest_ring(map: &CityMap, p: DVec2) -> Option<usize> {
        let mut best = ring_distance(&map.boundary, p);
        let mut label = None;
        for (k, b) in map.buildings.iter().enumerate() {
            let d = ring_distance(b, p);
            if d <= best {
                best = d;
                label = Some(k);
            }
        }
        label
    }

    #[test]
    fn the_index_answers_what_a_scan_of_every_building_answers() {
        let text = synthetic_district(120, 3);
        let map = parse_map(&text, "synthetic", None, &MapOptions::default()).expect("map");
        let index = BuildingIndex::new(&map);
        let (lo, hi) =
            index.boxes.iter().fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(l, h), (a, b)| (l.min(*a), h.max(*b)));
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut facades = 0;
        for _ in 0..4000 {
            // Points over the map and a margin beyond it.
            let p = DVec2::new(rng.random_range(lo.x - 60.0..hi.x + 60.0), rng.random_range(lo.y - 60.0..hi.y + 60.0));
            for cap in [3.0, 12.0, f64::INFINITY] {
                assert_eq!(
                    index.facade_distance(p, cap).to_bits(),
                    scan_facade_distance(&map, p, cap).to_bits(),
                    "{p}, cap {cap}"
                );
            }
            let label = index.nearest_ring(p);
            assert_eq!(label, scan_nearest_ring(&map, p), "{p}");
            facades += usize::from(label.is_some());
        }
        assert!(facades > 1000, "{facades} points nearest a façade: the test reaches buildings");
        // A tie between two buildings goes to the higher index, as the scan gives it: the
        // midpoint of the gap between two buildings of the same width.
        let twins = "{\"type\":\"FeatureCollection\",\"features\":[\
            {\"type\":\"Feature\",\"properties\":{},\"geometry\":{\"type\":\"Polygon\",\"coordinates\":[[[0,0],[10,0],[10,10],[0,10],[0,0]]]}},\
            {\"type\":\"Feature\",\"properties\":{},\"geometry\":{\"type\":\"Polygon\",\"coordinates\":[[[20,0],[30,0],[30,10],[20,10],[20,0]]]}}]}";
        let opts = MapOptions { metres: true, ..MapOptions::default() };
        let map = parse_map(twins, "twins", None, &opts).expect("twins");
        let index = BuildingIndex::new(&map);
        let mid = (map.buildings[0].iter().copied().fold(DVec2::NEG_INFINITY, DVec2::max).x
            + map.buildings[1].iter().copied().fold(DVec2::INFINITY, DVec2::min).x)
            / 2.0;
        let p = DVec2::new(mid, map.buildings[0].iter().map(|q| q.y).sum::<f64>() / 4.0);
        assert_eq!(index.nearest_ring(p), scan_nearest_ring(&map, p));
        assert_eq!(index.nearest_ring(p), Some(1));
    }
}
