//! Skeletal animation (book 7.2.2, 7.3.2 Algorithm 7.2): clips of keyframed joint rotations
//! and their evaluation into world joint transforms and a skinning palette.
//!
//! Evaluation follows the book's four steps: (1) retrieve the keyframe at the animation time
//! (interpolating the two around it, optionally blending two clips); (2) copy the skeleton's
//! relative (bind) joint transforms into a cache; (3) overwrite the joints the keyframe
//! animates — with [`Detail::Body`] the face and the fingers keep their bind posture, since
//! facial and hand animation are done only for the most detailed mesh; (4) concatenate to
//! world transforms and post-multiply each by the inverse bind world transform.

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

use super::skeleton::{Skeleton, Transform};

/// One sampled posture: the pelvis offset from its bind position and a local rotation per
/// joint (relative to the parent; it replaces the bind rotation, which is the identity).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Keyframe {
    /// Pelvis (root) offset from the bind posture, in place: locomotion clips carry no forward
    /// travel, the crowd simulation moves the character at [`Clip::speed`].
    pub root: Vec3,
    /// Local rotation per joint, in skeleton order, relative to the parent (it replaces the bind rotation).
    pub rotations: Vec<Quat>,
}

impl Keyframe {
    /// The bind posture of a skeleton of `joints` joints.
    #[must_use]
    pub fn bind(joints: usize) -> Self {
        Self { root: Vec3::ZERO, rotations: vec![Quat::IDENTITY; joints] }
    }
}

/// A skeletal animation: keyframes sampled at a fixed rate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clip {
    /// Name, e.g. `walk_1.5ms` or `pocket_l`; the clips a template stores bear the motion-kit catalogue's names.
    pub name: String,
    /// Seconds; `(keyframes.len() - 1) / frequency`.
    pub duration: f32,
    /// Root speed in m/s along +Z that the clip's feet are planted for; 0 for in-place clips.
    pub speed: f32,
    /// Keyframes per second.
    pub frequency: f32,
    /// Postures at 0, 1/`frequency`, 2/`frequency`, … seconds; fewer than two give an empty span.
    pub keyframes: Vec<Keyframe>,
    /// Looping clips have their last keyframe equal to the first, so the cycle closes.
    pub looping: bool,
}

impl Clip {
    /// A clip holding the bind posture (two identical keyframes), looping.
    #[must_use]
    pub fn bind(name: &str, joints: usize) -> Self {
        Self {
            name: name.into(),
            duration: 1.0,
            speed: 0.0,
            frequency: 1.0,
            keyframes: vec![Keyframe::bind(joints); 2],
            looping: true,
        }
    }

    /// The span the keyframes cover, seconds (authoritative over `duration` if they disagree).
    #[must_use]
    pub fn span(&self) -> f32 {
        if self.keyframes.len() < 2 || !(self.frequency > 0.0 && self.frequency.is_finite()) {
            return 0.0;
        }
        (self.keyframes.len() - 1) as f32 / self.frequency
    }

    /// Time in seconds of the animation phase `phase` (0 → start, 1 → end of the cycle).
    #[must_use]
    pub fn time_of_phase(&self, phase: f32) -> f32 {
        phase * self.span()
    }
}

/// How much of the skeleton an evaluation animates (book Algorithm 7.2, lines 8–10).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Detail {
    /// Body, face (jaw, eyes) and fingers: the most detailed deformable mesh.
    Full,
    /// Body only: jaw, eyes and finger joints keep their bind posture.
    Body,
}

/// Whether the joint called `name` belongs to the face or the hands' fingers (the joints only
/// [`Detail::Full`] animates).
#[must_use]
pub fn is_face_or_finger(name: &str) -> bool {
    const FACE: [&str; 3] = ["jaw", "eye_l", "eye_r"];
    const FINGERS: [&str; 5] = ["thumb_", "index_", "middle_", "ring_", "pinky_"];
    FACE.contains(&name) || FINGERS.iter().any(|f| name.starts_with(f))
}

/// A set of joints, e.g. one arm, for [`layer_pose`] and [`layer_clip`].
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct JointMask(pub Vec<bool>);

/// The left or right side of the body (an arm, a leg).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum BodySide {
    /// The character's left: +X, as it faces +Z.
    Left,
    /// The character's right: -X.
    Right,
}

impl BodySide {
    /// Suffix of the side's joint names: `_l` or `_r`.
    #[must_use]
    pub fn suffix(self) -> &'static str {
        match self {
            BodySide::Left => "_l",
            BodySide::Right => "_r",
        }
    }

    /// +1 for the left side (+X, the character faces +Z), -1 for the right.
    #[must_use]
    pub fn sign(self) -> f32 {
        match self {
            BodySide::Left => 1.0,
            BodySide::Right => -1.0,
        }
    }
}

impl JointMask {
    /// One arm: clavicle, upper arm, forearm, hand and fingers of `side`.
    #[must_use]
    pub fn arm(skeleton: &Skeleton, side: BodySide) -> Self {
        const ARM: [&str; 9] =
            ["clavicle", "upper_arm", "lower_arm", "hand", "thumb", "index", "middle", "ring", "pinky"];
        let suffix = side.suffix();
        Self(
            skeleton
                .joints
                .iter()
                .map(|j| j.name.ends_with(suffix) && ARM.iter().any(|a| j.name.starts_with(a)))
                .collect(),
        )
    }

    /// Whether joint index `joint` is in the mask; `false` past the mask's end.
    #[must_use]
    pub fn contains(&self, joint: usize) -> bool {
        self.0.get(joint).copied().unwrap_or(false)
    }
}

/// Reusable buffers of the evaluation, built once per skeleton: evaluating allocates nothing
/// once the cache and the output have been used with that skeleton.
#[derive(Clone, Debug, Default)]
pub struct AnimationCache {
    /// Inverse bind world transforms.
    inverse_bind: Vec<Transform>,
    /// Joints that only [`Detail::Full`] animates.
    face_or_finger: Vec<bool>,
    /// Step 2–3 cache: relative joint transforms.
    local: Vec<Transform>,
    pose: Keyframe,
    other: Keyframe,
}

impl Default for Keyframe {
    fn default() -> Self {
        Self { root: Vec3::ZERO, rotations: Vec::new() }
    }
}

impl AnimationCache {
    /// A cache with its buffers built for `skeleton`.
    #[must_use]
    pub fn new(skeleton: &Skeleton) -> Self {
        let mut c = Self::default();
        c.prepare(skeleton);
        c
    }

    /// (Re)builds the skeleton-dependent data if the cache was made for another skeleton size.
    fn prepare(&mut self, skeleton: &Skeleton) {
        if self.inverse_bind.len() == skeleton.len() && self.local.len() == skeleton.len() {
            return;
        }
        self.inverse_bind = skeleton.bind_world().iter().map(Transform::inverse).collect();
        self.face_or_finger = skeleton.joints.iter().map(|j| is_face_or_finger(&j.name)).collect();
        self.local = skeleton.joints.iter().map(|j| j.bind).collect();
        self.pose = Keyframe::bind(skeleton.len());
        self.other = Keyframe::bind(skeleton.len());
    }
}

/// What an evaluation produces, one entry per joint.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PoseOutput {
    /// World (model-space) joint transforms.
    pub world: Vec<Transform>,
    /// Skinning palette: world · inverse bind (identity in the bind posture).
    pub palette: Vec<Transform>,
}

/// Step 1: samples `clip` at `t` seconds into `out` (looping clips wrap, others clamp),
/// interpolating the two keyframes around `t` (slerp, shortest path). A clip without keyframes
/// leaves `out` at the bind posture of its current size. Reuses `out`'s allocation.
pub fn sample(clip: &Clip, t: f32, out: &mut Keyframe) {
    let n = clip.keyframes.len();
    if n == 0 {
        out.root = Vec3::ZERO;
        out.rotations.iter_mut().for_each(|q| *q = Quat::IDENTITY);
        return;
    }
    let span = clip.span();
    let (i0, i1, w) = if n == 1 || span <= 0.0 || !t.is_finite() {
        (0, 0, 0.0)
    } else {
        let t = if clip.looping { t.rem_euclid(span) } else { t.clamp(0.0, span) };
        let x = t * clip.frequency;
        let i0 = (x.floor() as usize).min(n - 2);
        (i0, i0 + 1, (x - i0 as f32).clamp(0.0, 1.0))
    };
    let (a, b) = (&clip.keyframes[i0], &clip.keyframes[i1]);
    out.root = a.root.lerp(b.root, w);
    out.rotations.clear();
    out.rotations.extend(a.rotations.iter().zip(&b.rotations).map(|(qa, qb)| qa.slerp(*qb, w).normalize()));
}

/// Blends `b` into `a` with weight `w` (0 → `a`, 1 → `b`), joint by joint; joints only one of
/// them has keep that one's rotation.
pub fn blend_poses(a: &mut Keyframe, b: &Keyframe, w: f32) {
    let w = if w.is_finite() { w.clamp(0.0, 1.0) } else { 0.0 };
    a.root = a.root.lerp(b.root, w);
    for (qa, qb) in a.rotations.iter_mut().zip(&b.rotations) {
        *qa = qa.slerp(*qb, w).normalize();
    }
    if b.rotations.len() > a.rotations.len() {
        a.rotations.extend_from_slice(&b.rotations[a.rotations.len()..]);
    }
}

/// Replaces the rotations of the joints in `mask` of `base` by those of `layer` (arm variants:
/// a hand in the pocket or holding a phone over a walk).
pub fn layer_pose(base: &mut Keyframe, layer: &Keyframe, mask: &JointMask) {
    for (i, (qb, ql)) in base.rotations.iter_mut().zip(&layer.rotations).enumerate() {
        if mask.contains(i) {
            *qb = *ql;
        }
    }
}

/// Steps 2–4 for a sampled posture: bind copy, overwrite of the animated joints (all of them
/// with [`Detail::Full`], all but face and fingers with [`Detail::Body`]), world
/// concatenation and multiplication by the inverse bind.
pub fn pose_to_output(skeleton: &Skeleton, detail: Detail, cache: &mut AnimationCache, out: &mut PoseOutput) {
    cache.prepare(skeleton);
    let AnimationCache { inverse_bind, face_or_finger, local, pose, .. } = cache;
    apply_pose(skeleton, pose, detail, face_or_finger, local);
    finish(skeleton, local, inverse_bind, out);
}

fn apply_pose(skeleton: &Skeleton, pose: &Keyframe, detail: Detail, face_or_finger: &[bool], local: &mut [Transform]) {
    // Step 2: the relative joint transforms of the bind posture.
    for (l, j) in local.iter_mut().zip(&skeleton.joints) {
        *l = j.bind;
    }
    // Step 3: overwrite the joints the keyframe animates.
    for (i, (l, q)) in local.iter_mut().zip(&pose.rotations).enumerate() {
        if detail == Detail::Body && face_or_finger[i] {
            continue;
        }
        l.rotation = *q;
    }
    for (l, j) in local.iter_mut().zip(&skeleton.joints) {
        if j.parent.is_none() {
            l.translation += pose.root;
        }
    }
}

fn finish(skeleton: &Skeleton, local: &[Transform], inverse_bind: &[Transform], out: &mut PoseOutput) {
    // Step 4: world transforms, then world · inverse bind.
    skeleton.world(local, &mut out.world);
    out.palette.clear();
    out.palette.extend(out.world.iter().zip(inverse_bind).map(|(w, ib)| w.mul(ib)));
}

/// Evaluates `clip` at `t` seconds on `skeleton` (the four steps of the module doc).
///
/// Precondition: the clip was made for this skeleton (joints beyond its keyframes' rotation
/// count keep their bind posture; extra rotations are ignored).
pub fn evaluate(
    skeleton: &Skeleton,
    clip: &Clip,
    t: f32,
    detail: Detail,
    cache: &mut AnimationCache,
    out: &mut PoseOutput,
) {
    cache.prepare(skeleton);
    sample(clip, t, &mut cache.pose);
    pose_to_output(skeleton, detail, cache, out);
}

/// Evaluates the blend of `a` at `ta` and `b` at `tb` seconds, `weight` of `b` (0 → `a`).
/// To blend two locomotion cycles of different durations, pass times of the same phase
/// ([`Clip::time_of_phase`]) so the feet stay in step.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_blend(
    skeleton: &Skeleton,
    a: (&Clip, f32),
    b: (&Clip, f32),
    weight: f32,
    detail: Detail,
    cache: &mut AnimationCache,
    out: &mut PoseOutput,
) {
    cache.prepare(skeleton);
    sample(a.0, a.1, &mut cache.pose);
    sample(b.0, b.1, &mut cache.other);
    blend_poses(&mut cache.pose, &cache.other, weight);
    pose_to_output(skeleton, detail, cache, out);
}

/// Evaluates `base` at `t` with the joints of `mask` taken from `layer` at `t_layer`.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_layered(
    skeleton: &Skeleton,
    base: (&Clip, f32),
    layer: (&Clip, f32),
    mask: &JointMask,
    detail: Detail,
    cache: &mut AnimationCache,
    out: &mut PoseOutput,
) {
    cache.prepare(skeleton);
    sample(base.0, base.1, &mut cache.pose);
    sample(layer.0, layer.1, &mut cache.other);
    layer_pose(&mut cache.pose, &cache.other, mask);
    pose_to_output(skeleton, detail, cache, out);
}

/// A new clip: `base` with the joints of `mask` taken from `layer` (sampled at the base's
/// keyframe times, looping layers wrap), e.g. "walk with the left hand in the pocket" as one
/// skeletal animation of a motion kit (book 7.4: left and right arm actions). A looping base
/// gives a looping clip whose last keyframe is its first again, whatever the layer's span (a
/// layer sampled at the base's end is in another phase than at its start).
#[must_use]
pub fn layer_clip(base: &Clip, layer: &Clip, mask: &JointMask, name: &str) -> Clip {
    let mut out = base.clone();
    out.name = name.into();
    let mut sampled = Keyframe::default();
    let freq = if base.frequency > 0.0 && base.frequency.is_finite() { base.frequency } else { 1.0 };
    for (k, kf) in out.keyframes.iter_mut().enumerate() {
        sample(layer, k as f32 / freq, &mut sampled);
        layer_pose(kf, &sampled, mask);
    }
    if out.looping
        && let [first, .., last] = out.keyframes.as_mut_slice()
    {
        last.clone_from(first);
    }
    out
}

/// Largest rotation angle (radians) between two unit quaternions, sign-insensitive.
#[must_use]
pub fn angle_between(a: Quat, b: Quat) -> f32 {
    let d = a.dot(b).abs().min(1.0);
    2.0 * d.acos()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crowd::assets::skeleton::{HumanKind, Proportions};

    fn skeleton() -> Skeleton {
        Skeleton::human(&Proportions::of(HumanKind::Man))
    }

    fn two_frame_clip(s: &Skeleton, q: Quat) -> Clip {
        let mut c = Clip::bind("test", s.len());
        c.keyframes[1].rotations.iter_mut().for_each(|r| *r = q);
        c.keyframes[1].root = Vec3::new(0.0, -0.1, 0.0);
        c.looping = false;
        c
    }

    #[test]
    fn bind_pose_gives_identity_palette() {
        let s = skeleton();
        let clip = Clip::bind("bind", s.len());
        let mut cache = AnimationCache::new(&s);
        let mut out = PoseOutput::default();
        evaluate(&s, &clip, 0.3, Detail::Full, &mut cache, &mut out);
        assert_eq!(out.palette.len(), s.len());
        for (p, (w, b)) in out.palette.iter().zip(out.world.iter().zip(s.bind_world())) {
            assert!(w.translation.distance(b.translation) < 1e-6);
            assert!(p.rotation.angle_between(Quat::IDENTITY) < 1e-6 && p.translation.length() < 1e-6, "{p:?}");
        }
    }

    #[test]
    fn sampling_interpolates_and_clamps() {
        let s = skeleton();
        let q = Quat::from_rotation_x(1.0);
        let clip = two_frame_clip(&s, q);
        let mut k = Keyframe::default();
        sample(&clip, 0.5, &mut k);
        assert!((k.rotations[3].angle_between(Quat::IDENTITY) - 0.5).abs() < 1e-5);
        assert!((k.root.y + 0.05).abs() < 1e-6);
        sample(&clip, 7.0, &mut k);
        assert!(k.rotations[3].angle_between(q) < 1e-5, "non-looping clamps at the end");
        let mut looping = clip.clone();
        looping.looping = true;
        sample(&looping, 1.25, &mut k);
        assert!((k.rotations[3].angle_between(Quat::IDENTITY) - 0.25).abs() < 1e-5, "looping wraps");
        sample(&looping, f32::NAN, &mut k);
        assert!(k.rotations.iter().all(|q| q.is_finite()));
    }

    #[test]
    fn body_detail_keeps_face_and_fingers_at_bind() {
        let s = skeleton();
        let clip = two_frame_clip(&s, Quat::from_rotation_z(0.4));
        let mut cache = AnimationCache::new(&s);
        let mut out = PoseOutput::default();
        evaluate(&s, &clip, 1.0, Detail::Body, &mut cache, &mut out);
        let bind = s.bind_world();
        let jaw = usize::from(s.find("jaw").unwrap());
        let index = usize::from(s.find("index_02_l").unwrap());
        let hand = usize::from(s.find("hand_l").unwrap());
        // Relative to its parent, a face/finger joint keeps its bind transform.
        for j in [jaw, index] {
            let parent = usize::from(s.joints[j].parent.unwrap());
            let rel = out.world[parent].inverse().mul(&out.world[j]);
            assert!(rel.rotation.angle_between(Quat::IDENTITY) < 1e-5, "{}", s.joints[j].name);
        }
        let rel = out.world[usize::from(s.joints[hand].parent.unwrap())].inverse().mul(&out.world[hand]);
        assert!(rel.rotation.angle_between(Quat::IDENTITY) > 0.3, "the body is animated");
        evaluate(&s, &clip, 1.0, Detail::Full, &mut cache, &mut out);
        let parent = usize::from(s.joints[jaw].parent.unwrap());
        let rel = out.world[parent].inverse().mul(&out.world[jaw]);
        assert!(rel.rotation.angle_between(Quat::IDENTITY) > 0.3, "Full animates the jaw");
        assert!(out.world[0].translation.distance(bind[0].translation + Vec3::new(0.0, -0.1, 0.0)) < 1e-5);
    }

    #[test]
    fn blend_and_layer() {
        let s = skeleton();
        let a = Clip::bind("a", s.len());
        let b = two_frame_clip(&s, Quat::from_rotation_y(0.8));
        let mut cache = AnimationCache::new(&s);
        let mut out = PoseOutput::default();
        evaluate_blend(&s, (&a, 0.0), (&b, 1.0), 0.25, Detail::Full, &mut cache, &mut out);
        let rel = out.world[0].inverse().mul(&out.world[1]);
        assert!((rel.rotation.angle_between(Quat::IDENTITY) - 0.2).abs() < 1e-4);
        let mask = JointMask::arm(&s, BodySide::Left);
        assert_eq!(mask.0.iter().filter(|m| **m).count(), 4 + 15);
        let once = Clip { looping: false, ..a.clone() };
        let layered = layer_clip(&once, &b, &mask, "layered");
        let last = layered.keyframes.last().unwrap();
        for (i, q) in last.rotations.iter().enumerate() {
            let moved = q.angle_between(Quat::IDENTITY) > 0.7;
            assert_eq!(moved, mask.contains(i), "{}", s.joints[i].name);
        }
        evaluate_layered(&s, (&a, 0.0), (&b, 1.0), &mask, Detail::Full, &mut cache, &mut out);
        let h = usize::from(s.find("hand_l").unwrap());
        assert!(out.world[h].rotation.angle_between(Quat::IDENTITY) > 0.7);
        assert!(out.world[1].rotation.angle_between(Quat::IDENTITY) < 1e-6);
    }

    /// A looping base layered with a layer of another span still closes its cycle (found by
    /// the glTF export's test: walk-with-pockets clips ended 5 mm away from where they begin).
    #[test]
    fn a_looping_layered_clip_ends_where_it_begins() {
        let s = skeleton();
        let mut base = Clip::bind("walk", s.len());
        base.keyframes = vec![Keyframe::bind(s.len()); 7];
        base.frequency = 6.0;
        base.duration = 1.0;
        let mut layer = Clip::bind("pocket", s.len());
        layer.keyframes = (0..5)
            .map(|k| {
                let mut kf = Keyframe::bind(s.len());
                kf.rotations.iter_mut().for_each(|r| *r = Quat::from_rotation_x(0.2 * k as f32));
                kf
            })
            .collect();
        layer.frequency = 5.0;
        let mask = JointMask::arm(&s, BodySide::Left);
        let layered = layer_clip(&base, &layer, &mask, "layered");
        assert_eq!(layered.keyframes.first(), layered.keyframes.last());
        assert!(layered.keyframes[3] != layered.keyframes[0], "the layer moves the arm between");
    }

    #[test]
    fn evaluation_reuses_buffers() {
        let s = skeleton();
        let b = two_frame_clip(&s, Quat::from_rotation_y(0.8));
        let mut cache = AnimationCache::new(&s);
        let mut out = PoseOutput::default();
        evaluate(&s, &b, 0.1, Detail::Full, &mut cache, &mut out);
        let ptrs = (out.world.as_ptr(), out.palette.as_ptr(), cache.local.as_ptr(), cache.pose.rotations.as_ptr());
        for k in 0..10 {
            evaluate(&s, &b, k as f32 * 0.1, Detail::Body, &mut cache, &mut out);
        }
        assert_eq!(
            ptrs,
            (out.world.as_ptr(), out.palette.as_ptr(), cache.local.as_ptr(), cache.pose.rotations.as_ptr())
        );
    }
}
