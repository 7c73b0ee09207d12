//! The GPU form of a human template that the renderer and the impostor bake both draw: its
//! mesh LODs (vertex layout and buffers) and its rigid and accessory meshes.

use bytemuck::{Pod, Zeroable};

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct MeshVertex {
    pub position: [f32; 3],
    pub normal: [f32; 3],
    pub uv: [f32; 2],
    pub joints: [u16; 4],
    pub weights: [f32; 4],
}

pub(crate) const MESH_ATTRIBUTES: [wgpu::VertexAttribute; 5] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Uint16x4, 4 => Float32x4];

/// One mesh LOD on the GPU.
pub struct MeshGpu {
    pub vertices: wgpu::Buffer,
    pub indices: wgpu::Buffer,
    pub index_count: u32,
    pub vertex_count: u32,
    /// Texture coordinates alone (compute pre-pass draws read positions from storage).
    pub uvs: wgpu::Buffer,
    /// The vertices as the compute pre-pass reads them (position, normal, joints, weights).
    pub storage: wgpu::Buffer,
}

/// One template's GPU data.
pub struct TemplateGpu {
    pub lods: Vec<MeshGpu>,
    /// The rigid LOD's UVs and indices (shared by all its keyframes).
    pub rigid_uvs: wgpu::Buffer,
    pub rigid_indices: wgpu::Buffer,
    pub rigid_index_count: u32,
    pub rigid_vertex_count: u32,
    pub joints: u32,
    /// Impostor quad: centre height, half width, half height (metres).
    pub impostor_extent: [f32; 3],
    /// One mesh per accessory mount, in the bind pose's model space, bound rigidly (weight 1)
    /// to its joint, so the deformable pipeline draws it with the wearer's palette.
    pub accessories: Vec<MeshGpu>,
    pub accessory_colours: Vec<[f32; 3]>,
}
