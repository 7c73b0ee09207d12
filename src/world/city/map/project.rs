//! The equirectangular projection of WGS84 lon/lat to local metres.

use glam::DVec2;

/// Mean Earth radius (IUGG), metres.
pub const EARTH_RADIUS: f64 = 6_371_008.8;

/// Equirectangular projection of `(lon, lat)` degrees about `origin` (degrees), in metres.
#[must_use]
pub fn project_lonlat(p: DVec2, origin: (f64, f64)) -> DVec2 {
    let (lon0, lat0) = origin;
    let k = EARTH_RADIUS * std::f64::consts::PI / 180.0;
    DVec2::new(k * (p.x - lon0) * lat0.to_radians().cos(), k * (p.y - lat0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_is_metres_about_the_origin() {
        let o = (2.35, 48.85);
        assert_eq!(project_lonlat(DVec2::new(2.35, 48.85), o), DVec2::ZERO);
        // One degree of latitude is R·π/180 ≈ 111 195 m.
        let north = project_lonlat(DVec2::new(2.35, 48.86), o);
        assert!((north.y - 1111.95).abs() < 0.01, "{north}");
        let east = project_lonlat(DVec2::new(2.36, 48.85), o);
        assert!((east.x - 1111.95 * 48.85f64.to_radians().cos()).abs() < 0.01, "{east}");
    }
}
