//! glTF 2.0 export of a human template (a GLB): one LOD's skinned mesh, its skeleton as a
//! node hierarchy with inverse bind matrices, the colours of one appearance set per vertex,
//! and every skeletal clip as an animation — what Blender, three.js or a game engine imports
//! as a rigged, animated character.
//!
//! The project's conventions are glTF's: metres, Y up, the character facing +Z. A joint's
//! node holds its bind transform (rotation then translation, relative to its parent); a
//! clip's keyframe replaces each joint's rotation and offsets the root joints' translation by
//! the pelvis offset, exactly as [`evaluate`](super::evaluate) poses the skeleton; keyframes
//! are interpolated with LINEAR (slerp), as [`sample`](super::sample) does.

use std::io::Write;

use glam::{Mat4, Quat, Vec3};
use serde_json::{Value, json};

use super::animation::Keyframe;
use super::appearance::AppearanceSet;
use super::body::BodyMesh;
use super::db::TemplateAssets;
use super::regions::REGION_COUNT;
use super::skeleton::Skeleton;
use crate::glb::{ARRAY_BUFFER, GlbBuffer};

/// What a template export wrote.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TemplateGlbSummary {
    /// Joints of the skin (the template's skeleton).
    pub joints: usize,
    /// Vertices of the exported LOD.
    pub vertices: usize,
    /// Triangles of the exported LOD.
    pub triangles: usize,
    /// Skeletal clips exported as animations.
    pub animations: usize,
    /// Clips left out: no keyframes, or a frequency that is not a positive number.
    pub skipped_clips: usize,
    /// Bytes of the GLB.
    pub bytes: usize,
}

/// Why a template could not be exported.
#[derive(Debug, thiserror::Error)]
pub enum TemplateGlbError {
    /// The template has no mesh at that level of detail.
    #[error("template {template} has LODs 0..{lods}, not {lod}; choose one of those")]
    NoLod {
        /// The template's name.
        template: String,
        /// The LOD asked for.
        lod: usize,
        /// How many LODs it has.
        lods: usize,
    },
    /// The template has no appearance set of that index.
    #[error("template {template} has appearance sets 0..{sets}, not {appearance}; choose one of those")]
    NoAppearance {
        /// The template's name.
        template: String,
        /// The set asked for.
        appearance: usize,
        /// How many sets it has.
        sets: usize,
    },
    /// Writing failed.
    #[error("writing the glTF file: {0}")]
    Io(#[from] std::io::Error),
}

/// Writes template `t` as a GLB: LOD `lod` skinned to its skeleton, coloured by appearance set
/// `appearance`, with every skeletal clip as an animation.
///
/// # Errors
/// A LOD or appearance set the template does not have, or what `out` reports.
pub fn write_template_glb<W: Write>(
    t: &TemplateAssets,
    lod: usize,
    appearance: usize,
    out: &mut W,
) -> Result<TemplateGlbSummary, TemplateGlbError> {
    let template = &t.template;
    let mesh = template.lods.get(lod).ok_or_else(|| TemplateGlbError::NoLod {
        template: template.name.clone(),
        lod,
        lods: template.lods.len(),
    })?;
    let set = template.appearances.get(appearance).ok_or_else(|| TemplateGlbError::NoAppearance {
        template: template.name.clone(),
        appearance,
        sets: template.appearances.len(),
    })?;
    let joints = &template.skeleton.joints;
    let mut buf = GlbBuffer::default();

    // Node 0 is the skinned mesh; joint j is node 1 + j.
    let node = |j: usize| 1 + j;
    let primitive = skinned_primitive(&mut buf, mesh, set, 0);
    let inverse_bind = inverse_binds(&mut buf, &template.skeleton);

    let mut nodes = vec![json!({ "name": template.name, "mesh": 0, "skin": 0 })];
    nodes.extend(joint_nodes(&template.skeleton, node(0), ""));
    let roots: Vec<usize> = (0..joints.len()).filter(|&j| joints[j].parent.is_none()).map(node).collect();

    let (mut animations, mut skipped) = (Vec::new(), 0);
    for clip in &t.skeletal {
        if clip.keyframes.is_empty() || !(clip.frequency.is_finite() && clip.frequency > 0.0) {
            skipped += 1;
            continue;
        }
        let times: Vec<f32> = (0..clip.keyframes.len()).map(|k| k as f32 / clip.frequency).collect();
        let input = buf.scalars(&times);
        let (mut samplers, mut channels) = (Vec::new(), Vec::new());
        let mut channel = |output: usize, j: usize, path: &str| {
            samplers.push(json!({ "input": input, "output": output, "interpolation": "LINEAR" }));
            channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": node(j), "path": path } }));
        };
        for (j, joint) in joints.iter().enumerate() {
            let output = buf.quats(&joint_rotations(clip.keyframes.iter(), j, joint.bind.rotation));
            channel(output, j, "rotation");
            if joint.parent.is_none() {
                let offsets: Vec<Vec3> = clip.keyframes.iter().map(|k| joint.bind.translation + k.root).collect();
                let output = buf.vec3(&offsets, None);
                channel(output, j, "translation");
            }
        }
        animations.push(json!({ "name": clip.name, "samplers": samplers, "channels": channels }));
    }

    let mut doc = json!({
        "asset": { "version": "2.0", "generator": concat!("crowdpatch ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "name": template.name, "nodes": std::iter::once(0).chain(roots).collect::<Vec<_>>() }],
        "nodes": nodes,
        "meshes": [{ "name": format!("{} LOD {lod}", template.name), "primitives": [primitive] }],
        "materials": [skin_material(&set.name)],
        "skins": [{
            "name": format!("{} skeleton", template.name),
            "inverseBindMatrices": inverse_bind,
            "joints": (0..joints.len()).map(node).collect::<Vec<_>>(),
        }],
    });
    if !animations.is_empty() {
        doc["animations"] = Value::Array(animations);
    }
    let summary = TemplateGlbSummary {
        joints: joints.len(),
        vertices: mesh.positions.len(),
        triangles: mesh.indices.len() / 3,
        animations: t.skeletal.len() - skipped,
        skipped_clips: skipped,
        bytes: 0,
    };
    let bytes = buf.write(doc, out)?;
    Ok(TemplateGlbSummary { bytes, ..summary })
}

/// The triangles of `mesh` with its skin (joints and weights) and the colours of appearance
/// set `set` per vertex (`COLOR_0`), drawn with material `material`.
pub(crate) fn skinned_primitive(buf: &mut GlbBuffer, mesh: &BodyMesh, set: &AppearanceSet, material: usize) -> Value {
    let colours: Vec<[f32; 4]> = mesh
        .regions
        .iter()
        .map(|&r| {
            let [r, g, b] = set.colours[usize::from(r).min(REGION_COUNT - 1)];
            [r, g, b, 1.0]
        })
        .collect();
    let weights: Vec<[f32; 4]> = mesh.weights.iter().map(|w| normalised(*w)).collect();
    let attributes = json!({
        "POSITION": buf.vec3(&mesh.positions, Some(ARRAY_BUFFER)),
        "NORMAL": buf.vec3(&mesh.normals, Some(ARRAY_BUFFER)),
        "TEXCOORD_0": buf.vec2(&mesh.uvs, Some(ARRAY_BUFFER)),
        "COLOR_0": buf.vec4(&colours, Some(ARRAY_BUFFER)),
        "JOINTS_0": buf.u16x4(&mesh.joints, Some(ARRAY_BUFFER)),
        "WEIGHTS_0": buf.vec4(&weights, Some(ARRAY_BUFFER)),
    });
    let indices = buf.indices(&mesh.indices);
    json!({ "attributes": attributes, "indices": indices, "material": material, "mode": 4 })
}

/// The accessor of `skeleton`'s inverse bind matrices (one per joint, in joint order).
pub(crate) fn inverse_binds(buf: &mut GlbBuffer, skeleton: &Skeleton) -> usize {
    let inverse_bind: Vec<Mat4> = skeleton.bind_world().iter().map(|w| w.inverse().to_mat4()).collect();
    buf.mat4(&inverse_bind)
}

/// A material that shows the vertex colours as they are (white base colour, matte).
pub(crate) fn skin_material(name: &str) -> Value {
    json!({
        "name": name,
        "pbrMetallicRoughness": { "baseColorFactor": [1.0, 1.0, 1.0, 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.8 },
    })
}

/// The skeleton's joints as glTF nodes in its bind posture, joint j to be node `first + j`,
/// each named `prefix` + its name.
pub(crate) fn joint_nodes(skeleton: &Skeleton, first: usize, prefix: &str) -> Vec<Value> {
    let joints = &skeleton.joints;
    joints
        .iter()
        .enumerate()
        .map(|(j, joint)| {
            let children: Vec<usize> =
                (0..joints.len()).filter(|&c| joints[c].parent == Some(j as u16)).map(|c| first + c).collect();
            let mut n = json!({
                "name": format!("{prefix}{}", joint.name),
                "translation": joint.bind.translation.to_array(),
                "rotation": joint.bind.rotation.to_array(),
            });
            if !children.is_empty() {
                n["children"] = json!(children);
            }
            n
        })
        .collect()
}

/// `rotations` each on the short way round from the previous one (the same rotations; LINEAR
/// interpolation then turns the way the project's slerp does).
pub(crate) fn continuous(rotations: impl Iterator<Item = Quat>) -> Vec<Quat> {
    let mut previous = Quat::IDENTITY;
    rotations
        .map(|q| {
            let q = if q.dot(previous) < 0.0 { -q } else { q };
            previous = q;
            q
        })
        .collect()
}

/// Joint `j`'s rotation in each of `poses` — a pose without this joint keeps `bind`, as
/// `evaluate` does — made [`continuous`].
pub(crate) fn joint_rotations<'a>(poses: impl Iterator<Item = &'a Keyframe>, j: usize, bind: Quat) -> Vec<Quat> {
    continuous(poses.map(|k| k.rotations.get(j).copied().unwrap_or(bind).normalize()))
}

/// Skin weights summing to 1 (glTF requires it within its tolerance; the asset pipeline's
/// sum to 1 in f32 already, so this only removes the rounding). All-zero weights bind to the
/// first joint slot.
fn normalised(w: [f32; 4]) -> [f32; 4] {
    let sum: f32 = w.iter().sum();
    if sum > 0.0 && sum.is_finite() { w.map(|x| x / sum) } else { [1.0, 0.0, 0.0, 0.0] }
}
