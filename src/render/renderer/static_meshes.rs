//! The statics on the GPU: one unit mesh per shape (box, sphere, cylinder) with a per-frame
//! instance buffer, drawn instanced by the statics pipelines; and the free-form meshes (a
//! map's grounds and buildings), uploaded once per [`Statics::meshes`] they come from and
//! drawn as one identity instance each.

use std::sync::Arc;

use glam::Mat4;

use super::frame::{FrameSettings, FrameStats};
use crate::render::gpu::{self, GrowBuffer};
use crate::render::statics::{PolyMesh, StaticInstance, Statics, UNIT_MESHES, unit_mesh};

pub(super) struct StaticMesh {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
    pub instances: GrowBuffer,
    /// Instances drawn this frame.
    pub count: u32,
}

/// The unit meshes (in [`UNIT_MESHES`]' order) followed by the free-form meshes.
pub(super) struct StaticSet {
    pub meshes: Vec<StaticMesh>,
    /// The free-form meshes now on the GPU (compared by pointer: a scene that replaces its
    /// meshes replaces the `Arc`).
    uploaded: Option<Arc<Vec<PolyMesh>>>,
}

fn mesh(device: &wgpu::Device, vertices: &[[f32; 6]], indices: &[u32], instances: u64) -> StaticMesh {
    StaticMesh {
        vertices: gpu::buffer_init(
            device,
            "static vertices",
            bytemuck::cast_slice(vertices),
            wgpu::BufferUsages::VERTEX,
        ),
        indices: gpu::buffer_init(device, "static indices", bytemuck::cast_slice(indices), wgpu::BufferUsages::INDEX),
        index_count: indices.len() as u32,
        instances: GrowBuffer::new(device, "static instances", wgpu::BufferUsages::VERTEX, instances),
        count: 0,
    }
}

/// One mesh per shape of [`UNIT_MESHES`], no free-form mesh yet.
pub(super) fn static_meshes(device: &wgpu::Device) -> StaticSet {
    let meshes = UNIT_MESHES
        .iter()
        .map(|&s| {
            let (v, i) = unit_mesh(s);
            mesh(device, &v, &i, 4096)
        })
        .collect();
    StaticSet { meshes, uploaded: None }
}

/// Uploads this frame's instances of each shape and, when the scene's free-form meshes
/// changed, those meshes (nothing is drawn when the statics are off).
pub(super) fn upload_statics(
    set: &mut StaticSet,
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    statics: &Statics,
    settings: &FrameSettings,
    stats: &mut FrameStats,
) {
    for (mesh, &shape) in set.meshes.iter_mut().zip(&UNIT_MESHES) {
        let instances = if settings.statics { statics.of(shape) } else { &[] };
        mesh.instances.write(device, queue, bytemuck::cast_slice(instances));
        mesh.count = instances.len() as u32;
        stats.uploads.statics += std::mem::size_of_val(instances) as u64;
        if settings.ground_detail {
            stats.procedural_grounds += instances.iter().filter(|i| i.colour[3] > 0.5).count() as u32;
        }
    }
    if !set.uploaded.as_ref().is_some_and(|u| Arc::ptr_eq(u, &statics.meshes)) {
        set.meshes.truncate(UNIT_MESHES.len());
        for m in statics.meshes.iter().filter(|m| !m.indices.is_empty()) {
            let mut gpu_mesh = mesh(device, &m.vertices, &m.indices, 256);
            let instance = StaticInstance::new(Mat4::IDENTITY, m.colour, m.material);
            gpu_mesh.instances.write(device, queue, bytemuck::bytes_of(&instance));
            stats.uploads.statics += std::mem::size_of_val(m.vertices.as_slice()) as u64
                + std::mem::size_of_val(m.indices.as_slice()) as u64;
            set.meshes.push(gpu_mesh);
        }
        set.uploaded = Some(Arc::clone(&statics.meshes));
    }
    for (gpu_mesh, m) in
        set.meshes[UNIT_MESHES.len()..].iter_mut().zip(statics.meshes.iter().filter(|m| !m.indices.is_empty()))
    {
        gpu_mesh.count = u32::from(settings.statics);
        if settings.statics && settings.ground_detail && m.material as u32 > 0 {
            stats.procedural_grounds += 1;
        }
    }
}
