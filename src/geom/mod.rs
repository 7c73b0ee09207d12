//! Planar geometry used by patches: convex polygons, segments and exact closest-approach
//! queries between linearly moving points; and the triangles of a footprint with holes, for
//! drawing a map. Pure; knows nothing of patterns or crowds.

mod motion;
mod polygon;
mod segment;
mod triangulate;

pub use motion::{Chunks, Motion, closest_approach, closest_approach_below};

use glam::{DVec2, Vec2};

/// Splits world coordinates (f64) into an origin and patch-local f32 offsets. The origin is
/// the whole-metre corner below the points, so local coordinates stay small (precise in
/// f32) wherever the patch lies, 10⁷ m away included.
#[must_use]
pub fn localize(world: &[DVec2]) -> (DVec2, Vec<Vec2>) {
    let min = world.iter().copied().fold(DVec2::INFINITY, DVec2::min);
    let origin = if min.is_finite() { min.floor() } else { DVec2::ZERO };
    (origin, world.iter().map(|p| (*p - origin).as_vec2()).collect())
}
pub use polygon::{ConvexPolygon, PolygonError};

/// The signed area of a ring of world points (shoelace): positive for counter-clockwise
/// rings. The ring is not closed (its last point is not its first again).
#[must_use]
pub fn signed_area(ring: &[glam::DVec2]) -> f64 {
    let n = ring.len();
    0.5 * (0..n).map(|i| ring[i].perp_dot(ring[(i + 1) % n])).sum::<f64>()
}
pub use segment::{
    point_in_polygon, point_segment_distance, ring_contains, segment_polygon_distance, segment_segment_distance,
};
pub use triangulate::{TriangulateError, triangulate_polygon};
