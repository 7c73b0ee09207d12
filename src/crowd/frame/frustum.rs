//! The camera's view frustum as six planes, for culling patches (book 7.3.2: the LOD selector
//! first frustum-culls the navigation graph's vertices — our patches).

use glam::{Mat4, Vec3, Vec4};

/// Six inward-facing planes `(n, d)`, `n·p + d ≥ 0` inside, `n` unit length.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frustum {
    planes: [Vec4; 6],
}

impl Frustum {
    /// The frustum of a view-projection matrix with WebGPU's clip space (x, y in [−w, w],
    /// z in [0, w]) — Gribb and Hartmann's plane extraction. Degenerate planes (a zero normal,
    /// from a singular matrix) accept everything rather than dividing by zero.
    #[must_use]
    pub fn from_view_proj(m: Mat4) -> Self {
        let (r0, r1, r2, r3) = (m.row(0), m.row(1), m.row(2), m.row(3));
        let raw = [r3 + r0, r3 - r0, r3 + r1, r3 - r1, r2, r3 - r2];
        let planes = raw.map(|p| {
            let len = p.truncate().length();
            if len > 1e-12 && len.is_finite() { p / len } else { Vec4::new(0.0, 0.0, 0.0, 1.0) }
        });
        Self { planes }
    }

    /// Whether a sphere touches the frustum (conservative: a sphere near a corner outside
    /// every plane's half-space but one may be kept; that only costs drawing it).
    #[must_use]
    pub fn intersects_sphere(&self, centre: Vec3, radius: f32) -> bool {
        self.planes.iter().all(|p| p.truncate().dot(centre) + p.w >= -radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::camera::rh::{proj::directx::perspective, view::look_at_mat4};

    #[test]
    fn spheres_in_front_are_kept_and_behind_or_aside_are_culled() {
        let view = look_at_mat4(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0), Vec3::Y);
        let proj = perspective(60f32.to_radians(), 16.0 / 9.0, 0.1, 100.0);
        let f = Frustum::from_view_proj(proj * view);
        assert!(f.intersects_sphere(Vec3::new(0.0, 0.0, -10.0), 0.5));
        assert!(!f.intersects_sphere(Vec3::new(0.0, 0.0, 10.0), 0.5), "behind");
        assert!(!f.intersects_sphere(Vec3::new(100.0, 0.0, -10.0), 0.5), "far right");
        assert!(!f.intersects_sphere(Vec3::new(0.0, 0.0, -200.0), 0.5), "beyond far");
        // Touching the left side from outside by less than its radius: kept.
        assert!(f.intersects_sphere(Vec3::new(-10.0 * 16.0 / 9.0 * 0.5774 - 0.3, 0.0, -10.0), 0.5));
    }

    #[test]
    fn a_singular_matrix_culls_nothing() {
        let f = Frustum::from_view_proj(Mat4::ZERO);
        assert!(f.intersects_sphere(Vec3::new(1e6, 0.0, 0.0), 0.0));
    }
}
