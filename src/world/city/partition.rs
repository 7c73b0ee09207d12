//! Partitioning a [`CityMap`]'s free space into convex cells.
//!
//! 0. **Limits** (`limits`): the region, the vertices and, after merging, the cells are
//!    checked before the work they bound; no free space at all is an error.
//! 1. **Free space** = boundary minus buildings, by geo's boolean operations (robust; its
//!    area is [`Partition::free_area`], computed independently of the triangulation). Its
//!    rings lose only vertices closer than 1 mm to a neighbour or within 0.1 mm of the line
//!    through their neighbours (rounding debris of the boolean operations), and are welded
//!    where two of them come closer than 1 mm (a vertex joins the nearby vertex or edge), so
//!    that no needle triangle reaches the merge. The map has already welded near-touching
//!    buildings, so what is left to weld here is rounding (~10⁻⁷ m) and moves no area that
//!    matters.
//! 2. **Constrained Delaunay triangulation** (spade) of those rings, every ring edge a
//!    constraint; constraints that cross (they should not) are split at the crossing rather
//!    than rejected, then refined (Delaunay refinement, spade's `refine`: angles ≥ 20° but
//!    for triangles under 0.5 m², triangles ≤ 40 m²; without it a long street between two
//!    façades is one needle triangle, a patch walkers cannot cross within a few periods).
//!    Triangles are
//!    classified free or not by region: the constraint edges bound regions that are
//!    wholly free or wholly not; one point of each region is tested against the free
//!    space.
//! 3. **Hertel–Mehlhorn**: free triangles are merged across diagonals (non-constraint edges
//!    between two free triangles), longest diagonal first — except that diagonals of thin
//!    triangles go first, so slivers get the first chance to join a neighbour — whenever
//!    the union stays *clearly* convex: the turn at both ends of the removed diagonal must
//!    be at least 15° (a sine above 0.2588; a flatter vertex would keep every crossing of
//!    its edges metres away from it, `patch::corner_margin`; 10⁻³ where either cell is a
//!    sliver, whose only way to be walked is to join a neighbour) with a height above 0.1 mm — or
//!    run straight on between two wall edges at a vertex only the two cells hold (a point the
//!    refinement put on a wall: it goes, so a street is not cut at every such point) — and
//!    the merged polygon must pass
//!    [`ConvexPolygon::new`] after [`localize`] and stay at most [`MAX_CELL_DIAMETER`]
//!    across (a patch is a local piece of crowd, and local f32 coordinates stay small).
//!    A diagonal once kept can never be removed later (cells only grow, so angles at its
//!    ends, diameters and widths only grow), so one pass is maximal under the turn rule: no
//!    two adjacent output cells have a union that turns by enough at both ends within that
//!    diameter. (A wall point is dropped only if the two cells hold it alone when their
//!    diagonal comes up; it is not looked at again.)
//! 4. **Slivers**: a cell narrower than [`THIN_WIDTH`] (its minimum width, exact for convex
//!    polygons) is marked `thin`; the pattern layer gives such cells no walkers.
//! 5. **Edges** are labelled (in `cells`, the nearest façade by `nearest`'s grid): shared with another cell (mutual, identical endpoints: both are
//!    the same spade vertices), a building facade (the nearest ring to the edge's midpoint is
//!    that building) or the boundary.
//!
//! Invariants (tested, also by proptest): every cell passes `ConvexPolygon::new` after
//! `localize`, shared edges are mutual with identical f64 endpoints, and Σ cell areas = the
//! free area to a relative 1e-6.

use std::collections::VecDeque;
use std::panic::AssertUnwindSafe;
use std::time::Instant;

use geo::{Area, BoundingRect, Contains, Intersects, MultiPolygon, Polygon, Rect};
use glam::DVec2;
use spade::{AngleLimit, ConstrainedDelaunayTriangulation, Point2, RefinementParameters, Triangulation};

use super::cells::{Partition, PartitionStats, THIN_WIDTH, label, min_width};
use super::error::CityError;
use super::limits::{MAX_VERTICES, RegionLimits, check_cells, check_region, check_vertices};
use super::map::model::CityMap;
use super::map::ring::{clean_ring, free_space, from_line_string};
use super::map::weld::weld;
use crate::geom::{ConvexPolygon, localize};

/// Free-space ring cleaning: vertices closer than this (metres) are merged.
const RING_MIN_EDGE: f64 = 1e-3;
/// Free-space ring cleaning: vertices within this (metres) of their neighbours' segment are dropped.
const RING_MAX_DEV: f64 = 1e-4;
/// Free-space rings are welded where they come closer than this (metres).
const WELD: f64 = 1e-3;
/// Delaunay refinement (Ruppert/Chew, spade's `refine`) before merging: no free triangle
/// with an angle below this (degrees) unless it is smaller than `REFINE_MIN_AREA`, none
/// larger than `REFINE_MAX_AREA` (m²). Without it a long street between two façades is one
/// needle triangle, and a patch that walkers cannot cross within a few periods.
const REFINE_ANGLE: f64 = 20.0;
const REFINE_MAX_AREA: f64 = 40.0;
const REFINE_MIN_AREA: f64 = 0.5;
/// Cells are merged only up to this diameter (metres): a patch is a local piece of crowd,
/// and local f32 coordinates stay small.
pub const MAX_CELL_DIAMETER: f64 = 20.0;
/// A merge keeps a vertex only if the sine of its turn is above this (sin 15°): next to a
/// flatter vertex a crossing must keep `(r + 1 cm) / sin θ` from it (over 1 m), and the
/// edges of a street's cells were too short for their patterns (the district lost 6 % of its
/// shared edges to it).
pub const MIN_TURN_SINE: f64 = 0.258_819;
/// ... or above this when either cell is a sliver ([`THIN_WIDTH`]): a sliver carries nobody,
/// and joining a neighbour is its only way to be walked.
pub const MIN_SLIVER_TURN_SINE: f64 = 1e-3;
/// ... and the vertex lies at least this far (metres) from the line through its neighbours.
const MIN_TURN_HEIGHT: f64 = 1e-4;

/// A triangle of the triangulation: vertices CCW, neighbour across edge `i` (vertex `i` →
/// `i + 1`), and whether that edge is a constraint.
struct Tri {
    v: [usize; 3],
    nbr: [Option<usize>; 3],
    constraint: [bool; 3],
}

/// Partitions the free space of `map` into convex cells, within the limits of a built city
/// ([`RegionLimits::BUILT`]).
pub fn partition(map: &CityMap) -> Result<Partition, CityError> {
    partition_within(map, &RegionLimits::BUILT)
}

/// [`partition`] within `limits` (a streamed city's are wider: [`RegionLimits::STREAMED`]).
pub fn partition_within(map: &CityMap, limits: &RegionLimits) -> Result<Partition, CityError> {
    let mut stats = PartitionStats {
        buildings: map.buildings.len(),
        buildings_outside: map.stats.outside_dropped,
        ..PartitionStats::default()
    };
    // A hand-made map may hold anything: only finite rings reach the geometry.
    let finite = |r: &[DVec2]| r.len() >= 3 && r.iter().all(|p| p.is_finite() && p.abs().max_element() < 1e12);
    if !finite(&map.boundary) || !map.buildings.iter().all(|b| finite(b)) {
        return Err(CityError::InvalidMap(
            "it holds a ring with fewer than 3 vertices or a coordinate that is not finite (or beyond 10¹² m)".into(),
        ));
    }
    // read_map checked these; a hand-made map is checked here, before any geometry.
    check_region(&map.boundary, limits)?;
    check_vertices(map.boundary.len() + map.buildings.iter().map(Vec::len).sum::<usize>(), "the map")?;

    let t = Instant::now();
    let free = free_space(map);
    let free_area = free.unsigned_area();
    let mut rings = Vec::new();
    for p in &free.0 {
        for ls in std::iter::once(p.exterior()).chain(p.interiors()) {
            let ring = from_line_string(ls);
            if let Some(r) =
                clean_ring(&ring, RING_MIN_EDGE, RING_MAX_DEV, &|_| false, &mut stats.ring_vertices_cleaned)
            {
                rings.push(r);
            }
        }
    }
    // Nothing to triangulate: the buildings cover the boundary.
    if rings.is_empty() || free_area <= 0.0 {
        return Err(CityError::NoFreeSpace { free_area });
    }
    check_vertices(rings.iter().map(Vec::len).sum(), "the free space")?;
    stats.welded = weld(&mut rings, WELD);
    stats.rings = rings.len();
    stats.time_free_space = t.elapsed();

    let t = Instant::now();
    let (pos, tris) = triangulate(&rings, free_area, limits)?;
    stats.vertices = pos.len();
    stats.triangles = tris.len();
    stats.time_triangulate = t.elapsed();

    let t = Instant::now();
    let free_tri = classify(&pos, &tris, &free);
    stats.free_triangles = free_tri.iter().filter(|f| **f).count();
    stats.time_classify = t.elapsed();

    let t = Instant::now();
    let polys = merge(&pos, &tris, &free_tri, &mut stats);
    stats.time_merge = t.elapsed();
    // Before labelling (a search over the buildings per edge) and before any patch.
    check_cells(polys.len(), free_area, limits)?;

    let t = Instant::now();
    let cells = label(map, &pos, polys, &mut stats)?;
    stats.cells = cells.len();
    stats.thin_cells = cells.iter().filter(|c| c.thin).count();
    stats.time_label = t.elapsed();
    // Slivers only (or nothing): no walker fits anywhere, the city would be empty.
    if cells.iter().all(|c| c.thin) {
        return Err(CityError::NoFreeSpace { free_area });
    }
    Ok(Partition { cells, free_area, stats })
}

/// The constrained Delaunay triangulation of the rings (enclosing `free_area` m²), as plain
/// arrays. spade is guarded against panics: a panic inside it becomes a typed error.
fn triangulate(
    rings: &[Vec<DVec2>],
    free_area: f64,
    limits: &RegionLimits,
) -> Result<(Vec<DVec2>, Vec<Tri>), CityError> {
    let built = std::panic::catch_unwind(AssertUnwindSafe(|| {
        let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
        let mut handles = Vec::with_capacity(rings.len());
        for ring in rings {
            let mut hs = Vec::with_capacity(ring.len());
            for p in ring {
                hs.push(cdt.insert(Point2::new(p.x, p.y)).map_err(|e| CityError::Triangulation(format!("{e:?}")))?);
            }
            handles.push(hs);
        }
        for hs in &handles {
            for i in 0..hs.len() {
                let (a, b) = (hs[i], hs[(i + 1) % hs.len()]);
                if a != b {
                    cdt.add_constraint_and_split(a, b, |p| p);
                }
            }
        }
        // Room for the refinement: a few Steiner points per REFINE_MAX_AREA of free space
        // (spade's default, 10 × the input vertices, runs out on large open squares; an open
        // square takes ~1 vertex per 50 m², so 4 per 40 m² leaves room for streets). The free
        // area is inside the region's limit and the per-vertex share at most MAX_VERTICES: that
        // bounds the triangulation's memory whatever the input.
        let per_area = (4.0 * free_area.min(limits.max_area) / REFINE_MAX_AREA) as usize;
        let budget = (10 * cdt.num_vertices()).min(MAX_VERTICES) + per_area;
        let params = RefinementParameters::<f64>::new()
            .with_max_additional_vertices(budget)
            .exclude_outer_faces(true)
            .with_angle_limit(AngleLimit::from_deg(REFINE_ANGLE))
            .with_max_allowed_area(REFINE_MAX_AREA)
            .with_min_required_area(REFINE_MIN_AREA);
        cdt.refine(params);
        Ok::<_, CityError>(cdt)
    }));
    let cdt = match built {
        Ok(r) => r?,
        Err(_) => return Err(CityError::Triangulation("the triangulator panicked on this input".into())),
    };
    let pos: Vec<DVec2> = cdt.vertices().map(|v| DVec2::new(v.position().x, v.position().y)).collect();
    // Inner faces are numbered from 1 in spade (0 is the outer face): index by position.
    let mut index = vec![usize::MAX; cdt.num_all_faces()];
    for (k, f) in cdt.inner_faces().enumerate() {
        index[f.fix().index()] = k;
    }
    let tris = cdt
        .inner_faces()
        .map(|f| {
            let e = f.adjacent_edges();
            let v = e.map(|e| e.from().fix().index());
            let nbr = e.map(|e| e.rev().face().as_inner().map(|g| index[g.fix().index()]));
            let constraint = e.map(|e| cdt.is_constraint_edge(e.fix().as_undirected()));
            Tri { v, nbr, constraint }
        })
        .collect();
    Ok((pos, tris))
}

/// Free or not. Constraint edges cut the triangles into regions that are each wholly free
/// or wholly not; one point per region — the centroid of its fattest triangle, well inside
/// — is tested against the free space itself. (Parity of constraint crossings would be
/// cheaper but breaks where welding made two rings share an edge.)
fn classify(pos: &[DVec2], tris: &[Tri], free: &MultiPolygon) -> Vec<bool> {
    let index = RingIndex::new(free);
    let mut region = vec![usize::MAX; tris.len()];
    let mut verdict = Vec::new();
    for start in 0..tris.len() {
        if region[start] != usize::MAX {
            continue;
        }
        let id = verdict.len();
        region[start] = id;
        let mut queue = VecDeque::from([start]);
        let mut fattest = (f64::NEG_INFINITY, start);
        while let Some(k) = queue.pop_front() {
            let [a, b, c] = tris[k].v.map(|i| pos[i]);
            let longest = a.distance(b).max(b.distance(c)).max(c.distance(a));
            let fatness = if longest > 0.0 { (b - a).perp_dot(c - a) / (longest * longest) } else { 0.0 };
            if fatness > fattest.0 {
                fattest = (fatness, k);
            }
            for i in 0..3 {
                if let Some(g) = tris[k].nbr[i]
                    && !tris[k].constraint[i]
                    && region[g] == usize::MAX
                {
                    region[g] = id;
                    queue.push_back(g);
                }
            }
        }
        let [a, b, c] = tris[fattest.1].v.map(|i| pos[i]);
        let m = (a + b + c) / 3.0;
        verdict.push(index.contains(m));
    }
    region.into_iter().map(|r| verdict[r]).collect()
}

/// Point-in-free-space by a grid over the rings' bounding boxes: `MultiPolygon::contains`
/// tests every hole (building) of the free space, so one test per region (a building is
/// one) made classification quadratic in the buildings — 25 s for 73 000 buildings.
/// Same answer as `free.contains(point)`: strictly inside an exterior, outside (not on)
/// every hole of that polygon.
struct RingIndex {
    /// (polygon, is a hole, the ring as a hole-less polygon)
    rings: Vec<(usize, bool, Polygon)>,
    lo: DVec2,
    size: f64,
    dims: (usize, usize),
    cells: Vec<Vec<usize>>,
}

impl RingIndex {
    fn new(free: &MultiPolygon) -> Self {
        let mut rings = Vec::new();
        for (k, p) in free.0.iter().enumerate() {
            rings.push((k, false, Polygon::new(p.exterior().clone(), vec![])));
            rings.extend(p.interiors().iter().map(|h| (k, true, Polygon::new(h.clone(), vec![]))));
        }
        let boxes: Vec<Option<Rect>> = rings.iter().map(|(_, _, r)| r.bounding_rect()).collect();
        let (mut lo, mut hi) = (DVec2::INFINITY, DVec2::NEG_INFINITY);
        for b in boxes.iter().flatten() {
            lo = lo.min(DVec2::new(b.min().x, b.min().y));
            hi = hi.max(DVec2::new(b.max().x, b.max().y));
        }
        let extent = (hi - lo).max(DVec2::splat(1e-9));
        // About one ring per cell; at most ~4 cells per ring (and a finite grid whatever
        // the extent).
        let n = rings.len().max(1) as f64;
        let size = (extent.x * extent.y / n).sqrt().max(extent.max_element() / (2.0 * n.sqrt()).ceil()).max(1e-9);
        let dims = (((extent.x / size).ceil() as usize).max(1), ((extent.y / size).ceil() as usize).max(1));
        let mut index = Self { rings, lo, size, dims, cells: vec![Vec::new(); dims.0 * dims.1] };
        for (r, b) in boxes.iter().enumerate() {
            let Some(b) = b else { continue };
            let (x0, y0) = index.cell(DVec2::new(b.min().x, b.min().y));
            let (x1, y1) = index.cell(DVec2::new(b.max().x, b.max().y));
            for x in x0..=x1 {
                for y in y0..=y1 {
                    index.cells[y * dims.0 + x].push(r);
                }
            }
        }
        index
    }

    /// The grid cell of `p`, clamped into the grid.
    fn cell(&self, p: DVec2) -> (usize, usize) {
        let c = ((p - self.lo) / self.size).floor();
        let clamp = |v: f64, n: usize| if v.is_finite() && v > 0.0 { (v as usize).min(n - 1) } else { 0 };
        (clamp(c.x, self.dims.0), clamp(c.y, self.dims.1))
    }

    fn contains(&self, p: DVec2) -> bool {
        let point = geo::Point::new(p.x, p.y);
        let (x, y) = self.cell(p);
        let near = &self.cells[y * self.dims.0 + x];
        near.iter().any(|&r| {
            let (k, hole, ring) = &self.rings[r];
            !hole
                && ring.contains(&point)
                && !near.iter().any(|&h| {
                    let (kh, is_hole, hole_ring) = &self.rings[h];
                    *is_hole && kh == k && hole_ring.intersects(&point)
                })
        })
    }
}

/// Hertel–Mehlhorn merging of the free triangles; returns the cells as vertex-index cycles.
fn merge(pos: &[DVec2], tris: &[Tri], free: &[bool], stats: &mut PartitionStats) -> Vec<Vec<usize>> {
    let mut cells: Vec<Option<Vec<usize>>> = tris.iter().zip(free).map(|(t, f)| f.then(|| t.v.to_vec())).collect();
    let thin_tri: Vec<bool> =
        cells.iter().map(|c| c.as_ref().is_some_and(|c| min_width(pos, c) < THIN_WIDTH)).collect();
    stats.thin_triangles = thin_tri.iter().filter(|t| **t).count();
    let mut parent: Vec<usize> = (0..tris.len()).collect();

    let mut diagonals = Vec::new();
    for (k, t) in tris.iter().enumerate() {
        for i in 0..3 {
            if let Some(g) = t.nbr[i]
                && g > k
                && free[k]
                && free[g]
                && !t.constraint[i]
            {
                let (u, v) = (t.v[i], t.v[(i + 1) % 3]);
                let thin = thin_tri[k] || thin_tri[g];
                diagonals.push((thin, pos[u].distance(pos[v]), u.min(v), u.max(v), u, v, k, g));
            }
        }
    }
    // Thin first, then longest first; vertex indices break ties, so the order is total.
    diagonals.sort_by(|a, b| b.0.cmp(&a.0).then(b.1.total_cmp(&a.1)).then(a.2.cmp(&b.2)).then(a.3.cmp(&b.3)));
    // Wall edges (constraints: façades and the boundary), as vertex pairs, and the free
    // triangles at each vertex.
    let pair = |p: usize, q: usize| (p.min(q), p.max(q));
    let mut walls: std::collections::HashSet<(usize, usize)> = std::collections::HashSet::new();
    let mut fan: Vec<Vec<usize>> = vec![Vec::new(); pos.len()];
    for (k, t) in tris.iter().enumerate().filter(|(k, _)| free[*k]) {
        for i in 0..3 {
            fan[t.v[i]].push(k);
            if t.constraint[i] {
                walls.insert(pair(t.v[i], t.v[(i + 1) % 3]));
            }
        }
    }

    for &(_, _, _, _, u, v, k, g) in &diagonals {
        let (ca, cb) = (find(&mut parent, k), find(&mut parent, g));
        if ca == cb {
            continue;
        }
        // A vertex the two cells alone hold (every free triangle at it is theirs): if the
        // union runs straight on there between two wall edges, the vertex can go.
        let mut alone = |w: usize| fan[w].iter().all(|&t| matches!(find(&mut parent, t), r if r == ca || r == cb));
        let alone = [alone(u), alone(v)];
        let (Some(a), Some(b)) = (&cells[ca], &cells[cb]) else { continue };
        let droppable = |w: usize, p: usize, q: usize| {
            let side = if w == u { alone[0] } else { alone[1] };
            side && walls.contains(&pair(p, w)) && walls.contains(&pair(w, q))
        };
        if let Some((m, dropped)) = merged(pos, a, b, u, v, &droppable) {
            for (p, q) in dropped {
                walls.insert(pair(p, q));
            }
            cells[ca] = Some(m);
            cells[cb] = None;
            parent[cb] = ca;
        }
    }
    cells.into_iter().flatten().collect()
}

fn find(parent: &mut [usize], mut k: usize) -> usize {
    while parent[k] != k {
        parent[k] = parent[parent[k]];
        k = parent[k];
    }
    k
}

/// A merge's result: the union's vertices, and the wall edges (p, q) it made by dropping a
/// vertex between two collinear wall edges.
type Merged = (Vec<usize>, Vec<(usize, usize)>);

/// The union of cells `a` (holding edge u → v) and `b` (holding v → u), if clearly convex —
/// or if it runs straight on at u or v between two wall edges where `droppable(w, p, q)`
/// says the vertex w (between p and q) may go: then it goes, and p → q is one wall edge.
/// Without that, a street's walls split at every point the refinement put on them would cut
/// the street into cells one wall piece long.
fn merged(
    pos: &[DVec2],
    a: &[usize],
    b: &[usize],
    u: usize,
    v: usize,
    droppable: &dyn Fn(usize, usize, usize) -> bool,
) -> Option<Merged> {
    let (na, nb) = (a.len(), b.len());
    let ia = (0..na).find(|&i| a[i] == u && a[(i + 1) % na] == v)?;
    let ib = (0..nb).find(|&i| b[i] == v && b[(i + 1) % nb] == u)?;
    // At u: from a's vertex before u to b's vertex after u. At v: from b's before v to a's after v.
    let ends = [(a[(ia + na - 1) % na], u, b[(ib + 2) % nb]), (b[(ib + nb - 1) % nb], v, a[(ia + 2) % na])];
    let sliver = min_width(pos, a) < THIN_WIDTH || min_width(pos, b) < THIN_WIDTH;
    let min_sine = if sliver { MIN_SLIVER_TURN_SINE } else { MIN_TURN_SINE };
    let mut drop = Vec::new();
    for (p, w, q) in ends {
        if clearly_convex(pos[p], pos[w], pos[q], min_sine) {
            continue;
        }
        if straight_on(pos[p], pos[w], pos[q]) && droppable(w, p, q) {
            drop.push((p, w, q));
            continue;
        }
        return None;
    }
    let mut m = Vec::with_capacity(na + nb - 2);
    m.extend((1..=na).map(|k| a[(ia + k) % na])); // v, ..., u
    m.extend((2..nb).map(|k| b[(ib + k) % nb])); // after u, ..., before v
    m.retain(|w| !drop.iter().any(|d| d.1 == *w));
    if m.len() < 3 {
        return None;
    }
    let world: Vec<DVec2> = m.iter().map(|&i| pos[i]).collect();
    let small = world.iter().all(|p| world.iter().all(|q| p.distance(*q) <= MAX_CELL_DIAMETER));
    (small && valid_f32(&world)).then(|| (m, drop.into_iter().map(|(p, _, q)| (p, q)).collect()))
}

/// a → b → c goes straight on: b lies on the segment a–c (to 10⁻⁹ of the lengths).
fn straight_on(a: DVec2, b: DVec2, c: DVec2) -> bool {
    let (e1, e2) = (b - a, c - b);
    e1.perp_dot(e2).abs() <= 1e-9 * e1.length() * e2.length() && e1.dot(e2) > 0.0
}

/// The turn a → b → c is counter-clockwise with a sine above `min_sine` and by a height that
/// survives rounding.
fn clearly_convex(a: DVec2, b: DVec2, c: DVec2, min_sine: f64) -> bool {
    let (e1, e2) = (b - a, c - b);
    let cross = e1.perp_dot(e2);
    cross > min_sine * e1.length() * e2.length() && cross > MIN_TURN_HEIGHT * (c - a).length()
}

fn valid_f32(world: &[DVec2]) -> bool {
    let (_, local) = localize(world);
    ConvexPolygon::new(local).is_ok()
}

#[cfg(test)]
mod tests {
    use super::super::cells::{Cell, CellEdge};
    use super::*;
    use crate::geom::signed_area;

    fn square(x0: f64, y0: f64, s: f64) -> Vec<DVec2> {
        vec![DVec2::new(x0, y0), DVec2::new(x0 + s, y0), DVec2::new(x0 + s, y0 + s), DVec2::new(x0, y0 + s)]
    }

    fn map(buildings: Vec<Vec<DVec2>>, boundary: Vec<DVec2>) -> CityMap {
        CityMap { buildings, boundary, origin_lonlat: None, details: vec![], stats: Default::default() }
    }

    #[test]
    fn small_empty_square_is_one_cell() {
        // Below the refinement's area limit nothing is split.
        let p = partition(&map(vec![], square(0.0, 0.0, 6.0))).unwrap();
        assert_eq!(p.cells.len(), 1);
        assert_eq!(p.cells[0].vertices.len(), 4);
        assert!(p.cells[0].edges.iter().all(|e| *e == CellEdge::Boundary));
        assert!((p.free_area - 36.0).abs() < 1e-9);
        assert!(!p.cells[0].thin);
    }

    #[test]
    fn large_empty_square_is_refined_into_bounded_cells() {
        let p = partition(&map(vec![], square(0.0, 0.0, 60.0))).unwrap();
        assert!(p.cells.len() > 4, "{}", p.cells.len());
        let sum: f64 = p.cells.iter().map(|c| signed_area(&c.vertices)).sum();
        assert!((sum - 3600.0).abs() < 1e-6, "{sum}");
        for c in &p.cells {
            let d = c.vertices.iter().flat_map(|a| c.vertices.iter().map(move |b| a.distance(*b))).fold(0.0, f64::max);
            assert!(d <= MAX_CELL_DIAMETER + 1e-9, "a cell {d} m across");
        }
    }

    #[test]
    fn square_hole_gives_facades_and_mutual_shared_edges() {
        let p = partition(&map(vec![square(4.0, 4.0, 2.0)], square(0.0, 0.0, 10.0))).unwrap();
        assert!((p.free_area - 96.0).abs() < 1e-9);
        let sum: f64 = p.cells.iter().map(|c| signed_area(&c.vertices)).sum();
        assert!((sum - 96.0).abs() < 1e-9, "{sum}");
        let facades =
            p.cells.iter().flat_map(|c| &c.edges).filter(|e| matches!(e, CellEdge::Facade { building: 0 })).count();
        assert_eq!(facades, 4);
        for (c, cell) in p.cells.iter().enumerate() {
            for (i, e) in cell.edges.iter().enumerate() {
                if let CellEdge::Shared { cell: d, edge: j } = *e {
                    assert_eq!(p.cells[d].edges[j], CellEdge::Shared { cell: c, edge: i });
                }
            }
        }
    }

    #[test]
    fn a_hand_made_map_with_nan_is_an_error() {
        let bad = map(vec![vec![DVec2::new(f64::NAN, 0.0), DVec2::X, DVec2::Y]], square(0.0, 0.0, 10.0));
        assert!(matches!(partition(&bad), Err(CityError::InvalidMap(_))));
        assert!(matches!(partition(&map(vec![], vec![DVec2::ZERO, DVec2::X])), Err(CityError::InvalidMap(_))));
    }

    #[test]
    fn clearly_convex_rejects_straight_flat_and_reflex_turns() {
        let (a, b) = (DVec2::new(0.0, 0.0), DVec2::new(10.0, 0.0));
        // 16.7° turns; 5.7° (flatter than 15°) does not.
        assert!(clearly_convex(a, b, DVec2::new(20.0, 3.0), MIN_TURN_SINE));
        assert!(!clearly_convex(a, b, DVec2::new(20.0, 1.0), MIN_TURN_SINE));
        assert!(clearly_convex(a, b, DVec2::new(20.0, 1.0), MIN_SLIVER_TURN_SINE));
        for sine in [MIN_TURN_SINE, MIN_SLIVER_TURN_SINE] {
            assert!(!clearly_convex(a, b, DVec2::new(20.0, 0.0), sine));
            assert!(!clearly_convex(a, b, DVec2::new(20.0, 1e-5), sine));
            assert!(!clearly_convex(a, b, DVec2::new(20.0, -1.0), sine));
        }
        assert!(straight_on(a, b, DVec2::new(20.0, 0.0)));
        assert!(!straight_on(a, b, DVec2::new(20.0, 1e-3)));
        assert!(!straight_on(a, b, DVec2::new(5.0, 0.0)));
    }

    /// A 2 m alley between two 40 m buildings: the refinement puts points on its walls, and a
    /// cell may drop a point where its wall runs straight on, so the alley is cut into cells
    /// as long as the diameter allows, not into 2 m squares (by hand: its 40 m need at least
    /// two cells, none shorter than 5 m along it), and no cell vertex is flatter than 15°
    /// unless it holds no shared edge.
    #[test]
    fn an_alley_is_not_cut_at_every_point_on_its_walls() {
        let walls = vec![
            vec![DVec2::new(0.0, 0.0), DVec2::new(40.0, 0.0), DVec2::new(40.0, 10.0), DVec2::new(0.0, 10.0)],
            vec![DVec2::new(0.0, 12.0), DVec2::new(40.0, 12.0), DVec2::new(40.0, 22.0), DVec2::new(0.0, 22.0)],
        ];
        let p = partition(&map(
            walls,
            vec![DVec2::new(0.0, 0.0), DVec2::new(40.0, 0.0), DVec2::new(40.0, 22.0), DVec2::new(0.0, 22.0)],
        ))
        .unwrap();
        let alley: Vec<&Cell> =
            p.cells.iter().filter(|c| c.vertices.iter().all(|v| (10.0..=12.0).contains(&v.y))).collect();
        let area: f64 = alley.iter().map(|c| signed_area(&c.vertices)).sum();
        assert!((area - 80.0).abs() < 1e-6, "the alley's cells cover {area} m², not 80");
        for c in &alley {
            let (lo, hi) =
                c.vertices.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v.x), h.max(v.x)));
            assert!(hi - lo >= 5.0, "an alley cell {:.2} m long: {:?}", hi - lo, c.vertices);
        }
        assert!(alley.len() >= 2 && alley.len() <= 8, "{} alley cells", alley.len());
        for c in &p.cells {
            let n = c.vertices.len();
            for k in 0..n {
                let (a, b, d) = (c.vertices[(k + n - 1) % n], c.vertices[k], c.vertices[(k + 1) % n]);
                let sine = (b - a).perp_dot(d - b) / ((b - a).length() * (d - b).length());
                let shared = matches!(c.edges[(k + n - 1) % n], CellEdge::Shared { .. })
                    || matches!(c.edges[k], CellEdge::Shared { .. });
                assert!(
                    !shared || sine > 0.2588,
                    "a {:.1}° turn at {b} next to a shared edge",
                    sine.asin().to_degrees()
                );
            }
        }
    }

    #[test]
    fn a_corner_a_hair_from_another_building_is_welded() {
        // Building 1's corner lies 0.5 mm below building 0's bottom edge: without the weld
        // the triangulation would hold a 0.5 mm needle.
        let b0 = square(0.0, 10.0, 10.0);
        let b1 = vec![DVec2::new(5.0, 9.9995), DVec2::new(2.0, 5.0), DVec2::new(8.0, 5.0)];
        let p = partition(&map(vec![b0, b1], square(-10.0, -10.0, 40.0))).unwrap();
        assert!(p.stats.welded >= 1);
        let sum: f64 = p.cells.iter().map(|c| signed_area(&c.vertices)).sum();
        // The weld bends building 0's bottom edge down to the corner: the cells lose exactly
        // that sliver, 10 m × 0.5 mm / 2 (up to the boolean operations' rounding of free_area).
        assert!((p.free_area - sum - 2.5e-3).abs() < 1e-6, "{sum} vs {}", p.free_area);
        for c in &p.cells {
            assert!(ConvexPolygon::new(localize(&c.vertices).1).is_ok());
        }
    }

    #[test]
    fn min_width_of_a_rectangle_is_its_short_side() {
        let pos = vec![DVec2::new(0.0, 0.0), DVec2::new(10.0, 0.0), DVec2::new(10.0, 0.4), DVec2::new(0.0, 0.4)];
        assert!((min_width(&pos, &[0, 1, 2, 3]) - 0.4).abs() < 1e-12);
    }
}
