//! What a view needs simulated (the book's levels of simulation): a camera's ground-plane view
//! cone and its reach. Patches wholly outside it are not evaluated
//! ([`super::Population::evaluate_needed`]).

use glam::{DVec2, DVec3};

/// The part of the world a view needs simulated: patches beyond `far` or wholly outside the
/// horizontal view cone are not evaluated. Conservative: a patch is skipped only when its
/// bounding circle is outside, and the cone test is left out when the camera looks steeply
/// down (its ground footprint is then not a cone).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimulationView {
    /// Camera position and view direction, world (x, y, z) with y up; the ground plane's
    /// (x, y) is the world's (x, −z).
    pub eye: DVec3,
    /// View direction, world (x, y, z), any non-zero length; looking down by more than 45°
    /// turns the cone test off.
    pub forward: DVec3,
    /// Half the horizontal field of view, radians, in [0, π/2].
    pub half_angle: f64,
    /// Farthest distance anything is drawn (the last LOD tier, or the far plane), metres.
    pub far: f64,
}

impl SimulationView {
    /// The view's test, with what every circle shares computed once (call it once a frame).
    #[must_use]
    pub fn cone(&self) -> ViewCone {
        let flat = DVec2::new(self.forward.x, -self.forward.z);
        let horizontal = flat.length();
        let half = self.half_angle.clamp(0.0, std::f64::consts::FRAC_PI_2);
        ViewCone {
            eye: DVec2::new(self.eye.x, -self.eye.z),
            // Looking down by more than 45°, or straight down: no cone.
            direction: (horizontal >= self.forward.y.abs() && horizontal > 0.0).then(|| flat / horizontal),
            sin_half: half.sin(),
            cos_half: half.cos(),
            far: self.far,
        }
    }

    /// Whether a circle of `radius` around world point `centre` (ground plane) may be seen.
    #[must_use]
    pub fn may_see(&self, centre: DVec2, radius: f64) -> bool {
        self.cone().may_see(centre, radius)
    }
}

/// [`SimulationView`]'s test, ready to ask for many circles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ViewCone {
    eye: DVec2,
    /// The view direction on the ground (unit); `None`: every direction is in view.
    direction: Option<DVec2>,
    sin_half: f64,
    cos_half: f64,
    far: f64,
}

impl ViewCone {
    /// Whether a circle of `radius` around `centre` (ground plane) may be seen: it reaches
    /// within `far` of the eye and into the cone.
    #[must_use]
    pub fn may_see(&self, centre: DVec2, radius: f64) -> bool {
        let d = centre - self.eye;
        let distance = d.length();
        if distance - radius > self.far {
            return false;
        }
        let Some(direction) = self.direction else { return true };
        if distance <= radius {
            return true;
        }
        // The centre is θ off the view direction and the circle spans β = asin(r / distance)
        // around it: seen when θ ≤ α + β, i.e. cos θ ≥ cos(α + β) (both angles in [0, π]),
        // without inverse trigonometric functions.
        let cos_theta = d.dot(direction) / distance;
        let sin_beta = radius / distance;
        let cos_beta = (1.0 - sin_beta * sin_beta).max(0.0).sqrt();
        cos_theta >= self.cos_half * cos_beta - self.sin_half * sin_beta
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::ChaCha8Rng;
    use rand::{RngExt, SeedableRng};

    /// The oracle: points of the disc sampled densely, each seen when it lies within `far`
    /// and within the half angle of the view direction (by `atan2`, no code shared).
    fn some_point_seen(view: &SimulationView, centre: DVec2, radius: f64) -> bool {
        let eye = DVec2::new(view.eye.x, -view.eye.z);
        let heading = (-view.forward.z).atan2(view.forward.x);
        (0..=24).any(|i| {
            (0..96).any(|j| {
                let r = radius * f64::from(i) / 24.0;
                let a = std::f64::consts::TAU * f64::from(j) / 96.0;
                let p = centre + DVec2::new(a.cos(), a.sin()) * r - eye;
                let mut off = (p.y.atan2(p.x) - heading).abs() % std::f64::consts::TAU;
                if off > std::f64::consts::PI {
                    off = std::f64::consts::TAU - off;
                }
                p.length() <= view.far && (off <= view.half_angle || p.length() < 1e-9)
            })
        })
    }

    /// Never skips a circle the oracle sees (conservative), and skips most of those it does
    /// not see (it culls).
    #[test]
    fn a_circle_any_point_of_which_is_in_view_is_kept() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let (mut seen, mut culled, mut unseen) = (0, 0, 0);
        for _ in 0..4000 {
            let heading: f64 = rng.random_range(0.0..std::f64::consts::TAU);
            let view = SimulationView {
                eye: DVec3::new(rng.random_range(-50.0..50.0), 1.7, rng.random_range(-50.0..50.0)),
                forward: DVec3::new(heading.cos(), rng.random_range(-0.3..0.0), -heading.sin()),
                half_angle: rng.random_range(0.2..1.2),
                far: rng.random_range(20.0..200.0),
            };
            let cone = view.cone();
            let centre = DVec2::new(rng.random_range(-250.0..250.0), rng.random_range(-250.0..250.0));
            let radius = rng.random_range(0.5..20.0);
            let kept = cone.may_see(centre, radius);
            if some_point_seen(&view, centre, radius) {
                seen += 1;
                assert!(kept, "{view:?}: a circle at {centre} r {radius} in view was skipped");
            } else {
                unseen += 1;
                culled += usize::from(!kept);
            }
        }
        assert!(seen > 200 && unseen > 2000, "{seen} seen, {unseen} not");
        assert!(culled as f64 > 0.95 * unseen as f64, "culled {culled} of {unseen} unseen");
    }

    /// Looking steeply down keeps every direction; the reach still applies.
    #[test]
    fn looking_down_keeps_every_direction_within_reach() {
        let view = SimulationView {
            eye: DVec3::new(0.0, 50.0, 0.0),
            forward: DVec3::new(0.3, -0.95, 0.0),
            half_angle: 0.5,
            far: 100.0,
        };
        assert!(view.may_see(DVec2::new(-60.0, 0.0), 1.0), "behind the camera, but looking down");
        assert!(!view.may_see(DVec2::new(-160.0, 0.0), 1.0), "beyond the reach");
    }
}
