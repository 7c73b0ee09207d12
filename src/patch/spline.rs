//! Clamped cubic splines in time: the curve of least squared acceleration through given
//! points at given times with given end velocities. Used to lay out a trajectory's particle
//! chain before collision avoidance.

use glam::Vec2;

/// Evaluates the clamped cubic spline through `points` at `times` (strictly increasing),
/// with velocity `v0` at the first and `v1` at the last point, at each time in `at`.
#[must_use]
pub fn clamped_spline(times: &[f64], points: &[Vec2], v0: Vec2, v1: Vec2, at: &[f64]) -> Vec<Vec2> {
    let n = points.len();
    debug_assert_eq!(times.len(), n);
    if n < 2 {
        return at.iter().map(|_| points.first().copied().unwrap_or(Vec2::ZERO)).collect();
    }
    // Slopes m_i at the knots: m_0 = v0, m_{n-1} = v1, interior from C² continuity
    // (tridiagonal system solved by the Thomas algorithm).
    let h: Vec<f64> = times.windows(2).map(|w| (w[1] - w[0]).max(1e-9)).collect();
    let p: Vec<glam::DVec2> = points.iter().map(|q| q.as_dvec2()).collect();
    let delta: Vec<glam::DVec2> = (0..n - 1).map(|i| (p[i + 1] - p[i]) / h[i]).collect();
    let mut m = vec![glam::DVec2::ZERO; n];
    m[0] = v0.as_dvec2();
    m[n - 1] = v1.as_dvec2();
    if n > 2 {
        let k = n - 2;
        let mut diag = vec![0.0; k];
        let mut upper = vec![0.0; k];
        let mut lower = vec![0.0; k];
        let mut rhs = vec![glam::DVec2::ZERO; k];
        for r in 0..k {
            let i = r + 1;
            lower[r] = h[i];
            diag[r] = 2.0 * (h[i - 1] + h[i]);
            upper[r] = h[i - 1];
            rhs[r] = 3.0 * (delta[i - 1] * h[i] + delta[i] * h[i - 1]);
        }
        rhs[0] -= m[0] * lower[0];
        rhs[k - 1] -= m[n - 1] * upper[k - 1];
        for r in 1..k {
            let w = lower[r] / diag[r - 1];
            diag[r] -= w * upper[r - 1];
            rhs[r] = rhs[r] - rhs[r - 1] * w;
        }
        m[k] = rhs[k - 1] / diag[k - 1];
        for r in (0..k - 1).rev() {
            m[r + 1] = (rhs[r] - m[r + 2] * upper[r]) / diag[r];
        }
    }
    at.iter()
        .map(|&t| {
            let i = times.partition_point(|&x| x <= t).clamp(1, n - 1) - 1;
            let s = ((t - times[i]) / h[i]).clamp(0.0, 1.0);
            let (s2, s3) = (s * s, s * s * s);
            let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
            let h10 = s3 - 2.0 * s2 + s;
            let h01 = -2.0 * s3 + 3.0 * s2;
            let h11 = s3 - s2;
            (p[i] * h00 + m[i] * (h10 * h[i]) + p[i + 1] * h01 + m[i + 1] * (h11 * h[i])).as_vec2()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_through_points_with_end_velocities() {
        let times = [0.0, 2.0, 5.0];
        let points = [Vec2::ZERO, Vec2::new(2.0, 1.0), Vec2::new(5.0, 0.0)];
        let v0 = Vec2::X;
        let v1 = Vec2::new(1.0, -0.5);
        let at = [0.0, 1e-4, 2.0, 5.0 - 1e-4, 5.0];
        let q = clamped_spline(&times, &points, v0, v1, &at);
        assert!(q[0].distance(points[0]) < 1e-6);
        assert!(q[2].distance(points[1]) < 1e-5);
        assert!(q[4].distance(points[2]) < 1e-5);
        assert!(((q[1] - q[0]) / 1e-4).distance(v0) < 1e-2);
        assert!(((q[4] - q[3]) / 1e-4).distance(v1) < 1e-2);
    }

    #[test]
    fn straight_constant_speed_stays_straight() {
        let times = [0.0, 4.0];
        let points = [Vec2::ZERO, Vec2::new(4.0, 0.0)];
        let at: Vec<f64> = (0..=8).map(|i| i as f64 * 0.5).collect();
        let q = clamped_spline(&times, &points, Vec2::X, Vec2::X, &at);
        for (t, p) in at.iter().zip(&q) {
            assert!((p.x - *t as f32).abs() < 1e-5 && p.y.abs() < 1e-6);
        }
    }
}
