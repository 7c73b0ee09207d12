//! What a partition is — its cells ([`Cell`]), what lies across each cell edge ([`CellEdge`]:
//! another cell, a building's façade, the map's boundary) and what partitioning did — and the
//! last stage that makes them: each merged polygon checked to be a usable convex,
//! counter-clockwise cell, its width measured, its edges labelled.

use std::time::Duration;

use glam::DVec2;
use rustc_hash::FxHashMap;

use super::error::CityError;
use super::map::model::CityMap;
use super::nearest::BuildingIndex;
use crate::geom::signed_area;
use crate::geom::{ConvexPolygon, localize};

/// Cells narrower than this (metres, a walker's width) are `thin`.
pub const THIN_WIDTH: f64 = 0.6;
/// The free space as convex cells.
#[derive(Clone, Debug, PartialEq)]
pub struct Partition {
    /// The cells, indexed by [`CellEdge::Shared`]'s `cell`; their areas sum to `free_area` (to 10⁻⁶).
    pub cells: Vec<Cell>,
    /// Area (m²) of boundary minus buildings, by geo, independent of the triangulation.
    pub free_area: f64,
    /// What partitioning did, and how long each stage took.
    pub stats: PartitionStats,
}

/// One convex cell of free space.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// Counter-clockwise, strictly convex, world metres.
    pub vertices: Vec<DVec2>,
    /// `edges[i]` is the edge `vertices[i] → vertices[i + 1]`.
    pub edges: Vec<CellEdge>,
    /// Minimum width (metres): the smallest distance between two parallel lines enclosing it.
    pub width: f64,
    /// Narrower than [`THIN_WIDTH`]: no walker fits through.
    pub thin: bool,
}

/// What lies across a cell edge.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum CellEdge {
    /// Another cell, whose edge `edge` is this edge reversed.
    Shared {
        /// Index of the other cell in [`Partition::cells`].
        cell: usize,
        /// Index of the edge in that cell's `edges`.
        edge: usize,
    },
    /// A facade of `CityMap::buildings[building]`.
    Facade {
        /// Index of the building in `CityMap::buildings`.
        building: usize,
    },
    /// The map's boundary.
    Boundary,
}

/// What partitioning did, and how long each stage took.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PartitionStats {
    /// Rings of the free space (outer rings and holes).
    pub rings: usize,
    /// Free-space ring vertices dropped as rounding debris.
    pub ring_vertices_cleaned: usize,
    /// Vertices moved onto a nearby vertex or inserted into a nearby edge (see `weld`).
    pub welded: usize,
    /// Vertices of the triangulation (constraint splits included).
    pub vertices: usize,
    /// Triangles of the triangulation (inside the convex hull).
    pub triangles: usize,
    /// Free triangles: the cells before merging.
    pub free_triangles: usize,
    /// Cells after merging.
    pub cells: usize,
    /// Thin triangles before merging, thin cells after.
    pub thin_triangles: usize,
    /// Cells narrower than [`THIN_WIDTH`] after merging.
    pub thin_cells: usize,
    /// Buildings of the map, and buildings its reading dropped as outside the boundary
    /// (`MapStats::outside_dropped`): a city with none of the first but some of the second
    /// is refused by `build_city`.
    pub buildings: usize,
    /// Buildings dropped while reading as entirely outside the boundary.
    pub buildings_outside: usize,
    /// Shortest cell edge (metres).
    pub min_edge: f64,
    /// Time computing, cleaning and welding the free space (boundary minus buildings).
    pub time_free_space: Duration,
    /// Time in the constrained Delaunay triangulation and its refinement.
    pub time_triangulate: Duration,
    /// Time classifying triangles as free or not.
    pub time_classify: Duration,
    /// Time merging free triangles into convex cells (Hertel–Mehlhorn).
    pub time_merge: Duration,
    /// Time labelling cell edges (shared, facade, boundary).
    pub time_label: Duration,
}

/// Minimum width of a convex polygon: over its edges, the largest distance of a vertex from
/// the edge's line (the minimum is attained with one side flush to an edge).
#[must_use]
pub fn min_width(pos: &[DVec2], cell: &[usize]) -> f64 {
    let n = cell.len();
    (0..n)
        .map(|i| {
            let (a, b) = (pos[cell[i]], pos[cell[(i + 1) % n]]);
            let len = a.distance(b);
            if len <= 0.0 {
                return 0.0;
            }
            cell.iter().map(|&k| (b - a).perp_dot(pos[k] - a) / len).fold(0.0, f64::max)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Builds the output cells: validation, edge labels, widths.
pub(super) fn label(
    map: &CityMap,
    pos: &[DVec2],
    polys: Vec<Vec<usize>>,
    stats: &mut PartitionStats,
) -> Result<Vec<Cell>, CityError> {
    // Looked up only, never iterated: a hash map's order cannot reach the output.
    let mut edge_of: FxHashMap<(usize, usize), (usize, usize)> = FxHashMap::default();
    for (c, p) in polys.iter().enumerate() {
        for i in 0..p.len() {
            edge_of.insert((p[i], p[(i + 1) % p.len()]), (c, i));
        }
    }
    let index = BuildingIndex::new(map);
    stats.min_edge = f64::INFINITY;
    let mut cells = Vec::with_capacity(polys.len());
    for p in &polys {
        let vertices: Vec<DVec2> = p.iter().map(|&i| pos[i]).collect();
        let (_, local) = localize(&vertices);
        if let Err(e) = ConvexPolygon::new(local) {
            let c = vertices.iter().copied().sum::<DVec2>() / vertices.len().max(1) as f64;
            return Err(CityError::Degenerate {
                x: c.x,
                y: c.y,
                message: format!("a free-space cell is not usable: {e}"),
            });
        }
        if signed_area(&vertices) <= 0.0 {
            let c = vertices[0];
            return Err(CityError::Degenerate { x: c.x, y: c.y, message: "a cell is not counter-clockwise".into() });
        }
        let n = p.len();
        let mut edges = Vec::with_capacity(n);
        for i in 0..n {
            let (a, b) = (p[i], p[(i + 1) % n]);
            stats.min_edge = stats.min_edge.min(pos[a].distance(pos[b]));
            let e = match edge_of.get(&(b, a)) {
                Some(&(cell, edge)) => CellEdge::Shared { cell, edge },
                None => index
                    .nearest_ring((pos[a] + pos[b]) * 0.5)
                    .map_or(CellEdge::Boundary, |building| CellEdge::Facade { building }),
            };
            edges.push(e);
        }
        let width = min_width(pos, p);
        cells.push(Cell { vertices, edges, width, thin: width < THIN_WIDTH });
    }
    Ok(cells)
}
