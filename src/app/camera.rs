//! The viewer's camera: walk (eye at 1.7 m, WASD + mouse, a run key), fly (an overview, up to
//! 30 m/s) and auto-walk along the street. Pure and frame-rate independent: velocities ease
//! towards their targets with `1 − e^(−k·dt)`, so the same input held for the same time
//! moves the camera the same way at 20 or 200 frames per second.
//!
//! Positions are world f64 (x east, y up, z = −north, the render frame's axes).

use glam::{DVec2, DVec3, Vec2};
use serde::{Deserialize, Serialize};

/// How the camera moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CameraMode {
    /// On foot, eye at [`EYE_HEIGHT`].
    Walk,
    /// Free flight.
    Fly,
    /// Walks along the street (+x) by itself; the mouse still looks around.
    AutoWalk,
}

/// Eye height when walking, metres above the ground.
pub const EYE_HEIGHT: f64 = 1.7;
pub const WALK_SPEED: f64 = 1.4;
pub const RUN_SPEED: f64 = 4.0;
/// Fastest flight, m/s (the run key's doubling included).
pub const MAX_FLY_SPEED: f64 = 30.0;
/// Easing rate of the velocity, 1/s.
const EASE: f64 = 8.0;
/// Street middle (z) auto-walk keeps to: the south sidewalk of the shipped street.
const AUTO_WALK_Z: f64 = -6.0;
/// Auto-walk keeps at least this far from walkers ahead, m (a body's width and a margin: at
/// eye height nobody's head fills the view).
pub const CLEAR: f64 = 1.6;
/// How far ahead auto-walk looks for walkers, m.
const LOOK_AHEAD: f64 = 8.0;
/// Lanes auto-walk may take, m either side of [`AUTO_WALK_Z`], and how many each side.
const LANE_SPAN: f64 = 2.5;
const LANES: i32 = 10;
/// Rate at which auto-walk moves to its lane, 1/s.
const LANE_RATE: f64 = 3.0;

/// Where auto-walk goes to keep clear of walkers ([`CameraRig::keep_clear`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clearance {
    /// The lane (z) it moves to.
    pub lane: f64,
    /// Its speed along the street at most, m/s.
    pub speed: f64,
}

/// What the user asks this frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CameraInput {
    /// −1..1 each: forward/back, right/left, up/down (fly only).
    pub forward: f32,
    pub right: f32,
    pub up: f32,
    pub run: bool,
    /// Mouse motion, radians of yaw and pitch.
    pub look: Vec2,
}

/// The camera's state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraRig {
    /// Walk, fly or auto-walk.
    pub mode: CameraMode,
    /// Eye position, world metres (y = [`EYE_HEIGHT`] on foot, 0.5–400 m in flight).
    pub position: DVec3,
    /// Radians: yaw about +y (0 looks along +x), pitch up.
    pub yaw: f64,
    /// Pitch, radians above the horizon, within ±1.45.
    pub pitch: f64,
    /// Current velocity, m/s, eased towards the input's target velocity.
    pub velocity: DVec3,
    /// Fly speed at full stick, m/s (clamped to [`MAX_FLY_SPEED`]).
    pub fly_speed: f64,
    /// Auto-walk's way around the walkers ahead, from the last [`CameraRig::keep_clear`].
    #[serde(skip)]
    pub clearance: Option<Clearance>,
}

impl Default for CameraRig {
    fn default() -> Self {
        Self {
            mode: CameraMode::AutoWalk,
            position: DVec3::new(0.0, EYE_HEIGHT, AUTO_WALK_Z),
            yaw: 0.0,
            pitch: -0.05,
            velocity: DVec3::ZERO,
            fly_speed: 12.0,
            clearance: None,
        }
    }
}

impl CameraRig {
    /// Unit view direction.
    #[must_use]
    pub fn forward(&self) -> DVec3 {
        DVec3::new(self.yaw.cos() * self.pitch.cos(), self.pitch.sin(), -self.yaw.sin() * self.pitch.cos())
    }

    /// A point the camera looks at.
    #[must_use]
    pub fn target(&self) -> DVec3 {
        self.position + self.forward()
    }

    /// Switches mode; walking puts the eye back at its height.
    pub fn set_mode(&mut self, mode: CameraMode) {
        self.mode = mode;
        if mode != CameraMode::Fly {
            self.position.y = EYE_HEIGHT;
            self.pitch = self.pitch.clamp(-0.6, 0.6);
        } else if self.position.y < 10.0 {
            self.position.y = 25.0;
            self.pitch = -0.5;
        }
    }

    /// Auto-walk's way around the walkers at `walkers` (x, z in the camera's frame; the others
    /// are ignored): of the lanes across its sidewalk, the one with fewest walkers ahead
    /// within [`CLEAR`] of it (the nearer ones weigh more; a lane near the current one and the
    /// sidewalk's middle wins ties), and a speed that stops [`CLEAR`] behind a walker in that
    /// lane. Used by the next [`CameraRig::update`]; other modes ignore it.
    pub fn keep_clear(&mut self, walkers: &[DVec2]) {
        if self.mode != CameraMode::AutoWalk {
            self.clearance = None;
            return;
        }
        let (x, z) = (self.position.x, self.position.z);
        let ahead: Vec<(f64, f64)> = walkers
            .iter()
            .filter(|w| w.is_finite())
            .map(|w| (w.x - x, w.y))
            .filter(|&(dx, _)| dx > -0.5 && dx < LOOK_AHEAD)
            .collect();
        let crowd = |lane: f64| -> f64 {
            ahead
                .iter()
                .map(|&(dx, wz)| {
                    let off = (wz - lane).abs();
                    if off < CLEAR { (CLEAR - off) * (1.0 - dx.max(0.0) / LOOK_AHEAD) } else { 0.0 }
                })
                .sum()
        };
        let (_, lane) = (-LANES..=LANES)
            .map(|k| AUTO_WALK_Z + f64::from(k) * LANE_SPAN / f64::from(LANES))
            .map(|lane| (10.0 * crowd(lane) + 0.2 * (lane - z).abs() + 0.1 * (lane - AUTO_WALK_Z).abs(), lane))
            .fold((f64::INFINITY, AUTO_WALK_Z), |best, c| if c.0 < best.0 { c } else { best });
        // The nearest walker ahead that the camera, on its way to the lane, would meet.
        let (lo, hi) = (z.min(lane) - 0.5 * CLEAR, z.max(lane) + 0.5 * CLEAR);
        let gap = ahead
            .iter()
            .filter(|&&(dx, wz)| dx > 0.0 && (lo..=hi).contains(&wz))
            .map(|&(dx, _)| dx)
            .fold(f64::INFINITY, f64::min);
        let speed = WALK_SPEED * ((gap - CLEAR) / CLEAR).clamp(0.0, 1.0);
        self.clearance = Some(Clearance { lane, speed });
    }

    /// Advances by `dt` seconds (non-finite or negative `dt` is taken as 0; long stalls are
    /// cut to 0.25 s so a hitch does not throw the camera far).
    pub fn update(&mut self, input: &CameraInput, dt: f64) {
        let dt = if dt.is_finite() { dt.clamp(0.0, 0.25) } else { 0.0 };
        let look = if input.look.is_finite() { input.look.as_dvec2() } else { glam::DVec2::ZERO };
        self.yaw = (self.yaw - look.x).rem_euclid(std::f64::consts::TAU);
        self.pitch = (self.pitch - look.y).clamp(-1.45, 1.45);
        let flat = DVec3::new(self.yaw.cos(), 0.0, -self.yaw.sin());
        let right = DVec3::new(self.yaw.sin(), 0.0, self.yaw.cos());
        let axis = |v: f32| if v.is_finite() { f64::from(v.clamp(-1.0, 1.0)) } else { 0.0 };
        let target = match self.mode {
            CameraMode::Walk => {
                let speed = if input.run { RUN_SPEED } else { WALK_SPEED };
                (flat * axis(input.forward) + right * axis(input.right)).clamp_length_max(1.0) * speed
            }
            CameraMode::Fly => {
                let speed = self.fly_speed.clamp(0.0, MAX_FLY_SPEED) * if input.run { 2.0 } else { 1.0 };
                let wish = self.forward() * axis(input.forward) + right * axis(input.right) + DVec3::Y * axis(input.up);
                wish.clamp_length_max(1.0) * speed.min(MAX_FLY_SPEED)
            }
            CameraMode::AutoWalk => {
                let speed = if input.run { RUN_SPEED } else { WALK_SPEED };
                DVec3::X * self.clearance.map_or(speed, |c| speed.min(c.speed))
            }
        };
        let k = 1.0 - (-EASE * dt).exp();
        // Exact integral of the eased velocity over the step, so the distance covered does not
        // depend on how the time is cut into frames.
        let v0 = self.velocity;
        let v1 = v0 + (target - v0) * k;
        let travelled = target * dt - (target - v0) * (k / EASE);
        self.velocity = v1;
        self.position += travelled;
        match self.mode {
            CameraMode::Fly => self.position.y = self.position.y.clamp(0.5, 400.0),
            CameraMode::Walk => self.position.y = EYE_HEIGHT,
            CameraMode::AutoWalk => {
                self.position.y = EYE_HEIGHT;
                // To the lane clear of walkers, or drift back to the sidewalk.
                let (lane, rate) = self.clearance.map_or((AUTO_WALK_Z, 1.0), |c| (c.lane, LANE_RATE));
                self.position.z += (lane - self.position.z) * (1.0 - (-rate * dt).exp());
            }
        }
    }

    /// Speed along the street (x), m/s, signed: what the world's prefetch looks ahead with.
    #[must_use]
    pub fn street_speed(&self) -> f64 {
        self.velocity.x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(rig: &mut CameraRig, input: CameraInput, seconds: f64, fps: f64) {
        let steps = (seconds * fps).round() as usize;
        for _ in 0..steps {
            rig.update(&input, 1.0 / fps);
        }
    }

    /// Runs auto-walk for `seconds` past `walkers` (x, z; each moving at its velocity), and
    /// returns the closest any came to the eye ahead of it (behind does not show).
    fn walk_past(walkers: &[(DVec2, DVec2)], seconds: f64) -> (f64, CameraRig) {
        let mut rig = CameraRig::default();
        let mut closest = f64::INFINITY;
        let fps = 60.0;
        for step in 0..(seconds * fps) as usize {
            let t = step as f64 / fps;
            let now: Vec<DVec2> = walkers.iter().map(|(p, v)| *p + *v * t).collect();
            rig.keep_clear(&now);
            rig.update(&CameraInput::default(), 1.0 / fps);
            let eye = DVec2::new(rig.position.x, rig.position.z);
            for w in &now {
                if w.x > eye.x {
                    closest = closest.min(w.distance(eye));
                }
            }
        }
        (closest, rig)
    }

    #[test]
    fn auto_walk_steps_around_a_walker_in_its_way() {
        let standing = [(DVec2::new(5.0, AUTO_WALK_Z), DVec2::ZERO)];
        let (closest, rig) = walk_past(&standing, 10.0);
        assert!(closest > CLEAR * 0.9, "came {closest:.2} m close");
        assert!(rig.position.x > 8.0, "and went on past it: x = {:.1}", rig.position.x);
        // Oncoming, head-on in its lane.
        let oncoming = [(DVec2::new(12.0, AUTO_WALK_Z), DVec2::new(-1.3, 0.0))];
        let (closest, _) = walk_past(&oncoming, 10.0);
        assert!(closest > CLEAR * 0.8, "came {closest:.2} m close");
    }

    #[test]
    fn auto_walk_waits_behind_a_wall_of_walkers() {
        let wall: Vec<(DVec2, DVec2)> =
            (-12..=12).map(|k| (DVec2::new(6.0, AUTO_WALK_Z + f64::from(k) * 0.3), DVec2::ZERO)).collect();
        let (closest, rig) = walk_past(&wall, 10.0);
        assert!(closest > CLEAR * 0.9, "came {closest:.2} m close");
        assert!(rig.position.x < 6.0 - CLEAR * 0.9, "stopped before them: x = {:.2}", rig.position.x);
    }

    #[test]
    fn with_nobody_about_auto_walk_keeps_to_the_sidewalk() {
        let (_, rig) = walk_past(&[], 5.0);
        assert!((rig.position.z - AUTO_WALK_Z).abs() < 1e-9);
        assert!((rig.position.x - WALK_SPEED * 5.0).abs() < 0.3, "x = {}", rig.position.x);
    }

    #[test]
    fn motion_does_not_depend_on_the_frame_rate() {
        let input = CameraInput { forward: 1.0, right: 0.3, ..Default::default() };
        for mode in [CameraMode::Walk, CameraMode::Fly, CameraMode::AutoWalk] {
            let mut slow = CameraRig { mode, ..CameraRig::default() };
            let mut fast = slow.clone();
            run(&mut slow, input, 3.0, 20.0);
            run(&mut fast, input, 3.0, 240.0);
            let gap = (slow.position - fast.position).length();
            assert!(gap < 0.02, "{mode:?}: {gap} m apart after 3 s at 20 vs 240 fps");
            assert!((slow.velocity - fast.velocity).length() < 1e-9);
        }
    }

    #[test]
    fn speeds_and_heights_hold() {
        let mut rig = CameraRig { mode: CameraMode::Walk, ..CameraRig::default() };
        run(&mut rig, CameraInput { forward: 1.0, run: true, ..Default::default() }, 3.0, 60.0);
        assert!((rig.velocity.length() - RUN_SPEED).abs() < 1e-3);
        assert_eq!(rig.position.y, EYE_HEIGHT);
        rig.set_mode(CameraMode::Fly);
        rig.fly_speed = 1000.0;
        run(&mut rig, CameraInput { forward: 1.0, run: true, ..Default::default() }, 5.0, 60.0);
        assert!(rig.velocity.length() <= MAX_FLY_SPEED + 1e-9, "{}", rig.velocity.length());
    }

    #[test]
    fn bad_input_never_makes_nan() {
        let mut rig = CameraRig::default();
        let input = CameraInput { forward: f32::NAN, right: f32::INFINITY, up: -f32::NAN, run: false, look: Vec2::NAN };
        rig.update(&input, f64::NAN);
        rig.update(&input, 1e300);
        rig.update(&input, -1.0);
        assert!(rig.position.is_finite() && rig.velocity.is_finite() && rig.yaw.is_finite() && rig.pitch.is_finite());
    }
}
