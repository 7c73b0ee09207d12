//! Convex polygons, counter-clockwise, in patch-local f32 coordinates.

use glam::Vec2;
use serde::{Deserialize, Serialize};

/// Why a list of points is not a usable convex polygon.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PolygonError {
    /// Fewer than 3 vertices were given (how many it got).
    #[error("a polygon needs at least 3 vertices, got {0}")]
    TooFewVertices(usize),
    /// The vertex at this index has a NaN or infinite coordinate.
    #[error("vertex {0} is not a finite number")]
    NotFinite(usize),
    /// Two consecutive vertices are less than 0.1 mm apart (a repeated vertex).
    #[error("edge {index} is {length:.3e} m long: vertices must be distinct")]
    DegenerateEdge {
        /// The edge, from vertex `index` to vertex `index + 1`.
        index: usize,
        /// Its length, metres (below 1e-4).
        length: f32,
    },
    /// The boundary does not turn strictly left at this vertex: the vertices are clockwise,
    /// the polygon is not convex, or three consecutive vertices are collinear.
    #[error("the polygon turns clockwise or reflex at vertex {0}: it must be convex and counter-clockwise")]
    NotConvexCcw(usize),
}

/// A convex polygon with counter-clockwise vertices. Face `i` runs from vertex `i` to `i + 1`,
/// and the interior lies on its left.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Vec<Vec2>", into = "Vec<Vec2>")]
pub struct ConvexPolygon {
    vertices: Vec<Vec2>,
    /// Inward unit normal and offset of each face: distance of `p` = normal · p − offset.
    /// Derived from the vertices once (the solver asks for face distances constantly).
    normals: Vec<Vec2>,
    offsets: Vec<f32>,
}

impl TryFrom<Vec<Vec2>> for ConvexPolygon {
    type Error = PolygonError;
    fn try_from(v: Vec<Vec2>) -> Result<Self, Self::Error> {
        Self::new(v)
    }
}

impl From<ConvexPolygon> for Vec<Vec2> {
    fn from(p: ConvexPolygon) -> Self {
        p.vertices
    }
}

impl ConvexPolygon {
    /// Checks convexity (strict, counter-clockwise) and that no edge is degenerate.
    pub fn new(vertices: Vec<Vec2>) -> Result<Self, PolygonError> {
        let n = vertices.len();
        if n < 3 {
            return Err(PolygonError::TooFewVertices(n));
        }
        if let Some(i) = vertices.iter().position(|v| !v.is_finite()) {
            return Err(PolygonError::NotFinite(i));
        }
        for i in 0..n {
            let a = vertices[i];
            let b = vertices[(i + 1) % n];
            let c = vertices[(i + 2) % n];
            let length = a.distance(b);
            if length < 1e-4 {
                return Err(PolygonError::DegenerateEdge { index: i, length });
            }
            let cross = (b - a).as_dvec2().perp_dot((c - b).as_dvec2());
            if cross <= 0.0 {
                return Err(PolygonError::NotConvexCcw((i + 1) % n));
            }
        }
        let normals: Vec<Vec2> = (0..n).map(|i| (vertices[(i + 1) % n] - vertices[i]).perp().normalize()).collect();
        let offsets = normals.iter().zip(&vertices).map(|(n, a)| n.dot(*a)).collect();
        Ok(Self { vertices, normals, offsets })
    }

    /// An axis-aligned rectangle from the origin, `width` × `height`.
    #[must_use]
    pub fn rectangle(width: f32, height: f32) -> Self {
        Self::new(vec![Vec2::ZERO, Vec2::new(width, 0.0), Vec2::new(width, height), Vec2::new(0.0, height)])
            .expect("a rectangle with positive sides is convex")
    }

    /// The vertices, counter-clockwise, patch-local metres.
    #[must_use]
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }

    /// Number of vertices, which is also the number of faces (≥ 3).
    #[must_use]
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// Whether there are no vertices: never, for a polygon that passed [`ConvexPolygon::new`].
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// Face `i` as (start, end).
    #[must_use]
    pub fn face(&self, i: usize) -> (Vec2, Vec2) {
        let n = self.vertices.len();
        (self.vertices[i % n], self.vertices[(i + 1) % n])
    }

    /// Signed distance from `p` to the line of face `i`, positive inside.
    #[must_use]
    pub fn face_distance(&self, i: usize, p: Vec2) -> f32 {
        let i = i % self.len();
        self.normals[i].dot(p) - self.offsets[i]
    }

    /// Minimum signed distance to the faces: positive inside, negative outside.
    #[must_use]
    pub fn inside_distance(&self, p: Vec2) -> f32 {
        self.normals.iter().zip(&self.offsets).map(|(n, c)| n.dot(p) - c).fold(f32::INFINITY, f32::min)
    }

    /// Moves `p` inside the polygon shrunk by `margin` (approximately, by successive
    /// half-plane projections; exact away from corners). Returns whether it moved.
    pub fn project_inside(&self, p: &mut Vec2, margin: f32) -> bool {
        let mut moved = false;
        for _ in 0..2 {
            for i in 0..self.len() {
                let d = self.face_distance(i, *p);
                if d < margin {
                    let (a, b) = self.face(i);
                    let n = (b - a).perp().normalize_or_zero();
                    *p += n * (margin - d);
                    moved = true;
                }
            }
        }
        moved
    }

    /// Area by the shoelace formula.
    #[must_use]
    pub fn area(&self) -> f32 {
        let n = self.len();
        0.5 * (0..n).map(|i| self.vertices[i].perp_dot(self.vertices[(i + 1) % n])).sum::<f32>()
    }

    /// Mean of the vertices (not the area centroid); inside, as the polygon is convex.
    #[must_use]
    pub fn centroid(&self) -> Vec2 {
        self.vertices.iter().copied().sum::<Vec2>() / self.len() as f32
    }

    /// Radius of the largest circle centred at the centroid that fits inside.
    #[must_use]
    pub fn inradius_at_centroid(&self) -> f32 {
        self.inside_distance(self.centroid())
    }

    /// Axis-aligned bounds (min, max).
    #[must_use]
    pub fn bounds(&self) -> (Vec2, Vec2) {
        let min = self.vertices.iter().copied().fold(Vec2::INFINITY, Vec2::min);
        let max = self.vertices.iter().copied().fold(Vec2::NEG_INFINITY, Vec2::max);
        (min, max)
    }

    /// The same polygon moved by `offset`.
    #[must_use]
    pub fn translated(&self, offset: Vec2) -> Self {
        Self::new(self.vertices.iter().map(|v| *v + offset).collect()).expect("a translated convex polygon is convex")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_clockwise_and_degenerate() {
        let cw = vec![Vec2::ZERO, Vec2::Y, Vec2::ONE, Vec2::X];
        assert!(matches!(ConvexPolygon::new(cw), Err(PolygonError::NotConvexCcw(_))));
        let dup = vec![Vec2::ZERO, Vec2::ZERO, Vec2::X, Vec2::Y];
        assert!(matches!(ConvexPolygon::new(dup), Err(PolygonError::DegenerateEdge { .. })));
        let nan = vec![Vec2::ZERO, Vec2::new(f32::NAN, 0.0), Vec2::Y];
        assert_eq!(ConvexPolygon::new(nan), Err(PolygonError::NotFinite(1)));
    }

    #[test]
    fn distances_and_projection() {
        let sq = ConvexPolygon::rectangle(8.0, 8.0);
        assert_eq!(sq.inside_distance(Vec2::new(4.0, 1.0)), 1.0);
        assert!(sq.inside_distance(Vec2::new(-1.0, 4.0)) < 0.0);
        let mut p = Vec2::new(-1.0, 4.0);
        assert!(sq.project_inside(&mut p, 0.3));
        assert!((p.x - 0.3).abs() < 1e-6);
        assert_eq!(sq.area(), 64.0);
    }
}
