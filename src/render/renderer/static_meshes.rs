//! The statics on the GPU: one unit mesh per shape (box, sphere, cylinder) with a per-frame
//! instance buffer, drawn instanced by the statics pipelines.

use super::frame::{FrameSettings, FrameStats};
use crate::render::gpu::{self, GrowBuffer};
use crate::render::statics::{Statics, UNIT_MESHES, unit_mesh};

pub(super) struct StaticMesh {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
    pub instances: GrowBuffer,
    /// Instances uploaded this frame.
    pub count: u32,
}

/// One mesh per shape of [`UNIT_MESHES`], in that order.
pub(super) fn static_meshes(device: &wgpu::Device) -> Vec<StaticMesh> {
    UNIT_MESHES
        .iter()
        .map(|&s| {
            let (v, i) = unit_mesh(s);
            StaticMesh {
                vertices: gpu::buffer_init(
                    device,
                    "static vertices",
                    bytemuck::cast_slice(&v),
                    wgpu::BufferUsages::VERTEX,
                ),
                indices: gpu::buffer_init(
                    device,
                    "static indices",
                    bytemuck::cast_slice(&i),
                    wgpu::BufferUsages::INDEX,
                ),
                index_count: i.len() as u32,
                instances: GrowBuffer::new(device, "static instances", wgpu::BufferUsages::VERTEX, 4096),
                count: 0,
            }
        })
        .collect()
}

/// Uploads this frame's instances of each shape (none when the statics are off).
pub(super) fn upload_statics(
    meshes: &mut [StaticMesh],
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    statics: &Statics,
    settings: &FrameSettings,
    stats: &mut FrameStats,
) {
    for (mesh, &shape) in meshes.iter_mut().zip(&UNIT_MESHES) {
        let instances = if settings.statics { statics.of(shape) } else { &[] };
        mesh.instances.write(device, queue, bytemuck::cast_slice(instances));
        mesh.count = instances.len() as u32;
        stats.uploads.statics += std::mem::size_of_val(instances) as u64;
        if settings.ground_detail {
            stats.procedural_grounds += instances.iter().filter(|i| i.colour[3] > 0.5).count() as u32;
        }
    }
}
