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
    pub frames: u64,
    pub walkers: u64,
    pub endogenous: u64,
    pub statics: u64,
    pub bytes: u64,
}

/// Why a glTF export could not be written.
#[derive(Debug, thiserror::Error)]
pub enum GltfError {
    #[error(transparent)]
    Recording(#[from] RecordingError),
    #[error(
        "the export would hold {keyframes} keyframes (markers × frames), more than {MAX_KEYFRAMES}; raise the frame step, shorten the time or export a smaller stretch"
    )]
    TooLarge { keyframes: u64 },
    #[error("writing the glTF file: {0}")]
    Io(#[from] std::io::Error),
}

/// One marker's track: its frames' positions (glTF coordinates) and whether it is present.
struct Track {
    positions: Vec<Vec3>,
    present: Vec<bool>,
}

/// Geometry and binary data being assembled.
#[derive(Default)]
struct Builder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl Builder {
    /// Appends `bytes` as a buffer view (4-byte aligned) and returns its index.
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut v = json!({ "buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len() });
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    fn vec3(&mut self, values: &[Vec3], target: Option<u32>) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_array()).flat_map(f32::to_le_bytes).collect();
        let view = self.view(&bytes, target);
        let (lo, hi) =
            values.iter().fold((Vec3::splat(f32::MAX), Vec3::splat(f32::MIN)), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
        self.accessors.push(json!({
            "bufferView": view, "componentType": 5126, "count": values.len(), "type": "VEC3",
            "min": lo.to_array(), "max": hi.to_array(),
        }));
        self.accessors.len() - 1
    }

    fn scalars(&mut self, values: &[f32]) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes, None);
        let (lo, hi) = values.iter().fold((f32::MAX, f32::MIN), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
        self.accessors.push(json!({
            "bufferView": view, "componentType": 5126, "count": values.len(), "type": "SCALAR",
            "min": [lo], "max": [hi],
        }));
        self.accessors.len() - 1
    }

    fn indices(&mut self, values: &[u32]) -> usize {
        let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        let view = self.view(&bytes, Some(34963));
        self.accessors
            .push(json!({ "bufferView": view, "componentType": 5125, "count": values.len(), "type": "SCALAR" }));
        self.accessors.len() - 1
    }

    /// A triangle-list primitive of `mesh` with material `material`.
    fn primitive(&mut self, mesh: &Mesh, material: usize) -> Value {
        let position = self.vec3(&mesh.positions, Some(34962));
        let normal = self.vec3(&mesh.normals, Some(34962));
        let indices = self.indices(&mesh.indices);
        json!({ "attributes": { "POSITION": position, "NORMAL": normal }, "indices": indices, "material": material })
    }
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

/// Writes `placed` (its ground, static objects, walkers and endogenous people over the frames
/// `opts` asks for) as a GLB to `out`.
///
/// # Errors
/// The recording's ranges ([`RecordingOptions::frames`]), an empty world or patches of
/// different periods ([`RecordingError`]), [`GltfError::TooLarge`], or a write error.
pub fn write_glb_points<W: Write>(
    placed: &[Placed],
    opts: &RecordingOptions,
    mut out: W,
) -> Result<(W, GltfSummary), GltfError> {
    let frames = opts.frames()?;
    let endogenous_count: u64 = placed.iter().map(|p| p.patch.endogenous.len() as u64).sum();
    let origin = scene_origin(placed);
    let to_gltf = move |world: DVec2, y: f32| {
        let d = world - origin;
        Vec3::new(d.x as f32, y, -(d.y as f32))
    };

    let (mut walkers, times) = record_walkers(placed, opts, frames, &to_gltf)?;
    let markers = walkers.len() as u64 + endogenous_count;
    let keyframes = markers.saturating_mul(frames);
    if keyframes > MAX_KEYFRAMES {
        return Err(GltfError::TooLarge { keyframes });
    }
    for track in walkers.values_mut() {
        let last = *track.positions.last().expect("a walker has a frame");
        track.positions.resize(frames as usize, last);
        track.present.resize(frames as usize, false);
    }
    let endogenous = endogenous_tracks(placed, opts, frames, &to_gltf);

    let mut b = Builder::default();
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
        let primitive = b.primitive(mesh, mat);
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
        let primitive = b.primitive(&marker, mat);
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

    let mut doc = json!({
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
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{ "byteLength": b.bin.len() }],
    });
    if !channels.is_empty() {
        doc["animations"] = json!([{ "name": "crowd", "channels": channels, "samplers": samplers }]);
    }
    let total = write_container(&mut out, &doc, b.bin)?;
    let summary = GltfSummary {
        frames,
        walkers: walkers.len() as u64,
        endogenous: endogenous.len() as u64,
        statics: static_count,
        bytes: total as u64,
    };
    Ok((out, summary))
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

/// Writes the GLB container (header, JSON chunk, binary chunk, each padded to 4 bytes) of
/// `doc` and `bin`; returns its length.
fn write_container<W: Write>(out: &mut W, doc: &Value, mut bin: Vec<u8>) -> Result<usize, GltfError> {
    let mut json_bytes = serde_json::to_vec(doc).map_err(std::io::Error::other)?;
    while !json_bytes.len().is_multiple_of(4) {
        json_bytes.push(b' ');
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    let length = |n: usize| u32::try_from(n).map_err(|_| std::io::Error::other("a GLB is at most 4 GiB"));
    out.write_all(b"glTF")?;
    out.write_all(&2u32.to_le_bytes())?;
    out.write_all(&length(total)?.to_le_bytes())?;
    out.write_all(&length(json_bytes.len())?.to_le_bytes())?;
    out.write_all(b"JSON")?;
    out.write_all(&json_bytes)?;
    out.write_all(&length(bin.len())?.to_le_bytes())?;
    out.write_all(b"BIN\0")?;
    out.write_all(&bin)?;
    out.flush()?;
    Ok(total)
}
