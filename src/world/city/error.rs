//! Why a map could not be read or partitioned. Every message names the file (and where it
//! can, the line, column or feature) and says what to do about it.

use std::path::PathBuf;

/// Failure of [`super::read_map`], [`super::parse_map`] or [`super::partition`].
#[derive(Debug, thiserror::Error)]
pub enum CityError {
    /// The map or boundary file could not be read; check the path and its permissions.
    #[error("{path}: cannot read the file: {source}")]
    Io {
        /// The map or boundary file.
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not JSON at all.
    #[error("{path}:{line}:{column}: invalid JSON: {message}")]
    Json {
        /// The file's name, as given.
        path: String,
        /// Line of the error, counted from 1.
        line: usize,
        /// Column of the error, counted from 1.
        column: usize,
        /// What the JSON parser objected to.
        message: String,
    },
    #[error(
        "{path}: {what}: not valid GeoJSON: {message} (expected an RFC 7946 FeatureCollection, Feature or Geometry)"
    )]
    /// The JSON is not GeoJSON: a feature or geometry of the wrong shape, or a
    /// FeatureCollection without a `features` array.
    GeoJson {
        /// The file's name, as given.
        path: String,
        /// Which object failed: "feature 3", "the feature", "the top-level object", ….
        what: String,
        /// What was wrong with it.
        message: String,
    },
    /// A polygon position has fewer than 2 coordinates, or one that is not finite or not
    /// below 10⁹ in magnitude.
    #[error("{path}: feature {feature}: {message}")]
    BadGeometry {
        /// The file's name, as given.
        path: String,
        /// Index of the feature in the file, from 0.
        feature: usize,
        /// What is wrong with the position.
        message: String,
    },
    #[error(
        "{path}: feature {feature}: coordinate ({x}, {y}) is not a longitude/latitude (lon must lie in [-180, 180], lat in [-90, 90]); use --metres for projected input"
    )]
    /// Lon/lat input (no `--metres`) with a coordinate outside [-180, 180] × [-90, 90]:
    /// most likely projected metres given without `--metres`.
    NotLonLat {
        /// The file's name, as given.
        path: String,
        /// Index of the feature in the file, from 0.
        feature: usize,
        /// The offending longitude (first coordinate), as read.
        x: f64,
        /// The offending latitude (second coordinate), as read.
        y: f64,
    },
    /// The boundary file holds no polygon, a degenerate one, or several disconnected parts;
    /// give one connected polygon.
    #[error("{path}: {message}")]
    BadBoundary {
        /// The boundary file's name, as given.
        path: String,
        /// What is wrong with the boundary.
        message: String,
    },
    /// No boundary file and no building polygon to take a bounding box from.
    #[error("{path}: the map holds no building polygon and no boundary was given, so there is no area to partition")]
    Empty {
        /// The map file's name, as given.
        path: String,
    },
    /// A [`super::MapOptions`] value out of range (snap, margin or minimum gap); the text
    /// says which and its range.
    #[error("invalid map options: {0}")]
    Options(String),
    /// Coordinates are local metres (for lon/lat input, from the map's centre).
    #[error(
        "the free space is degenerate near ({x:.3}, {y:.3}) m (local metres; for lon/lat input, from the map's centre): {message}; fix the footprints there (join buildings that almost touch, or move them apart by a few centimetres) or leave that spot out of --boundary"
    )]
    Degenerate {
        /// East coordinate of the bad cell (its centre or a vertex), local metres.
        x: f64,
        /// North coordinate of the bad cell (its centre or a vertex), local metres.
        y: f64,
        /// What is wrong with the cell.
        message: String,
    },
    /// The region (boundary, or bounding box plus margin) exceeds
    /// [`super::MAX_REGION_AREA`] or [`super::MAX_REGION_SIDE`].
    #[error(
        "the map's region is {width:.0} m × {height:.0} m ({area_km2:.3} km²), beyond the limit of {max_area_km2} km² and {max_side:.0} m a side (a city's every cell is a patch: this would take hours and gigabytes); {hint}",
        area_km2 = .area / 1e6,
        max_area_km2 = .max_area / 1e6
    )]
    RegionTooLarge {
        /// Width of the region's bounding box, metres.
        width: f64,
        /// Height of the region's bounding box, metres.
        height: f64,
        /// Area of the region, m².
        area: f64,
        /// The area limit, m² ([`super::MAX_REGION_AREA`]).
        max_area: f64,
        /// The limit on either side of the bounding box, metres ([`super::MAX_REGION_SIDE`]).
        max_side: f64,
        /// What to change (narrow the boundary, lower the margin, split the map, check units).
        hint: &'static str,
    },
    /// More vertices than a limit: the map's or the free space's ([`super::MAX_VERTICES`]),
    /// or one ring's (`MAX_RING_VERTICES`).
    #[error(
        "{what} has {vertices} vertices, beyond the limit of {limit}; narrow --boundary, or simplify the footprints (or split the map into districts)"
    )]
    TooManyVertices {
        /// What was counted: "the map", "the free space", "one ring of the map", ….
        what: &'static str,
        /// How many vertices it has.
        vertices: usize,
        /// The limit it exceeds.
        limit: usize,
    },
    /// More cells than [`super::MAX_CELLS`]: checked before the cells are labelled and
    /// before any patch is generated.
    #[error(
        "the free space ({free_area:.0} m²) makes {cells} cells, beyond the limit of {limit} (every cell is a generated patch: about 12 ms and 20 kB each); narrow --boundary, lower --margin, or split the map into districts"
    )]
    TooManyCells {
        /// Cells the partition made.
        cells: usize,
        /// The limit, [`super::MAX_CELLS`].
        limit: usize,
        /// Area of the free space, m².
        free_area: f64,
    },
    /// The map had buildings but none lies inside the boundary (all were dropped as
    /// outside): raised by `build_city`, since the free space itself is valid (a plaza).
    #[error(
        "the map has {buildings} building(s) but none lies inside the boundary, so the city would have no building; check that the boundary file is the right one and in the map's coordinates (--metres applies to both files), or leave --boundary out to use the buildings' bounding box"
    )]
    NoBuildingInside {
        /// Buildings the map held, all dropped as outside the boundary.
        buildings: usize,
    },
    /// The buildings cover the boundary: no cell a walker fits in (or none at all).
    #[error(
        "the buildings cover the whole boundary: {free_area:.2} m² of free space is left and no walker fits in it, so the city would be empty; widen --boundary (or raise --margin) to take in streets around the buildings"
    )]
    NoFreeSpace {
        /// Free space left inside the boundary, m² (slivers only, or none).
        free_area: f64,
    },
    /// A [`super::CityMap`] made by hand (not by `read_map` / `parse_map`) holds a ring of
    /// fewer than 3 vertices or a coordinate that is not finite or beyond 10¹² m.
    #[error("the map cannot be partitioned: {0}; build it with read_map or parse_map")]
    InvalidMap(String),
    /// The constrained Delaunay triangulation rejected a vertex or panicked on this input.
    #[error("the triangulation failed: {0}")]
    Triangulation(String),
}
