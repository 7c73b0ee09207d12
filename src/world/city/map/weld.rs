//! Welding rings where they (nearly) touch, so the triangulation sees no needle.

use std::collections::HashMap;

use glam::DVec2;

use super::ring::segment_distance;
use crate::geom::signed_area;

/// Welds rings where they (nearly) touch, so that the triangulation never
/// sees two vertices, or a vertex and an edge, closer than `tol` (they would make needle
/// triangles no f32 cell can hold): vertices closer than `tol` become one (the first one
/// met), and a vertex closer than `tol` to another ring's edge (or a non-adjacent edge of
/// its own) is inserted into that edge. Moves nothing farther than `tol`. Returns how many
/// vertices moved or were inserted.
pub(crate) fn weld(rings: &mut Vec<Vec<DVec2>>, tol: f64) -> usize {
    let mut count = 0;
    // Vertices: snap to the first representative within tol (a grid of tol-sized cells).
    let key = |p: DVec2, size: f64| ((p.x / size).floor() as i64, (p.y / size).floor() as i64);
    let mut reps: HashMap<(i64, i64), Vec<DVec2>> = HashMap::new();
    for ring in rings.iter_mut() {
        for p in ring.iter_mut() {
            let (kx, ky) = key(*p, tol);
            let near = (-1..=1)
                .flat_map(|dx| (-1..=1).map(move |dy| (kx + dx, ky + dy)))
                .filter_map(|k| reps.get(&k))
                .flatten()
                .copied()
                .filter(|q| q.distance(*p) < tol)
                .min_by(|a, b| a.distance(*p).total_cmp(&b.distance(*p)));
            match near {
                Some(q) => {
                    if q != *p {
                        *p = q;
                        count += 1;
                    }
                }
                None => reps.entry((kx, ky)).or_default().push(*p),
            }
        }
    }
    // Vertices near edges: insert them there. A few rounds: an insertion makes new edges.
    const CELL: f64 = 8.0;
    for _ in 0..3 {
        let mut grid: HashMap<(i64, i64), Vec<(usize, usize)>> = HashMap::new();
        for (r, ring) in rings.iter().enumerate() {
            let n = ring.len();
            for i in 0..n {
                let (a, b) = (ring[i], ring[(i + 1) % n]);
                for k in cells_along(a, b, tol, CELL) {
                    grid.entry(k).or_default().push((r, i));
                }
            }
        }
        let mut inserts: Vec<(usize, usize, f64, DVec2)> = Vec::new();
        for ring in rings.iter() {
            for &v in ring {
                let Some(edges) = grid.get(&key(v, CELL)) else { continue };
                for &(r, i) in edges {
                    let n = rings[r].len();
                    let (a, b) = (rings[r][i], rings[r][(i + 1) % n]);
                    if a.distance(v) < tol || b.distance(v) < tol || segment_distance(v, a, b) >= tol {
                        continue;
                    }
                    let ab = b - a;
                    let t = (v - a).dot(ab) / ab.length_squared().max(f64::MIN_POSITIVE);
                    inserts.push((r, i, t, v));
                }
            }
        }
        if inserts.is_empty() {
            break;
        }
        inserts.sort_by(|x, y| x.0.cmp(&y.0).then(y.1.cmp(&x.1)).then(x.2.total_cmp(&y.2)));
        inserts.dedup_by(|x, y| x.0 == y.0 && x.1 == y.1 && x.3 == y.3);
        count += inserts.len();
        // Edges in decreasing index order, so earlier indices stay valid; along an edge by t.
        let mut k = 0;
        while k < inserts.len() {
            let (r, i) = (inserts[k].0, inserts[k].1);
            let mut j = k;
            while j < inserts.len() && inserts[j].0 == r && inserts[j].1 == i {
                j += 1;
            }
            let points: Vec<DVec2> = inserts[k..j].iter().map(|x| x.3).collect();
            rings[r].splice(i + 1..i + 1, points);
            k = j;
        }
    }
    // Welding can leave repeats and zero-width spikes (a → b → a): drop them.
    for ring in rings.iter_mut() {
        let mut changed = true;
        while changed && ring.len() >= 3 {
            changed = false;
            let n = ring.len();
            if let Some(i) = (0..n).find(|&i| ring[i] == ring[(i + 1) % n]) {
                ring.remove(i);
                changed = true;
            } else if let Some(i) = (0..n).find(|&i| ring[(i + n - 1) % n] == ring[(i + 1) % n]) {
                // Remove the spike tip and one copy of its base.
                let j = (i + 1) % n;
                let (first, second) = if i > j { (i, j) } else { (j, i) };
                ring.remove(first);
                ring.remove(second);
                changed = true;
            }
        }
    }
    rings.retain(|r| r.len() >= 3 && signed_area(r).abs() > 0.0);
    count
}

/// The `size` grid cells within `tol` of the segment `a`–`b`: per column, only the rows the
/// segment crosses there. As many cells as the segment is long (not its bounding box: a
/// long diagonal edge would fill a square of cells).
fn cells_along(a: DVec2, b: DVec2, tol: f64, size: f64) -> Vec<(i64, i64)> {
    let key = |v: f64| (v / size).floor() as i64;
    let (x0, x1) = (key(a.x.min(b.x) - tol), key(a.x.max(b.x) + tol));
    let d = b - a;
    let mut out = Vec::new();
    for x in x0..=x1 {
        // The part of the segment over this column (widened by tol), as a range of t.
        let (lo, hi) = (x as f64 * size - tol, (x + 1) as f64 * size + tol);
        let (t0, t1) = if d.x == 0.0 {
            (0.0, 1.0)
        } else {
            let (u, v) = ((lo - a.x) / d.x, (hi - a.x) / d.x);
            (u.min(v).clamp(0.0, 1.0), u.max(v).clamp(0.0, 1.0))
        };
        let (y0, y1) = (a.y + d.y * t0, a.y + d.y * t1);
        for y in key(y0.min(y1) - tol)..=key(y0.max(y1) + tol) {
            out.push((x, y));
        }
    }
    out
}
