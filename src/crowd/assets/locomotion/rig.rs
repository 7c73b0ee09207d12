//! The rig the procedural clips are solved on: joint indices and bind geometry of a human
//! skeleton, analytic two-bone IK, the foot roll of a stance and swing (heel → flat → toes),
//! and small shared helpers (smoothing, finger curl, clip assembly).

use std::f32::consts::PI;

use glam::{Quat, Vec3};

use crate::crowd::assets::animation::{BodySide, Clip, Keyframe};
use crate::crowd::assets::skeleton::Skeleton;

use super::gait::{Gait, KEYFRAME_RATE};

pub(super) fn smooth(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Fractions of the swing spent lifting the foot straight up and putting it straight down.
pub(super) const LIFT_OFF: f32 = 0.1;
pub(super) const LAND: f32 = 0.85;

pub(super) fn rx(a: f32) -> Quat {
    Quat::from_rotation_x(a)
}

/// Joint indices and bind geometry of a human skeleton.
#[derive(Clone, Debug)]
pub(super) struct Rig {
    pub(super) n: usize,
    pub(super) pelvis: usize,
    pub(super) pelvis_bind: Vec3,
    pub(super) spine: [usize; 3],
    pub(super) neck: usize,
    pub(super) head: usize,
    pub(super) jaw: usize,
    pub(super) legs: [Leg; 2],
    pub(super) arms: [Arm; 2],
    pub(super) height: f32,
}

#[derive(Clone, Copy, Debug)]
pub(super) struct Leg {
    pub(super) thigh: usize,
    pub(super) calf: usize,
    pub(super) foot: usize,
    pub(super) toes: usize,
    /// Thigh joint offset in the pelvis frame.
    pub(super) hip: Vec3,
    /// Knee offset from the hip, ankle offset from the knee, toes offset from the ankle.
    pub(super) u1: Vec3,
    pub(super) u2: Vec3,
    pub(super) toe_rel: Vec3,
    /// Heel (ground point under the back of the foot) offset from the ankle.
    pub(super) heel_rel: Vec3,
    /// Bind ankle height above the ground.
    pub(super) ankle_y: f32,
}

#[derive(Clone, Copy, Debug)]
pub(super) struct Arm {
    pub(super) side: f32,
    pub(super) upper: usize,
    pub(super) lower: usize,
    pub(super) hand: usize,
    /// Finger joints, thumb first, three phalanges each.
    pub(super) fingers: [[usize; 3]; 5],
}

impl Rig {
    pub(super) fn new(s: &Skeleton) -> Option<Rig> {
        let f = |name: &str| s.find(name).map(usize::from);
        let bind = s.bind_world();
        let leg = |side: BodySide| -> Option<Leg> {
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
        let arm = |side: BodySide| -> Option<Arm> {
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
            legs: [leg(BodySide::Left)?, leg(BodySide::Right)?],
            arms: [arm(BodySide::Left)?, arm(BodySide::Right)?],
            height: bind[head].translation.y.max(0.1),
        })
    }
}

/// Analytic two-bone IK: world rotations of the upper and lower bone so that the chain rooted
/// at `root` (bone vectors `u1`, `u2` in their bind frames, parent world rotation `parent`)
/// ends at `target`, bending towards `pole`. Out-of-reach targets are clamped along the
/// root→target line.
pub(super) fn two_bone(root: Vec3, parent: Quat, u1: Vec3, u2: Vec3, target: Vec3, pole: Vec3) -> (Quat, Quat) {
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
pub(super) struct FootState {
    pub(super) ankle: Vec3,
    pub(super) pitch: f32,
    pub(super) toes: Quat,
    /// How much the pelvis must stay low enough for this foot to be reached: 1 on the
    /// ground, fading out early in the swing (a swing foot out of reach is simply lifted).
    pub(super) support: f32,
}

/// Stance/swing shape of a gait.
#[derive(Clone, Copy, Debug)]
pub(super) struct FootPlan {
    pub(super) gait: Gait,
    /// Heel-strike dorsiflexion, radians.
    pub(super) heel_strike: f32,
    /// Toe-off pitch, radians.
    pub(super) toe_off: f32,
    /// End of the heel rocker and start of the toe rocker, fractions of the stance.
    pub(super) flat_from: f32,
    pub(super) heel_off: f32,
    /// Ankle lift at mid-swing, m.
    pub(super) lift: f32,
    /// Fraction of the leg's length a stance leg may extend to.
    pub(super) reach: f32,
    /// Fraction of the swing over which the lifted foot stops holding the pelvis down.
    pub(super) release: f32,
}

impl FootPlan {
    pub(super) fn stance(&self, leg: &Leg, phase: f32, anchor: f32, x: f32) -> FootState {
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
    pub(super) fn state(&self, leg: &Leg, phase: f32, anchor: f32, x: f32) -> FootState {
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
pub(super) fn reachable_hip_y(leg: &Leg, reach: f32, hip: Vec3, ankle: Vec3) -> f32 {
    let reach = reach * (leg.u1.length() + leg.u2.length());
    let dxz = Vec3::new(hip.x - ankle.x, 0.0, hip.z - ankle.z).length();
    if dxz >= reach { ankle.y + 0.1 * reach } else { ankle.y + (reach * reach - dxz * dxz).sqrt() }
}

/// Cyclic dilation then box blur of `v` by `w` samples: a smooth curve never below `v`.
pub(super) fn smooth_upper(v: &[f32], w: usize) -> Vec<f32> {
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
pub(super) fn curl_fingers(rot: &mut [Quat], arm: &Arm, curl: [f32; 3]) {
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

pub(super) fn make_clip(
    name: String,
    speed: f32,
    duration: f32,
    rig_n: usize,
    mut frame: impl FnMut(f32) -> Keyframe,
) -> Clip {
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
pub(super) fn solve_legs(rig: &Rig, rot: &mut [Quat], pelvis: Vec3, pelvis_rot: Quat, feet: &[FootState; 2]) {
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

pub(super) fn bind_clip(name: &str, skeleton: &Skeleton, speed: f32) -> Clip {
    let mut c = Clip::bind(name, skeleton.len());
    c.speed = speed;
    c
}
