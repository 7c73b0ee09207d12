//! glTF 2.0 export of a world stretch with its crowd as skinned humans: the ground and static
//! objects of [`gltf_scene`], and every walker and endogenous person as the body the crowd
//! stage makes of it ([`CrowdBodies`]: template, appearance set, motion kit, animation time) —
//! a skinned mesh of its template with a skeleton of its own, animated over the recorded
//! frames: the root placed and turned as the body is, each joint posed by the kit's skeletal
//! clip at the body's time (as [`sample`] poses it), hidden (scale 0) on the frames it is not
//! in the world.

use std::collections::{BTreeMap, BTreeSet};
use std::io::Write;

use glam::{Quat, Vec3};
use serde_json::json;

use super::assets::gltf_template::{
    continuous, inverse_binds, joint_nodes, joint_rotations, skin_material, skinned_primitive,
};
use super::assets::{Assets, Keyframe, Skeleton, sample};
use super::frame::{BodiesError, BodyOptions, CrowdBodies, PatchRef, TemplateMix};
use crate::world::{
    BehaviourRecipe, GltfError, GltfScene, GltfSummary, MAX_KEYFRAMES, Placed, RecordingOptions, gltf_scene,
    play_frames,
};

/// Why a skinned crowd could not be exported.
#[derive(Debug, thiserror::Error)]
pub enum CrowdGltfError {
    /// The scene itself (ranges, an empty world, a write error).
    #[error(transparent)]
    Gltf(#[from] GltfError),
    /// The behaviour recipe does not fit the asset database's motion kits.
    #[error(transparent)]
    Bodies(#[from] BodiesError),
    /// The asset database has no template, or none with that LOD.
    #[error("the asset database has no template with LOD {0}; choose a LOD of 0..=3")]
    NoLod(usize),
}

/// One body's frames.
struct Track {
    template: u16,
    appearance: u16,
    /// Per frame: on screen, root position (glTF), heading, pose.
    present: Vec<bool>,
    positions: Vec<Vec3>,
    headings: Vec<Quat>,
    poses: Vec<Keyframe>,
}

/// Writes `placed` over the frames `opts` asks for as a GLB to `out`, its walkers (and, with
/// `endogenous`, its endogenous people) as skinned humans of `assets` at LOD `lod`, behaving
/// as `recipe` says.
///
/// # Errors
/// See [`CrowdGltfError`]; [`GltfError::TooLarge`] past [`MAX_KEYFRAMES`] joint keyframes.
pub fn write_glb_skinned<W: Write>(
    placed: &[Placed],
    opts: &RecordingOptions,
    assets: &Assets,
    recipe: &BehaviourRecipe,
    lod: usize,
    out: W,
) -> Result<(W, GltfSummary), CrowdGltfError> {
    if assets.templates.is_empty() || assets.templates.iter().any(|t| t.template.lods.len() <= lod) {
        return Err(CrowdGltfError::NoLod(lod));
    }
    let mut scene = gltf_scene(placed, opts, false)?;
    let (origin, frames) = (scene.origin, scene.frames as usize);
    let mut bodies = CrowdBodies::new(recipe, &assets.kits)?;
    let patches: Vec<PatchRef<'_>> =
        placed.iter().map(|p| PatchRef { id: p.id, origin: p.origin, patch: &p.patch }).collect();
    let options = BodyOptions {
        templates: TemplateMix::uniform(assets.templates.len()),
        appearances: assets.templates.iter().map(|t| t.template.appearances.len()).min().unwrap_or(1).max(1) as u16,
        accessories: 0.0,
        endogenous: true,
    };
    let joints_of = |t: u16| assets.templates[usize::from(t)].template.skeleton.len();
    let mut tracks: BTreeMap<u64, Track> = BTreeMap::new();
    let mut walker_ids: BTreeSet<u64> = BTreeSet::new();
    let mut keyframes = 0u64;
    let played = play_frames(placed, opts, |k, t, views| {
        walker_ids.extend(views.iter().map(|v| v.id));
        bodies.update(views, patches.iter().copied(), origin, t, &options);
        for (b, &id) in bodies.bodies.iter().zip(&bodies.ids) {
            let ta = &assets.templates[usize::from(b.template)];
            let mut pose = Keyframe::bind(joints_of(b.template));
            if let Some(clip) = assets.kits.get(b.kit).and_then(|kit| ta.skeletal.get(kit.skeletal as usize)) {
                sample(clip, b.time, &mut pose);
            }
            let track = tracks.entry(id).or_insert_with(|| Track {
                template: b.template,
                appearance: b.appearance,
                present: Vec::with_capacity(frames),
                positions: Vec::with_capacity(frames),
                headings: Vec::with_capacity(frames),
                poses: Vec::with_capacity(frames),
            });
            let (position, heading) = (b.position, Quat::from_rotation_y(b.heading));
            // Frames before it appeared: hidden, as it first is.
            while (track.present.len() as u64) < k {
                track.present.push(false);
                track.positions.push(position);
                track.headings.push(heading);
                track.poses.push(pose.clone());
            }
            track.present.push(true);
            track.positions.push(position);
            track.headings.push(heading);
            track.poses.push(pose);
            keyframes += joints_of(b.template) as u64 + 3;
        }
        // Stopped early: the memory of a file past the limit is never spent.
        if keyframes > MAX_KEYFRAMES {
            return Err(std::io::Error::other("too many keyframes"));
        }
        Ok(())
    });
    if keyframes > MAX_KEYFRAMES {
        return Err(GltfError::TooLarge { keyframes }.into());
    }
    played.map_err(GltfError::from)?;

    // One mesh per (template, appearance set) drawn, one material for all (vertex colours).
    let material = scene.doc["materials"].as_array().map_or(0, Vec::len);
    scene.doc["materials"].as_array_mut().expect("materials").push(skin_material("people"));
    let mut meshes: BTreeMap<(u16, u16), usize> = BTreeMap::new();
    let mut inverse: BTreeMap<u16, usize> = BTreeMap::new();
    let (mut walkers, mut endogenous) = (0u64, 0u64);
    for (&id, track) in &mut tracks {
        let ta = &assets.templates[usize::from(track.template)];
        let t = &ta.template;
        let set = &t.appearances[usize::from(track.appearance).min(t.appearances.len() - 1)];
        let mesh = *meshes.entry((track.template, track.appearance)).or_insert_with(|| {
            let primitive = skinned_primitive(&mut scene.buffer, &t.lods[lod], set, material);
            scene.add_mesh(json!({ "name": format!("{} {}", t.name, set.name), "primitives": [primitive] }))
        });
        let ib = *inverse.entry(track.template).or_insert_with(|| inverse_binds(&mut scene.buffer, &t.skeleton));
        // Frames after it left: hidden, as it last was.
        while track.present.len() < frames {
            track.present.push(false);
            track.positions.push(*track.positions.last().expect("a frame"));
            track.headings.push(*track.headings.last().expect("a frame"));
            track.poses.push(track.poses.last().expect("a frame").clone());
        }
        let is_walker = walker_ids.contains(&id);
        let name = if is_walker { format!("walker {id}") } else { format!("endogenous {id}") };
        if is_walker {
            walkers += 1;
        } else {
            endogenous += 1;
        }
        add_skinned_body(&mut scene, &name, track, &t.skeleton, mesh, ib);
    }
    scene.summary.walkers = walkers;
    scene.summary.endogenous = endogenous;
    Ok(scene.write(out)?)
}

/// Adds one body of the skinned crowd: a root node placed, turned and shown (scale 0/1) as
/// `track` plays, its own skeleton of nodes posed by the track's keyframes, and the body's
/// skinned `mesh` (inverse bind matrices accessor `ib`).
fn add_skinned_body(scene: &mut GltfScene, name: &str, track: &Track, skeleton: &Skeleton, mesh: usize, ib: usize) {
    let root = scene.add_node(json!({ "name": name, "children": [] }));
    scene.add_to_world(root);
    let translation = scene.buffer.vec3(&track.positions, None);
    scene.animate(root, "translation", translation, "LINEAR");
    let rotation = scene.buffer.quats(&continuous(track.headings.iter().copied()));
    scene.animate(root, "rotation", rotation, "LINEAR");
    let scales: Vec<Vec3> = track.present.iter().map(|&on| if on { Vec3::ONE } else { Vec3::ZERO }).collect();
    let scale = scene.buffer.vec3(&scales, None);
    scene.animate(root, "scale", scale, "STEP");
    // The skeleton: joint j is node first + j.
    let first = scene.doc["nodes"].as_array().map_or(0, Vec::len);
    for n in joint_nodes(skeleton, first, &format!("{name} ")) {
        scene.add_node(n);
    }
    for (j, joint) in skeleton.joints.iter().enumerate() {
        let output = scene.buffer.quats(&joint_rotations(track.poses.iter(), j, joint.bind.rotation));
        scene.animate(first + j, "rotation", output, "LINEAR");
        if joint.parent.is_none() {
            scene.doc["nodes"][root]["children"].as_array_mut().expect("children").push(json!(first + j));
            let offsets: Vec<Vec3> = track.poses.iter().map(|p| joint.bind.translation + p.root).collect();
            let output = scene.buffer.vec3(&offsets, None);
            scene.animate(first + j, "translation", output, "LINEAR");
        }
    }
    let skin = scene.doc.get("skins").and_then(|s| s.as_array()).map_or(0, Vec::len);
    let joints: Vec<usize> = (0..skeleton.joints.len()).map(|j| first + j).collect();
    let skins = scene.doc.as_object_mut().expect("doc").entry("skins").or_insert_with(|| json!([]));
    skins
        .as_array_mut()
        .expect("skins")
        .push(json!({ "inverseBindMatrices": ib, "joints": joints, "skeleton": first }));
    let body = scene.add_node(json!({ "name": format!("{name} body"), "mesh": mesh, "skin": skin }));
    scene.add_root(body);
}
