//! glTF 2.0 import of a human template: a skinned GLB (one skin, one or more meshes) becomes a
//! [`HumanTemplate`] on the project's rig, so that procedural locomotion, the motion kits and
//! the renderer use it like the built-in templates.
//!
//! * **Joints** are mapped onto the project's 55-joint rig by name ([`RigMapping`]: the
//!   project's own names and Mixamo's are shipped; a RON file maps any other convention).
//!   A project joint the source lacks (fingers, jaw, eyes) sits where the reference rig has it,
//!   scaled to the source's height, and is simply not animated: no vertex weighs on it.
//! * **Bind posture**: a mapped joint's bind position is the source's (the inverse of its
//!   inverse bind matrix, else its node's world transform) — turned with its limb where the
//!   limb was bound otherwise than the rig, see below; as the project's rig, bind rotations
//!   are the identity, so a joint's bind transform is its offset from its parent. The clips
//!   assume the rig's posture (arms hanging 8° out): a source bound in another — a T-pose, a
//!   45° A-pose, legs apart — has its limb bones turned onto the rig's directions and its mesh
//!   posed there by its own skin weights ([`import_human`]).
//! * **Skin weights**: a source joint that maps to nothing gives its weight to its nearest
//!   mapped ancestor; weights on the same project joint are merged, the four largest kept and
//!   renormalised to 1.
//! * **Mesh**: every triangle primitive of every node that uses the skin, in bind space; the
//!   first LOD is the source, the others simplified with meshopt to the built-in templates'
//!   triangle budgets. Each material — or, where the file has vertex colours, each colour (a
//!   template the project exported carries its regions so) — is a region, up to five (the
//!   renderer's SKIN…SHOES slots), coloured by its base-colour factor times the mean of its
//!   base-colour texture (where the file embeds one as PNG or JPEG); the appearance sets are those
//!   colours and tints of them.
//!
//! Bad files get a typed error naming what is wrong ([`ImportError`]); nothing is imported in
//! part.

use std::collections::BTreeMap;
use std::path::Path;

use glam::{Mat4, Quat, Vec2, Vec3};

use super::accessory;
use super::appearance::{AppearanceSet, PrintPattern};
use super::body::{BodyMesh, HumanTemplate, LOD_TRIANGLES, SegmentationMap};
use super::regions::REGION_COUNT;
use super::skeleton::{HumanKind, Joint, Proportions, Skeleton, Transform};

/// Source joint names → the project's joint names.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct RigMapping {
    /// Each source joint's name and the project joint it drives (`pelvis`, `spine_01`, …,
    /// `hand_l`, `index_02_r`, `toes_l`; see [`Skeleton::human`]).
    pub joints: BTreeMap<String, String>,
}

impl RigMapping {
    /// The shipped mapping: the project's own joint names, and Mixamo's (`mixamorig:Hips`,
    /// with or without the `mixamorig:` prefix).
    #[must_use]
    pub fn shipped() -> Self {
        let mut joints = BTreeMap::new();
        for j in &Skeleton::human(&Proportions::of(HumanKind::Man)).joints {
            joints.insert(j.name.clone(), j.name.clone());
        }
        let mut mixamo = |from: &str, to: &str| {
            joints.insert(format!("mixamorig:{from}"), to.to_owned());
            joints.insert(from.to_owned(), to.to_owned());
        };
        for (from, to) in [
            ("Hips", "pelvis"),
            ("Spine", "spine_01"),
            ("Spine1", "spine_02"),
            ("Spine2", "spine_03"),
            ("Neck", "neck"),
            ("Head", "head"),
        ] {
            mixamo(from, to);
        }
        for (side, s) in [("Left", "l"), ("Right", "r")] {
            for (from, to) in [
                ("Shoulder", "clavicle"),
                ("Arm", "upper_arm"),
                ("ForeArm", "lower_arm"),
                ("Hand", "hand"),
                ("UpLeg", "thigh"),
                ("Leg", "calf"),
                ("Foot", "foot"),
                ("ToeBase", "toes"),
                ("Eye", "eye"),
            ] {
                mixamo(&format!("{side}{from}"), &format!("{to}_{s}"));
            }
            for (from, to) in
                [("Thumb", "thumb"), ("Index", "index"), ("Middle", "middle"), ("Ring", "ring"), ("Pinky", "pinky")]
            {
                for k in 1..=3 {
                    mixamo(&format!("{side}Hand{from}{k}"), &format!("{to}_0{k}_{s}"));
                }
            }
        }
        Self { joints }
    }

    /// Reads a mapping from a RON file (`(joints: {"Hips": "pelvis", …})`).
    ///
    /// # Errors
    /// The file cannot be read or is not a mapping (with its line and column).
    pub fn load(path: &Path) -> Result<Self, crate::ron_file::RonFileError> {
        crate::ron_file::load(path, "see the README's import-human section for a mapping's form")
    }
}

/// Why a glTF file cannot be imported as a human template.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// Not a glTF file the reader accepts.
    #[error("not a readable glTF 2.0 file: {0}")]
    Gltf(String),
    /// The file keeps its binary data outside (a `.gltf` with `.bin` files).
    #[error("buffer {0} is outside the file; pack the character as one GLB (Blender: glTF Binary)")]
    ExternalBuffer(usize),
    /// The file has no skin, or more than one.
    #[error("the file has {0} skins; a character needs exactly one (join the armatures into one)")]
    Skins(usize),
    /// No mesh uses the skin.
    #[error("no mesh uses the skin; parent the meshes to the armature")]
    NoMesh,
    /// A primitive is not a triangle list.
    #[error("mesh {mesh} has a primitive of mode {mode}, not triangles; triangulate it before export")]
    NotTriangles {
        /// The mesh's name or index.
        mesh: String,
        /// Its glTF primitive mode.
        mode: String,
    },
    /// A primitive lacks a vertex attribute the template needs.
    #[error("mesh {mesh} has no {attribute}; export it with normals and skin weights")]
    MissingAttribute {
        /// The mesh's name or index.
        mesh: String,
        /// The attribute it lacks (`NORMAL`, `JOINTS_0`, `WEIGHTS_0`).
        attribute: &'static str,
    },
    /// The node hierarchy is not a tree.
    #[error("node {0} is its own ancestor or has two parents: the node hierarchy must be a tree")]
    HierarchyLoop(usize),
    /// A number is NaN or infinite.
    #[error("{0} holds a NaN or an infinite number")]
    NotFinite(String),
    /// A vertex refers to a joint the skin does not have.
    #[error("a vertex of mesh {mesh} weighs on joint {joint}, but the skin has {joints} joints")]
    BadJoint {
        /// The mesh's name or index.
        mesh: String,
        /// The joint index in `JOINTS_0`.
        joint: u16,
        /// The skin's joint count.
        joints: usize,
    },
    /// The imported character could not be kept beside the asset database.
    #[error(transparent)]
    Keep(#[from] crate::output::OutputError),
    /// The name cannot name an imported template.
    #[error("the template name {name:?} {why}")]
    BadName {
        /// The name given.
        name: String,
        /// What is wrong with it, and what to do.
        why: &'static str,
    },
    /// The mapping names a project joint that does not exist.
    #[error("the rig mapping sends {from:?} to {to:?}, which is not a joint of the project's rig")]
    UnknownJoint {
        /// The source joint's name.
        from: String,
        /// The project joint named.
        to: String,
    },
    /// The root of the project's rig (the pelvis) is not among the mapped joints.
    #[error("no source joint maps to the pelvis (mapped: {mapped}); name the hips joint in a --rig mapping file")]
    NoPelvis {
        /// How many source joints were mapped.
        mapped: usize,
    },
}

/// Imports the skinned character of the GLB `bytes` as template `name` of `kind` (whose
/// reference rig places the joints the source lacks and whose accessory mounts it gets),
/// its limbs turned onto the rig's posture where the source was bound otherwise
/// ([`import_human`], which also says which bones were turned).
///
/// # Errors
/// See [`ImportError`].
pub fn import_human_glb(
    bytes: &[u8],
    name: &str,
    kind: HumanKind,
    mapping: &RigMapping,
) -> Result<HumanTemplate, ImportError> {
    import_human(bytes, name, kind, mapping).map(|imported| imported.template)
}

/// A character imported by [`import_human`]: its template, and the bones its bind posture
/// turned to the rig's.
#[derive(Clone, Debug)]
pub struct ImportedHuman {
    /// The template, bound in the rig's posture.
    pub template: HumanTemplate,
    /// The bones turned onto the reference rig's direction, parents first (empty for a source
    /// bound in the rig's own posture).
    pub reposed: Vec<Reposed>,
}

/// One bone of a source bound in another posture, turned onto the reference rig's direction.
#[derive(Clone, Debug, PartialEq)]
pub struct Reposed {
    /// The project joint that was turned (`upper_arm_l`, …).
    pub joint: String,
    /// By how much, in degrees.
    pub degrees: f32,
}

/// The bones whose direction the clips assume (the joint and the child its bone points at):
/// a source bound with its arms out (a T-pose) or at 45° (Blender's and Mixamo's A-pose), or
/// with its legs apart or a knee or elbow bent, is turned onto the reference rig's posture
/// bone by bone, parents first. The limbs only: where a rig puts its clavicle, its hand's
/// knuckles or its spine is a matter of its joint placement, not of posture, and turning them
/// would only bend a character bound as the rig is. Joints with several children of their
/// own (pelvis, chest) keep their rotation.
const POSTURE_BONES: [(&str, &str); 4] =
    [("upper_arm", "lower_arm"), ("lower_arm", "hand"), ("thigh", "calf"), ("calf", "foot")];

/// A bone within this of the reference rig's direction keeps the source's: the kinds' rigs
/// and a source's own proportions differ by a few degrees (turning them would only blur the
/// source's shape), a posture that the clips would draw wrong differs by tens.
pub const REPOSE_MIN_DEGREES: f32 = 5.0;

/// [`import_human_glb`], with the bones that were turned to the rig's posture.
///
/// **Bind posture.** The project's clips replace each joint's rotation, and assume the
/// reference rig's bind posture (arms hanging 8° out, legs straight). A source bound
/// otherwise is turned onto it: each limb bone (upper arm, forearm, thigh, calf) more than
/// [`REPOSE_MIN_DEGREES`] off the reference direction is turned by the shortest arc about its
/// joint (its children follow), and the mesh is posed there by its own skin weights (linear
/// blend skinning) and taken as the bind mesh.
///
/// # Errors
/// See [`ImportError`].
pub fn import_human(
    bytes: &[u8],
    name: &str,
    kind: HumanKind,
    mapping: &RigMapping,
) -> Result<ImportedHuman, ImportError> {
    let g = gltf::Gltf::from_slice(bytes).map_err(|e| ImportError::Gltf(e.to_string()))?;
    let blob = g.blob.as_deref().unwrap_or(&[]);
    if let Some(b) = g.buffers().find(|b| !matches!(b.source(), gltf::buffer::Source::Bin)) {
        return Err(ImportError::ExternalBuffer(b.index()));
    }
    let parents = node_parents(&g)?;
    let skins: Vec<_> = g.skins().collect();
    let [skin] = skins.as_slice() else { return Err(ImportError::Skins(skins.len())) };
    let joints: Vec<usize> = skin.joints().map(|n| n.index()).collect();
    let reference = Skeleton::human(&Proportions::of(kind));
    for (from, to) in &mapping.joints {
        if reference.find(to).is_none() {
            return Err(ImportError::UnknownJoint { from: from.clone(), to: to.clone() });
        }
    }

    // Source joints' bind posture (model space) and what they map to.
    let node_world = node_world_transforms(&g, &parents);
    let inverse_bind: Option<Vec<Mat4>> = skin
        .reader(|_| Some(blob))
        .read_inverse_bind_matrices()
        .map(|m| m.map(|m| Mat4::from_cols_array_2d(&m)).collect());
    let bind: Vec<Mat4> = joints
        .iter()
        .enumerate()
        .map(|(s, &n)| inverse_bind.as_ref().and_then(|ib| ib.get(s)).map_or(node_world[n], |m| m.inverse()))
        .collect();
    if bind.iter().any(|m| !m.is_finite()) {
        return Err(ImportError::NotFinite("the skin's inverse bind matrices".into()));
    }
    let node_name = |n: usize| g.nodes().nth(n).and_then(|n| n.name().map(str::to_owned)).unwrap_or_default();
    let target: Vec<Option<u16>> =
        joints.iter().map(|&n| mapping.joints.get(&node_name(n)).and_then(|to| reference.find(to))).collect();
    // A source joint mapped to nothing weighs on its nearest mapped ancestor (else the pelvis).
    let skin_slot: BTreeMap<usize, usize> = joints.iter().enumerate().map(|(s, &n)| (n, s)).collect();
    let effective: Vec<u16> = (0..joints.len())
        .map(|s| {
            let mut node = Some(joints[s]);
            while let Some(n) = node {
                if let Some(t) = skin_slot.get(&n).and_then(|&slot| target[slot]) {
                    return t;
                }
                node = parents[n];
            }
            0
        })
        .collect();

    // The project's rig with the source's positions.
    let mut world_pos: Vec<Option<Vec3>> = vec![None; reference.joints.len()];
    for (s, t) in target.iter().enumerate() {
        if let Some(t) = *t {
            world_pos[usize::from(t)].get_or_insert(bind[s].w_axis.truncate());
        }
    }
    let Some(pelvis) = world_pos[0] else {
        return Err(ImportError::NoPelvis { mapped: target.iter().flatten().count() });
    };

    let (mut lod0, materials) = read_mesh(&g, blob, skin.index(), &effective)?;
    let (lo, hi) = lod0.bounds();
    let scale = (hi.y - lo.y).max(0.1) / Proportions::of(kind).height;
    let posture = Posture::new(&reference, &world_pos, pelvis, scale);
    posture.pose_mesh(&mut lod0);
    let mut skeleton = Skeleton { joints: Vec::with_capacity(reference.joints.len()) };
    for (j, joint) in reference.joints.iter().enumerate() {
        let offset = joint.parent.map_or(posture.posed[j], |p| posture.posed[j] - posture.posed[usize::from(p)]);
        skeleton.joints.push(Joint {
            name: joint.name.clone(),
            parent: joint.parent,
            bind: Transform::from_translation(offset),
        });
    }
    let (lo, hi) = lod0.bounds();
    let height = (hi.y - lo.y).max(0.1);
    let lods = lods_of(lod0);
    let proportions = proportions_of(kind, &skeleton, height);
    let segmentation = segmentation_of(&lods[0]);
    let appearances = appearances_of(&materials, name);
    let template = HumanTemplate {
        kind,
        name: name.to_owned(),
        proportions,
        accessories: accessory::mounts(kind, &proportions, &skeleton),
        skeleton,
        lods,
        segmentation,
        appearances,
    };
    Ok(ImportedHuman { template, reposed: posture.reposed })
}

/// The source's bind posture turned onto the reference rig's (see [`import_human`]): per
/// project joint, where it is in the source (`source`), where it goes (`posed`) and the
/// rotation about it that carries the source there (`rotation`, inherited by children).
struct Posture {
    source: Vec<Vec3>,
    posed: Vec<Vec3>,
    rotation: Vec<Quat>,
    reposed: Vec<Reposed>,
}

impl Posture {
    /// `mapped`: each project joint's source position, where the source has it. A joint the
    /// source lacks is placed where the reference rig has it relative to its parent (scaled
    /// by `scale`), in the posed frame: it carries no weight, and its children's clips
    /// expect the reference's posture.
    fn new(reference: &Skeleton, mapped: &[Option<Vec3>], pelvis: Vec3, scale: f32) -> Self {
        let n = reference.joints.len();
        let reference_world = reference.bind_world();
        let reference_at = |j: usize| reference_world[j].translation;
        let mut p = Self {
            source: Vec::with_capacity(n),
            posed: Vec::with_capacity(n),
            rotation: Vec::with_capacity(n),
            reposed: Vec::new(),
        };
        let bone_child: Vec<Option<usize>> = reference
            .joints
            .iter()
            .map(|joint| {
                let (stem, side) = joint.name.rsplit_once('_')?;
                let (_, child) = POSTURE_BONES.iter().find(|(j, _)| *j == stem)?;
                reference.find(&format!("{child}_{side}")).map(usize::from)
            })
            .collect();
        for (j, joint) in reference.joints.iter().enumerate() {
            let (source, posed, rotation) = match (joint.parent.map(usize::from), mapped[j]) {
                (None, at) => (at.unwrap_or(pelvis), at.unwrap_or(pelvis), Quat::IDENTITY),
                // Below no turned bone a joint stays exactly where the source has it.
                (Some(q), Some(at)) if p.rotation[q] == Quat::IDENTITY && p.posed[q] == p.source[q] => {
                    (at, at, Quat::IDENTITY)
                }
                (Some(q), Some(at)) => {
                    let r = p.rotation[q];
                    (at, p.posed[q] + r * (at - p.source[q]), r)
                }
                (Some(q), None) => {
                    let r = p.rotation[q];
                    let posed = p.posed[q] + (reference_at(j) - reference_at(q)) * scale;
                    (p.source[q] + r.inverse() * (posed - p.posed[q]), posed, r)
                }
            };
            p.source.push(source);
            p.posed.push(posed);
            p.rotation.push(rotation);
            // The bone from j to its child, as posed so far, against the reference's.
            let Some(c) = bone_child[j] else { continue };
            let (Some(at), Some(child)) = (mapped[j], mapped[c]) else { continue };
            let (from, to) = (rotation * (child - at), reference_at(c) - reference_at(j));
            let (Some(from), Some(to)) = (from.try_normalize(), to.try_normalize()) else { continue };
            let degrees = from.angle_between(to).to_degrees();
            if degrees > REPOSE_MIN_DEGREES {
                p.rotation[j] = (Quat::from_rotation_arc(from, to) * rotation).normalize();
                p.reposed.push(Reposed { joint: joint.name.clone(), degrees });
            }
        }
        p
    }

    /// Poses `mesh` (bound in the source's posture) in the rig's by its skin weights.
    fn pose_mesh(&self, mesh: &mut BodyMesh) {
        if self.reposed.is_empty() {
            return;
        }
        for ((position, normal), (joints, weights)) in
            mesh.positions.iter_mut().zip(&mut mesh.normals).zip(mesh.joints.iter().zip(&mesh.weights))
        {
            let (mut p, mut n) = (Vec3::ZERO, Vec3::ZERO);
            for (&j, &w) in joints.iter().zip(weights) {
                let j = usize::from(j);
                p += (self.posed[j] + self.rotation[j] * (*position - self.source[j])) * w;
                n += self.rotation[j] * *normal * w;
            }
            *position = p;
            *normal = n.normalize_or(*normal);
        }
    }
}

/// Each node's parent, once the hierarchy is checked to be a forest.
fn node_parents(g: &gltf::Gltf) -> Result<Vec<Option<usize>>, ImportError> {
    let n = g.nodes().count();
    let mut parents = vec![None; n];
    for node in g.nodes() {
        for c in node.children() {
            if parents[c.index()].replace(node.index()).is_some() {
                return Err(ImportError::HierarchyLoop(c.index()));
            }
        }
    }
    for start in 0..n {
        let (mut at, mut steps) = (parents[start], 0);
        while let Some(p) = at {
            steps += 1;
            if p == start || steps > n {
                return Err(ImportError::HierarchyLoop(start));
            }
            at = parents[p];
        }
    }
    Ok(parents)
}

/// World transforms of every node (parents before children: computed by walking up).
fn node_world_transforms(g: &gltf::Gltf, parents: &[Option<usize>]) -> Vec<Mat4> {
    let local: Vec<Mat4> = g.nodes().map(|n| Mat4::from_cols_array_2d(&n.transform().matrix())).collect();
    (0..local.len())
        .map(|n| {
            let (mut m, mut at) = (local[n], parents[n]);
            while let Some(p) = at {
                m = local[p] * m;
                at = parents[p];
            }
            m
        })
        .collect()
}

/// The colour of each surface (material or vertex colour) used, in first-use order: a
/// region each, up to five.
type Materials = Vec<[f32; 3]>;

/// What tells one region from another.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Surface {
    /// A material (its index; `None`: the default material).
    Material(Option<usize>),
    /// A vertex colour (RGB in 1/1023 steps).
    Colour([u16; 3]),
}

/// Every triangle primitive of the nodes skinned by `skin`, joined; `effective` maps a skin
/// joint slot to the project joint it weighs on.
fn read_mesh(
    g: &gltf::Gltf,
    blob: &[u8],
    skin: usize,
    effective: &[u16],
) -> Result<(BodyMesh, Materials), ImportError> {
    let mut mesh = BodyMesh::default();
    let mut materials: Vec<(Surface, [f32; 3])> = Vec::new();
    let meshes: Vec<_> =
        g.nodes().filter(|n| n.skin().is_some_and(|s| s.index() == skin)).filter_map(|n| n.mesh()).collect();
    if meshes.is_empty() {
        return Err(ImportError::NoMesh);
    }
    for m in meshes {
        let label = m.name().map_or_else(|| m.index().to_string(), str::to_owned);
        for p in m.primitives() {
            if p.mode() != gltf::mesh::Mode::Triangles {
                return Err(ImportError::NotTriangles { mesh: label, mode: format!("{:?}", p.mode()) });
            }
            let r = p.reader(|_| Some(blob));
            let missing = |attribute| ImportError::MissingAttribute { mesh: label.clone(), attribute };
            let positions: Vec<Vec3> = r.read_positions().ok_or_else(|| missing("POSITION"))?.map(Vec3::from).collect();
            let normals: Vec<Vec3> = r.read_normals().ok_or_else(|| missing("NORMAL"))?.map(Vec3::from).collect();
            let joints: Vec<[u16; 4]> = r.read_joints(0).ok_or_else(|| missing("JOINTS_0"))?.into_u16().collect();
            let weights: Vec<[f32; 4]> = r.read_weights(0).ok_or_else(|| missing("WEIGHTS_0"))?.into_f32().collect();
            let n = positions.len();
            if normals.len() != n || joints.len() != n || weights.len() != n {
                return Err(ImportError::Gltf(format!("mesh {label}: attributes of different lengths")));
            }
            let uvs: Vec<Vec2> =
                r.read_tex_coords(0).map_or_else(|| vec![Vec2::ZERO; n], |t| t.into_f32().map(Vec2::from).collect());
            let finite = positions.iter().chain(&normals).all(|v| v.is_finite())
                && weights.iter().flatten().all(|w| w.is_finite())
                && uvs.iter().all(|v| v.is_finite());
            if !finite {
                return Err(ImportError::NotFinite(format!("mesh {label}")));
            }
            // A vertex's region: its colour's where the primitive has vertex colours (a
            // template exported by the project carries its regions so), else its material's.
            let material = p.material();
            let [fr, fg, fb, _] = material.pbr_metallic_roughness().base_color_factor();
            let [tr, tg, tb] = texture_mean(&material, blob);
            let [mr, mg, mb] = [fr * tr, fg * tg, fb * tb];
            let colours: Option<Vec<[f32; 3]>> = r.read_colors(0).map(|c| c.into_rgb_f32().collect());
            let mut region_of = |key: Surface, colour: [f32; 3]| -> u8 {
                let i = materials.iter().position(|(k, _)| *k == key).unwrap_or_else(|| {
                    materials.push((key, colour));
                    materials.len() - 1
                });
                i.min(REGION_COUNT - 1) as u8
            };
            let regions: Vec<u8> = match &colours {
                Some(c) if c.len() == n => c
                    .iter()
                    .map(|&[r, g, b]| {
                        let q = |x: f32| (x.clamp(0.0, 1.0) * 1023.0).round() as u16;
                        region_of(Surface::Colour([q(r), q(g), q(b)]), [r, g, b])
                    })
                    .collect(),
                _ => vec![region_of(Surface::Material(material.index()), [mr, mg, mb]); n],
            };
            let base = mesh.positions.len() as u32;
            for (slots, w) in joints.iter().zip(&weights) {
                let mut merged: Vec<(u16, f32)> = Vec::with_capacity(4);
                for (&s, &w) in slots.iter().zip(w) {
                    if w <= 0.0 {
                        continue;
                    }
                    let t = *effective.get(usize::from(s)).ok_or(ImportError::BadJoint {
                        mesh: label.clone(),
                        joint: s,
                        joints: effective.len(),
                    })?;
                    match merged.iter_mut().find(|(j, _)| *j == t) {
                        Some((_, acc)) => *acc += w,
                        None => merged.push((t, w)),
                    }
                }
                merged.sort_by(|a, b| b.1.total_cmp(&a.1));
                merged.truncate(4);
                let sum: f32 = merged.iter().map(|(_, w)| w).sum();
                let (mut js, mut ws) = ([0u16; 4], [0f32; 4]);
                if sum > 0.0 {
                    for (k, (j, w)) in merged.iter().enumerate() {
                        js[k] = *j;
                        ws[k] = w / sum;
                    }
                } else {
                    ws[0] = 1.0;
                }
                mesh.joints.push(js);
                mesh.weights.push(ws);
            }
            mesh.positions.extend(positions);
            mesh.normals.extend(normals.iter().map(|v| v.normalize_or(Vec3::Y)));
            mesh.uvs.extend(uvs);
            mesh.regions.extend(regions);
            match r.read_indices() {
                Some(i) => mesh.indices.extend(i.into_u32().map(|i| i + base)),
                None => mesh.indices.extend(base..base + n as u32),
            }
            if mesh.indices.iter().any(|&i| i as usize >= mesh.positions.len()) || mesh.indices.len() % 3 != 0 {
                return Err(ImportError::Gltf(format!("mesh {label}: indices outside its vertices")));
            }
        }
    }
    Ok((mesh, materials.into_iter().map(|(_, c)| c).collect()))
}

/// The mean colour (linear RGB) of `material`'s base-colour texture where the file embeds one
/// as PNG or JPEG, weighted by its alpha; white otherwise (the factor alone colours the material). The
/// template's appearance sets colour regions, not texels, so a texture tints its region.
fn texture_mean(material: &gltf::Material<'_>, blob: &[u8]) -> [f32; 3] {
    let white = [1.0; 3];
    let Some(info) = material.pbr_metallic_roughness().base_color_texture() else { return white };
    let gltf::image::Source::View { view, .. } = info.texture().source().source() else { return white };
    let Some(bytes) = blob.get(view.offset()..view.offset() + view.length()) else { return white };
    let Ok(img) = image::load_from_memory(bytes) else { return white };
    let img = img.to_rgba8();
    let linear = |c: u8| (f32::from(c) / 255.0).powf(2.2);
    let (mut sum, mut weight) = ([0f64; 3], 0f64);
    for p in img.pixels() {
        let a = f64::from(p[3]) / 255.0;
        for c in 0..3 {
            sum[c] += a * f64::from(linear(p[c]));
        }
        weight += a;
    }
    if weight <= 0.0 { white } else { sum.map(|s| (s / weight) as f32) }
}

/// LOD 0 is the source; each next LOD simplifies it (meshopt) to the built-in templates'
/// budget, keeping only the vertices its triangles use.
fn lods_of(lod0: BodyMesh) -> Vec<BodyMesh> {
    let positions: Vec<[f32; 3]> = lod0.positions.iter().map(|p| p.to_array()).collect();
    let mut lods = vec![lod0];
    for &budget in &LOD_TRIANGLES[1..] {
        let source = &lods[0];
        let target = budget.min(lods.last().map_or(budget, BodyMesh::triangle_count));
        let indices = meshopt::simplify_decoder(
            &source.indices,
            &positions,
            target * 3,
            0.5,
            meshopt::SimplifyOptions::None,
            None,
        );
        let indices =
            if indices.is_empty() { lods.last().map(|m| m.indices.clone()).unwrap_or_default() } else { indices };
        lods.push(compact(source, &indices));
    }
    lods
}

/// The vertices of `source` that `indices` use, renumbered.
fn compact(source: &BodyMesh, indices: &[u32]) -> BodyMesh {
    let mut remap = vec![u32::MAX; source.positions.len()];
    let mut out = BodyMesh::default();
    for &i in indices {
        let i = i as usize;
        if remap[i] == u32::MAX {
            remap[i] = out.positions.len() as u32;
            out.positions.push(source.positions[i]);
            out.normals.push(source.normals[i]);
            out.uvs.push(source.uvs[i]);
            out.joints.push(source.joints[i]);
            out.weights.push(source.weights[i]);
            out.regions.push(source.regions[i]);
        }
        out.indices.push(remap[i]);
    }
    out
}

/// The template's proportions, measured on its rig (the renderer and the accessory mounts
/// read them).
fn proportions_of(kind: HumanKind, s: &Skeleton, height: f32) -> Proportions {
    let world = s.bind_world();
    let at = |name: &str| s.find(name).map(|j| world[usize::from(j)].translation);
    let reference = Proportions::of(kind);
    let half = |a: &str, b: &str, default: f32| match (at(a), at(b)) {
        (Some(a), Some(b)) => 0.5 * (a.x - b.x).abs(),
        _ => default,
    };
    let ratio = height / reference.height;
    Proportions {
        height,
        shoulder_half_width: half("upper_arm_l", "upper_arm_r", reference.shoulder_half_width * ratio),
        hip_half_width: half("thigh_l", "thigh_r", reference.hip_half_width * ratio),
        head_radius: reference.head_radius * ratio,
        girth: reference.girth,
        leg_fraction: at("pelvis").map_or(reference.leg_fraction, |p| (p.y / height).clamp(0.3, 0.7)),
    }
}

/// Region labels in UV space: each texel a triangle covers takes the triangle's region (a
/// material's triangles are all of its region).
fn segmentation_of(mesh: &BodyMesh) -> SegmentationMap {
    let size = 256usize;
    let mut labels = vec![0u8; size * size];
    for t in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| i as usize);
        let uv = [mesh.uvs[a], mesh.uvs[b], mesh.uvs[c]].map(|x| x * size as f32);
        let region = mesh.regions[a];
        let lo = uv[0].min(uv[1]).min(uv[2]).floor().max(Vec2::ZERO);
        let hi = uv[0].max(uv[1]).max(uv[2]).ceil().min(Vec2::splat(size as f32 - 1.0));
        let area = (uv[1] - uv[0]).perp_dot(uv[2] - uv[0]);
        if !(lo.is_finite() && hi.is_finite()) || area.abs() < 1e-9 {
            continue;
        }
        for y in lo.y as usize..=hi.y as usize {
            for x in lo.x as usize..=hi.x as usize {
                let q = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let w0 = (uv[2] - uv[1]).perp_dot(q - uv[1]) / area;
                let w1 = (uv[0] - uv[2]).perp_dot(q - uv[2]) / area;
                if w0 >= 0.0 && w1 >= 0.0 && w0 + w1 <= 1.0 {
                    labels[y * size + x] = region;
                }
            }
        }
    }
    SegmentationMap { width: size as u32, height: size as u32, labels }
}

/// The materials' colours as the first appearance set, and nine tints of them (each region
/// lighter or darker, seeded by the template's name so that an import is reproducible).
fn appearances_of(materials: &[[f32; 3]], name: &str) -> Vec<AppearanceSet> {
    let base: [[f32; 3]; REGION_COUNT] =
        std::array::from_fn(|r| materials.get(r).or(materials.last()).copied().unwrap_or([0.8, 0.7, 0.6]));
    let seed = crate::pattern::stable_hash(name.as_bytes());
    (0..10u64)
        .map(|k| {
            let colours = std::array::from_fn(|r| {
                let h = seed.rotate_left((k * 7 + r as u64) as u32) ^ (k * 0x9e37_79b9);
                let tint = if k == 0 { 1.0 } else { 0.75 + 0.5 * ((h % 1000) as f32 / 1000.0) };
                base[r].map(|c| (c * tint).clamp(0.0, 1.0))
            });
            AppearanceSet { name: format!("{name} {k}"), colours, pattern: PrintPattern::Plain }
        })
        .collect()
}
