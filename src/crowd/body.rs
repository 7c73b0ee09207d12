//! Procedural body meshes of the human templates (book 7.2.1–7.2.2): a signed distance field
//! of the body (a smooth union of tapered capsules and ellipsoids laid along the bind-pose
//! skeleton), extracted with marching tetrahedra (closed and manifold by construction),
//! simplified into a LOD chain with meshoptimizer, skinned (≤ 4 influences), unwrapped into one
//! chart per body part and segmented into the regions an appearance set colours.

use std::collections::HashMap;

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use super::accessory::{self, AccessoryMount};
use super::appearance::{self, AppearanceSet};
use super::skeleton::{HumanKind, Proportions, Skeleton};

/// Region labels of the segmentation map (what an appearance set colours).
pub const SKIN: u8 = 0;
pub const HAIR: u8 = 1;
pub const TOP: u8 = 2;
pub const BOTTOM: u8 = 3;
pub const SHOES: u8 = 4;
pub const REGION_COUNT: usize = 5;

/// Target triangle counts of the LOD chain (deformable meshes of decreasing detail).
pub const LOD_TRIANGLES: [usize; 4] = [6000, 3000, 1500, 1000];

/// Side of the segmentation map, texels.
pub const SEGMENTATION_SIZE: u32 = 256;

/// A skinned body mesh in the bind posture (model space, metres).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BodyMesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    /// Up to four joint influences per vertex; unused slots have weight 0 (joint 0).
    pub joints: Vec<[u16; 4]>,
    /// Sum to 1.
    pub weights: Vec<[f32; 4]>,
    /// Region label per vertex (SKIN, HAIR, TOP, BOTTOM, SHOES).
    pub regions: Vec<u8>,
    pub indices: Vec<u32>,
}

impl BodyMesh {
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    /// Axis-aligned bounds (min, max); zeros when empty.
    #[must_use]
    pub fn bounds(&self) -> (Vec3, Vec3) {
        if self.positions.is_empty() {
            return (Vec3::ZERO, Vec3::ZERO);
        }
        let lo = self.positions.iter().fold(Vec3::splat(f32::MAX), |a, &p| a.min(p));
        let hi = self.positions.iter().fold(Vec3::splat(f32::MIN), |a, &p| a.max(p));
        (lo, hi)
    }

    /// Why the surface is not closed and consistently oriented, if it is not. Vertices split
    /// along UV seams share a position, so edges are compared between welded positions.
    #[must_use]
    pub fn topology_error(&self) -> Option<String> {
        let mut weld: HashMap<[u32; 3], u32> = HashMap::new();
        let ids: Vec<u32> = self
            .positions
            .iter()
            .map(|p| {
                let n = weld.len() as u32;
                *weld.entry([p.x.to_bits(), p.y.to_bits(), p.z.to_bits()]).or_insert(n)
            })
            .collect();
        // Directed edge → count; a closed, oriented surface has each directed edge once and its
        // reverse once.
        let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
        for t in self.indices.chunks_exact(3) {
            let v = [ids[t[0] as usize], ids[t[1] as usize], ids[t[2] as usize]];
            if v[0] == v[1] || v[1] == v[2] || v[0] == v[2] {
                return Some(format!("degenerate triangle {v:?}"));
            }
            for k in 0..3 {
                *directed.entry((v[k], v[(k + 1) % 3])).or_insert(0) += 1;
            }
        }
        for (&(a, b), &n) in &directed {
            if n != 1 {
                return Some(format!("directed edge {a}->{b} used {n} times (orientation or non-manifold)"));
            }
            if !directed.contains_key(&(b, a)) {
                return Some(format!("edge {a}-{b} has one triangle (hole)"));
            }
        }
        None
    }
}

/// Region labels in texture space (R8), row-major, row 0 at v = 0.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SegmentationMap {
    pub width: u32,
    pub height: u32,
    pub labels: Vec<u8>,
}

impl SegmentationMap {
    /// Nearest texel's label at `uv` (clamped to the map).
    #[must_use]
    pub fn label_at(&self, uv: Vec2) -> u8 {
        if self.width == 0 || self.height == 0 || self.labels.is_empty() {
            return SKIN;
        }
        let x = ((uv.x.clamp(0.0, 1.0) * self.width as f32) as u32).min(self.width - 1);
        let y = ((uv.y.clamp(0.0, 1.0) * self.height as f32) as u32).min(self.height - 1);
        self.labels.get((y * self.width + x) as usize).copied().unwrap_or(SKIN)
    }
}

/// A human template (book 7.2.1): skeleton, meshes of decreasing detail, appearance sets and
/// the accessories it can wear.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HumanTemplate {
    pub kind: HumanKind,
    pub name: String,
    pub proportions: Proportions,
    pub skeleton: Skeleton,
    pub lods: Vec<BodyMesh>,
    pub segmentation: SegmentationMap,
    pub appearances: Vec<AppearanceSet>,
    pub accessories: Vec<AccessoryMount>,
}

/// Builds the template of `kind`. Deterministic.
#[must_use]
pub fn build_template(kind: HumanKind) -> HumanTemplate {
    let proportions = Proportions::of(kind);
    let skeleton = Skeleton::human(&proportions);
    let body = Body::new(kind, &proportions, &skeleton);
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

/// Removes pairs of triangles on the same three vertices: the zero-volume fins that edge
/// collapses leave where a thin tube (a finger) flattens. Without them the surface is closed
/// again; an odd count keeps one triangle.
fn remove_fins(indices: &[u32]) -> Vec<u32> {
    let key = |t: &[u32]| {
        let mut k = [t[0], t[1], t[2]];
        k.sort_unstable();
        k
    };
    let mut count: HashMap<[u32; 3], u32> = HashMap::new();
    for t in indices.chunks_exact(3) {
        *count.entry(key(t)).or_insert(0) += 1;
    }
    let mut out = Vec::with_capacity(indices.len());
    for t in indices.chunks_exact(3) {
        let c = count.get_mut(&key(t)).map_or(0, |c| std::mem::replace(c, 0));
        if c % 2 == 1 {
            out.extend_from_slice(t);
        }
    }
    out
}

/// Directed edges of `indices` that break closure: used more than once, or without a reverse.
/// Sorted, so repairs that pick among them stay deterministic.
fn bad_edges(indices: &[u32]) -> Vec<(u32, u32)> {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(indices.len());
    for t in indices.chunks_exact(3) {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    let mut bad: Vec<(u32, u32)> =
        directed.iter().filter(|&(&(a, b), &n)| n != 1 || directed.get(&(b, a)) != Some(&1)).map(|(&e, _)| e).collect();
    bad.sort_unstable();
    bad
}

/// Repairs pinches: where an edge collapse pressed two sheets of the surface together (the arm
/// against the torso at the armpit of a coarse LOD), an edge has four triangles. Collapsing that
/// edge into one of its ends removes them and leaves the sheets touching at a single vertex, so
/// every edge is shared by two consistently oriented triangles again. A collapse is kept only if
/// it flips no triangle and leaves fewer broken edges; a few rounds handle several pinches.
fn repair_pinches(indices: &[u32], positions: &[[f32; 3]]) -> Vec<u32> {
    let mut out = indices.to_vec();
    let mut bad = bad_edges(&out);
    for _ in 0..8 {
        let Some(&(a, b)) = bad.first() else { break };
        let normal = |t: &[u32]| {
            let [p, q, r] = [t[0], t[1], t[2]].map(|i| Vec3::from(positions[i as usize]));
            (q - p).cross(r - p)
        };
        let collapse = |from: u32, to: u32| -> Option<Vec<u32>> {
            let mut next = Vec::with_capacity(out.len());
            for t in out.chunks_exact(3) {
                if !t.contains(&from) {
                    next.extend_from_slice(t);
                    continue;
                }
                if t.contains(&to) {
                    continue;
                }
                let moved = t.iter().map(|&i| if i == from { to } else { i }).collect::<Vec<_>>();
                if normal(&moved).dot(normal(t)) <= 0.0 {
                    return None;
                }
                next.extend_from_slice(&moved);
            }
            Some(remove_fins(&next))
        };
        let repaired = [(b, a), (a, b)]
            .into_iter()
            .filter_map(|(from, to)| collapse(from, to))
            .map(|next| {
                let nb = bad_edges(&next);
                (next, nb)
            })
            .find(|(_, nb)| nb.len() < bad.len());
        match repaired {
            Some((next, nb)) => {
                out = next;
                bad = nb;
            }
            None => break,
        }
    }
    out
}

/// Whether every directed edge of `indices` appears once and its reverse once.
fn is_closed(indices: &[u32]) -> bool {
    let mut directed: HashMap<(u32, u32), u32> = HashMap::with_capacity(indices.len());
    for t in indices.chunks_exact(3) {
        for k in 0..3 {
            *directed.entry((t[k], t[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    directed.iter().all(|(&(a, b), &n)| n == 1 && directed.get(&(b, a)) == Some(&1))
}

/// Centre of the head ellipsoid (the accessories sit relative to it).
#[must_use]
pub fn head_centre(p: &Proportions) -> Vec3 {
    Vec3::new(0.0, p.height - 1.05 * p.head_radius, 0.01 * p.height / 1.78)
}

/// Half depth of the chest (the backpack rests on it).
#[must_use]
pub fn chest_half_depth(kind: HumanKind, p: &Proportions) -> f32 {
    let s = p.height / 1.78;
    let bust = if kind == HumanKind::Woman { 0.01 } else { 0.0 };
    (0.1 + bust) * s * p.girth
}

/// Body parts; each has its own UV chart.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Part {
    Head,
    Torso,
    ArmL,
    ArmR,
    HandL,
    HandR,
    LegL,
    LegR,
    FootL,
    FootR,
}

const PARTS: [Part; 10] = [
    Part::Head,
    Part::Torso,
    Part::ArmL,
    Part::ArmR,
    Part::HandL,
    Part::HandR,
    Part::LegL,
    Part::LegR,
    Part::FootL,
    Part::FootR,
];

#[derive(Clone, Copy, Debug)]
enum Shape {
    /// A capsule whose radius goes linearly from `ra` at `a` to `rb` at `b`.
    Cone {
        a: Vec3,
        b: Vec3,
        ra: f32,
        rb: f32,
    },
    Ellipsoid {
        c: Vec3,
        r: Vec3,
    },
}

impl Shape {
    fn distance(&self, p: Vec3) -> f32 {
        match *self {
            Shape::Cone { a, b, ra, rb } => {
                let ba = b - a;
                let l2 = ba.length_squared();
                let t = if l2 > 1e-12 { ((p - a).dot(ba) / l2).clamp(0.0, 1.0) } else { 0.0 };
                (p - (a + ba * t)).length() - (ra + (rb - ra) * t)
            }
            Shape::Ellipsoid { c, r } => {
                // Quílez's bound-ish ellipsoid distance: exact on the surface, good nearby.
                let q = p - c;
                let k0 = (q / r).length();
                let k1 = (q / (r * r)).length();
                if k1 < 1e-9 { -r.min_element() } else { k0 * (k0 - 1.0) / k1 }
            }
        }
    }

    fn bounds(&self) -> (Vec3, Vec3) {
        match *self {
            Shape::Cone { a, b, ra, rb } => (a.min(b) - Vec3::splat(ra.max(rb)), a.max(b) + Vec3::splat(ra.max(rb))),
            Shape::Ellipsoid { c, r } => (c - r, c + r),
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Prim {
    shape: Shape,
    /// Smooth-union radius with what came before.
    k: f32,
    joint: u16,
    part: Part,
    lo: Vec3,
    hi: Vec3,
}

/// Polynomial smooth minimum (Quílez).
fn smin(a: f32, b: f32, k: f32) -> f32 {
    if k <= 1e-9 {
        return a.min(b);
    }
    let h = (0.5 + 0.5 * (b - a) / k).clamp(0.0, 1.0);
    b + (a - b) * h - k * h * (1.0 - h)
}

/// A UV chart: cylindrical about `axis` (spherical for the head), into `rect` = (u0, v0, w, h).
#[derive(Clone, Copy, Debug)]
struct Chart {
    origin: Vec3,
    axis: Vec3,
    e1: Vec3,
    e2: Vec3,
    len: f32,
    spherical: bool,
    rect: [f32; 4],
}

impl Chart {
    fn new(origin: Vec3, axis: Vec3, front: Vec3, len: f32, spherical: bool, rect: [f32; 4]) -> Self {
        let axis = axis.normalize_or(Vec3::Y);
        let e1 = (front - axis * front.dot(axis)).normalize_or(axis.any_orthonormal_vector());
        Chart { origin, axis, e1, e2: axis.cross(e1), len: len.max(1e-4), spherical, rect }
    }

    /// Angle about the axis in (-π, π] (seam at -e1) and height along it in [0, 1].
    fn coords(&self, p: Vec3) -> (f32, f32) {
        let d = p - self.origin;
        let angle = d.dot(self.e2).atan2(d.dot(self.e1));
        let t = if self.spherical {
            let l = d.length();
            if l > 1e-9 { (d.dot(self.axis) / l).clamp(-1.0, 1.0).acos() / std::f32::consts::PI } else { 0.5 }
        } else {
            (d.dot(self.axis) / self.len).clamp(0.0, 1.0)
        };
        (angle, t)
    }

    fn uv(&self, angle: f32, t: f32) -> Vec2 {
        let [u0, v0, w, h] = self.rect;
        // A small margin keeps bilinear lookups inside the chart.
        let (pu, pv) = (0.01_f32.min(0.2 * w), 0.01_f32.min(0.2 * h));
        let a = ((angle + std::f32::consts::PI) / std::f32::consts::TAU).clamp(0.0, 1.0);
        Vec2::new(u0 + pu + a * (w - 2.0 * pu), v0 + pv + t.clamp(0.0, 1.0) * (h - 2.0 * pv))
    }
}

/// The body of one template: its primitives, charts and the levels used by the segmentation.
struct Body {
    prims: Vec<Prim>,
    charts: [Chart; 10],
    cell: f32,
    ground_k: f32,
    sigma: f32,
    kind: HumanKind,
    head_c: Vec3,
    head_r: f32,
    neck_y: f32,
    neck_half_width: f32,
    waist_y: f32,
    shoe_y: f32,
    sleeve: f32,
}

impl Body {
    #[allow(clippy::too_many_lines)]
    fn new(kind: HumanKind, p: &Proportions, sk: &Skeleton) -> Self {
        let world = sk.bind_world();
        let at = |name: &str| sk.find(name).map_or(Vec3::ZERO, |i| world[usize::from(i)].translation);
        let id = |name: &str| sk.find(name).unwrap_or(0);
        let h = p.height;
        let s = h / 1.78;
        // Girth thins a child less than proportionally: its limbs would be sticks otherwise.
        let g = p.girth.powf(0.6);
        let gs = g.sqrt();
        let rh = p.head_radius;
        let woman = kind == HumanKind::Woman;
        let mut prims = Vec::with_capacity(80);
        let mut add = |shape: Shape, k: f32, joint: u16, part: Part| {
            let (lo, hi) = shape.bounds();
            prims.push(Prim { shape, k, joint, part, lo, hi });
        };
        let cone = |a: Vec3, b: Vec3, ra: f32, rb: f32| Shape::Cone { a, b, ra, rb };
        let ell = |c: Vec3, r: Vec3| Shape::Ellipsoid { c, r };

        // Torso: pelvis, belly, chest, shoulders. A woman has a narrower waist, wider hips.
        let hip_y = at("pelvis").y;
        let chest_y = at("spine_03").y;
        let neck_y = at("neck").y;
        let (waist_f, hip_f): (f32, f32) = if woman { (0.8, 1.12) } else { (1.0, 1.0) };
        let pelvis_j = id("pelvis");
        add(
            ell(
                Vec3::new(0.0, hip_y - 0.005 * h, -0.01 * s),
                Vec3::new((p.hip_half_width + 0.07 * s * g) * hip_f.sqrt(), 0.085 * h, 0.095 * s * g),
            ),
            0.0,
            pelvis_j,
            Part::Torso,
        );
        for x in [1.0_f32, -1.0] {
            add(
                ell(
                    Vec3::new(x * 0.065 * s * hip_f, hip_y - 0.03 * h, -0.045 * s),
                    Vec3::new(0.075 * hip_f, 0.07, 0.065) * s * g,
                ),
                0.03 * s,
                pelvis_j,
                Part::Torso,
            );
        }
        add(
            ell(Vec3::new(0.0, hip_y + 0.1 * h, 0.0), Vec3::new(0.145 * waist_f, 0.11, 0.09 * waist_f.sqrt()) * s * g),
            0.06 * s,
            id("spine_01"),
            Part::Torso,
        );
        let chest_c = Vec3::new(0.0, chest_y - 0.02 * h, -0.005 * s);
        add(
            ell(chest_c, Vec3::new(p.shoulder_half_width * 0.84, 0.1 * h, 0.1 * s * g)),
            0.06 * s,
            id("spine_03"),
            Part::Torso,
        );
        if woman {
            for x in [1.0_f32, -1.0] {
                add(
                    ell(Vec3::new(x * 0.055 * s, chest_y - 0.055 * h, 0.05 * s), Vec3::new(0.06, 0.055, 0.055) * s * g),
                    0.03 * s,
                    id("spine_03"),
                    Part::Torso,
                );
            }
        }
        let neck_base = Vec3::new(0.0, neck_y - 0.02 * h, -0.015 * s);
        let head_c = head_centre(p);
        add(
            cone(neck_base, head_c + Vec3::new(0.0, -0.55 * rh, -0.15 * rh), 0.062 * s * gs, 0.052 * s * gs),
            0.03 * s,
            id("neck"),
            Part::Torso,
        );
        for (side, x) in [("l", 1.0_f32), ("r", -1.0)] {
            let shoulder = at(&format!("upper_arm_{side}"));
            // Trapezius and deltoid: the slope from the neck to the shoulder.
            add(
                cone(
                    neck_base + Vec3::new(0.0, -0.01 * h, 0.0),
                    shoulder + Vec3::new(-x * 0.015 * s, 0.015 * h, 0.0),
                    0.055 * s * g,
                    0.05 * s * g,
                ),
                0.04 * s,
                id(&format!("clavicle_{side}")),
                Part::Torso,
            );
        }

        // Head: skull, back of the skull, jaw and chin, brow, nose, ears.
        let head_j = id("head");
        add(ell(head_c, Vec3::new(0.76, 1.0, 0.9) * rh), 0.03 * s, head_j, Part::Head);
        add(
            ell(head_c + Vec3::new(0.0, 0.12 * rh, -0.12 * rh), Vec3::new(0.78, 0.88, 0.88) * rh),
            0.03 * s,
            head_j,
            Part::Head,
        );
        add(
            ell(head_c + Vec3::new(0.0, -0.52 * rh, 0.25 * rh), Vec3::new(0.52, 0.45, 0.6) * rh),
            0.05 * rh,
            id("jaw"),
            Part::Head,
        );
        add(
            ell(head_c + Vec3::new(0.0, 0.3 * rh, 0.7 * rh), Vec3::new(0.62, 0.14, 0.22) * rh),
            0.1 * rh,
            head_j,
            Part::Head,
        );
        add(
            cone(
                head_c + Vec3::new(0.0, 0.1 * rh, 0.86 * rh),
                head_c + Vec3::new(0.0, -0.22 * rh, 1.0 * rh),
                0.06 * rh,
                0.12 * rh,
            ),
            0.12 * rh,
            head_j,
            Part::Head,
        );
        for x in [1.0_f32, -1.0] {
            add(
                ell(head_c + Vec3::new(x * 0.74 * rh, -0.05 * rh, -0.05 * rh), Vec3::new(0.15, 0.28, 0.18) * rh),
                0.06 * rh,
                head_j,
                Part::Head,
            );
        }

        // Arms, hands and fingers.
        let mut hand_len = 0.1 * h;
        for (side, x) in [("l", 1.0_f32), ("r", -1.0)] {
            let (arm, hand) = if x > 0.0 { (Part::ArmL, Part::HandL) } else { (Part::ArmR, Part::HandR) };
            let sh = at(&format!("upper_arm_{side}"));
            let el = at(&format!("lower_arm_{side}"));
            let wr = at(&format!("hand_{side}"));
            let down = (wr - el).normalize_or(Vec3::NEG_Y);
            hand_len = (at(&format!("middle_03_{side}")) - wr).length() / 0.82;
            add(cone(sh, el, 0.05 * s * g, 0.038 * s * g), 0.03 * s, id(&format!("upper_arm_{side}")), arm);
            add(cone(el, wr, 0.039 * s * g, 0.026 * s * g), 0.02 * s, id(&format!("lower_arm_{side}")), arm);
            add(
                ell(wr + down * 0.24 * hand_len, Vec3::new(0.017 * s * gs, 0.26 * hand_len, 0.042 * s * gs)),
                0.015 * s,
                id(&format!("hand_{side}")),
                hand,
            );
            for finger in ["thumb", "index", "middle", "ring", "pinky"] {
                let j: Vec<Vec3> = (1..=3).map(|k| at(&format!("{finger}_0{k}_{side}"))).collect();
                let tip = j[2] + (j[2] - j[1]) * 0.9;
                let rf = (0.0085 * s * gs).max(0.0075)
                    * if finger == "thumb" {
                        1.2
                    } else if finger == "pinky" {
                        0.85
                    } else {
                        1.0
                    };
                let ends = [j[0], j[1], j[2], tip];
                for k in 0..3 {
                    let r0 = rf * (1.0 - 0.05 * k as f32);
                    add(
                        cone(ends[k], ends[k + 1], r0, r0 * 0.95),
                        0.005 * s,
                        id(&format!("{finger}_0{}_{side}", k + 1)),
                        hand,
                    );
                }
            }
        }

        // Legs and feet (shoes: a heel, an instep and a toe box, cut flat by the ground).
        for (side, x) in [("l", 1.0_f32), ("r", -1.0)] {
            let (leg, foot) = if x > 0.0 { (Part::LegL, Part::FootL) } else { (Part::LegR, Part::FootR) };
            let hp = at(&format!("thigh_{side}"));
            let kn = at(&format!("calf_{side}"));
            let an = at(&format!("foot_{side}"));
            let to = at(&format!("toes_{side}"));
            let thigh_r = if woman { 0.087 } else { 0.083 };
            // The thigh starts a little inside and below the hip joint, so its rounded top
            // disappears into the pelvis instead of bulging out at the side.
            let top = hp + Vec3::new(-x * 0.015 * s, -0.02 * h, 0.0);
            add(cone(top, kn, thigh_r * s * g, 0.052 * s * g), 0.05 * s, id(&format!("thigh_{side}")), leg);
            add(cone(kn, an, 0.05 * s * g, 0.032 * s * g), 0.02 * s, id(&format!("calf_{side}")), leg);
            add(
                ell(kn + (an - kn) * 0.3 + Vec3::new(0.0, 0.0, -0.018 * s), Vec3::new(0.045 * g, 0.1, 0.045 * g) * s),
                0.03 * s,
                id(&format!("calf_{side}")),
                leg,
            );
            let foot_j = id(&format!("foot_{side}"));
            add(
                ell(Vec3::new(an.x, 0.03 * s, an.z - 0.03 * s), Vec3::new(0.038, 0.042, 0.045) * s * gs),
                0.02 * s,
                foot_j,
                foot,
            );
            add(
                cone(
                    Vec3::new(an.x, 0.04 * s, an.z - 0.01 * s),
                    Vec3::new(to.x, 0.026 * s, to.z),
                    0.036 * s * gs,
                    0.03 * s * gs,
                ),
                0.02 * s,
                foot_j,
                foot,
            );
            add(
                ell(Vec3::new(to.x, 0.024 * s, to.z + 0.012 * s), Vec3::new(0.043, 0.032, 0.05) * s * gs),
                0.02 * s,
                id(&format!("toes_{side}")),
                foot,
            );
        }

        // Charts, packed into the unit square.
        let mut charts = [Chart::new(Vec3::ZERO, Vec3::Y, Vec3::Z, 1.0, false, [0.0, 0.0, 1.0, 1.0]); 10];
        charts[0] = Chart::new(head_c, Vec3::NEG_Y, Vec3::Z, 1.0, true, [0.5, 0.0, 0.5, 0.45]);
        let torso_top = neck_y + 0.05 * h;
        let torso_bottom = hip_y - 0.1 * h;
        charts[1] = Chart::new(
            Vec3::new(0.0, torso_top, 0.0),
            Vec3::NEG_Y,
            Vec3::Z,
            torso_top - torso_bottom,
            false,
            [0.0, 0.0, 0.5, 0.45],
        );
        for (i, (side, x)) in [("l", 1.0_f32), ("r", -1.0)].into_iter().enumerate() {
            let sh = at(&format!("upper_arm_{side}"));
            let wr = at(&format!("hand_{side}"));
            let fi = at(&format!("middle_03_{side}"));
            let out = Vec3::new(x, 0.0, 0.0);
            charts[2 + i] =
                Chart::new(sh, wr - sh, out, (wr - sh).length(), false, [0.5 + 0.125 * i as f32, 0.45, 0.125, 0.4]);
            charts[4 + i] = Chart::new(
                wr,
                fi - wr,
                out,
                (fi - wr).length() * 1.3,
                false,
                [0.75 + 0.125 * i as f32, 0.45, 0.125, 0.2],
            );
            let hp = at(&format!("thigh_{side}"));
            let an = at(&format!("foot_{side}"));
            charts[6 + i] = Chart::new(hp, an - hp, out, (an - hp).length(), false, [0.25 * i as f32, 0.45, 0.25, 0.4]);
            let heel = Vec3::new(an.x, 0.03 * s, an.z - 0.08 * s);
            charts[8 + i] =
                Chart::new(heel, Vec3::Z, Vec3::Y, 0.3 * s, false, [0.75 + 0.125 * i as f32, 0.65, 0.125, 0.2]);
        }
        let _ = hand_len;

        Body {
            prims,
            charts,
            cell: 0.0085 * s,
            ground_k: 0.006 * s,
            sigma: 0.013 * s,
            kind,
            head_c,
            head_r: rh,
            neck_y: neck_y - 0.015 * h,
            neck_half_width: 0.075 * s * gs,
            waist_y: hip_y + 0.06 * h,
            shoe_y: at("foot_l").y + 0.02 * h,
            sleeve: 0.42,
        }
    }

    fn sdf_with(&self, p: Vec3, list: impl Iterator<Item = usize>) -> f32 {
        let mut d = 1e3_f32;
        for i in list {
            let prim = &self.prims[i];
            d = smin(d, prim.shape.distance(p), prim.k);
        }
        // The ground cuts the soles flat.
        -smin(-d, p.y, self.ground_k)
    }

    fn sdf(&self, p: Vec3) -> f32 {
        self.sdf_with(p, 0..self.prims.len())
    }

    fn normal(&self, p: Vec3) -> Vec3 {
        let e = 0.25 * self.cell;
        let g = Vec3::new(
            self.sdf(p + Vec3::X * e) - self.sdf(p - Vec3::X * e),
            self.sdf(p + Vec3::Y * e) - self.sdf(p - Vec3::Y * e),
            self.sdf(p + Vec3::Z * e) - self.sdf(p - Vec3::Z * e),
        );
        g.normalize_or(Vec3::Y)
    }

    /// Samples the SDF on a grid (only near the primitives) and extracts its zero set with
    /// marching tetrahedra: each cube splits into six tetrahedra about its main diagonal, the
    /// same split in every cube, so neighbouring cubes agree and the surface is closed and
    /// manifold; triangles are oriented from the integer grid, so orientation is exact.
    fn extract(&self) -> (Vec<[f32; 3]>, Vec<u32>) {
        let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
        for prim in &self.prims {
            lo = lo.min(prim.lo);
            hi = hi.max(prim.hi);
        }
        let cell = self.cell;
        lo -= Vec3::splat(2.0 * cell);
        hi += Vec3::splat(2.0 * cell);
        lo.y = lo.y.max(-2.0 * cell);
        let n = ((hi - lo) / cell).ceil().as_uvec3() + 1;
        let (nx, ny, nz) = (n.x as usize, n.y as usize, n.z as usize);
        let idx = |i: usize, j: usize, k: usize| i + nx * (j + ny * k);
        let point = |i: usize, j: usize, k: usize| lo + Vec3::new(i as f32, j as f32, k as f32) * cell;
        let mut values = vec![1.0_f32; nx * ny * nz];
        // Blocks of B³ points evaluate only the primitives that can reach them.
        const B: usize = 8;
        let mut list = Vec::with_capacity(self.prims.len());
        for bk in (0..nz).step_by(B) {
            for bj in (0..ny).step_by(B) {
                for bi in (0..nx).step_by(B) {
                    let blo = point(bi, bj, bk);
                    let bhi = point((bi + B - 1).min(nx - 1), (bj + B - 1).min(ny - 1), (bk + B - 1).min(nz - 1));
                    list.clear();
                    for (pi, prim) in self.prims.iter().enumerate() {
                        let m = Vec3::splat(prim.k + 2.0 * cell);
                        if prim.lo.cmple(bhi + m).all() && prim.hi.cmpge(blo - m).all() {
                            list.push(pi);
                        }
                    }
                    if list.is_empty() {
                        continue;
                    }
                    for k in bk..(bk + B).min(nz) {
                        for j in bj..(bj + B).min(ny) {
                            for i in bi..(bi + B).min(nx) {
                                let v = self.sdf_with(point(i, j, k), list.iter().copied());
                                // No exact zeros: every grid point is strictly in or out.
                                values[idx(i, j, k)] = if v == 0.0 { 1e-9 } else { v };
                            }
                        }
                    }
                }
            }
        }

        const TETS: [[usize; 4]; 6] =
            [[0, 1, 3, 7], [0, 1, 5, 7], [0, 2, 3, 7], [0, 2, 6, 7], [0, 4, 5, 7], [0, 4, 6, 7]];
        let mut positions: Vec<[f32; 3]> = Vec::new();
        let mut indices: Vec<u32> = Vec::new();
        let mut edge_vertex: HashMap<u64, u32> = HashMap::new();
        let mut vertex = |ga: usize, gb: usize, pa: Vec3, pb: Vec3, fa: f32, fb: f32| -> u32 {
            let (ga, gb, pa, pb, fa, fb) = if ga < gb { (ga, gb, pa, pb, fa, fb) } else { (gb, ga, pb, pa, fb, fa) };
            let key = ((ga as u64) << 32) | gb as u64;
            *edge_vertex.entry(key).or_insert_with(|| {
                let den = fa - fb;
                let t = if den.abs() > 1e-12 { (fa / den).clamp(0.02, 0.98) } else { 0.5 };
                let q = pa + (pb - pa) * t;
                positions.push([q.x, q.y, q.z]);
                (positions.len() - 1) as u32
            })
        };
        let det = |a: [i32; 3], b: [i32; 3], c: [i32; 3], d: [i32; 3]| -> i32 {
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let w = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
            u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0])
        };
        for k in 0..nz - 1 {
            for j in 0..ny - 1 {
                for i in 0..nx - 1 {
                    let mut g = [0usize; 8];
                    let mut f = [0f32; 8];
                    let mut ip = [[0i32; 3]; 8];
                    let mut inside = 0;
                    for c in 0..8 {
                        let (di, dj, dk) = (c & 1, (c >> 1) & 1, (c >> 2) & 1);
                        g[c] = idx(i + di, j + dj, k + dk);
                        f[c] = values[g[c]];
                        ip[c] = [(i + di) as i32, (j + dj) as i32, (k + dk) as i32];
                        inside += usize::from(f[c] < 0.0);
                    }
                    if inside == 0 || inside == 8 {
                        continue;
                    }
                    for tet in TETS {
                        let ins: Vec<usize> = tet.iter().copied().filter(|&c| f[c] < 0.0).collect();
                        let outs: Vec<usize> = tet.iter().copied().filter(|&c| f[c] >= 0.0).collect();
                        let pos = |c: usize| point(ip[c][0] as usize, ip[c][1] as usize, ip[c][2] as usize);
                        let mut e = |a: usize, b: usize| vertex(g[a], g[b], pos(a), pos(b), f[a], f[b]);
                        match ins.len() {
                            1 | 3 => {
                                // `a` is the lone vertex; the triangle faces away from the inside.
                                let (a, mut rest) =
                                    if ins.len() == 1 { (ins[0], outs) } else { (outs[0], ins.clone()) };
                                let want_positive = ins.len() == 1;
                                if (det(ip[a], ip[rest[0]], ip[rest[1]], ip[rest[2]]) > 0) != want_positive {
                                    rest.swap(1, 2);
                                }
                                let t = [e(a, rest[0]), e(a, rest[1]), e(a, rest[2])];
                                indices.extend_from_slice(&t);
                            }
                            2 => {
                                let (a, b) = (ins[0], ins[1]);
                                let (mut c, mut d) = (outs[0], outs[1]);
                                if det(ip[a], ip[b], ip[c], ip[d]) < 0 {
                                    std::mem::swap(&mut c, &mut d);
                                }
                                let (ac, ad, bd, bc) = (e(a, c), e(a, d), e(b, d), e(b, c));
                                indices.extend_from_slice(&[ac, ad, bd, ac, bd, bc]);
                            }
                            _ => {}
                        }
                    }
                }
            }
        }
        (positions, indices)
    }

    /// Distances of `p` to every primitive.
    fn distances(&self, p: Vec3) -> Vec<f32> {
        self.prims.iter().map(|prim| prim.shape.distance(p)).collect()
    }

    /// The part whose primitive is nearest.
    fn part_of(&self, d: &[f32]) -> Part {
        let mut best = (f32::MAX, Part::Torso);
        for (prim, &di) in self.prims.iter().zip(d) {
            if di < best.0 {
                best = (di, prim.part);
            }
        }
        best.1
    }

    /// Skin weights: a Gaussian of each primitive's distance beyond the nearest one, summed per
    /// joint, top four, normalised. Where two bones' shapes meet (a joint), both weigh in.
    fn skin(&self, d: &[f32]) -> ([u16; 4], [f32; 4]) {
        let dmin = d.iter().copied().fold(f32::MAX, f32::min);
        let mut acc: Vec<(u16, f32)> = Vec::with_capacity(8);
        for (prim, &di) in self.prims.iter().zip(d) {
            let x = (di - dmin) / self.sigma;
            if x > 3.0 {
                continue;
            }
            let w = (-x * x).exp();
            match acc.iter_mut().find(|(j, _)| *j == prim.joint) {
                Some(e) => e.1 += w,
                None => acc.push((prim.joint, w)),
            }
        }
        acc.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
        acc.truncate(4);
        let top = acc.first().map_or(0.0, |e| e.1);
        acc.retain(|e| e.1 >= 0.02 * top);
        let sum: f32 = acc.iter().map(|e| e.1).sum();
        let mut joints = [0u16; 4];
        let mut weights = [0f32; 4];
        if acc.is_empty() || sum <= 0.0 {
            weights[0] = 1.0;
            return (joints, weights);
        }
        for (k, (j, w)) in acc.iter().enumerate() {
            joints[k] = *j;
            weights[k] = w / sum;
        }
        // Put the rounding error on the largest weight so the sum is 1 to the last bit or so.
        let err = 1.0 - weights.iter().sum::<f32>();
        weights[0] += err;
        (joints, weights)
    }

    /// The region label at `p` on the part `part`.
    fn region(&self, part: Part, p: Vec3) -> u8 {
        match part {
            Part::Head => {
                let q = (p - self.head_c) / self.head_r.max(1e-4);
                // Hair covers the crown and the back of the head; a woman's goes lower.
                let (line, low) = if self.kind == HumanKind::Woman { (0.05, -0.9) } else { (0.2, -0.55) };
                if q.y - 0.8 * q.z > line && q.y > low { HAIR } else { SKIN }
            }
            Part::Torso => {
                // A crew neckline: bare neck, covered shoulders.
                if p.y > self.neck_y && p.x.abs() < self.neck_half_width {
                    SKIN
                } else if p.y > self.waist_y {
                    TOP
                } else {
                    BOTTOM
                }
            }
            Part::ArmL | Part::ArmR => {
                let (_, t) = self.charts[part as usize].coords(p);
                if t < self.sleeve { TOP } else { SKIN }
            }
            Part::HandL | Part::HandR => SKIN,
            Part::LegL | Part::LegR => {
                if p.y < self.shoe_y {
                    SHOES
                } else {
                    BOTTOM
                }
            }
            Part::FootL | Part::FootR => SHOES,
        }
    }

    /// Builds a LOD from the triangles `indices` of the extracted vertices: compacts the
    /// vertices, computes normals, skin weights and regions, then splits vertices where
    /// triangles of different charts (or both sides of a chart's seam) meet.
    fn finish_lod(&self, all: &[[f32; 3]], indices: &[u32]) -> BodyMesh {
        let mut remap: HashMap<u32, u32> = HashMap::new();
        let mut source: Vec<u32> = Vec::new();
        for &i in indices {
            remap.entry(i).or_insert_with(|| {
                source.push(i);
                (source.len() - 1) as u32
            });
        }
        struct V {
            p: Vec3,
            n: Vec3,
            part: Part,
            joints: [u16; 4],
            weights: [f32; 4],
        }
        let verts: Vec<V> = source
            .iter()
            .map(|&i| {
                let p = Vec3::from(all[i as usize]);
                let d = self.distances(p);
                let (joints, weights) = self.skin(&d);
                V { p, n: self.normal(p), part: self.part_of(&d), joints, weights }
            })
            .collect();
        let mut mesh = BodyMesh::default();
        let mut split: HashMap<(u32, u8, bool), u32> = HashMap::new();
        for t in indices.chunks_exact(3) {
            let c = [remap[&t[0]], remap[&t[1]], remap[&t[2]]];
            let parts = c.map(|i| verts[i as usize].part);
            // The triangle's chart: the part most of its corners belong to.
            let part = if parts[1] == parts[2] { parts[1] } else { parts[0] };
            let chart = &self.charts[part as usize];
            let coords = c.map(|i| chart.coords(verts[i as usize].p));
            let (amin, amax) = coords.iter().fold((f32::MAX, f32::MIN), |(a, b), &(x, _)| (a.min(x), b.max(x)));
            let wraps = amax - amin > std::f32::consts::PI;
            for (k, &vi) in c.iter().enumerate() {
                // Across the seam, the corners on the negative side move to the end of the chart.
                let wrapped = wraps && coords[k].0 < 0.0;
                let key = (vi, part as u8, wrapped);
                let out = *split.entry(key).or_insert_with(|| {
                    let v = &verts[vi as usize];
                    let angle = if wrapped { std::f32::consts::PI } else { coords[k].0 };
                    mesh.positions.push(v.p);
                    mesh.normals.push(v.n);
                    mesh.uvs.push(chart.uv(angle, coords[k].1));
                    mesh.joints.push(v.joints);
                    mesh.weights.push(v.weights);
                    mesh.regions.push(self.region(part, v.p));
                    (mesh.positions.len() - 1) as u32
                });
                mesh.indices.push(out);
            }
        }
        mesh.indices = meshopt::optimize_vertex_cache(&mesh.indices, mesh.positions.len());
        mesh
    }

    /// Rasterises the LOD 0 charts into a label map: each texel takes the region of the
    /// surface point it maps to, so region borders are smooth curves, not vertex steps.
    fn segmentation(&self, mesh: &BodyMesh) -> SegmentationMap {
        let size = SEGMENTATION_SIZE as usize;
        const EMPTY: u8 = u8::MAX;
        let mut labels = vec![EMPTY; size * size];
        let chart_of = |uv: Vec2| -> Part {
            PARTS
                .iter()
                .copied()
                .find(|&pt| {
                    let [u0, v0, w, h] = self.charts[pt as usize].rect;
                    uv.x >= u0 && uv.x < u0 + w && uv.y >= v0 && uv.y < v0 + h
                })
                .unwrap_or(Part::Torso)
        };
        for t in mesh.indices.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
            let uv = [mesh.uvs[a], mesh.uvs[b], mesh.uvs[c]].map(|x| x * size as f32);
            let pos = [mesh.positions[a], mesh.positions[b], mesh.positions[c]];
            let part = chart_of((mesh.uvs[a] + mesh.uvs[b] + mesh.uvs[c]) / 3.0);
            let area = (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]);
            if area.abs() < 1e-9 {
                continue;
            }
            let lo = uv[0].min(uv[1]).min(uv[2]).floor().max(Vec2::ZERO);
            let hi = uv[0].max(uv[1]).max(uv[2]).ceil().min(Vec2::splat(size as f32 - 1.0));
            for y in lo.y as usize..=hi.y as usize {
                for x in lo.x as usize..=hi.x as usize {
                    let q = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                    let w0 = (uv[2] - uv[1]).perp_dot(q - uv[1]) / area;
                    let w1 = (uv[0] - uv[2]).perp_dot(q - uv[2]) / area;
                    let w2 = 1.0 - w0 - w1;
                    if w0 < -1e-4 || w1 < -1e-4 || w2 < -1e-4 {
                        continue;
                    }
                    let p = pos[0] * w0 + pos[1] * w1 + pos[2] * w2;
                    labels[y * size + x] = self.region(part, p);
                }
            }
        }
        // Grow the charts by a few texels so filtered lookups at their edges stay right.
        for _ in 0..3 {
            let prev = labels.clone();
            for y in 0..size {
                for x in 0..size {
                    if prev[y * size + x] != EMPTY {
                        continue;
                    }
                    let nb = [(x.wrapping_sub(1), y), (x + 1, y), (x, y.wrapping_sub(1)), (x, y + 1)];
                    if let Some(&l) = nb
                        .iter()
                        .filter(|&&(i, j)| i < size && j < size)
                        .map(|&(i, j)| &prev[j * size + i])
                        .find(|&&l| l != EMPTY)
                    {
                        labels[y * size + x] = l;
                    }
                }
            }
        }
        for l in &mut labels {
            if *l == EMPTY {
                *l = SKIN;
            }
        }
        SegmentationMap { width: SEGMENTATION_SIZE, height: SEGMENTATION_SIZE, labels }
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
    use super::*;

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
