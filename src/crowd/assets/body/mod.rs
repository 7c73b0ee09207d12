//! Procedural body meshes of the human templates (book 7.2.1–7.2.2): a signed distance field
//! of the body (a smooth union of tapered capsules and ellipsoids laid along the bind-pose
//! skeleton), extracted with marching tetrahedra (closed and manifold by construction),
//! simplified into a LOD chain with meshoptimizer, skinned (≤ 4 influences), unwrapped into one
//! chart per body part and segmented into the regions an appearance set colours.
//!
//! Files: `mesh` (the mesh types) and `shape` (lays out the primitives and answers distance,
//! part, skin-weight and region questions) → `extract` (that field into triangles, LODs and
//! the segmentation map); `repair` fixes what edge collapses break; this file builds the
//! template and its LOD chain.

mod extract;
mod mesh;
mod repair;
mod shape;

use serde::{Deserialize, Serialize};

pub use self::mesh::{BodyMesh, SEGMENTATION_SIZE, SegmentationMap};
use self::repair::{is_closed, remove_fins, repair_pinches};
use self::shape::BodyModel;
use super::accessory::{self, AccessoryMount};
use super::appearance::{self, AppearanceSet};
use super::skeleton::{HumanKind, Proportions, Skeleton};

/// Target triangle counts of the LOD chain (deformable meshes of decreasing detail).
pub const LOD_TRIANGLES: [usize; 4] = [6000, 3000, 1500, 1000];

/// A human template (book 7.2.1): skeleton, meshes of decreasing detail, appearance sets and
/// the accessories it can wear.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HumanTemplate {
    /// Which of the three templates.
    pub kind: HumanKind,
    /// The kind's name: `man`, `woman` or `child`.
    pub name: String,
    /// Body proportions the skeleton and the meshes are built from.
    pub proportions: Proportions,
    /// The 55-joint skeleton in its bind posture.
    pub skeleton: Skeleton,
    /// Deformable meshes of decreasing detail, LOD 0 first: LOD `i` has about [`LOD_TRIANGLES`]`[i]` triangles.
    pub lods: Vec<BodyMesh>,
    /// Region labels in texture space, rasterised from LOD 0; every LOD maps its UVs through the same charts.
    pub segmentation: SegmentationMap,
    /// Appearance sets: colourings of this body, pairwise distinct.
    pub appearances: Vec<AppearanceSet>,
    /// The accessory table: each accessory on its joint, with this template's offset.
    pub accessories: Vec<AccessoryMount>,
}

/// Builds the template of `kind`. Deterministic.
#[must_use]
pub fn build_template(kind: HumanKind) -> HumanTemplate {
    let proportions = Proportions::of(kind);
    let skeleton = Skeleton::human(&proportions);
    let body = BodyModel::new(kind, &proportions, &skeleton);
    let (positions, indices) = body.extract();
    let mut lods = Vec::with_capacity(LOD_TRIANGLES.len());
    let mut current = indices.clone();
    for &target in &LOD_TRIANGLES {
        // Each LOD simplifies the previous one: the chain nests and costs less to build. Edge
        // collapses can flatten a thin part into fins or press two sheets together into a
        // non-manifold edge; both are repaired locally, and should that fail a few nearby targets
        // (and the full-resolution source) are tried before keeping the last result.
        let mut best: Option<Vec<u32>> = None;
        for attempt in 0..4 {
            // The second attempt starts over from the full-resolution surface (costlier).
            let source = if attempt == 1 { &indices } else { &current };
            let simplified = repair_pinches(
                &remove_fins(&meshopt::simplify_decoder(
                    source,
                    &positions,
                    (target - attempt * 7) * 3,
                    0.5,
                    meshopt::SimplifyOptions::None,
                    None,
                )),
                &positions,
            );
            let closed = is_closed(&simplified);
            if !simplified.is_empty() {
                best = Some(simplified);
            }
            if closed {
                break;
            }
        }
        if let Some(b) = best {
            current = b;
        }
        lods.push(body.finish_lod(&positions, &current));
    }
    let segmentation = body.segmentation(&lods[0]);
    HumanTemplate {
        kind,
        name: kind.name().to_string(),
        proportions,
        appearances: appearance::appearance_sets(kind, 10),
        accessories: accessory::mounts(kind, &proportions, &skeleton),
        skeleton,
        lods,
        segmentation,
    }
}

/// The three templates, built once for the tests of every crowd module.
#[cfg(test)]
pub(crate) fn test_templates() -> &'static [HumanTemplate] {
    static T: std::sync::OnceLock<Vec<HumanTemplate>> = std::sync::OnceLock::new();
    T.get_or_init(|| HumanKind::ALL.iter().map(|&k| build_template(k)).collect())
}

#[cfg(test)]
mod tests {
    use glam::{Vec2, Vec3};

    use super::*;
    use crate::crowd::assets::landmarks::head_centre;
    use crate::crowd::assets::regions::{HAIR, REGION_COUNT, SHOES};

    #[test]
    fn every_lod_is_closed_oriented_and_finite() {
        for t in test_templates() {
            assert_eq!(t.lods.len(), LOD_TRIANGLES.len(), "{}", t.name);
            for (lod, (m, &target)) in t.lods.iter().zip(&LOD_TRIANGLES).enumerate() {
                assert_eq!(m.topology_error(), None, "{} LOD {lod}", t.name);
                let off = m.triangle_count().abs_diff(target);
                assert!(off * 10 <= target, "{} LOD {lod}: {} triangles", t.name, m.triangle_count());
                for tri in m.indices.chunks_exact(3) {
                    let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| m.positions[i as usize]);
                    assert!((b - a).cross(c - a).length() > 1e-10, "{} LOD {lod}: degenerate triangle", t.name);
                }
                let n = m.positions.len();
                assert!(m.indices.iter().all(|&i| (i as usize) < n));
                assert!(
                    m.normals.len() == n
                        && m.uvs.len() == n
                        && m.joints.len() == n
                        && m.weights.len() == n
                        && m.regions.len() == n
                );
                assert!(m.positions.iter().chain(&m.normals).all(|v| v.is_finite()));
                assert!(
                    m.uvs.iter().all(|uv| uv.is_finite() && uv.cmpge(Vec2::ZERO).all() && uv.cmple(Vec2::ONE).all())
                );
                assert!(m.normals.iter().all(|v| (v.length() - 1.0).abs() < 1e-3));
            }
        }
    }

    #[test]
    fn lod0_normals_point_outwards() {
        // Consistent orientation could still be inside out: the signed volume must be positive.
        for t in test_templates() {
            let m = &t.lods[0];
            let vol: f32 = m
                .indices
                .chunks_exact(3)
                .map(|tri| {
                    let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| m.positions[i as usize]);
                    a.dot(b.cross(c)) / 6.0
                })
                .sum();
            assert!(vol > 0.01 * t.proportions.height.powi(3) * 0.01, "{}: volume {vol}", t.name);
            let agree = m
                .indices
                .chunks_exact(3)
                .filter(|tri| {
                    let [a, b, c] = [tri[0], tri[1], tri[2]].map(|i| m.positions[i as usize]);
                    (b - a).cross(c - a).dot(m.normals[tri[0] as usize]) > 0.0
                })
                .count();
            assert!(agree as f32 > 0.95 * m.triangle_count() as f32, "{}: {agree}", t.name);
        }
    }

    #[test]
    fn lod_chain_decreases() {
        for t in test_templates() {
            let counts: Vec<usize> = t.lods.iter().map(BodyMesh::triangle_count).collect();
            assert!((4000..=9000).contains(&counts[0]), "{}: {counts:?}", t.name);
            assert!(counts.windows(2).all(|w| w[1] < w[0]), "{}: {counts:?}", t.name);
            assert!(*counts.last().unwrap() <= 1500, "{}: {counts:?}", t.name);
            for m in &t.lods {
                assert!(m.positions.iter().all(|p| p.is_finite()));
                assert!(m.indices.iter().all(|&i| (i as usize) < m.positions.len()));
            }
        }
    }

    #[test]
    fn skin_weights_are_valid_and_sensible() {
        for t in test_templates() {
            let joints = t.skeleton.len();
            let world = t.skeleton.bind_world();
            for m in &t.lods {
                for (j, w) in m.joints.iter().zip(&m.weights) {
                    assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5, "{w:?}");
                    assert!(w.iter().all(|&x| (0.0..=1.0).contains(&x)));
                    assert!(j.iter().all(|&i| usize::from(i) < joints));
                }
            }
            let m = &t.lods[0];
            let nearest = |target: Vec3| -> usize {
                (0..m.positions.len())
                    .min_by(|&a, &b| (m.positions[a] - target).length().total_cmp(&(m.positions[b] - target).length()))
                    .unwrap()
            };
            let top_joint = |v: usize| -> &str {
                let k = (0..4).max_by(|&a, &b| m.weights[v][a].total_cmp(&m.weights[v][b])).unwrap();
                &t.skeleton.joints[usize::from(m.joints[v][k])].name
            };
            // Beyond the middle fingertip.
            let j2 = world[usize::from(t.skeleton.find("middle_02_l").unwrap())].translation;
            let j3 = world[usize::from(t.skeleton.find("middle_03_l").unwrap())].translation;
            let tip = nearest(j3 + (j3 - j2) * 1.5);
            let name = top_joint(tip);
            assert!(
                ["thumb", "index", "middle", "ring", "pinky"].iter().any(|f| name.starts_with(f)),
                "{}: fingertip → {name}",
                t.name
            );
            // Front of the shin, halfway between knee and ankle.
            let knee = world[usize::from(t.skeleton.find("calf_l").unwrap())].translation;
            let ankle = world[usize::from(t.skeleton.find("foot_l").unwrap())].translation;
            let shin = nearest((knee + ankle) * 0.5 + Vec3::Z * 0.2);
            assert_eq!(top_joint(shin), "calf_l", "{}", t.name);
            let k = (0..4).max_by(|&a, &b| m.weights[shin][a].total_cmp(&m.weights[shin][b])).unwrap();
            assert!(m.weights[shin][k] > 0.9, "{}: {:?}", t.name, m.weights[shin]);
            // Below the chin: the jaw.
            let chin = nearest(head_centre(&t.proportions) + Vec3::new(0.0, -1.0, 0.6) * t.proportions.head_radius);
            assert_eq!(top_joint(chin), "jaw", "{}", t.name);
        }
    }

    #[test]
    fn every_region_appears() {
        for t in test_templates() {
            for r in 0..REGION_COUNT as u8 {
                assert!(t.lods[0].regions.contains(&r), "{}: vertex region {r}", t.name);
                assert!(t.segmentation.labels.contains(&r), "{}: texel region {r}", t.name);
            }
            assert_eq!(t.segmentation.labels.len(), (t.segmentation.width * t.segmentation.height) as usize);
            // The map agrees with the vertex labels almost everywhere (borders may differ).
            let m = &t.lods[0];
            let agree = (0..m.positions.len()).filter(|&v| t.segmentation.label_at(m.uvs[v]) == m.regions[v]).count();
            assert!(agree as f32 > 0.9 * m.positions.len() as f32, "{}: {agree}/{}", t.name, m.positions.len());
            // Shoes are at the bottom, hair at the top.
            let (lo, hi) = m.bounds();
            for (v, &r) in m.regions.iter().enumerate() {
                let y = (m.positions[v].y - lo.y) / (hi.y - lo.y);
                match r {
                    SHOES => assert!(y < 0.15, "{}", t.name),
                    HAIR => assert!(y > 0.8, "{}", t.name),
                    _ => {}
                }
            }
        }
    }

    #[test]
    fn templates_differ_in_proportions() {
        let t = test_templates();
        let dims: Vec<(f32, f32)> = t
            .iter()
            .map(|t| {
                let m = &t.lods[0];
                let (lo, hi) = m.bounds();
                // Shoulder width: the widest extent of the vertices between chest and neck height.
                let (y0, y1) = (0.74 * t.proportions.height, 0.8 * t.proportions.height);
                let w = m.positions.iter().filter(|p| p.y > y0 && p.y < y1).map(|p| p.x.abs()).fold(0.0, f32::max);
                assert!((hi.y - t.proportions.height).abs() < 0.03, "{}: top {}", t.name, hi.y);
                assert!(lo.y > -0.01 && lo.y < 0.02, "{}: bottom {}", t.name, lo.y);
                (hi.y - lo.y, w)
            })
            .collect();
        let (man, woman, child) = (dims[0], dims[1], dims[2]);
        assert!(man.0 > woman.0 + 0.05 && woman.0 > child.0 + 0.2, "{dims:?}");
        assert!(man.1 > woman.1 + 0.01 && woman.1 > child.1 + 0.01, "{dims:?}");
    }

    #[test]
    fn build_time() {
        let t0 = std::time::Instant::now();
        let all: Vec<HumanTemplate> = HumanKind::ALL.iter().map(|&k| build_template(k)).collect();
        let t = &all[0];
        // Generous: debug builds; release takes a fraction of this.
        assert!(t0.elapsed().as_secs_f32() < 20.0, "{:?}", t0.elapsed());
        assert!(!t.lods.is_empty());
        println!("three templates built in {:?}", t0.elapsed());
        for t in &all {
            let counts: Vec<usize> = t.lods.iter().map(BodyMesh::triangle_count).collect();
            let closed: Vec<bool> = t.lods.iter().map(|m| m.topology_error().is_none()).collect();
            println!("{}: LOD triangles {counts:?}, closed {closed:?}", t.name);
        }
    }

    #[test]
    fn build_is_deterministic() {
        let a = build_template(HumanKind::Child);
        assert_eq!(&a, &test_templates()[2]);
    }
}
