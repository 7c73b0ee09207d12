//! The sizes a map file controls, and their limits. Each limit is checked before the work it
//! bounds, so that a map far too large (wrong units, two buildings on opposite sides of the
//! Earth, a margin of kilometres) fails in milliseconds with a [`CityError`] that says the
//! size, the limit and what to change, instead of allocating gigabytes or running for hours.
//!
//! Measured on a 2-core machine (release build of `crowdpatch city`): an open plaza of
//! 400 m × 400 m is 6 158 triangles → 2 233 cells, 11.8 s and 63 MB in all (≈ 5 ms and 20 kB a
//! cell); central Helsinki, 426 footprints → 18 823 cells, took 225 s and 365 MB (≈ 12 ms and
//! 19 kB a cell: cells between buildings cost more than open ones). Reading and partitioning
//! are cheap next to that (see `measure_partition_at_the_area_limit` in
//! `tests/city_limits.rs`): a 2 km × 2 km plaza, the area limit, partitions in 0.3–0.5 s
//! into 55 000 cells; generating a patch per cell is the long stage.

use glam::DVec2;

use super::error::CityError;
use crate::geom::signed_area;

/// Largest area (m²) of the map's region: the boundary polygon, or the buildings' bounding
/// box grown by the margin. 4 km² is a 2 km × 2 km district; at the ~70 m² of free space a
/// cell of open ground takes, that is about [`MAX_CELLS`] cells, so the area check catches
/// what the cell limit would reject anyway, before any geometry runs. Beyond a few km the
/// equirectangular projection of lon/lat input is no longer accurate either.
pub const MAX_REGION_AREA: f64 = 4.0e6;

/// Longest side (m) of the region's bounding box. The area alone lets a thin strip (or a
/// thin diagonal polygon) be arbitrarily long; the triangulation refines along its whole
/// length and welding indexes every edge along its length. 10 km is a long city district.
pub const MAX_REGION_SIDE: f64 = 10_000.0;

/// Most vertices of the map's rings: buildings and boundary as read from the file, and the
/// free space's rings handed to the triangulation. They bound the polygon operations of
/// [`super::read_map`] (union, closing) and the triangulation (whose refinement adds at most
/// this many Steiner points plus 4 per 40 m² of free space). Measured (debug build with
/// optimised dependencies, 2 cores): 73 441 huts of 5 m, 2 m apart, over 1.9 km × 1.9 km —
/// 293 764 vertices, denser than any real district — read in 3–4 s and partition in 3.6 s
/// (then too many cells), 311 MB at most; a district of 8 100 blocks (32 400 vertices) reads
/// in 0.35 s and partitions in 0.6 s. Real footprints have ~10 vertices, so this allows
/// ~30 000 buildings in the region, more than a 4 km² city centre holds.
pub const MAX_VERTICES: usize = 300_000;

/// Most vertices of one ring (a building's or the boundary's outline) as read. Cleaning a
/// ring (merging near-duplicate and nearly collinear vertices, one at a time) is quadratic
/// in its vertices: a round building of 20 000 vertices 0.1 m apart reads in 0.85 s, one of
/// 40 000 in 3.3 s (debug build, optimised dependencies). At 10 000 a ring takes ~0.2 s, and
/// the worst map, [`MAX_VERTICES`] / 10 000 = 30 such rings, ~6 s. OpenStreetMap caps a way
/// at 2 000 nodes; only an over-detailed boundary comes near this.
pub const MAX_RING_VERTICES: usize = 10_000;

/// Most cells a partition may have: every cell is one generated patch, at ≈ 12 ms (2 cores)
/// and ≈ 20 kB each in a built-up district (measured above), so 50 000 cells is a build of
/// about 10 minutes and 1 GB. Checked before the cells are labelled and before any patch is
/// generated.
pub const MAX_CELLS: usize = 50_000;

/// How large a map may be: its region's area and its cells. A built city generates every
/// cell, so its limits are [`MAX_REGION_AREA`] and [`MAX_CELLS`]; a streamed city generates
/// only the cells around the camera, so only the partition (≈ 0.4 kB a cell) bounds it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RegionLimits {
    /// Largest area of the region, m².
    pub max_area: f64,
    /// Most cells of the partition.
    pub max_cells: usize,
}

impl RegionLimits {
    /// Every cell is generated: [`MAX_REGION_AREA`], [`MAX_CELLS`].
    pub const BUILT: Self = Self { max_area: MAX_REGION_AREA, max_cells: MAX_CELLS };
    /// Cells are generated around the camera: a 6 km × 6 km town, 1 000 000 cells (measured in
    /// `report city-scale`: a 5 000-building town partitions into ~240 000 cells).
    pub const STREAMED: Self = Self { max_area: 36.0e6, max_cells: 1_000_000 };
}

impl Default for RegionLimits {
    fn default() -> Self {
        Self::BUILT
    }
}

/// What to change when the region is too large.
pub(crate) const REGION_HINT: &str = "narrow --boundary, lower --margin, or split the map into districts and build each one; projected input must be in metres (--metres), lon/lat input in degrees";

/// Checks the region's area and bounding box against `limits` and [`MAX_REGION_SIDE`].
pub(crate) fn check_region(ring: &[DVec2], limits: &RegionLimits) -> Result<(), CityError> {
    let (lo, hi) = ring.iter().fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let size = (hi - lo).max(DVec2::ZERO);
    let area = signed_area(ring).abs();
    // NaN never passes: a ring that is not finite is reported as too large, not let through.
    let fits = |v: f64, max: f64| v.is_finite() && v <= max;
    if fits(area, limits.max_area) && fits(size.x, MAX_REGION_SIDE) && fits(size.y, MAX_REGION_SIDE) {
        return Ok(());
    }
    Err(CityError::RegionTooLarge {
        width: size.x,
        height: size.y,
        area,
        max_area: limits.max_area,
        max_side: MAX_REGION_SIDE,
        hint: REGION_HINT,
    })
}

/// Checks a vertex count against [`MAX_VERTICES`]; `what` names what was counted.
pub(crate) fn check_vertices(vertices: usize, what: &'static str) -> Result<(), CityError> {
    if vertices <= MAX_VERTICES {
        Ok(())
    } else {
        Err(CityError::TooManyVertices { what, vertices, limit: MAX_VERTICES })
    }
}

/// Checks the longest ring against [`MAX_RING_VERTICES`].
pub(crate) fn check_ring_vertices(longest: usize) -> Result<(), CityError> {
    if longest <= MAX_RING_VERTICES {
        Ok(())
    } else {
        Err(CityError::TooManyVertices { what: "one ring of the map", vertices: longest, limit: MAX_RING_VERTICES })
    }
}

/// Checks a cell count against `limits`.
pub(crate) fn check_cells(cells: usize, free_area: f64, limits: &RegionLimits) -> Result<(), CityError> {
    if cells <= limits.max_cells {
        Ok(())
    } else {
        Err(CityError::TooManyCells { cells, limit: limits.max_cells, free_area })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(w: f64, h: f64) -> Vec<DVec2> {
        vec![DVec2::ZERO, DVec2::new(w, 0.0), DVec2::new(w, h), DVec2::new(0.0, h)]
    }

    #[test]
    fn a_region_at_the_limits_passes_and_beyond_them_fails() {
        assert!(check_region(&rect(2000.0, 2000.0), &RegionLimits::BUILT).is_ok());
        assert!(matches!(
            check_region(&rect(2000.0, 2001.0), &RegionLimits::BUILT),
            Err(CityError::RegionTooLarge { .. })
        ));
        // A thin strip: small area, too long.
        assert!(matches!(
            check_region(&rect(10_001.0, 1.0), &RegionLimits::BUILT),
            Err(CityError::RegionTooLarge { .. })
        ));
        assert!(check_region(&rect(10_000.0, 1.0), &RegionLimits::BUILT).is_ok());
        let nan = vec![DVec2::ZERO, DVec2::new(f64::NAN, 0.0), DVec2::ONE];
        assert!(check_region(&nan, &RegionLimits::BUILT).is_err());
        // A streamed city takes a 6 km square, a built one does not.
        assert!(check_region(&rect(6000.0, 6000.0), &RegionLimits::STREAMED).is_ok());
        assert!(check_region(&rect(6000.0, 6001.0), &RegionLimits::STREAMED).is_err());
        assert!(check_region(&rect(6000.0, 6000.0), &RegionLimits::BUILT).is_err());
        assert!(check_cells(MAX_CELLS + 1, 1.0, &RegionLimits::STREAMED).is_ok());
    }

    #[test]
    fn counts_at_the_limits_pass() {
        assert!(check_vertices(MAX_VERTICES, "x").is_ok());
        assert!(check_vertices(MAX_VERTICES + 1, "x").is_err());
        assert!(check_ring_vertices(MAX_RING_VERTICES).is_ok());
        assert!(check_ring_vertices(MAX_RING_VERTICES + 1).is_err());
        assert!(check_cells(MAX_CELLS, 1.0, &RegionLimits::BUILT).is_ok());
        assert!(check_cells(MAX_CELLS + 1, 1.0, &RegionLimits::BUILT).is_err());
    }
}
