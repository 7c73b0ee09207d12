//! Planar geometry used by patches: convex polygons, segments and exact closest-approach
//! queries between linearly moving points. Pure; knows nothing of patterns or crowds.

mod motion;
mod polygon;
mod segment;

pub use motion::{Motion, closest_approach};
pub use polygon::{ConvexPolygon, PolygonError};
pub use segment::{point_in_polygon, point_segment_distance, segment_polygon_distance, segment_segment_distance};
