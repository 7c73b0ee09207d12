//! The sun's shadow box (book 7.6): an orthographic light frustum fitted every frame to the
//! visible crowd, computed in the book's four steps (crowd AABB in world space with a 2 m
//! height; light axes Lx = normalize(Y × Lz), Ly = normalize(Lz × Lx); Ml = [Lx, Ly, Lz]; the
//! eight corners taken to light space by Mlᵀ), then the light-space AABB of those corners.

use glam::{Mat3, Mat4, Vec3, Vec4};

/// The fitted box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightBox {
    /// World → light clip space (x, y in [−1, 1], depth in [0, 1], 0 nearest the sun).
    pub view_proj: Mat4,
    /// Light-space bounds (Mlᵀ · world).
    pub min: Vec3,
    pub max: Vec3,
}

/// Height of the crowd box above the lowest foot (book: 2 m, people at full height).
pub const CROWD_HEIGHT: f32 = 2.0;

/// Fits the light box to `feet` (visible humans' positions) for a sun in direction `to_sun`.
/// `margin` widens the box sideways (metres, for soft-shadow kernels and impostor quads);
/// `caster_reach` extends it towards the sun so taller static casters (buildings) between the
/// sun and the crowd still cast. Returns `None` with no finite point or a zero sun direction.
#[must_use]
pub fn fit_light_box(
    feet: impl IntoIterator<Item = Vec3>,
    to_sun: Vec3,
    margin: f32,
    caster_reach: f32,
) -> Option<LightBox> {
    let lz = (-to_sun).try_normalize()?;
    // Step 1: world AABB of the visible crowd, CROWD_HEIGHT tall.
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for p in feet {
        if p.is_finite() {
            lo = lo.min(p);
            hi = hi.max(p + Vec3::Y * CROWD_HEIGHT);
        }
    }
    if !lo.is_finite() || !hi.is_finite() {
        return None;
    }
    // Step 2: light axes (a sun straight above or below: any horizontal Lx will do).
    let lx = Vec3::Y.cross(lz).try_normalize().unwrap_or(Vec3::X);
    let ly = lz.cross(lx).normalize();
    // Step 3: Ml = [Lx, Ly, Lz]; its inverse is its transpose.
    let ml = Mat3::from_cols(lx, ly, lz);
    let mt = ml.transpose();
    // Step 4: the eight corners in light space.
    let (mut qlo, mut qhi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    for i in 0..8 {
        let c = Vec3::new(
            if i & 1 == 0 { lo.x } else { hi.x },
            if i & 2 == 0 { lo.y } else { hi.y },
            if i & 4 == 0 { lo.z } else { hi.z },
        );
        let q = mt * c;
        qlo = qlo.min(q);
        qhi = qhi.max(q);
    }
    let m = margin.max(0.0);
    qlo -= Vec3::new(m, m, m + caster_reach.max(0.0));
    qhi += Vec3::new(m, m, m);
    let size = (qhi - qlo).max(Vec3::splat(1e-3));
    // Light space → clip: x, y to [−1, 1], z to [0, 1].
    let sx = 2.0 / size.x;
    let sy = 2.0 / size.y;
    let sz = 1.0 / size.z;
    let proj = Mat4::from_cols(
        Vec4::new(sx, 0.0, 0.0, 0.0),
        Vec4::new(0.0, sy, 0.0, 0.0),
        Vec4::new(0.0, 0.0, sz, 0.0),
        Vec4::new(-(qlo.x + qhi.x) / size.x, -(qlo.y + qhi.y) / size.y, -qlo.z * sz, 1.0),
    );
    let view = Mat4::from_mat3(mt);
    Some(LightBox { view_proj: proj * view, min: qlo, max: qhi })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inside(b: &LightBox, p: Vec3) -> bool {
        let c = b.view_proj * p.extend(1.0);
        let n = c.truncate() / c.w;
        n.x.abs() <= 1.0 + 1e-5 && n.y.abs() <= 1.0 + 1e-5 && (-1e-5..=1.0 + 1e-5).contains(&n.z)
    }

    #[test]
    fn the_box_contains_every_human_head_to_foot() {
        let feet: Vec<Vec3> = (0..50).map(|i| Vec3::new((i * 7 % 23) as f32 - 11.0, 0.0, -(i as f32) * 1.3)).collect();
        for sun in [Vec3::new(0.3, 0.8, 0.4), Vec3::new(-0.9, 0.2, 0.1), Vec3::Y] {
            let b = fit_light_box(feet.iter().copied(), sun, 0.5, 0.0).unwrap();
            for &f in &feet {
                assert!(inside(&b, f) && inside(&b, f + Vec3::Y * CROWD_HEIGHT), "sun {sun}, human at {f}");
            }
        }
    }

    #[test]
    fn depth_grows_away_from_the_sun() {
        let b = fit_light_box([Vec3::ZERO, Vec3::new(5.0, 0.0, 5.0)], Vec3::new(0.0, 1.0, 0.0), 0.0, 0.0).unwrap();
        let z = |p: Vec3| (b.view_proj * p.extend(1.0)).z;
        assert!(z(Vec3::new(1.0, 1.5, 1.0)) < z(Vec3::new(1.0, 0.5, 1.0)));
    }

    #[test]
    fn the_box_is_tight() {
        // A sun straight above: the light-space box is the crowd's footprint plus the margin.
        let b = fit_light_box([Vec3::ZERO, Vec3::new(10.0, 0.0, 4.0)], Vec3::Y, 0.0, 0.0).unwrap();
        let size = b.max - b.min;
        let mut s = [size.x, size.y];
        s.sort_by(f32::total_cmp);
        assert!((s[0] - 4.0).abs() < 1e-4 && (s[1] - 10.0).abs() < 1e-4, "{size}");
        assert!((size.z - CROWD_HEIGHT).abs() < 1e-4);
    }

    #[test]
    fn no_points_or_no_sun_gives_none() {
        assert!(fit_light_box(std::iter::empty(), Vec3::Y, 0.0, 0.0).is_none());
        assert!(fit_light_box([Vec3::ZERO], Vec3::ZERO, 0.0, 0.0).is_none());
        assert!(fit_light_box([Vec3::NAN], Vec3::Y, 0.0, 0.0).is_none());
    }
}
