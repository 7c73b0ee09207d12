//! Walk and run cycles: planted feet rolling heel → flat → toes, legs solved by two-bone IK,
//! the pelvis lowered where a leg could not reach (the walk's bob), torso, head and arms
//! counter-swinging.

use std::f32::consts::{PI, TAU};

use glam::{EulerRot, Quat, Vec3};

use super::gait::{Gait, KEYFRAME_RATE, REACH, REFERENCE_LEG, RUN_REACH, run_gait, walk_gait};
use super::rig::{
    FootPlan, FootState, Rig, bind_clip, curl_fingers, make_clip, reachable_hip_y, rx, smooth_upper, solve_legs,
};
use crate::crowd::assets::animation::{Clip, Keyframe};
use crate::crowd::assets::skeleton::{Proportions, Skeleton};

/// A walk cycle at `speed` m/s (clamped to [`WALK_RANGE`](super::WALK_RANGE)), one gait cycle long, looping.
/// Precondition: `skeleton` is a [`Skeleton::human`] (other skeletons get a bind clip).
#[must_use]
pub fn walk(skeleton: &Skeleton, proportions: &Proportions, speed: f32) -> Clip {
    cycle(skeleton, walk_gait(proportions, speed))
}

/// A run cycle at `speed` m/s (clamped to [`RUN_RANGE`](super::RUN_RANGE)), with a flight phase, looping.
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
    let plan = foot_plan(gait, vn);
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
    // Where the heel lands (in-place z at heel strike).
    let anchor = heel_anchor(&rig, &plan, h, foot_x, &base_y);
    let pelvis_rot = |phase: f32| -> Quat {
        let a = TAU * phase;
        Quat::from_rotation_y(-yaw_amp * a.cos()) * Quat::from_rotation_z(list_amp * a.sin())
    };
    let feet_at = |phase: f32| -> [FootState; 2] {
        [plan.state(&rig.legs[0], phase, anchor, foot_x[0]), plan.state(&rig.legs[1], phase + 0.5, anchor, foot_x[1])]
    };
    // Pelvis drop needed so that both legs reach their targets, then smoothed (never less).
    let samples = ((KEYFRAME_RATE / gait.frequency.max(0.1)).round() as usize).max(8) * 2;
    let drops = pelvis_drops(&rig, &plan, samples, sway, &base_y, &pelvis_rot, &feet_at);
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

/// How the feet roll at this gait: a run strikes flatter and lifts higher; a walk's roll
/// (heel strike, toe-off) grows with `vn`, the speed at the reference leg's Froude number.
fn foot_plan(gait: Gait, vn: f32) -> FootPlan {
    let v = gait.speed;
    if gait.running {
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
    }
}

/// Where the heel lands (in-place z at heel strike): the one needing the least pelvis drop
/// over the stance, the middle of the best ones.
fn heel_anchor(rig: &Rig, plan: &FootPlan, h: f32, foot_x: [f32; 2], base_y: &impl Fn(f32) -> f32) -> f32 {
    let leg = &rig.legs[0];
    let mut scores = Vec::new();
    for k in -40..=40 {
        let c = k as f32 * 0.01 * h;
        let mut worst = 0.0_f32;
        for i in 0..=24 {
            let phase = plan.gait.stance * i as f32 / 24.0;
            let foot = plan.stance(leg, phase, c, foot_x[0]);
            let hip = rig.pelvis_bind + Vec3::new(0.0, base_y(phase), 0.0) + leg.hip;
            worst = worst.max(hip.y - reachable_hip_y(leg, plan.reach, hip, foot.ankle));
        }
        scores.push((c, worst));
    }
    let best = scores.iter().map(|s| s.1).fold(f32::MAX, f32::min);
    let good: Vec<f32> = scores.iter().filter(|s| s.1 <= best + 1e-3).map(|s| s.0).collect();
    good.get(good.len() / 2).copied().unwrap_or(0.0)
}

/// Pelvis drop needed at each of `samples` phases so that both legs reach their targets
/// (before smoothing).
fn pelvis_drops(
    rig: &Rig,
    plan: &FootPlan,
    samples: usize,
    sway: f32,
    base_y: &impl Fn(f32) -> f32,
    pelvis_rot: &impl Fn(f32) -> Quat,
    feet_at: &impl Fn(f32) -> [FootState; 2],
) -> Vec<f32> {
    (0..samples)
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
        .collect()
}
