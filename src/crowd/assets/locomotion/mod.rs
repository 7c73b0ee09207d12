//! Procedural skeletal animations for the human templates (book 7.4: the motion kits' clips):
//! walk and run cycles at any speed with planted feet, idle, talk, sit, and arm variants
//! (hand in the pocket, holding a phone) layered over them with
//! [`crate::crowd::assets::animation::layer_clip`].
//!
//! Gait model (per gait cycle = two steps):
//! * walk: cycle frequency `f = 0.80 · v^0.5 · √(L₀/L)` Hz (cadence grows as the square root
//!   of speed, scaled for leg length `L` at equal Froude number, L₀ = 0.926 m), stride
//!   `S = v / f`, stance fraction `β = 0.67 − 0.06 v̂` (double support shrinks with speed);
//! * run: `f = 1.25 · v^0.15 · √(L₀/L)`, `S = v / f`, `β = 0.44 − 0.06 (v̂ − 2.5)` (< 0.5: a
//!   flight phase).
//!
//! `v̂ = v·√(L₀/L)` is the speed at the reference leg's Froude number; the foot rolls further
//! (stronger heel strike, earlier heel-off, higher toe-off) as it grows.
//!
//! Feet: each stance rolls heel → flat → toes. The ground contact point (heel, then toes) is
//! fixed in the world: in the clip's in-place frame it moves backwards at exactly `v`. The legs
//! are solved with analytic two-bone IK from the hip to the planned ankle; the pelvis is
//! lowered where a leg could not reach (smoothly), which produces the walk's bob.

use std::f32::consts::{PI, TAU};

use glam::{EulerRot, Quat, Vec3};

use crate::crowd::assets::animation::{Clip, JointMask, Keyframe, Side};
use crate::crowd::assets::skeleton::{Proportions, Skeleton, Transform};

/// Keyframe rate of the skeletal clips, Hz.
pub const KEYFRAME_RATE: f32 = 30.0;
/// Speed range [`walk`] accepts (clamped), m/s.
pub const WALK_RANGE: (f32, f32) = (0.2, 2.6);
/// Speed range [`run`] accepts (clamped), m/s.
pub const RUN_RANGE: (f32, f32) = (1.8, 7.0);
/// Hip height of the reference (man) template the gait formulas were fitted for, m.
const REFERENCE_LEG: f32 = 0.52 * 1.78;
/// Legs never fully straighten: IK targets are kept within this fraction of the leg's length
/// (walks; runs keep a little more knee bend, which also keeps the keyframe interpolation of
/// the fast-swinging stance leg from dipping the foot into the ground).
const REACH: f32 = 0.99;
const RUN_REACH: f32 = 0.985;

/// Walk speeds of the library: every 0.1 m/s from 0.5 to 2.0.
#[must_use]
pub fn walk_speeds() -> Vec<f32> {
    (5..=20).map(|k| k as f32 / 10.0).collect()
}

/// Run speeds of the library: every 0.25 m/s from 2.5 to 4.0.
#[must_use]
pub fn run_speeds() -> Vec<f32> {
    (10..=16).map(|k| k as f32 / 4.0).collect()
}

/// Parameters of a gait cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gait {
    /// m/s.
    pub speed: f32,
    /// Gait cycles (strides) per second.
    pub frequency: f32,
    /// Distance travelled per cycle, m (`speed / frequency`).
    pub stride: f32,
    /// Fraction of the cycle a foot is on the ground.
    pub stance: f32,
    pub running: bool,
}

fn leg_scale(p: &Proportions) -> f32 {
    let leg = (p.leg_fraction * p.height).max(0.1);
    (REFERENCE_LEG / leg).sqrt()
}

fn clamp_speed(v: f32, range: (f32, f32)) -> f32 {
    if v.is_finite() { v.clamp(range.0, range.1) } else { range.0 }
}

/// The walking gait at `speed` (clamped to [`WALK_RANGE`]).
#[must_use]
pub fn walk_gait(p: &Proportions, speed: f32) -> Gait {
    let v = clamp_speed(speed, WALK_RANGE);
    let frequency = 0.80 * v.powf(0.5) * leg_scale(p);
    Gait {
        speed: v,
        frequency,
        stride: v / frequency,
        stance: (0.67 - 0.06 * v * leg_scale(p)).clamp(0.53, 0.7),
        running: false,
    }
}

/// The running gait at `speed` (clamped to [`RUN_RANGE`]).
#[must_use]
pub fn run_gait(p: &Proportions, speed: f32) -> Gait {
    let v = clamp_speed(speed, RUN_RANGE);
    let frequency = 1.25 * v.powf(0.15) * leg_scale(p);
    Gait {
        speed: v,
        frequency,
        stride: v / frequency,
        stance: (0.44 - 0.06 * (v * leg_scale(p) - 2.5)).clamp(0.28, 0.46),
        running: true,
    }
}

fn smooth(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Fractions of the swing spent lifting the foot straight up and putting it straight down.
const LIFT_OFF: f32 = 0.1;
const LAND: f32 = 0.85;

fn rx(a: f32) -> Quat {
    Quat::from_rotation_x(a)
}

/// Joint indices and bind geometry of a human skeleton.
#[derive(Clone, Debug)]
struct Rig {
    n: usize,
    pelvis: usize,
    pelvis_bind: Vec3,
    spine: [usize; 3],
    neck: usize,
    head: usize,
    jaw: usize,
    legs: [Leg; 2],
    arms: [Arm; 2],
    height: f32,
}

#[derive(Clone, Copy, Debug)]
struct Leg {
    thigh: usize,
    calf: usize,
    foot: usize,
    toes: usize,
    /// Thigh joint offset in the pelvis frame.
    hip: Vec3,
    /// Knee offset from the hip, ankle offset from the knee, toes offset from the ankle.
    u1: Vec3,
    u2: Vec3,
    toe_rel: Vec3,
    /// Heel (ground point under the back of the foot) offset from the ankle.
    heel_rel: Vec3,
    /// Bind ankle height above the ground.
    ankle_y: f32,
}

#[derive(Clone, Copy, Debug)]
struct Arm {
    side: f32,
    upper: usize,
    lower: usize,
    hand: usize,
    /// Finger joints, thumb first, three phalanges each.
    fingers: [[usize; 3]; 5],
}

impl Rig {
    fn new(s: &Skeleton) -> Option<Rig> {
        let f = |name: &str| s.find(name).map(usize::from);
        let bind = s.bind_world();
        let leg = |side: Side| -> Option<Leg> {
            let sx = side.suffix();
            let (thigh, calf, foot, toes) = (
                f(&format!("thigh{sx}"))?,
                f(&format!("calf{sx}"))?,
                f(&format!("foot{sx}"))?,
                f(&format!("toes{sx}"))?,
            );
            let ankle_y = bind[foot].translation.y;
            let toe_rel = s.joints[toes].bind.translation;
            Some(Leg {
                thigh,
                calf,
                foot,
                toes,
                hip: s.joints[thigh].bind.translation,
                u1: s.joints[calf].bind.translation,
                u2: s.joints[foot].bind.translation,
                toe_rel,
                heel_rel: Vec3::new(0.0, -ankle_y, -0.3 * toe_rel.z.abs()),
                ankle_y,
            })
        };
        let arm = |side: Side| -> Option<Arm> {
            let sx = side.suffix();
            let mut fingers = [[0; 3]; 5];
            for (k, name) in ["thumb", "index", "middle", "ring", "pinky"].iter().enumerate() {
                for (p, slot) in fingers[k].iter_mut().enumerate() {
                    *slot = f(&format!("{name}_0{}{sx}", p + 1))?;
                }
            }
            Some(Arm {
                side: side.sign(),
                upper: f(&format!("upper_arm{sx}"))?,
                lower: f(&format!("lower_arm{sx}"))?,
                hand: f(&format!("hand{sx}"))?,
                fingers,
            })
        };
        let pelvis = f("pelvis")?;
        let head = f("head")?;
        Some(Rig {
            n: s.len(),
            pelvis,
            pelvis_bind: bind[pelvis].translation,
            spine: [f("spine_01")?, f("spine_02")?, f("spine_03")?],
            neck: f("neck")?,
            head,
            jaw: f("jaw")?,
            legs: [leg(Side::Left)?, leg(Side::Right)?],
            arms: [arm(Side::Left)?, arm(Side::Right)?],
            height: bind[head].translation.y.max(0.1),
        })
    }
}

/// Analytic two-bone IK: world rotations of the upper and lower bone so that the chain rooted
/// at `root` (bone vectors `u1`, `u2` in their bind frames, parent world rotation `parent`)
/// ends at `target`, bending towards `pole`. Out-of-reach targets are clamped along the
/// root→target line.
fn two_bone(root: Vec3, parent: Quat, u1: Vec3, u2: Vec3, target: Vec3, pole: Vec3) -> (Quat, Quat) {
    let (l1, l2) = (u1.length().max(1e-4), u2.length().max(1e-4));
    let d = target - root;
    let dir = d.try_normalize().unwrap_or(-Vec3::Y);
    let len = d.length().clamp((l1 - l2).abs() + 1e-4, l1 + l2 - 1e-5);
    let a = (l1 * l1 - l2 * l2 + len * len) / (2.0 * len);
    let h = (l1 * l1 - a * a).max(0.0).sqrt();
    let bend = (pole - dir * pole.dot(dir))
        .try_normalize()
        .or_else(|| dir.any_orthonormal_vector().try_normalize())
        .unwrap_or(Vec3::Z);
    let mid = root + dir * a + bend * h;
    let end = root + dir * len;
    let r1 = Quat::from_rotation_arc(parent * (u1 / l1), (mid - root).try_normalize().unwrap_or(dir)) * parent;
    let r2 = Quat::from_rotation_arc(r1 * (u2 / l2), (end - mid).try_normalize().unwrap_or(dir)) * r1;
    (r1.normalize(), r2.normalize())
}

/// A foot's planned state: ankle position (in-place frame), foot pitch (positive: heel up)
/// and the world rotation of the toes.
#[derive(Clone, Copy, Debug)]
struct FootState {
    ankle: Vec3,
    pitch: f32,
    toes: Quat,
    /// How much the pelvis must stay low enough for this foot to be reached: 1 on the
    /// ground, fading out early in the swing (a swing foot out of reach is simply lifted).
    support: f32,
}

/// Stance/swing shape of a gait.
#[derive(Clone, Copy, Debug)]
struct FootPlan {
    gait: Gait,
    /// Heel-strike dorsiflexion, radians.
    heel_strike: f32,
    /// Toe-off pitch, radians.
    toe_off: f32,
    /// End of the heel rocker and start of the toe rocker, fractions of the stance.
    flat_from: f32,
    heel_off: f32,
    /// Ankle lift at mid-swing, m.
    lift: f32,
    /// Fraction of the leg's length a stance leg may extend to.
    reach: f32,
    /// Fraction of the swing over which the lifted foot stops holding the pelvis down.
    release: f32,
}

impl FootPlan {
    fn stance(&self, leg: &Leg, phase: f32, anchor: f32, x: f32) -> FootState {
        let g = self.gait;
        let u = (phase / g.stance.max(1e-3)).clamp(0.0, 1.0);
        // The ground moves backwards under the in-place character at exactly the speed.
        let ground = -g.stride * phase;
        if u < self.heel_off {
            let pitch =
                if u < self.flat_from { -self.heel_strike * (1.0 - smooth(u / self.flat_from.max(1e-3))) } else { 0.0 };
            let heel = Vec3::new(x, 0.0, anchor + ground);
            let toes = if u < self.flat_from { rx(pitch) } else { Quat::IDENTITY };
            FootState { ankle: heel - rx(pitch) * leg.heel_rel, pitch, toes, support: 1.0 }
        } else {
            let r = (u - self.heel_off) / (1.0 - self.heel_off).max(1e-3);
            let pitch = self.toe_off * r * r;
            let toe = Vec3::new(x, leg.ankle_y + leg.toe_rel.y, anchor - leg.heel_rel.z + leg.toe_rel.z + ground);
            FootState { ankle: toe - rx(pitch) * leg.toe_rel, pitch, toes: Quat::IDENTITY, support: 1.0 }
        }
    }

    /// `phase` in [0, 1): 0 is the heel strike.
    fn state(&self, leg: &Leg, phase: f32, anchor: f32, x: f32) -> FootState {
        let g = self.gait;
        let phase = phase.rem_euclid(1.0);
        if phase <= g.stance {
            return self.stance(leg, phase, anchor, x);
        }
        let s = ((phase - g.stance) / (1.0 - g.stance).max(1e-3)).clamp(0.0, 1.0);
        let a = self.stance(leg, g.stance, anchor, x);
        let b = self.stance(leg, 0.0, anchor, x);
        // World-frame travel, relative to the landing point: the foot first lifts straight up,
        // then travels, then lands straight down, so nothing near the ground slides. In the
        // in-place frame the world stands still by moving backwards at the speed.
        let ground = g.stride * (1.0 - g.stance);
        let start = a.ankle.z - b.ankle.z - ground;
        let travel = start * (1.0 - smooth((s - LIFT_OFF) / (LAND - LIFT_OFF)));
        let z = b.ankle.z + travel + ground * (1.0 - s);
        let y = a.ankle.y + (b.ankle.y - a.ankle.y) * smooth(s) + self.lift * (PI * s).sin().powi(2);
        let pitch = a.pitch + (b.pitch - a.pitch) * smooth((s - LIFT_OFF) / (0.7 - LIFT_OFF));
        let foot = rx(pitch);
        let toes = Quat::IDENTITY.slerp(foot, smooth(s / 0.3));
        FootState { ankle: Vec3::new(x, y, z), pitch, toes, support: 1.0 - smooth(s / self.release.max(1e-3)) }
    }
}

/// Hip height allowing the leg rooted at `hip_xz` to reach `ankle` with its knee still bent.
fn reachable_hip_y(leg: &Leg, reach: f32, hip: Vec3, ankle: Vec3) -> f32 {
    let reach = reach * (leg.u1.length() + leg.u2.length());
    let dxz = Vec3::new(hip.x - ankle.x, 0.0, hip.z - ankle.z).length();
    if dxz >= reach { ankle.y + 0.1 * reach } else { ankle.y + (reach * reach - dxz * dxz).sqrt() }
}

/// Cyclic dilation then box blur of `v` by `w` samples: a smooth curve never below `v`.
fn smooth_upper(v: &[f32], w: usize) -> Vec<f32> {
    let n = v.len();
    if n == 0 {
        return Vec::new();
    }
    let at = |i: isize| v[i.rem_euclid(n as isize) as usize];
    let w = w as isize;
    let dil: Vec<f32> = (0..n as isize).map(|i| (-w..=w).map(|k| at(i + k)).fold(f32::MIN, f32::max)).collect();
    let dat = |i: isize| dil[i.rem_euclid(n as isize) as usize];
    (0..n as isize).map(|i| (-w..=w).map(|k| dat(i + k)).sum::<f32>() / (2 * w + 1) as f32).collect()
}

/// Sets the finger curl of `arm` (radians per phalanx, thumb curled less), rotating towards
/// the palm, which faces the body in the bind posture.
fn curl_fingers(rot: &mut [Quat], arm: &Arm, curl: [f32; 3]) {
    for (k, finger) in arm.fingers.iter().enumerate() {
        for (p, &j) in finger.iter().enumerate() {
            let c = curl[p];
            rot[j] = if k == 0 {
                Quat::from_rotation_z(-arm.side * 0.5 * c) * rx(0.3 * c)
            } else {
                Quat::from_rotation_z(-arm.side * c * (1.0 + 0.08 * k as f32))
            };
        }
    }
}

fn make_clip(name: String, speed: f32, duration: f32, rig_n: usize, mut frame: impl FnMut(f32) -> Keyframe) -> Clip {
    let duration = if duration.is_finite() && duration > 1e-3 { duration } else { 1.0 };
    let intervals = ((duration * KEYFRAME_RATE).round() as usize).max(1);
    let keyframes: Vec<Keyframe> = (0..=intervals)
        .map(|k| {
            let mut kf = frame(k as f32 / intervals as f32);
            kf.rotations.resize(rig_n, Quat::IDENTITY);
            kf
        })
        .collect();
    Clip { name, duration, speed, frequency: intervals as f32 / duration, keyframes, looping: true }
}

/// Legs of a posture from foot targets: IK for both legs, with the pelvis at `pelvis`
/// (world translation) and rotation `pelvis_rot`.
fn solve_legs(rig: &Rig, rot: &mut [Quat], pelvis: Vec3, pelvis_rot: Quat, feet: &[FootState; 2]) {
    for (leg, foot) in rig.legs.iter().zip(feet) {
        let hip = pelvis + pelvis_rot * leg.hip;
        let pole = pelvis_rot * Vec3::Z;
        let (thigh, calf) = two_bone(hip, pelvis_rot, leg.u1, leg.u2, foot.ankle, pole);
        let foot_world = rx(foot.pitch);
        rot[leg.thigh] = (pelvis_rot.conjugate() * thigh).normalize();
        rot[leg.calf] = (thigh.conjugate() * calf).normalize();
        rot[leg.foot] = (calf.conjugate() * foot_world).normalize();
        rot[leg.toes] = (foot_world.conjugate() * foot.toes).normalize();
    }
}

fn bind_clip(name: &str, skeleton: &Skeleton, speed: f32) -> Clip {
    let mut c = Clip::bind(name, skeleton.len());
    c.speed = speed;
    c
}

/// A walk cycle at `speed` m/s (clamped to [`WALK_RANGE`]), one gait cycle long, looping.
/// Precondition: `skeleton` is a [`Skeleton::human`] (other skeletons get a bind clip).
#[must_use]
pub fn walk(skeleton: &Skeleton, proportions: &Proportions, speed: f32) -> Clip {
    cycle(skeleton, walk_gait(proportions, speed))
}

/// A run cycle at `speed` m/s (clamped to [`RUN_RANGE`]), with a flight phase, looping.
/// Precondition: as [`walk`].
#[must_use]
pub fn run(skeleton: &Skeleton, proportions: &Proportions, speed: f32) -> Clip {
    cycle(skeleton, run_gait(proportions, speed))
}

/// The gait cycle clip of `gait`.
#[must_use]
pub fn cycle(skeleton: &Skeleton, gait: Gait) -> Clip {
    let name = if gait.running { format!("run_{:.2}ms", gait.speed) } else { format!("walk_{:.1}ms", gait.speed) };
    let Some(rig) = Rig::new(skeleton) else { return bind_clip(&name, skeleton, gait.speed) };
    let v = gait.speed;
    let run = gait.running;
    // Speed at the equivalent Froude number for the reference leg: the foot roll follows it.
    let hip_h = (rig.pelvis_bind.y + rig.legs[0].hip.y).max(0.1);
    let vn = v * (REFERENCE_LEG / hip_h).sqrt();
    let plan = if run {
        FootPlan {
            gait,
            heel_strike: 12f32.to_radians(),
            toe_off: (55.0 + 5.0 * (vn - 2.5)).min(68.0).to_radians(),
            flat_from: 0.1,
            heel_off: 0.35,
            lift: 0.16 + 0.04 * (v - 2.5),
            reach: RUN_REACH,
            release: 0.04,
        }
    } else {
        FootPlan {
            gait,
            heel_strike: (6.0 + 8.0 * vn).min(24.0).to_radians(),
            toe_off: (40.0 + 15.0 * vn).min(72.0).to_radians(),
            flat_from: 0.15,
            heel_off: (0.55 - 0.1 * vn).clamp(0.35, 0.5),
            lift: 0.035 + 0.02 * v,
            reach: REACH,
            release: 0.12,
        }
    };
    let h = rig.height;
    let leg_len = rig.legs[0].u1.length() + rig.legs[0].u2.length();
    // Desired pelvis height (before the reach constraint lowers it): a walk keeps the knees
    // slightly bent; a run is lowest at mid-stance (11.5 % of the leg down) and highest in
    // flight, bobbing a little less at high speed (the landing dips deeper there).
    let bob = (0.085 - 0.01 * (vn - 2.5)).clamp(0.06, 0.085);
    let base_y = |phase: f32| -> f32 {
        if run {
            -(0.115 - bob) * leg_len - bob * leg_len * (2.0 * TAU * (phase - 0.5 * gait.stance)).cos()
        } else {
            -0.015 * leg_len
        }
    };
    let sway = if run { 0.008 } else { (0.035 - 0.012 * v).clamp(0.01, 0.03) };
    let yaw_amp = if run { 7f32 } else { (3.0 + 3.0 * v).min(9.0) }.to_radians();
    let list_amp = if run { 3f32 } else { 2.0 + 1.0 * v }.to_radians();
    let lean = if run { 8.0 + 2.0 * (v - 2.5) } else { 1.5 + 1.5 * v }.to_radians();
    let foot_x: [f32; 2] = [rig.legs[0].hip.x * 0.85, rig.legs[1].hip.x * 0.85];
    // Where the heel lands (in-place z at heel strike): the one needing the least pelvis drop
    // over the stance, the middle of the best ones.
    let anchor = {
        let leg = &rig.legs[0];
        let mut scores = Vec::new();
        for k in -40..=40 {
            let c = k as f32 * 0.01 * h;
            let mut worst = 0.0_f32;
            for i in 0..=24 {
                let phase = gait.stance * i as f32 / 24.0;
                let foot = plan.stance(leg, phase, c, foot_x[0]);
                let hip = rig.pelvis_bind + Vec3::new(0.0, base_y(phase), 0.0) + leg.hip;
                worst = worst.max(hip.y - reachable_hip_y(leg, plan.reach, hip, foot.ankle));
            }
            scores.push((c, worst));
        }
        let best = scores.iter().map(|s| s.1).fold(f32::MAX, f32::min);
        let good: Vec<f32> = scores.iter().filter(|s| s.1 <= best + 1e-3).map(|s| s.0).collect();
        good.get(good.len() / 2).copied().unwrap_or(0.0)
    };
    let pelvis_rot = |phase: f32| -> Quat {
        let a = TAU * phase;
        Quat::from_rotation_y(-yaw_amp * a.cos()) * Quat::from_rotation_z(list_amp * a.sin())
    };
    let feet_at = |phase: f32| -> [FootState; 2] {
        [plan.state(&rig.legs[0], phase, anchor, foot_x[0]), plan.state(&rig.legs[1], phase + 0.5, anchor, foot_x[1])]
    };
    // Pelvis drop needed so that both legs reach their targets, then smoothed (never less).
    let samples = ((KEYFRAME_RATE / gait.frequency.max(0.1)).round() as usize).max(8) * 2;
    let drops: Vec<f32> = (0..samples)
        .map(|i| {
            let phase = i as f32 / samples as f32;
            let p = rig.pelvis_bind + Vec3::new(sway * (TAU * phase).sin(), base_y(phase), 0.0);
            let r = pelvis_rot(phase);
            let feet = feet_at(phase);
            rig.legs.iter().zip(&feet).fold(0.0_f32, |d, (leg, f)| {
                let hip = p + r * leg.hip;
                d.max(f.support * (hip.y - reachable_hip_y(leg, plan.reach, hip, f.ankle)))
            })
        })
        .collect();
    // Runs smooth less, so that the landing's dip does not flatten the flight.
    let drops = smooth_upper(&drops, if run { 1 } else { samples / 24 + 1 });
    // Sampled at twice the keyframe rate; the max of the two neighbours never undershoots.
    let drop_at = |phase: f32| -> f32 {
        let i = ((phase.rem_euclid(1.0) * samples as f32).floor() as usize).min(samples - 1);
        drops[i].max(drops[(i + 1) % samples])
    };
    let arm_amp = if run { 30f32 } else { 8.0 + 10.0 * v }.to_radians();
    let elbow = if run { 80f32 } else { 12.0 + 4.0 * v }.to_radians();
    let curl = if run { [0.9, 1.0, 0.8] } else { [0.25, 0.3, 0.2] };
    make_clip(name, v, 1.0 / gait.frequency, rig.n, |phase| {
        let mut rot = vec![Quat::IDENTITY; rig.n];
        let a = TAU * phase;
        let root = Vec3::new(sway * a.sin(), base_y(phase) - drop_at(phase), 0.0);
        let pr = pelvis_rot(phase);
        rot[rig.pelvis] = pr;
        solve_legs(&rig, &mut rot, rig.pelvis_bind + root, pr, &feet_at(phase));
        // Torso: counter-rotate the pelvis yaw (shoulders slightly opposite), keep the chest
        // level, lean forward; the head keeps looking ahead.
        let twist = (yaw_amp * 1.4) * a.cos() / 3.0;
        let level = -list_amp * a.sin() / 3.0;
        for (k, &j) in rig.spine.iter().enumerate() {
            let pitch = if k == 0 { lean } else { 0.0 };
            rot[j] = Quat::from_euler(EulerRot::YXZ, twist, pitch, level);
        }
        rot[rig.neck] = Quat::from_euler(EulerRot::YXZ, -0.2 * yaw_amp * a.cos(), -0.5 * lean, 0.0);
        rot[rig.head] = Quat::from_euler(EulerRot::YXZ, -0.2 * yaw_amp * a.cos(), -0.4 * lean, 0.0);
        // Arms swing opposite to the legs: the left arm is back when the left foot strikes.
        for arm in &rig.arms {
            let arm_phase = if arm.side > 0.0 { a } else { a + PI };
            let swing = -arm_amp * (arm_phase - 0.1).cos();
            rot[arm.upper] = rx(-swing) * Quat::from_rotation_z(arm.side * 0.03);
            rot[arm.lower] = rx(-(elbow + 0.5 * swing.max(0.0)));
            rot[arm.hand] = rx(-0.1);
            curl_fingers(&mut rot, arm, curl);
        }
        Keyframe { root, rotations: rot }
    })
}

/// Idle-like in-place body motion shared by [`idle`] and [`talk`]: weight shift from one leg
/// to the other (feet planted by IK), breathing, small head motion. `phase` in [0, 1] over
/// `duration` seconds; frequencies are whole multiples of the cycle so it loops.
fn idle_pose(rig: &Rig, phase: f32) -> Keyframe {
    let mut rot = vec![Quat::IDENTITY; rig.n];
    let a = TAU * phase;
    let leg_len = rig.legs[0].u1.length() + rig.legs[0].u2.length();
    let root = Vec3::new(0.025 * a.sin(), -0.012 * leg_len - 0.004 * (2.0 * a).cos(), 0.005 * (2.0 * a).sin());
    let pr = Quat::from_rotation_z(0.03 * a.sin()) * Quat::from_rotation_y(0.02 * (a + 0.5).sin());
    rot[rig.pelvis] = pr;
    let feet = [0, 1].map(|k| {
        let leg = &rig.legs[k];
        FootState {
            ankle: Vec3::new(leg.hip.x * 1.1, leg.ankle_y, 0.0),
            pitch: 0.0,
            toes: Quat::IDENTITY,
            support: 1.0,
        }
    });
    solve_legs(rig, &mut rot, rig.pelvis_bind + root, pr, &feet);
    // Breathing: four breaths per cycle, chest lifts a little.
    let breath = (4.0 * a).sin();
    for (k, &j) in rig.spine.iter().enumerate() {
        let level = -0.03 * a.sin() / 3.0;
        rot[j] = Quat::from_euler(EulerRot::YXZ, 0.0, -0.01 * breath * (k as f32 * 0.5), level);
    }
    rot[rig.neck] = Quat::from_euler(EulerRot::YXZ, 0.05 * (2.0 * a).sin(), 0.02 * breath, 0.0);
    rot[rig.head] = Quat::from_euler(EulerRot::YXZ, 0.08 * a.sin(), 0.03 * (3.0 * a).sin(), 0.02 * (2.0 * a).cos());
    for arm in &rig.arms {
        rot[arm.upper] = rx(0.02 * breath) * Quat::from_rotation_z(arm.side * 0.02);
        rot[arm.lower] = rx(-0.15 - 0.02 * breath);
        curl_fingers(&mut rot, arm, [0.3, 0.35, 0.25]);
    }
    Keyframe { root, rotations: rot }
}

/// Standing idle: weight shift, breathing, small head motion, 6 s loop.
#[must_use]
pub fn idle(skeleton: &Skeleton, _proportions: &Proportions) -> Clip {
    let Some(rig) = Rig::new(skeleton) else { return bind_clip("idle", skeleton, 0.0) };
    make_clip("idle".into(), 0.0, 6.0, rig.n, |phase| idle_pose(&rig, phase))
}

/// Talking: the idle plus jaw opening and closing (syllables), head nods and right-hand
/// gestures with finger motion, 4 s loop. The jaw and fingers only show with
/// [`crate::crowd::assets::animation::Detail::Full`].
#[must_use]
pub fn talk(skeleton: &Skeleton, _proportions: &Proportions) -> Clip {
    let Some(rig) = Rig::new(skeleton) else { return bind_clip("talk", skeleton, 0.0) };
    make_clip("talk".into(), 0.0, 4.0, rig.n, |phase| {
        let mut kf = idle_pose(&rig, phase);
        let a = TAU * phase;
        let rot = &mut kf.rotations;
        // About four syllables a second, their loudness varying.
        let syllable = 0.5 - 0.5 * (16.0 * a).cos();
        rot[rig.jaw] = rx(0.18 * syllable * (0.65 + 0.35 * (3.0 * a).sin()));
        rot[rig.head] *= rx(0.07 * (2.0 * a).sin().powi(3));
        let arm = rig.arms[1];
        let g = (2.0 * a).sin();
        rot[arm.upper] = rx(-(0.35 + 0.1 * g)) * Quat::from_rotation_z(arm.side * (0.15 + 0.05 * (3.0 * a).sin()));
        rot[arm.lower] = rx(-(1.2 + 0.25 * g)) * Quat::from_rotation_y(arm.side * 0.3 * (a).sin());
        rot[arm.hand] = Quat::from_rotation_z(arm.side * 0.3) * rx(0.2 * (3.0 * a).sin());
        let c = 0.35 + 0.3 * (3.0 * a).sin();
        curl_fingers(rot, &arm, [c, c * 1.2, c]);
        kf
    })
}

/// Bench seat height for an adult, m (children get it scaled with their height).
pub const BENCH_HEIGHT: f32 = 0.45;

/// Sitting on a bench ~0.45 m high: hips lowered to the seat, knees bent, feet on the ground
/// (where the legs reach), hands on the thighs, breathing, 4 s loop.
#[must_use]
pub fn sit(skeleton: &Skeleton, proportions: &Proportions) -> Clip {
    let Some(rig) = Rig::new(skeleton) else { return bind_clip("sit", skeleton, 0.0) };
    let h = proportions.height.max(0.5);
    let seat = BENCH_HEIGHT * (h / 1.75).min(1.0);
    let hip_y = seat + 0.05 * h;
    let leg = rig.legs[0];
    make_clip("sit".into(), 0.0, 4.0, rig.n, |phase| {
        let mut rot = vec![Quat::IDENTITY; rig.n];
        let a = TAU * phase;
        let root = Vec3::new(0.0, hip_y - (rig.pelvis_bind.y + leg.hip.y), -0.05 * h);
        let pr = rx(-0.08);
        rot[rig.pelvis] = pr;
        let pelvis = rig.pelvis_bind + root;
        for l in &rig.legs {
            let hip = pelvis + pr * l.hip;
            let ankle = Vec3::new(hip.x * 1.15, l.ankle_y, hip.z + l.u1.length() + 0.04 * h);
            let (thigh, calf) = two_bone(hip, pr, l.u1, l.u2, ankle, Vec3::new(0.0, 1.0, 1.0));
            rot[l.thigh] = pr.conjugate() * thigh;
            rot[l.calf] = thigh.conjugate() * calf;
            rot[l.foot] = calf.conjugate();
        }
        let breath = (a).sin();
        rot[rig.spine[0]] = rx(0.12 - 0.01 * breath);
        rot[rig.spine[2]] = rx(-0.01 * breath);
        rot[rig.head] = Quat::from_rotation_y(0.1 * (2.0 * a).sin()) * rx(0.05);
        for arm in &rig.arms {
            rot[arm.upper] = rx(-0.45) * Quat::from_rotation_z(arm.side * 0.05);
            rot[arm.lower] = rx(-0.75 - 0.02 * breath);
            curl_fingers(&mut rot, arm, [0.25, 0.3, 0.2]);
        }
        Keyframe { root, rotations: rot }
    })
}

/// How a phone is held.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PhoneHold {
    /// Hand raised near the ear (a call).
    Ear,
    /// Hand in front of the chest (reading).
    Chest,
}

/// An arm pose reached with two-bone IK from the bind shoulder to `wrist` (model space, bind
/// posture of the torso), elbow towards `pole`, then the hand rotation and finger curl.
fn arm_pose_clip(
    skeleton: &Skeleton,
    name: &str,
    side: Side,
    wrist: impl Fn(&Rig, &[Transform]) -> Vec3,
    pole: Vec3,
    hand: Quat,
    curl: [f32; 3],
) -> Clip {
    let Some(rig) = Rig::new(skeleton) else { return bind_clip(name, skeleton, 0.0) };
    let bind = skeleton.bind_world();
    let arm = rig.arms[if side == Side::Left { 0 } else { 1 }];
    let target = wrist(&rig, &bind);
    let shoulder = bind[arm.upper].translation;
    let u1 = skeleton.joints[arm.lower].bind.translation;
    let u2 = skeleton.joints[arm.hand].bind.translation;
    let parent = bind[arm.upper].rotation;
    let (upper, lower) = two_bone(shoulder, parent, u1, u2, target, pole);
    make_clip(name.into(), 0.0, 1.0, rig.n, |phase| {
        let mut rot = vec![Quat::IDENTITY; rig.n];
        // A slight tremor-free breathing motion so the layer is not frozen.
        let b = 0.01 * (TAU * phase).sin();
        rot[arm.upper] = (parent.conjugate() * upper).normalize() * rx(b);
        rot[arm.lower] = (upper.conjugate() * lower).normalize();
        rot[arm.hand] = hand;
        curl_fingers(&mut rot, &arm, curl);
        Keyframe { root: Vec3::ZERO, rotations: rot }
    })
}

/// Arm layer: the hand of `side` in the trouser pocket, fingers curled. Layer it over a clip
/// with [`crate::crowd::assets::animation::layer_clip`] and [`arm_mask`].
#[must_use]
pub fn pocket(skeleton: &Skeleton, side: Side) -> Clip {
    let s = side.sign();
    arm_pose_clip(
        skeleton,
        &format!("pocket{}", side.suffix()),
        side,
        |rig, bind| {
            let leg = rig.legs[if s > 0.0 { 0 } else { 1 }];
            bind[leg.thigh].translation + Vec3::new(s * 0.06, 0.03 * rig.height, 0.03)
        },
        Vec3::new(s * 0.6, 0.0, -1.0),
        Quat::from_rotation_y(s * 0.4),
        [0.9, 1.1, 0.9],
    )
}

/// Arm layer: the hand of `side` holding a phone, at the ear or in front of the chest,
/// fingers wrapped around it.
#[must_use]
pub fn phone(skeleton: &Skeleton, side: Side, hold: PhoneHold) -> Clip {
    let s = side.sign();
    let name = match hold {
        PhoneHold::Ear => format!("phone_ear{}", side.suffix()),
        PhoneHold::Chest => format!("phone_chest{}", side.suffix()),
    };
    match hold {
        PhoneHold::Ear => arm_pose_clip(
            skeleton,
            &name,
            side,
            |rig, bind| bind[rig.head].translation + Vec3::new(s * 0.1, -0.06, 0.03),
            Vec3::new(s * 0.6, -1.0, 0.2),
            Quat::from_rotation_x(-0.3) * Quat::from_rotation_z(s * 0.2),
            [0.6, 0.9, 0.7],
        ),
        PhoneHold::Chest => arm_pose_clip(
            skeleton,
            &name,
            side,
            |rig, bind| bind[rig.spine[2]].translation + Vec3::new(s * 0.06, 0.02 * rig.height, 0.28),
            Vec3::new(s * 0.8, -1.0, -0.2),
            Quat::from_rotation_x(-0.9),
            [0.6, 0.9, 0.7],
        ),
    }
}

/// The joints an arm layer replaces.
#[must_use]
pub fn arm_mask(skeleton: &Skeleton, side: Side) -> JointMask {
    JointMask::arm(skeleton, side)
}

/// The clip library of a template: walks every 0.1 m/s from 0.5 to 2.0, runs every 0.25 m/s
/// from 2.5 to 4.0, then idle, talk and sit.
#[must_use]
pub fn library(skeleton: &Skeleton, proportions: &Proportions) -> Vec<Clip> {
    let mut clips: Vec<Clip> = walk_speeds().into_iter().map(|v| walk(skeleton, proportions, v)).collect();
    clips.extend(run_speeds().into_iter().map(|v| run(skeleton, proportions, v)));
    clips.push(idle(skeleton, proportions));
    clips.push(talk(skeleton, proportions));
    clips.push(sit(skeleton, proportions));
    clips
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crowd::assets::animation::{AnimationCache, Detail, PoseOutput, angle_between, evaluate, layer_clip};
    use crate::crowd::assets::skeleton::HumanKind;

    /// World positions over two cycles, sampled 4× per keyframe, of a foot's heel and toes
    /// points; returns the max horizontal slide of either point while it touches the ground,
    /// and the number of contact samples.
    fn foot_slide(s: &Skeleton, clip: &Clip, leg: &Leg) -> (f32, usize) {
        let mut cache = AnimationCache::new(s);
        let mut out = PoseOutput::default();
        let steps = 4 * (clip.keyframes.len() - 1) * 2;
        let dt = clip.span() * 2.0 / steps as f32;
        let mut heel = Vec::new();
        let mut toes = Vec::new();
        for i in 0..=steps {
            let t = i as f32 * dt;
            evaluate(s, clip, t, Detail::Body, &mut cache, &mut out);
            let travel = Vec3::new(0.0, 0.0, clip.speed * t);
            heel.push(out.world[leg.foot].transform_point(leg.heel_rel) + travel);
            toes.push(out.world[leg.toes].translation + travel);
        }
        let mut worst = 0.0_f32;
        let mut contacts = 0;
        for (points, ground) in [(&heel, 0.0), (&toes, leg.ankle_y + leg.toe_rel.y)] {
            assert!(points.iter().all(|p| p.is_finite() && p.y > ground - 0.01), "{} under the ground", clip.name);
            let on = |p: &Vec3| p.y <= ground + 0.002;
            let mut i = 0;
            while i < points.len() {
                if !on(&points[i]) {
                    i += 1;
                    continue;
                }
                let start = i;
                while i < points.len() && on(&points[i]) {
                    i += 1;
                }
                // Only runs fully inside the sampled window.
                if start > 0 && i < points.len() {
                    contacts += i - start;
                    let first = points[start];
                    for p in &points[start..i] {
                        worst = worst.max(Vec3::new(p.x - first.x, 0.0, p.z - first.z).length());
                    }
                }
            }
        }
        (worst, contacts)
    }

    #[test]
    fn feet_do_not_slide_at_any_library_speed() {
        for kind in HumanKind::ALL {
            let p = Proportions::of(kind);
            let s = Skeleton::human(&p);
            let rig = Rig::new(&s).unwrap();
            let clips = walk_speeds()
                .into_iter()
                .map(|v| walk(&s, &p, v))
                .chain(run_speeds().into_iter().map(|v| run(&s, &p, v)));
            for clip in clips {
                for leg in &rig.legs {
                    let (slide, contacts) = foot_slide(&s, &clip, leg);
                    assert!(contacts > 8, "{} {kind:?}: the foot touches the ground ({contacts})", clip.name);
                    assert!(slide < 0.02, "{} {kind:?}: foot slides {slide} m", clip.name);
                }
            }
        }
    }

    #[test]
    fn pelvis_stays_natural_at_every_speed() {
        // Walking moves the pelvis ~4–5 cm up and down; running lowers it a few cm and bobs it
        // ~6–10 cm (less for a smaller body: the lower bound scales with the leg). The child
        // walking at 1.9–2.0 m/s (Froude number ~0.65, near its walk–run transition) keeps a
        // slightly deeper dip.
        for kind in HumanKind::ALL {
            let p = Proportions::of(kind);
            let s = Skeleton::human(&p);
            let (walk_low, walk_bob) = if kind == HumanKind::Child { (-0.07, 0.06) } else { (-0.06, 0.05) };
            for v in walk_speeds() {
                let (lo, bob, _) = pelvis_and_slide(&s, &walk(&s, &p, v));
                assert!(lo >= walk_low && bob <= walk_bob, "walk {v} {kind:?}: lowest {lo} bob {bob}");
            }
            let min_bob = 0.055 * p.leg_fraction * p.height / REFERENCE_LEG;
            for v in run_speeds() {
                let (lo, bob, _) = pelvis_and_slide(&s, &run(&s, &p, v));
                assert!(lo >= -0.10 && (min_bob..=0.10).contains(&bob), "run {v} {kind:?}: lowest {lo} bob {bob}");
            }
        }
    }

    #[test]
    fn stride_and_frequency_grow_with_speed() {
        for kind in HumanKind::ALL {
            let p = Proportions::of(kind);
            let s = Skeleton::human(&p);
            for (speeds, gait) in [
                (walk_speeds(), walk_gait as fn(&Proportions, f32) -> Gait),
                (run_speeds(), run_gait as fn(&Proportions, f32) -> Gait),
            ] {
                let gaits: Vec<Gait> = speeds.iter().map(|&v| gait(&p, v)).collect();
                for w in gaits.windows(2) {
                    assert!(w[1].stride > w[0].stride && w[1].frequency > w[0].frequency, "{w:?}");
                }
                for (g, &v) in gaits.iter().zip(&speeds) {
                    assert!((g.speed - v).abs() < 1e-6 && (g.stride * g.frequency - v).abs() < 1e-4);
                    let clip = cycle(&s, *g);
                    assert_eq!(clip.speed, v);
                    assert!((clip.span() - 1.0 / g.frequency).abs() < 1e-4, "{}", clip.name);
                }
            }
            assert!(run_gait(&p, 2.5).stance < 0.5, "running has a flight phase");
            assert!(walk_gait(&p, 2.0).stance > 0.5, "walking has double support");
        }
        let man = walk_gait(&Proportions::of(HumanKind::Man), 1.4);
        assert!((1.3..1.7).contains(&man.stride) && (0.8..1.1).contains(&man.frequency), "{man:?}");
    }

    fn all_clips(s: &Skeleton, p: &Proportions) -> Vec<Clip> {
        let mut clips = library(s, p);
        for side in [Side::Left, Side::Right] {
            clips.push(pocket(s, side));
            clips.push(phone(s, side, PhoneHold::Ear));
            clips.push(phone(s, side, PhoneHold::Chest));
        }
        clips
    }

    #[test]
    fn clips_are_unit_finite_and_loop_seamlessly() {
        for kind in HumanKind::ALL {
            let p = Proportions::of(kind);
            let s = Skeleton::human(&p);
            for clip in all_clips(&s, &p) {
                assert!(clip.looping && clip.keyframes.len() >= 2, "{}", clip.name);
                assert!((clip.frequency - KEYFRAME_RATE).abs() < 3.0 || clip.keyframes.len() < 40);
                for k in &clip.keyframes {
                    assert_eq!(k.rotations.len(), s.len());
                    assert!(k.root.is_finite());
                    for q in &k.rotations {
                        assert!(q.is_finite() && (q.length() - 1.0).abs() < 1e-4, "{} {q}", clip.name);
                    }
                }
                let (first, last) = (&clip.keyframes[0], clip.keyframes.last().unwrap());
                assert!(first.root.distance(last.root) < 1e-4, "{}", clip.name);
                let mut seam = 0.0_f32;
                let mut step = 0.0_f32;
                let n = clip.keyframes.len();
                for j in 0..s.len() {
                    seam = seam.max(angle_between(first.rotations[j], last.rotations[j]));
                    // The step across the seam is like any other step (no kink in the loop).
                    let across = angle_between(clip.keyframes[n - 2].rotations[j], first.rotations[j]);
                    let inside = (1..n)
                        .map(|i| angle_between(clip.keyframes[i - 1].rotations[j], clip.keyframes[i].rotations[j]))
                        .fold(0.0, f32::max);
                    step = step.max(across - 2.0 * inside - 1e-3);
                }
                assert!(seam < 1e-3, "{}: first != last ({seam})", clip.name);
                assert!(step <= 0.0, "{}: kink at the seam ({step})", clip.name);
            }
        }
    }

    #[test]
    fn talk_moves_the_jaw_only_in_full_detail() {
        let p = Proportions::of(HumanKind::Woman);
        let s = Skeleton::human(&p);
        let clip = talk(&s, &p);
        let jaw = usize::from(s.find("jaw").unwrap());
        let head = usize::from(s.find("head").unwrap());
        let fingers: Vec<usize> =
            s.joints.iter().enumerate().filter(|(_, j)| j.name.starts_with("index_")).map(|(i, _)| i).collect();
        let mut cache = AnimationCache::new(&s);
        let mut out = PoseOutput::default();
        let (mut full_jaw, mut full_finger) = (0.0_f32, 0.0_f32);
        for k in 0..40 {
            let t = k as f32 * 0.1;
            evaluate(&s, &clip, t, Detail::Body, &mut cache, &mut out);
            let rel =
                |out: &PoseOutput, j: usize, parent: usize| out.world[parent].inverse().mul(&out.world[j]).rotation;
            assert!(angle_between(rel(&out, jaw, head), Quat::IDENTITY) < 1e-4);
            for &f in &fingers {
                let parent = usize::from(s.joints[f].parent.unwrap());
                assert!(angle_between(rel(&out, f, parent), Quat::IDENTITY) < 1e-4);
            }
            evaluate(&s, &clip, t, Detail::Full, &mut cache, &mut out);
            full_jaw = full_jaw.max(angle_between(rel(&out, jaw, head), Quat::IDENTITY));
            let f = fingers[1];
            full_finger =
                full_finger.max(angle_between(rel(&out, f, usize::from(s.joints[f].parent.unwrap())), Quat::IDENTITY));
        }
        assert!(full_jaw > 0.1, "jaw opens: {full_jaw}");
        assert!(full_finger > 0.2, "fingers move: {full_finger}");
    }

    #[test]
    fn postures_put_hands_and_hips_where_they_belong() {
        let p = Proportions::of(HumanKind::Man);
        let s = Skeleton::human(&p);
        let rig = Rig::new(&s).unwrap();
        let mut cache = AnimationCache::new(&s);
        let mut out = PoseOutput::default();
        let hand_l = rig.arms[0].hand;
        // Sitting: hips at the bench, knees bent, feet on the ground.
        evaluate(&s, &sit(&s, &p), 0.0, Detail::Full, &mut cache, &mut out);
        let hip = out.world[rig.legs[0].thigh].translation;
        let knee = out.world[rig.legs[0].calf].translation;
        let ankle = out.world[rig.legs[0].foot].translation;
        assert!((hip.y - BENCH_HEIGHT - 0.05 * p.height).abs() < 0.03, "{hip}");
        assert!(knee.z > hip.z + 0.3 && (ankle.y - rig.legs[0].ankle_y).abs() < 0.02, "{knee} {ankle}");
        // Phone at the ear, pocket at the hip, phone before the chest.
        let walk_clip = walk(&s, &p, 1.3);
        let head = usize::from(s.find("head").unwrap());
        for (layer, check) in [
            (phone(&s, Side::Left, PhoneHold::Ear), 0),
            (pocket(&s, Side::Left), 1),
            (phone(&s, Side::Left, PhoneHold::Chest), 2),
        ] {
            let clip = layer_clip(&walk_clip, &layer, &arm_mask(&s, Side::Left), "layered");
            evaluate(&s, &clip, 0.3, Detail::Full, &mut cache, &mut out);
            let hand = out.world[hand_l].translation;
            match check {
                0 => assert!(hand.distance(out.world[head].translation) < 0.2, "{hand}"),
                1 => {
                    let hip = out.world[rig.legs[0].thigh].translation;
                    assert!((hand.y - hip.y).abs() < 0.15 && hand.x > hip.x, "{hand} {hip}");
                }
                _ => assert!(hand.z > 0.15 && hand.y > 0.6 * p.height, "{hand}"),
            }
        }
    }

    #[test]
    fn any_speed_gives_a_valid_clip() {
        let p = Proportions::of(HumanKind::Child);
        let s = Skeleton::human(&p);
        for v in [f32::NAN, -1.0, 0.0, 0.05, 9.0, f32::INFINITY] {
            for clip in [walk(&s, &p, v), run(&s, &p, v)] {
                assert!(clip.speed.is_finite() && clip.speed > 0.0);
                assert!(clip.keyframes.iter().all(|k| k.root.is_finite() && k.rotations.iter().all(|q| q.is_finite())));
            }
        }
        let empty = Skeleton { joints: vec![] };
        assert!(walk(&empty, &p, 1.0).keyframes.len() >= 2);
    }

    /// Lowest root offset, bob (max − min root height) and worst foot slide of a clip.
    fn pelvis_and_slide(s: &Skeleton, clip: &Clip) -> (f32, f32, f32) {
        let rig = Rig::new(s).unwrap();
        let ys: Vec<f32> = clip.keyframes.iter().map(|k| k.root.y).collect();
        let (lo, hi) = (ys.iter().copied().fold(f32::MAX, f32::min), ys.iter().copied().fold(f32::MIN, f32::max));
        let slide = rig.legs.iter().map(|leg| foot_slide(s, clip, leg).0).fold(0.0, f32::max);
        (lo, hi - lo, slide)
    }

    #[test]
    fn print_gait_table() {
        // Documentation aid (run with --nocapture): stride, frequency, stance and keyframes of
        // the man's gait, then the lowest root offset, the pelvis bob and the worst foot slide
        // of each template (man, woman, child).
        let speeds = walk_speeds().into_iter().map(|v| (v, false)).chain(run_speeds().into_iter().map(|v| (v, true)));
        for (v, running) in speeds {
            let p = Proportions::of(HumanKind::Man);
            let g = if running { run_gait(&p, v) } else { walk_gait(&p, v) };
            let mut line = format!(
                "{v:5.2} m/s stride {:.3} m freq {:.3} Hz stance {:.3} keys {}",
                g.stride,
                g.frequency,
                g.stance,
                cycle(&Skeleton::human(&p), g).keyframes.len()
            );
            for kind in HumanKind::ALL {
                let p = Proportions::of(kind);
                let s = Skeleton::human(&p);
                let clip = if running { run(&s, &p, v) } else { walk(&s, &p, v) };
                let (lo, bob, slide) = pelvis_and_slide(&s, &clip);
                line += &format!(" | {kind:?} lowest {lo:.3} bob {bob:.3} slide {slide:.4}");
            }
            println!("{line}");
        }
    }
}
