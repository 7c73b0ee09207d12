//! Skeletons of the human templates (book 7.2): a joint hierarchy with a bind posture.
//!
//! Conventions: metres, Y up, the character faces +Z, its origin on the ground between the
//! feet. Bind rotations are the identity (the bind posture is an A-pose: arms hanging a few
//! degrees out from the body), so a joint's bind transform is its offset from its parent.

use glam::{Mat4, Quat, Vec3};
use serde::{Deserialize, Serialize};

/// A rigid transform: rotation (unit quaternion) then translation. What a joint sends to the
/// GPU: two vec4 (the quaternion and the translation), as in the book.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Rotation, a unit quaternion, applied first.
    pub rotation: Quat,
    /// Translation, metres, applied after the rotation.
    pub translation: Vec3,
}

impl Transform {
    /// No rotation, no translation.
    pub const IDENTITY: Self = Self { rotation: Quat::IDENTITY, translation: Vec3::ZERO };

    /// A pure translation by `translation` metres.
    #[must_use]
    pub fn from_translation(translation: Vec3) -> Self {
        Self { rotation: Quat::IDENTITY, translation }
    }

    /// `self` applied after `child` (parent space ← child space).
    #[must_use]
    pub fn mul(&self, child: &Transform) -> Transform {
        Transform {
            rotation: (self.rotation * child.rotation).normalize(),
            translation: self.translation + self.rotation * child.translation,
        }
    }

    /// The transform that undoes `self`.
    #[must_use]
    pub fn inverse(&self) -> Transform {
        let r = self.rotation.conjugate();
        Transform { rotation: r, translation: -(r * self.translation) }
    }

    /// `p` rotated then translated.
    #[must_use]
    pub fn transform_point(&self, p: Vec3) -> Vec3 {
        self.rotation * p + self.translation
    }

    /// `v` rotated only (a direction or a normal).
    #[must_use]
    pub fn transform_vector(&self, v: Vec3) -> Vec3 {
        self.rotation * v
    }

    /// The same transform as a 4×4 matrix.
    #[must_use]
    pub fn to_mat4(&self) -> Mat4 {
        Mat4::from_rotation_translation(self.rotation, self.translation)
    }
}

/// One joint: its name, its parent (joints come after their parents) and its bind transform
/// relative to the parent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    /// Name, unique in the skeleton, e.g. `pelvis`, `spine_03`, `upper_arm_l`, `index_02_r`.
    pub name: String,
    /// Index of the parent joint, lower than this joint's; `None` for the root (the pelvis).
    pub parent: Option<u16>,
    /// Bind transform relative to the parent: its offset, metres (its rotation is the identity).
    pub bind: Transform,
}

/// The three human templates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum HumanKind {
    /// The man template: 1.78 m.
    Man,
    /// The woman template: 1.66 m.
    Woman,
    /// The child template: 1.25 m, larger head and shorter legs for its height.
    Child,
}

impl HumanKind {
    /// The three templates: man, woman, child.
    pub const ALL: [HumanKind; 3] = [HumanKind::Man, HumanKind::Woman, HumanKind::Child];

    /// Lower-case name: `man`, `woman` or `child`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            HumanKind::Man => "man",
            HumanKind::Woman => "woman",
            HumanKind::Child => "child",
        }
    }
}

/// Body proportions, metres. The skeleton and the body mesh are both built from these.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Proportions {
    /// Standing height, metres.
    pub height: f32,
    /// Half the distance between the shoulder joints.
    pub shoulder_half_width: f32,
    /// Half the distance between the hip joints.
    pub hip_half_width: f32,
    /// Radius of the head, metres.
    pub head_radius: f32,
    /// Scales every limb's and the torso's thickness (the mesh's radii).
    pub girth: f32,
    /// Height of the hip joints as a fraction of the height (long legs: larger).
    pub leg_fraction: f32,
}

impl Proportions {
    /// The proportions of the template `kind`.
    #[must_use]
    pub fn of(kind: HumanKind) -> Self {
        match kind {
            HumanKind::Man => Self {
                height: 1.78,
                shoulder_half_width: 0.19,
                hip_half_width: 0.095,
                head_radius: 0.105,
                girth: 1.0,
                leg_fraction: 0.52,
            },
            HumanKind::Woman => Self {
                height: 1.66,
                shoulder_half_width: 0.165,
                hip_half_width: 0.11,
                head_radius: 0.1,
                girth: 0.9,
                leg_fraction: 0.53,
            },
            // A child's head is larger and its legs shorter for its height.
            HumanKind::Child => Self {
                height: 1.25,
                shoulder_half_width: 0.13,
                hip_half_width: 0.075,
                head_radius: 0.095,
                girth: 0.75,
                leg_fraction: 0.47,
            },
        }
    }
}

/// A joint hierarchy with a bind posture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    /// Joints in hierarchy order: every parent before its children.
    pub joints: Vec<Joint>,
}

/// Finger names, thumb first, and their spread across the hand (metres, along the hand's
/// width) and length (as a fraction of the hand's length).
const FINGERS: [(&str, f32, f32); 5] = [
    ("thumb", 0.035, 0.55),
    ("index", 0.022, 0.75),
    ("middle", 0.007, 0.8),
    ("ring", -0.008, 0.75),
    ("pinky", -0.022, 0.6),
];

impl Skeleton {
    /// The human skeleton of `p`: 55 joints — pelvis, three spine joints, neck, head, jaw,
    /// two eyes; per side a clavicle, upper arm, forearm, hand and five fingers of three
    /// phalanges; per side a thigh, calf, foot and toes.
    #[must_use]
    pub fn human(p: &Proportions) -> Self {
        let h = p.height;
        let mut s = Skeleton { joints: Vec::with_capacity(56) };
        let add = |s: &mut Skeleton, name: String, parent: Option<u16>, offset: Vec3| -> u16 {
            s.joints.push(Joint { name, parent, bind: Transform::from_translation(offset) });
            (s.joints.len() - 1) as u16
        };
        let hip_y = p.leg_fraction * h;
        let pelvis = add(&mut s, "pelvis".into(), None, Vec3::new(0.0, hip_y, 0.0));
        let chest_y = 0.72 * h;
        let spine1 = add(&mut s, "spine_01".into(), Some(pelvis), Vec3::new(0.0, 0.04 * h, 0.0));
        let spine2 =
            add(&mut s, "spine_02".into(), Some(spine1), Vec3::new(0.0, 0.5 * (chest_y - hip_y - 0.04 * h), 0.0));
        let spine3 =
            add(&mut s, "spine_03".into(), Some(spine2), Vec3::new(0.0, 0.5 * (chest_y - hip_y - 0.04 * h), 0.0));
        let neck_y = h - 2.0 * p.head_radius - 0.06 * h;
        let neck = add(&mut s, "neck".into(), Some(spine3), Vec3::new(0.0, neck_y - chest_y, -0.01));
        let head = add(&mut s, "head".into(), Some(neck), Vec3::new(0.0, 0.05 * h, 0.01));
        add(&mut s, "jaw".into(), Some(head), Vec3::new(0.0, 0.0, 0.03));
        for (side, x) in [("l", 1.0_f32), ("r", -1.0)] {
            add(
                &mut s,
                format!("eye_{side}"),
                Some(head),
                Vec3::new(x * 0.32 * p.head_radius, 0.65 * p.head_radius, 0.85 * p.head_radius),
            );
        }
        let arm_angle = 8f32.to_radians();
        let upper_len = 0.17 * h;
        let lower_len = 0.155 * h;
        let hand_len = 0.1 * h;
        for (side, x) in [("l", 1.0_f32), ("r", -1.0)] {
            let down = Vec3::new(x * arm_angle.sin(), -arm_angle.cos(), 0.0);
            let clavicle = add(
                &mut s,
                format!("clavicle_{side}"),
                Some(spine3),
                Vec3::new(x * 0.03, neck_y - chest_y - 0.03 * h, 0.0),
            );
            let shoulder = add(
                &mut s,
                format!("upper_arm_{side}"),
                Some(clavicle),
                Vec3::new(x * (p.shoulder_half_width - 0.03), 0.0, -0.01),
            );
            let elbow = add(&mut s, format!("lower_arm_{side}"), Some(shoulder), down * upper_len);
            let hand = add(&mut s, format!("hand_{side}"), Some(elbow), down * lower_len);
            for (finger, spread, length) in FINGERS {
                // The palm takes the first 45 % of the hand; fingers start at the knuckles.
                let base = if finger == "thumb" {
                    down * 0.2 * hand_len + Vec3::new(0.0, 0.0, spread)
                } else {
                    down * 0.45 * hand_len + Vec3::new(0.0, 0.0, spread)
                };
                let segment = down * (length * 0.55 * hand_len / 3.0);
                let mut parent = add(&mut s, format!("{finger}_01_{side}"), Some(hand), base);
                for k in 2..=3 {
                    parent = add(&mut s, format!("{finger}_0{k}_{side}"), Some(parent), segment);
                }
            }
        }
        let knee_y = 0.285 * h;
        let ankle_y = 0.045 * h;
        for (side, x) in [("l", 1.0_f32), ("r", -1.0)] {
            let thigh =
                add(&mut s, format!("thigh_{side}"), Some(pelvis), Vec3::new(x * p.hip_half_width, -0.03 * h, 0.0));
            let calf =
                add(&mut s, format!("calf_{side}"), Some(thigh), Vec3::new(0.0, knee_y - (hip_y - 0.03 * h), 0.01));
            let foot = add(&mut s, format!("foot_{side}"), Some(calf), Vec3::new(0.0, ankle_y - knee_y, -0.01));
            add(&mut s, format!("toes_{side}"), Some(foot), Vec3::new(0.0, -ankle_y * 0.6, 0.085 * h));
        }
        s
    }

    /// World (model-space) transforms of every joint for local transforms `local` (one per
    /// joint, relative to the parent), written into `out`.
    ///
    /// # Panics
    /// If `local` has fewer entries than the skeleton has joints.
    pub fn world(&self, local: &[Transform], out: &mut Vec<Transform>) {
        out.clear();
        for (i, j) in self.joints.iter().enumerate() {
            let t = match j.parent {
                Some(p) => out[usize::from(p)].mul(&local[i]),
                None => local[i],
            };
            out.push(t);
        }
    }

    /// World transforms of the bind posture.
    #[must_use]
    pub fn bind_world(&self) -> Vec<Transform> {
        let local: Vec<Transform> = self.joints.iter().map(|j| j.bind).collect();
        let mut out = Vec::with_capacity(local.len());
        self.world(&local, &mut out);
        out
    }

    /// Index of the joint called `name`.
    #[must_use]
    pub fn find(&self, name: &str) -> Option<u16> {
        self.joints.iter().position(|j| j.name == name).map(|i| i as u16)
    }

    /// Number of joints (55 for the human skeleton).
    #[must_use]
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    /// Whether the skeleton has no joint.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn human_skeletons_have_hands_fingers_and_a_jaw() {
        for kind in HumanKind::ALL {
            let s = Skeleton::human(&Proportions::of(kind));
            assert!(s.len() >= 40, "{}", s.len());
            for name in ["jaw", "index_03_l", "thumb_01_r", "toes_l", "head"] {
                assert!(s.find(name).is_some(), "{name}");
            }
            let names: std::collections::BTreeSet<_> = s.joints.iter().map(|j| j.name.as_str()).collect();
            assert_eq!(names.len(), s.len(), "names are unique");
            for (i, j) in s.joints.iter().enumerate() {
                assert!(j.parent.is_none_or(|p| usize::from(p) < i), "parents come first");
            }
            let world = s.bind_world();
            let head = world[usize::from(s.find("head").unwrap())].translation;
            let p = Proportions::of(kind);
            assert!(head.y < p.height && head.y > 0.8 * p.height, "{head}");
            let toe = world[usize::from(s.find("toes_l").unwrap())].translation;
            assert!(toe.y.abs() < 0.05 && toe.z > 0.05, "{toe}");
        }
    }

    #[test]
    fn transforms_compose_and_invert() {
        let a = Transform { rotation: Quat::from_rotation_y(0.7), translation: Vec3::new(1.0, 2.0, 3.0) };
        let b = Transform { rotation: Quat::from_rotation_x(-0.3), translation: Vec3::new(-0.5, 0.1, 0.2) };
        let p = Vec3::new(0.3, -0.2, 0.9);
        let ab = a.mul(&b);
        assert!((ab.transform_point(p) - a.transform_point(b.transform_point(p))).length() < 1e-6);
        assert!((ab.to_mat4().transform_point3(p) - ab.transform_point(p)).length() < 1e-6);
        assert!((a.inverse().transform_point(a.transform_point(p)) - p).length() < 1e-6);
    }
}
