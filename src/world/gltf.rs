//! glTF 2.0 export of a placed world as a GLB (the binary container): the ground (every
//! patch's polygon), the static objects (their outlines extruded), and every walker and
//! endogenous person as an animated marker over the recorded frames, for Blender, three.js,
//! game engines and viewers. Skinned humans are not exported yet.
//!
//! glTF is Y-up: world `(x, y)` on the ground is glTF `(x, 0, −y)`, relative to the scene's
//! `origin` (whole metres near the middle of the world, kept in f64 in the asset's `extras`
//! and as the root node's translation), so positions stay exact in f32 far from 0.
//!
//! A walker's node holds its translation at every frame (LINEAR) and its scale (STEP): 1 on
//! the frames it is present, 0 before and after (its position held), so it appears and
//! disappears where the runtime lets it in and out. Frames come from [`play_frames`]: the
//! walkers, their ids and positions are those of the CSV and JSON Lines trajectory files.

use std::collections::BTreeMap;
use std::io::Write;

use glam::{DVec2, Vec2, Vec3};
use serde_json::{Value, json};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};

use super::population::Placed;
use super::recording::{RecordingError, RecordingOptions, play_frames};
use crate::glb::{ARRAY_BUFFER, GlbBuffer};
use crate::patch::Outline;

/// Most keyframe values (nodes × frames) one export holds: 24 bytes each, 1.2 GB at most.
pub const MAX_KEYFRAMES: u64 = 50_000_000;

/// A marker's body: a prism of this radius and height, m (the walkers' 0.3 m radius, a bit
/// less, so that two side by side do not merge on screen).
const MARKER_RADIUS: f32 = 0.25;
const MARKER_HEIGHT: f32 = 1.7;
const MARKER_SIDES: usize = 8;

/// Height of a static object by kind, m.
fn static_height(kind: &str) -> f32 {
    match kind {
        "building" => 6.0,
        "tree" | "lamp" => 3.0,
        _ => 0.8,
    }
}

/// What an export wrote.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct GltfSummary {
    /// Animation keyframes per marker (the recording's frames).
    pub frames: u64,
    /// Distinct walkers (by id) exported as animated markers.
    pub walkers: u64,
    /// Endogenous people exported as animated markers.
    pub endogenous: u64,
    /// Static objects exported as extruded outlines.
    pub statics: u64,
    /// Size of the GLB written, bytes.
    pub bytes: u64,
}

/// Why a glTF export could not be written.
#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    /// The frames could not be played: out-of-range options, an empty world or patches of
    /// different periods.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// More than [`MAX_KEYFRAMES`] keyframes; raise the frame step, shorten the time or export
    /// a smaller stretch.
    #[error(
        "the export would hold {keyframes} keyframes (markers × frames), more than {MAX_KEYFRAMES}; raise the frame step, shorten the time or export a smaller stretch"
    )]
    TooLarge {
        /// Markers × frames the export would hold.
        keyframes: u64,
    },
    /// Writing the GLB to its output failed.
    #[error("writing the glTF file: {0}")]
    Io(#[from] std::io::Error),
}

/// One marker's track: its frames' positions (glTF coordinates) and whether it is present.
struct Track {
    positions: Vec<Vec3>,
    present: Vec<bool>,
}

/// A triangle-list primitive of `mesh` with material `material`.
fn primitive(b: &mut GlbBuffer, mesh: &Mesh, material: usize) -> Value {
    let position = b.vec3(&mesh.positions, Some(ARRAY_BUFFER));
    let normal = b.vec3(&mesh.normals, Some(ARRAY_BUFFER));
    let indices = b.indices(&mesh.indices);
    json!({ "attributes": { "POSITION": position, "NORMAL": normal }, "indices": indices, "material": material })
}

/// Triangles with per-vertex normals.
#[derive(Default)]
struct Mesh {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    indices: Vec<u32>,
}

impl Mesh {
    fn triangle(&mut self, a: Vec3, b: Vec3, c: Vec3) {
        let n = (b - a).cross(c - a).normalize_or_zero();
        if n == Vec3::ZERO {
            return; // degenerate
        }
        for p in [a, b, c] {
            self.indices.push(self.positions.len() as u32);
            self.positions.push(p);
            self.normals.push(n);
        }
    }

    /// A horizontal cap over the counter-clockwise ring `ring` (ground coordinates) at height
    /// `y`, facing up: the ring's constrained Delaunay triangles that lie inside it.
    fn cap(&mut self, ring: &[Vec2], y: f32, to_gltf: impl Fn(Vec2, f32) -> Vec3) {
        let mut cdt = ConstrainedDelaunayTriangulation::<Point2<f64>>::new();
        let mut handles = Vec::with_capacity(ring.len());
        for p in ring {
            match cdt.insert(Point2::new(f64::from(p.x), f64::from(p.y))) {
                Ok(h) => handles.push(h),
                Err(_) => return, // a non-finite point: nothing to cap
            }
        }
        for i in 0..handles.len() {
            let (a, b) = (handles[i], handles[(i + 1) % handles.len()]);
            if a != b && cdt.can_add_constraint(a, b) {
                cdt.add_constraint(a, b);
            }
        }
        for face in cdt.inner_faces() {
            let [a, b, c] = face.positions().map(|p| Vec2::new(p.x as f32, p.y as f32));
            let centre = (a + b + c) / 3.0;
            if crate::geom::point_in_polygon(centre.as_dvec2(), ring) {
                // Counter-clockwise on the ground stays counter-clockwise seen from above.
                self.triangle(to_gltf(a, y), to_gltf(b, y), to_gltf(c, y));
            }
        }
    }

    /// The walls of the ring `ring` from the ground to `height`, facing out.
    fn walls(&mut self, ring: &[Vec2], height: f32, to_gltf: impl Fn(Vec2, f32) -> Vec3) {
        for i in 0..ring.len() {
            let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
            let (a0, b0, a1, b1) = (to_gltf(a, 0.0), to_gltf(b, 0.0), to_gltf(a, height), to_gltf(b, height));
            self.triangle(a0, b0, b1);
            self.triangle(a0, b1, a1);
        }
    }
}

/// The ground outline of a shape, counter-clockwise (a circle as a polygon of 16 sides).
fn outline(shape: &Outline) -> Vec<Vec2> {
    match shape {
        Outline::Circle { centre, radius } => {
            (0..16).map(|k| *centre + Vec2::from_angle(k as f32 * std::f32::consts::TAU / 16.0) * *radius).collect()
        }
        Outline::Polygon(points) => points.clone(),
    }
}

/// A world stretch's glTF document being assembled: the ground, the static objects and (with
/// markers) the walkers and endogenous people, to which a caller may add its own nodes and
/// animation channels (the crowd layer's skinned humans) before [`GltfScene::write`].
pub struct GltfScene {
    /// The document so far (its buffer, views and accessors are added by `write`).
    pub doc: Value,
    /// The binary data.
    pub buffer: GlbBuffer,
    /// The scene's origin, world metres: world `(x, y)` is glTF `(x − ox, 0, −(y − oy))` under
    /// the root node `world` (node 0), which is translated by it.
    pub origin: DVec2,
    /// The accessor of the frame times, seconds from the first frame: every channel's input.
    pub times: usize,
    /// The number of frames.
    pub frames: u64,
    /// What the scene holds so far (`bytes` is set by `write`).
    pub summary: GltfSummary,
    channels: Vec<Value>,
    samplers: Vec<Value>,
}

impl GltfScene {
    /// Adds `node` to the document; returns its index.
    pub fn add_node(&mut self, node: Value) -> usize {
        let nodes = self.doc["nodes"].as_array_mut().expect("nodes");
        nodes.push(node);
        nodes.len() - 1
    }

    /// Makes node `child` a child of the root node `world` (so it is placed relative to the
    /// scene's origin).
    pub fn add_to_world(&mut self, child: usize) {
        self.doc["nodes"][0]["children"].as_array_mut().expect("children").push(json!(child));
    }

    /// Adds node `node` to the scene's root nodes (what a skinned mesh's node should be).
    pub fn add_root(&mut self, node: usize) {
        self.doc["scenes"][0]["nodes"].as_array_mut().expect("scene nodes").push(json!(node));
    }

    /// Adds `mesh` to the document; returns its index.
    pub fn add_mesh(&mut self, mesh: Value) -> usize {
        let meshes = self.doc["meshes"].as_array_mut().expect("meshes");
        meshes.push(mesh);
        meshes.len() - 1
    }

    /// Animates `path` ("translation", "rotation", "scale") of `node` with the values of
    /// accessor `output`, one per frame.
    pub fn animate(&mut self, node: usize, path: &str, output: usize, interpolation: &str) {
        self.samplers.push(json!({ "input": self.times, "output": output, "interpolation": interpolation }));
        self.channels.push(json!({ "sampler": self.samplers.len() - 1, "target": { "node": node, "path": path } }));
    }

    /// Writes the GLB to `out`.
    ///
    /// # Errors
    /// A write error.
    pub fn write<W: Write>(self, mut out: W) -> Result<(W, GltfSummary), GltfError> {
        let Self { mut doc, buffer, channels, samplers, summary, .. } = self;
        if !channels.is_empty() {
            doc["animations"] = json!([{ "name": "crowd", "channels": channels, "samplers": samplers }]);
        }
        let total = buffer.write(doc, &mut out)?;
        Ok((out, GltfSummary { bytes: total as u64, ..summary }))
    }
}

/// Writes `placed` (its ground, static objects, walkers and endogenous people over the frames
/// `opts` asks for) as a GLB to `out`.
///
/// # Errors
/// As [`gltf_scene`], or a write error.
pub fn write_glb_points<W: Write>(
    placed: &[Placed],
    opts: &RecordingOptions,
    out: W,
) -> Result<(W, GltfSummary), GltfError> {
    gltf_scene(placed, opts, true)?.write(out)
}

/// The glTF scene of `placed` over the frames `opts` asks for: its ground and static objects,
/// and with `markers` every walker and endogenous person as an animated marker.
///
/// # Errors
/// The recording's ranges ([`RecordingOptions::frames`]), an empty world or patches of
/// different periods ([`RecordingError`]), [`GltfError::TooLarge`].
pub fn gltf_scene(placed: &[Placed], opts: &RecordingOptions, markers: bool) -> Result<GltfScene, GltfError> {
    let frames = opts.frames()?;
    let endogenous_count: u64 = placed.iter().map(|p| p.patch.endogenous.len() as u64).sum();
    let origin = scene_origin(placed);
    let to_gltf = move |world: DVec2, y: f32| {
        let d = world - origin;
        Vec3::new(d.x as f32, y, -(d.y as f32))
    };

    let (mut walkers, times) = if markers {
        record_walkers(placed, opts, frames, &to_gltf)?
    } else {
        // Checked as a recording would check them.
        play_frames(placed, opts, |_, _, _| Ok(()))?;
        (BTreeMap::new(), (0..frames).map(|k| (opts.time(k) - opts.start) as f32).collect())
    };
    let markers_count = if markers { walkers.len() as u64 + endogenous_count } else { 0 };
    let keyframes = markers_count.saturating_mul(frames);
    if keyframes > MAX_KEYFRAMES {
        return Err(GltfError::TooLarge { keyframes });
    }
    for track in walkers.values_mut() {
        let last = *track.positions.last().expect("a walker has a frame");
        track.positions.resize(frames as usize, last);
        track.present.resize(frames as usize, false);
    }
    let endogenous = if markers { endogenous_tracks(placed, opts, frames, &to_gltf) } else { Vec::new() };

    let mut b = GlbBuffer::default();
    let materials = materials();
    let mut meshes = Vec::new();
    let mut nodes =
        vec![json!({ "name": "world", "translation": [origin.x as f32, 0.0, -(origin.y as f32)], "children": [] })];
    let mut children = Vec::new();

    let (ground, statics, static_count) = ground_and_statics(placed, &to_gltf);
    for (name, mesh, mat) in [("ground", &ground, 0), ("statics", &statics, 1)] {
        if mesh.indices.is_empty() {
            continue;
        }
        let primitive = primitive(&mut b, mesh, mat);
        meshes.push(json!({ "name": name, "primitives": [primitive] }));
        nodes.push(json!({ "name": name, "mesh": meshes.len() - 1 }));
        children.push(nodes.len() - 1);
    }

    let marker = marker_mesh();
    let mut marker_meshes = [0usize; 2];
    for (k, mat) in [2usize, 3].into_iter().enumerate() {
        if (k == 0 && walkers.is_empty()) || (k == 1 && endogenous.is_empty()) {
            continue; // an unused mesh is a validator hint
        }
        let primitive = primitive(&mut b, &marker, mat);
        meshes.push(json!({ "name": if k == 0 { "walker" } else { "endogenous" }, "primitives": [primitive] }));
        marker_meshes[k] = meshes.len() - 1;
    }

    let input = b.scalars(&times);
    let (mut channels, mut samplers) = (Vec::new(), Vec::new());
    let named = walkers.iter().map(|(id, t)| (format!("walker {id}"), t, marker_meshes[0]));
    let people = endogenous.iter().enumerate().map(|(i, t)| (format!("endogenous {i}"), t, marker_meshes[1]));
    for (name, track, mesh) in named.chain(people) {
        nodes.push(json!({ "name": name, "mesh": mesh }));
        let node = nodes.len() - 1;
        children.push(node);
        let translation = b.vec3(&track.positions, None);
        let scales: Vec<Vec3> = track.present.iter().map(|&on| if on { Vec3::ONE } else { Vec3::ZERO }).collect();
        let scale = b.vec3(&scales, None);
        for (output, path, interpolation) in [(translation, "translation", "LINEAR"), (scale, "scale", "STEP")] {
            samplers.push(json!({ "input": input, "output": output, "interpolation": interpolation }));
            channels.push(json!({ "sampler": samplers.len() - 1, "target": { "node": node, "path": path } }));
        }
    }
    nodes[0]["children"] = json!(children);

    let doc = json!({
        "asset": {
            "version": "2.0",
            "generator": concat!("crowdpatch ", env!("CARGO_PKG_VERSION")),
            "extras": { "origin": [origin.x, origin.y], "axes": "world (x, y) = glTF (x, -z) + origin; y up" },
        },
        "scene": 0,
        "scenes": [{ "nodes": [0] }],
        "nodes": nodes,
        "meshes": meshes,
        "materials": materials,
    });
    let summary = GltfSummary {
        frames,
        walkers: walkers.len() as u64,
        endogenous: endogenous.len() as u64,
        statics: static_count,
        bytes: 0,
    };
    Ok(GltfScene { doc, buffer: b, origin, times: input, frames, summary, channels, samplers })
}

/// The scene's origin: whole metres at the middle of the patches' origins.
fn scene_origin(placed: &[Placed]) -> DVec2 {
    let (lo, hi) = placed
        .iter()
        .fold((DVec2::splat(f64::MAX), DVec2::splat(f64::MIN)), |(lo, hi), p| (lo.min(p.origin), hi.max(p.origin)));
    if placed.is_empty() { DVec2::ZERO } else { ((lo + hi) * 0.5).round() }
}

/// The walkers, frame by frame (each track from its first frame to its last; frames before
/// it appeared hidden at its first position), and the frames' times from the start.
fn record_walkers(
    placed: &[Placed],
    opts: &RecordingOptions,
    frames: u64,
    to_gltf: &impl Fn(DVec2, f32) -> Vec3,
) -> Result<(BTreeMap<u64, Track>, Vec<f32>), GltfError> {
    let mut walkers: BTreeMap<u64, Track> = BTreeMap::new();
    let mut times = Vec::with_capacity(frames as usize);
    play_frames(placed, opts, |k, t, views| {
        times.push((t - opts.start) as f32);
        for v in views {
            let p = to_gltf(v.world(), 0.0);
            let track = walkers.entry(v.id).or_insert_with(|| Track { positions: Vec::new(), present: Vec::new() });
            // Frames before it appeared: hidden, at its first position.
            while (track.positions.len() as u64) < k {
                track.positions.push(p);
                track.present.push(false);
            }
            track.positions.push(p);
            track.present.push(true);
        }
        Ok(())
    })?;
    Ok((walkers, times))
}

/// Every endogenous person's track over the frames (always present).
fn endogenous_tracks(
    placed: &[Placed],
    opts: &RecordingOptions,
    frames: u64,
    to_gltf: &impl Fn(DVec2, f32) -> Vec3,
) -> Vec<Track> {
    placed
        .iter()
        .flat_map(|p| p.patch.endogenous.iter().map(move |e| (p, e)))
        .map(|(p, e)| Track {
            positions: (0..frames)
                .map(|k| to_gltf(p.origin + e.position(opts.time(k), p.patch.period()).as_dvec2(), 0.0))
                .collect(),
            present: vec![true; frames as usize],
        })
        .collect()
}

/// The materials: 0 ground, 1 statics, 2 walkers, 3 endogenous people.
fn materials() -> Vec<Value> {
    let material = |name: &str, rgb: [f32; 3]| json!({ "name": name, "pbrMetallicRoughness": { "baseColorFactor": [rgb[0], rgb[1], rgb[2], 1.0], "metallicFactor": 0.0, "roughnessFactor": 0.9 } });
    vec![
        material("ground", [0.55, 0.55, 0.52]),
        material("static", [0.45, 0.38, 0.30]),
        material("walker", [0.85, 0.25, 0.15]),
        material("endogenous", [0.15, 0.35, 0.85]),
    ]
}

/// The ground mesh (every patch's polygon), the static objects' mesh (outlines extruded)
/// and how many static objects there are.
fn ground_and_statics(placed: &[Placed], to_gltf: &impl Fn(DVec2, f32) -> Vec3) -> (Mesh, Mesh, u64) {
    let mut ground = Mesh::default();
    let mut statics = Mesh::default();
    let mut static_count = 0u64;
    for p in placed {
        let at = |v: Vec2, y: f32| to_gltf(p.origin + v.as_dvec2(), y);
        ground.cap(p.patch.polygon.vertices(), 0.0, at);
        for s in &p.patch.statics {
            let ring = outline(&s.shape);
            let h = static_height(&s.kind);
            statics.walls(&ring, h, at);
            statics.cap(&ring, h, at);
            static_count += 1;
        }
    }
    (ground, statics, static_count)
}

/// The marker: a prism standing on the ground, shared by every walker (and, in another
/// colour, every endogenous person).
fn marker_mesh() -> Mesh {
    let mut marker = Mesh::default();
    let ring: Vec<Vec2> = (0..MARKER_SIDES)
        .map(|k| Vec2::from_angle(k as f32 * std::f32::consts::TAU / MARKER_SIDES as f32) * MARKER_RADIUS)
        .collect();
    let local = |v: Vec2, y: f32| Vec3::new(v.x, y, -v.y);
    marker.walls(&ring, MARKER_HEIGHT, local);
    marker.cap(&ring, MARKER_HEIGHT, local);
    marker
}
