//! In-place clips and arm layers: idle, talk and sit, and the arm poses layered over a walk
//! (a hand in the pocket, a phone at the ear or in front of the chest).

use std::f32::consts::TAU;

use glam::{EulerRot, Quat, Vec3};

use crate::crowd::assets::animation::{BodySide, Clip, JointMask, Keyframe};
use crate::crowd::assets::skeleton::{Proportions, Skeleton, Transform};

use super::rig::{FootState, Rig, bind_clip, curl_fingers, make_clip, rx, solve_legs, two_bone};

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
    side: BodySide,
    wrist: impl Fn(&Rig, &[Transform]) -> Vec3,
    pole: Vec3,
    hand: Quat,
    curl: [f32; 3],
) -> Clip {
    let Some(rig) = Rig::new(skeleton) else { return bind_clip(name, skeleton, 0.0) };
    let bind = skeleton.bind_world();
    let arm = rig.arms[if side == BodySide::Left { 0 } else { 1 }];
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
pub fn pocket(skeleton: &Skeleton, side: BodySide) -> Clip {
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
pub fn phone(skeleton: &Skeleton, side: BodySide, hold: PhoneHold) -> Clip {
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
pub fn arm_mask(skeleton: &Skeleton, side: BodySide) -> JointMask {
    JointMask::arm(skeleton, side)
}
