//! The debug overlay's lines (book Fig. 7.10, right: patch borders and trajectories), drawn
//! by the renderer after the scene in the main pass; an empty overlay records no draw and
//! fills no buffer. Shader: `shaders/overlay.wgsl`.

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

/// One end of a line segment (render frame, linear RGBA).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct LineVertex {
    pub position: [f32; 4],
    pub colour: [f32; 4],
}

/// Line segments to draw over the scene (a line list: vertices in pairs).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overlay {
    /// The segments' ends, two per segment.
    pub vertices: Vec<LineVertex>,
}

impl Overlay {
    /// Removes every segment (keeps the allocation).
    pub fn clear(&mut self) {
        self.vertices.clear();
    }

    /// Whether there is no segment to draw (an empty overlay records no draw).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// Segments joining consecutive `points` (and the last to the first when `closed`);
    /// non-finite points break the line instead of drawing to infinity.
    pub fn polyline(&mut self, points: impl IntoIterator<Item = Vec3>, colour: [f32; 4], closed: bool) {
        let mut first: Option<Vec3> = None;
        let mut last: Option<Vec3> = None;
        for p in points {
            if !p.is_finite() {
                last = None;
                continue;
            }
            if let Some(a) = last {
                self.segment(a, p, colour);
            } else if first.is_none() {
                first = Some(p);
            }
            last = Some(p);
        }
        if let (true, Some(a), Some(b)) = (closed, last, first) {
            self.segment(a, b, colour);
        }
    }

    fn segment(&mut self, a: Vec3, b: Vec3, colour: [f32; 4]) {
        self.vertices.push(LineVertex { position: [a.x, a.y, a.z, 1.0], colour });
        self.vertices.push(LineVertex { position: [b.x, b.y, b.z, 1.0], colour });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn polylines_make_pairs_and_skip_non_finite_points() {
        let mut o = Overlay::default();
        o.polyline([Vec3::ZERO, Vec3::X, Vec3::Y], [1.0; 4], true);
        assert_eq!(o.vertices.len(), 6);
        o.clear();
        o.polyline([Vec3::ZERO, Vec3::NAN, Vec3::X, Vec3::Y], [1.0; 4], false);
        assert_eq!(o.vertices.len(), 2, "the NaN point breaks the line");
        assert!(o.vertices.iter().all(|v| v.position.iter().all(|c| c.is_finite())));
    }
}
