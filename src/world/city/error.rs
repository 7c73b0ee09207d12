//! Why a map could not be read or partitioned. Every message names the file (and where it
//! can, the line, column or feature) and says what to do about it.

use std::path::PathBuf;

/// Failure of [`super::read_map`], [`super::parse_map`] or [`super::partition`].
#[derive(Debug, thiserror::Error)]
pub enum CityError {
    #[error("{path}: cannot read the file: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{path}:{line}:{column}: invalid JSON: {message}")]
    Json { path: String, line: usize, column: usize, message: String },
    #[error(
        "{path}: {what}: not valid GeoJSON: {message} (expected an RFC 7946 FeatureCollection, Feature or Geometry)"
    )]
    GeoJson { path: String, what: String, message: String },
    #[error("{path}: feature {feature}: {message}")]
    BadGeometry { path: String, feature: usize, message: String },
    #[error(
        "{path}: feature {feature}: coordinate ({x}, {y}) is not a longitude/latitude (lon must lie in [-180, 180], lat in [-90, 90]); use --metres for projected input"
    )]
    NotLonLat { path: String, feature: usize, x: f64, y: f64 },
    #[error("{path}: {message}")]
    BadBoundary { path: String, message: String },
    #[error("{path}: the map holds no building polygon and no boundary was given, so there is no area to partition")]
    Empty { path: String },
    #[error("invalid map options: {0}")]
    Options(String),
    /// Coordinates are local metres (for lon/lat input, from the map's centre).
    #[error(
        "the free space is degenerate near ({x:.3}, {y:.3}) m (local metres; for lon/lat input, from the map's centre): {message}; fix the footprints there (join buildings that almost touch, or move them apart by a few centimetres) or leave that spot out of --boundary"
    )]
    Degenerate { x: f64, y: f64, message: String },
    /// The region (boundary, or bounding box plus margin) exceeds
    /// [`super::MAX_REGION_AREA`] or [`super::MAX_REGION_SIDE`].
    #[error(
        "the map's region is {width:.0} m × {height:.0} m ({area_km2:.3} km²), beyond the limit of {max_area_km2} km² and {max_side:.0} m a side (a city's every cell is a patch: this would take hours and gigabytes); {hint}",
        area_km2 = .area / 1e6,
        max_area_km2 = .max_area / 1e6
    )]
    RegionTooLarge { width: f64, height: f64, area: f64, max_area: f64, max_side: f64, hint: &'static str },
    /// More ring vertices than [`super::MAX_VERTICES`].
    #[error(
        "{what} has {vertices} vertices, beyond the limit of {limit}; narrow --boundary, or simplify the footprints (or split the map into districts)"
    )]
    TooManyVertices { what: &'static str, vertices: usize, limit: usize },
    /// More cells than [`super::MAX_CELLS`]: checked before the cells are labelled and
    /// before any patch is generated.
    #[error(
        "the free space ({free_area:.0} m²) makes {cells} cells, beyond the limit of {limit} (every cell is a generated patch: about 12 ms and 20 kB each); narrow --boundary, lower --margin, or split the map into districts"
    )]
    TooManyCells { cells: usize, limit: usize, free_area: f64 },
    /// The map had buildings but none lies inside the boundary (all were dropped as
    /// outside): raised by `build_city`, since the free space itself is valid (a plaza).
    #[error(
        "the map has {buildings} building(s) but none lies inside the boundary, so the city would have no building; check that the boundary file is the right one and in the map's coordinates (--metres applies to both files), or leave --boundary out to use the buildings' bounding box"
    )]
    NoBuildingInside { buildings: usize },
    /// The buildings cover the boundary: no cell a walker fits in (or none at all).
    #[error(
        "the buildings cover the whole boundary: {free_area:.2} m² of free space is left and no walker fits in it, so the city would be empty; widen --boundary (or raise --margin) to take in streets around the buildings"
    )]
    NoFreeSpace { free_area: f64 },
    #[error("the map cannot be partitioned: {0}; build it with read_map or parse_map")]
    InvalidMap(String),
    #[error("the triangulation failed: {0}")]
    Triangulation(String),
}
