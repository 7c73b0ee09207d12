//! CPU skinning (book eq. 7.1, linear blend skinning): the reference the GPU skinning is
//! tested against, and the pre-deformation of rigid animations (book 7.2.3).
//!
//! The palette is one quaternion + translation per joint, as the book sends it to the GPU (two
//! vec4 per joint instead of a 4×4 matrix's four, so twice the joints fit the uniform budget),
//! converted to a matrix and blended linearly, which gives exactly matrix LBS. We keep that
//! rather than dual quaternions because dual quaternions cost the same two vec4 but deform
//! differently (non-linear blend), so the rigid keyframes, the impostors and the matrix
//! reference would no longer match the GPU, and their gain (no candy-wrapper at twisted wrists)
//! is invisible at crowd distances.

use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

use super::animation::{AnimationCache, Clip, Detail, PoseOutput, evaluate};
use super::skeleton::{Skeleton, Transform};

/// Weights summing below this are treated as unbound (the vertex keeps its bind position).
const MIN_WEIGHT_SUM: f32 = 1e-8;

/// Makes every vertex's weights non-negative and sum to 1 (NaN and negative weights count as
/// 0; a vertex with no weight left is bound to its first joint with weight 1).
pub fn normalize_weights(weights: &mut [[f32; 4]]) {
    for w in weights {
        for x in w.iter_mut() {
            if !(x.is_finite() && *x > 0.0) {
                *x = 0.0;
            }
        }
        let sum: f32 = w.iter().sum();
        if sum > MIN_WEIGHT_SUM {
            w.iter_mut().for_each(|x| *x /= sum);
        } else {
            *w = [1.0, 0.0, 0.0, 0.0];
        }
    }
}

/// The matrices of a quaternion + translation palette.
pub fn palette_matrices(palette: &[Transform], out: &mut Vec<Mat4>) {
    out.clear();
    out.extend(palette.iter().map(Transform::to_mat4));
}

/// Linear blend skinning with a quaternion + translation palette (what the GPU receives):
/// each influence's quaternion and translation, i.e. its 3×4 matrix, are blended with the
/// vertex's weights. Normals are blended the same way (rotation only) and renormalised.
///
/// Preconditions: `positions`, `normals`, `joints`, `weights` have the same length (extra
/// entries of the longer ones are ignored); weights are normalised ([`normalize_weights`]).
/// Influences naming a joint outside the palette are skipped; a vertex with no influence
/// left keeps its bind position and normal. Reuses the output buffers.
pub fn skin_linear(
    positions: &[Vec3],
    normals: &[Vec3],
    joints: &[[u16; 4]],
    weights: &[[f32; 4]],
    palette: &[Transform],
    out_pos: &mut Vec<Vec3>,
    out_nrm: &mut Vec<Vec3>,
) {
    skin_with(positions, normals, joints, weights, out_pos, out_nrm, |j, p, n| {
        palette.get(j).map(|t| (t.transform_point(p), t.transform_vector(n)))
    });
}

/// Plain matrix linear blend skinning, same contract as [`skin_linear`].
pub fn skin_matrices(
    positions: &[Vec3],
    normals: &[Vec3],
    joints: &[[u16; 4]],
    weights: &[[f32; 4]],
    palette: &[Mat4],
    out_pos: &mut Vec<Vec3>,
    out_nrm: &mut Vec<Vec3>,
) {
    skin_with(positions, normals, joints, weights, out_pos, out_nrm, |j, p, n| {
        palette.get(j).map(|m| (m.transform_point3(p), m.transform_vector3(n)))
    });
}

fn skin_with(
    positions: &[Vec3],
    normals: &[Vec3],
    joints: &[[u16; 4]],
    weights: &[[f32; 4]],
    out_pos: &mut Vec<Vec3>,
    out_nrm: &mut Vec<Vec3>,
    apply: impl Fn(usize, Vec3, Vec3) -> Option<(Vec3, Vec3)>,
) {
    out_pos.clear();
    out_nrm.clear();
    for (((&p, &n), js), ws) in positions.iter().zip(normals).zip(joints).zip(weights) {
        let (mut sp, mut sn, mut sw) = (Vec3::ZERO, Vec3::ZERO, 0.0);
        for (&j, &w) in js.iter().zip(ws) {
            if w == 0.0 {
                continue;
            }
            if let Some((tp, tn)) = apply(usize::from(j), p, n) {
                sp += w * tp;
                sn += w * tn;
                sw += w;
            }
        }
        if sw > MIN_WEIGHT_SUM {
            out_pos.push(sp / sw);
            out_nrm.push(sn.try_normalize().unwrap_or(n));
        } else {
            out_pos.push(p);
            out_nrm.push(n);
        }
    }
}

/// A rigid animation (book 7.2.3): every keyframe of a skeletal clip pre-deformed on the CPU.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RigidAnimation {
    /// Name of the skeletal clip it is baked from, e.g. `walk_1.5ms`.
    pub clip_name: String,
    /// Keyframes per second (that of the source clip).
    pub frequency: f32,
    /// Per keyframe: deformed positions and normals.
    pub frames: Vec<(Vec<Vec3>, Vec<Vec3>)>,
}

/// The mesh data skinning needs, borrowed.
#[derive(Clone, Copy, Debug)]
pub struct SkinnedMesh<'a> {
    /// Bind-posture vertex positions, model space, metres.
    pub positions: &'a [Vec3],
    /// Bind-posture unit normals, one per vertex.
    pub normals: &'a [Vec3],
    /// Up to four joint indices per vertex.
    pub joints: &'a [[u16; 4]],
    /// The four joints' weights per vertex, summing to 1 (0 for an unused slot).
    pub weights: &'a [[f32; 4]],
}

/// Pre-deforms every keyframe of `clip` with [`skin_linear`] on the palette of
/// [`evaluate`] at the keyframe's time, so a rigid mesh looks exactly like the skeletal
/// animation it comes from. `detail` is [`Detail::Body`] for rigid meshes in the book (no
/// facial or hand animation at that level of detail).
#[must_use]
pub fn rigid_keyframes(skeleton: &Skeleton, clip: &Clip, mesh: SkinnedMesh<'_>, detail: Detail) -> RigidAnimation {
    let mut cache = AnimationCache::new(skeleton);
    let mut pose = PoseOutput::default();
    let freq = if clip.frequency > 0.0 && clip.frequency.is_finite() { clip.frequency } else { 1.0 };
    let frames = (0..clip.keyframes.len())
        .map(|k| {
            evaluate(skeleton, clip, k as f32 / freq, detail, &mut cache, &mut pose);
            let (mut p, mut n) = (Vec::new(), Vec::new());
            skin_linear(mesh.positions, mesh.normals, mesh.joints, mesh.weights, &pose.palette, &mut p, &mut n);
            (p, n)
        })
        .collect();
    RigidAnimation { clip_name: clip.name.clone(), frequency: freq, frames }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crowd::assets::animation::Keyframe;
    use crate::crowd::assets::skeleton::{HumanKind, Proportions};
    use glam::Quat;

    /// Tiny deterministic generator (tests must not depend on a rand version's API).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f32 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((self.0 >> 40) as f32) / ((1u64 << 24) as f32)
        }
        fn signed(&mut self) -> f32 {
            2.0 * self.next() - 1.0
        }
        fn quat(&mut self) -> Quat {
            let axis = Vec3::new(self.signed(), self.signed(), self.signed()).try_normalize().unwrap_or(Vec3::Y);
            Quat::from_axis_angle(axis, 3.0 * self.signed())
        }
    }

    /// A few vertices around each bone of the skeleton: bound to the bone's joint and its
    /// parent with weights depending on where along the bone they sit.
    type Mesh = (Vec<Vec3>, Vec<Vec3>, Vec<[u16; 4]>, Vec<[f32; 4]>);

    fn test_mesh(s: &Skeleton) -> Mesh {
        let bind = s.bind_world();
        let (mut p, mut n, mut j, mut w) = (vec![], vec![], vec![], vec![]);
        for (i, joint) in s.joints.iter().enumerate() {
            let Some(parent) = joint.parent else { continue };
            let a = bind[usize::from(parent)].translation;
            let b = bind[i].translation;
            for (k, dir) in [Vec3::X, Vec3::Z, -Vec3::X, -Vec3::Z].into_iter().enumerate() {
                let f = 0.2 + 0.2 * k as f32;
                p.push(a.lerp(b, f) + 0.03 * dir);
                n.push(dir);
                j.push([parent, i as u16, 0, 0]);
                w.push([1.0 - f, f, 0.0, 0.0]);
            }
        }
        (p, n, j, w)
    }

    fn random_pose(s: &Skeleton, rng: &mut Lcg) -> Keyframe {
        Keyframe {
            root: Vec3::new(rng.signed(), rng.signed(), rng.signed()) * 0.2,
            rotations: (0..s.len()).map(|_| rng.quat()).collect(),
        }
    }

    #[test]
    fn weights_normalize_to_one() {
        let mut w = vec![[0.5, 0.5, 0.5, 0.5], [2.0, -1.0, f32::NAN, 0.0], [0.0; 4], [1e-3, 0.0, 0.0, 3e-3]];
        normalize_weights(&mut w);
        for x in &w {
            assert!((x.iter().sum::<f32>() - 1.0).abs() < 1e-6, "{x:?}");
            assert!(x.iter().all(|v| v.is_finite() && *v >= 0.0));
        }
        assert_eq!(w[1], [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(w[2], [1.0, 0.0, 0.0, 0.0]);
        assert!((w[3][3] - 0.75).abs() < 1e-6);
    }

    #[test]
    fn single_joint_vertex_follows_its_joint_exactly() {
        let s = Skeleton::human(&Proportions::of(HumanKind::Woman));
        let bind = s.bind_world();
        let mut rng = Lcg(7);
        let mut cache = AnimationCache::new(&s);
        let mut out = PoseOutput::default();
        for _ in 0..20 {
            let clip =
                Clip { keyframes: vec![random_pose(&s, &mut rng); 2], looping: false, ..Clip::bind("r", s.len()) };
            evaluate(&s, &clip, 0.0, Detail::Full, &mut cache, &mut out);
            for (ji, (bw, w)) in bind.iter().zip(&out.world).enumerate() {
                let local = Vec3::new(0.05, -0.02, 0.03);
                let v = bw.transform_point(local);
                let (mut p, mut n) = (vec![], vec![]);
                skin_linear(
                    &[v],
                    &[Vec3::Y],
                    &[[ji as u16, 0, 0, 0]],
                    &[[1.0, 0.0, 0.0, 0.0]],
                    &out.palette,
                    &mut p,
                    &mut n,
                );
                assert!(p[0].distance(w.transform_point(local)) <= 1e-6, "{} {}", s.joints[ji].name, p[0]);
                assert!(n[0].distance(w.transform_vector(Vec3::Y)) <= 1e-6);
            }
        }
    }

    #[test]
    fn bind_pose_reproduces_the_mesh() {
        let s = Skeleton::human(&Proportions::of(HumanKind::Child));
        let (p, n, j, w) = test_mesh(&s);
        let mut cache = AnimationCache::new(&s);
        let mut out = PoseOutput::default();
        evaluate(&s, &Clip::bind("bind", s.len()), 0.0, Detail::Full, &mut cache, &mut out);
        let (mut sp, mut sn) = (vec![], vec![]);
        skin_linear(&p, &n, &j, &w, &out.palette, &mut sp, &mut sn);
        assert_eq!(sp.len(), p.len());
        for (a, b) in sp.iter().zip(&p) {
            assert!(a.distance(*b) < 1e-6);
        }
        for (a, b) in sn.iter().zip(&n) {
            assert!(a.distance(*b) < 1e-6);
        }
    }

    #[test]
    fn quaternion_palette_matches_matrix_skinning() {
        let s = Skeleton::human(&Proportions::of(HumanKind::Man));
        let (p, n, j, mut w) = test_mesh(&s);
        // Spread some weight onto two more joints so all four influences are exercised.
        for (k, ww) in w.iter_mut().enumerate() {
            ww[2] = 0.1 * (k % 3) as f32;
            ww[3] = 0.05;
        }
        let j: Vec<[u16; 4]> = j.iter().enumerate().map(|(k, x)| [x[0], x[1], (k % 55) as u16, 0]).collect();
        normalize_weights(&mut w);
        let mut rng = Lcg(42);
        let mut cache = AnimationCache::new(&s);
        let mut out = PoseOutput::default();
        let (mut a, mut an, mut b, mut bn, mut mats) = (vec![], vec![], vec![], vec![], vec![]);
        for _ in 0..10 {
            let clip =
                Clip { keyframes: vec![random_pose(&s, &mut rng); 2], looping: false, ..Clip::bind("r", s.len()) };
            evaluate(&s, &clip, 0.0, Detail::Full, &mut cache, &mut out);
            skin_linear(&p, &n, &j, &w, &out.palette, &mut a, &mut an);
            palette_matrices(&out.palette, &mut mats);
            skin_matrices(&p, &n, &j, &w, &mats, &mut b, &mut bn);
            for (x, y) in a.iter().zip(&b).chain(an.iter().zip(&bn)) {
                assert!(x.is_finite() && x.distance(*y) < 1e-5, "{x} {y}");
            }
        }
    }

    #[test]
    fn rigid_keyframes_equal_skinned_skeletal_keyframes() {
        let s = Skeleton::human(&Proportions::of(HumanKind::Man));
        let (p, n, j, w) = test_mesh(&s);
        let mut rng = Lcg(3);
        let clip = Clip {
            name: "random".into(),
            duration: 0.4,
            speed: 0.0,
            frequency: 10.0,
            keyframes: (0..5).map(|_| random_pose(&s, &mut rng)).collect(),
            looping: false,
        };
        let mesh = SkinnedMesh { positions: &p, normals: &n, joints: &j, weights: &w };
        let rigid = rigid_keyframes(&s, &clip, mesh, Detail::Full);
        assert_eq!(rigid.frames.len(), 5);
        let mut cache = AnimationCache::new(&s);
        let mut out = PoseOutput::default();
        let (mut sp, mut sn) = (vec![], vec![]);
        let mut moved = 0.0_f32;
        for (k, (rp, rn)) in rigid.frames.iter().enumerate() {
            evaluate(&s, &clip, k as f32 * 0.1, Detail::Full, &mut cache, &mut out);
            skin_linear(&p, &n, &j, &w, &out.palette, &mut sp, &mut sn);
            for (a, b) in rp.iter().zip(&sp).chain(rn.iter().zip(&sn)) {
                assert!(a.distance(*b) <= 1e-6);
            }
            moved = moved.max(rp.iter().zip(&p).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max));
        }
        assert!(moved > 0.1, "the rigid frames are deformed");
        let bytes = postcard::to_allocvec(&rigid).unwrap();
        let back: RigidAnimation = postcard::from_bytes(&bytes).unwrap();
        assert_eq!(back, rigid);
    }

    #[test]
    fn out_of_range_influences_are_skipped() {
        let palette = [Transform::from_translation(Vec3::X)];
        let (mut p, mut n) = (vec![], vec![]);
        skin_linear(&[Vec3::ZERO], &[Vec3::Y], &[[0, 9, 0, 0]], &[[0.5, 0.5, 0.0, 0.0]], &palette, &mut p, &mut n);
        assert!(p[0].distance(Vec3::X) < 1e-6);
        skin_linear(&[Vec3::ZERO], &[Vec3::Y], &[[9, 9, 0, 0]], &[[0.5, 0.5, 0.0, 0.0]], &palette, &mut p, &mut n);
        assert_eq!(p[0], Vec3::ZERO);
    }
}
