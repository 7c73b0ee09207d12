//! Triangles of a simple polygon with holes (a building footprint with its courtyards), by a
//! constrained Delaunay triangulation (spade) of its rings, keeping the triangles that lie
//! inside the outer ring and outside every hole.

use std::panic::AssertUnwindSafe;

use glam::DVec2;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

use super::segment::ring_contains as contains;

/// Why a polygon could not be triangulated.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TriangulateError {
    /// A ring with fewer than 3 vertices (the count).
    #[error("a ring has {0} vertices, it needs at least 3")]
    TooFewVertices(usize),
    /// A vertex with a NaN or infinite coordinate.
    #[error("a vertex is not finite")]
    NotFinite,
    /// spade refused a vertex or panicked.
    #[error("the triangulator failed on this polygon: {0}")]
    Triangulator(String),
}

/// The triangles (counter-clockwise) covering `outer` minus `holes`. Rings are unclosed (the
/// last vertex is not the first again), of either orientation; holes are expected inside
/// the outer ring and disjoint (where rings cross, the crossing is split and the even–odd
/// rule decides what is inside).
///
/// # Errors
/// A ring with fewer than 3 vertices, a non-finite vertex, or a failure inside spade (caught,
/// never a panic).
pub fn triangulate_polygon(outer: &[DVec2], holes: &[Vec<DVec2>]) -> Result<Vec<[DVec2; 3]>, TriangulateError> {
    let rings: Vec<&[DVec2]> = std::iter::once(outer).chain(holes.iter().map(Vec::as_slice)).collect();
    for r in &rings {
        if r.len() < 3 {
            return Err(TriangulateError::TooFewVertices(r.len()));
        }
        if !r.iter().all(|p| p.is_finite()) {
            return Err(TriangulateError::NotFinite);
        }
    }
    let built = std::panic::catch_unwind(AssertUnwindSafe(|| {
        let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
        for ring in &rings {
            let mut handles = Vec::with_capacity(ring.len());
            for p in ring.iter() {
                handles.push(
                    cdt.insert(Point2::new(p.x, p.y)).map_err(|e| TriangulateError::Triangulator(format!("{e:?}")))?,
                );
            }
            for i in 0..handles.len() {
                let (a, b) = (handles[i], handles[(i + 1) % handles.len()]);
                if a != b {
                    cdt.add_constraint_and_split(a, b, |p| p);
                }
            }
        }
        Ok::<_, TriangulateError>(cdt)
    }));
    let cdt = match built {
        Ok(r) => r?,
        Err(_) => return Err(TriangulateError::Triangulator("spade panicked".into())),
    };
    let mut out = Vec::new();
    for f in cdt.inner_faces() {
        let v = f.vertices().map(|v| DVec2::new(v.position().x, v.position().y));
        let centre = (v[0] + v[1] + v[2]) / 3.0;
        // Even–odd over all rings: inside the outer ring and outside every hole.
        let inside = rings.iter().filter(|r| contains(r, centre)).count() % 2 == 1;
        if !inside {
            continue;
        }
        let ccw = (v[1] - v[0]).perp_dot(v[2] - v[0]) > 0.0;
        out.push(if ccw { v } else { [v[0], v[2], v[1]] });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<DVec2> {
        vec![DVec2::new(x0, y0), DVec2::new(x1, y0), DVec2::new(x1, y1), DVec2::new(x0, y1)]
    }

    /// Shoelace area, the oracle the triangles' areas are checked against.
    fn ring_area(r: &[DVec2]) -> f64 {
        (0..r.len()).map(|i| r[i].perp_dot(r[(i + 1) % r.len()])).sum::<f64>().abs() * 0.5
    }

    fn area(tris: &[[DVec2; 3]]) -> f64 {
        tris.iter().map(|t| 0.5 * (t[1] - t[0]).perp_dot(t[2] - t[0])).sum()
    }

    #[test]
    fn a_courtyard_is_left_out() {
        let outer = rect(0.0, 0.0, 30.0, 20.0);
        let yard = rect(10.0, 5.0, 20.0, 15.0);
        let tris = triangulate_polygon(&outer, std::slice::from_ref(&yard)).unwrap();
        assert!((area(&tris) - (ring_area(&outer) - ring_area(&yard))).abs() < 1e-9, "{}", area(&tris));
        assert!(tris.iter().all(|t| (t[1] - t[0]).perp_dot(t[2] - t[0]) > 0.0), "every triangle counter-clockwise");
        // No triangle inside the courtyard.
        assert!(!tris.iter().any(|t| contains(&yard, (t[0] + t[1] + t[2]) / 3.0)));
    }

    #[test]
    fn a_concave_clockwise_footprint_is_covered_exactly() {
        // An L, clockwise.
        let mut l = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(12.0, 0.0),
            DVec2::new(12.0, 4.0),
            DVec2::new(4.0, 4.0),
            DVec2::new(4.0, 10.0),
            DVec2::new(0.0, 10.0),
        ];
        l.reverse();
        let tris = triangulate_polygon(&l, &[]).unwrap();
        assert!((area(&tris) - ring_area(&l)).abs() < 1e-9);
        assert!(!tris.iter().any(|t| (t[0] + t[1] + t[2]) / 3.0 == DVec2::new(8.0, 7.0)));
        assert!(tris.iter().all(|t| contains(&l, (t[0] + t[1] + t[2]) / 3.0)));
    }

    #[test]
    fn bad_rings_are_typed_errors() {
        assert_eq!(triangulate_polygon(&rect(0.0, 0.0, 1.0, 1.0)[..2], &[]), Err(TriangulateError::TooFewVertices(2)));
        let mut r = rect(0.0, 0.0, 1.0, 1.0);
        r[1].x = f64::NAN;
        assert_eq!(triangulate_polygon(&r, &[]), Err(TriangulateError::NotFinite));
    }
}
