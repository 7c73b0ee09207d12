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
    #[error(
        "the free space is degenerate near ({x:.3}, {y:.3}): {message}; try a coarser --snap or fix the footprints there"
    )]
    Degenerate { x: f64, y: f64, message: String },
    #[error("the map cannot be partitioned: {0}; build it with read_map or parse_map")]
    InvalidMap(String),
    #[error("the triangulation failed: {0}")]
    Triangulation(String),
}
