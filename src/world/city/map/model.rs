//! What map reading takes and gives: its options, its counts and the cleaned map.

use glam::DVec2;

use crate::world::city::error::CityError;

/// How a map file is read.
#[derive(Clone, Debug, PartialEq)]
pub struct MapOptions {
    /// Input coordinates are already projected in metres; otherwise WGS84 lon/lat.
    pub metres: bool,
    /// Margin (metres) around the buildings' bounding box when no boundary is given.
    pub margin: f64,
    /// Snap grid (metres).
    pub snap: f64,
    /// Gaps and notches narrower than this (metres) are not walkable: a walker's width.
    pub min_gap: f64,
    /// How large the region may be (a built city's limits by default).
    pub limits: crate::world::city::limits::RegionLimits,
}

impl Default for MapOptions {
    fn default() -> Self {
        Self { metres: false, margin: 20.0, snap: 0.05, min_gap: 0.6, limits: Default::default() }
    }
}

/// What cleaning did to the input: every polygon is accounted for.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MapStats {
    /// Features in the file (a bare geometry counts as one).
    pub features: usize,
    /// Polygons read (each part of a MultiPolygon counts).
    pub polygons: usize,
    /// Geometries that are not polygons, and features without a geometry: skipped.
    pub skipped_geometries: usize,
    /// Interior rings filled: input courtyards and free space enclosed by buildings.
    pub holes_filled: usize,
    /// Vertices removed by snapping: duplicates, near-duplicates and nearly collinear ones.
    pub vertices_snapped: usize,
    /// Rings dropped because snapping left them degenerate.
    pub degenerate_dropped: usize,
    /// Polygons that disappeared into another one by union (overlapping or touching).
    pub merged: usize,
    /// Buildings that disappeared into another one because the gap was narrower than `min_gap`.
    pub gap_merged: usize,
    /// Buildings cut by the boundary.
    pub clipped: usize,
    /// Buildings entirely outside the boundary, dropped.
    pub outside_dropped: usize,
    /// Buildings in the cleaned map.
    pub buildings: usize,
    /// Features whose `height` or `building:levels` is not a positive number up to 1 km:
    /// their buildings get the default height.
    pub heights_unreadable: usize,
    /// Courtyards (input holes and yards that buildings enclose) kept for drawing.
    pub courtyards: usize,
}

/// What the map says of one building beyond the ring walkers avoid, for drawing it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BuildingDetail {
    /// Metres: the tallest `height` (or `building:levels` × 3 m) of the input footprints
    /// inside this building; `None` where the map gives none.
    pub height: Option<f64>,
    /// Counter-clockwise rings inside the building ring: its courtyards and the yards that
    /// buildings enclose. Filled for walking (no street reaches them), drawn as open ground.
    pub courtyards: Vec<Vec<DVec2>>,
}

/// A cleaned city map in local metres.
#[derive(Clone, Debug, PartialEq)]
pub struct CityMap {
    /// Counter-clockwise outer rings (not closed: the last vertex is not the first again),
    /// disjoint, no holes, inside the boundary.
    pub buildings: Vec<Vec<DVec2>>,
    /// The walkable area's outer limit, counter-clockwise.
    pub boundary: Vec<DVec2>,
    /// One per building, in order (heights and courtyards for drawing); empty for a map
    /// made in code.
    pub details: Vec<BuildingDetail>,
    /// The lon/lat (degrees) of the local origin, when the input was lon/lat.
    pub origin_lonlat: Option<(f64, f64)>,
    /// What cleaning did to the input.
    pub stats: MapStats,
}

pub(super) fn check_options(opts: &MapOptions) -> Result<(), CityError> {
    if !(opts.snap.is_finite() && opts.snap > 0.0 && opts.snap <= 1.0) {
        return Err(CityError::Options(format!("snap must lie in (0, 1] m, got {}", opts.snap)));
    }
    if !(opts.margin.is_finite() && opts.margin >= 0.0) {
        return Err(CityError::Options(format!("margin must be finite and ≥ 0 m, got {}", opts.margin)));
    }
    if !(opts.min_gap.is_finite() && (0.0..=10.0).contains(&opts.min_gap)) {
        return Err(CityError::Options(format!("min_gap must lie in [0, 10] m, got {}", opts.min_gap)));
    }
    Ok(())
}
