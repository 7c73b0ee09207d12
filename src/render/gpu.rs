//! Small wgpu helpers shared by the render features: buffers from slices, WGSL assembly, the
//! one instance layout of humans.

use wgpu::util::DeviceExt;

/// The shared WGSL prelude of crowd and static pipelines.
pub const COMMON_WGSL: &str = include_str!("shaders/common.wgsl");
pub const SKIN_WGSL: &str = include_str!("shaders/skin.wgsl");
pub const HUMAN_FRAGMENT_WGSL: &str = include_str!("shaders/human_fragment.wgsl");

/// Offscreen colour format: sRGB, shaders write linear colour.
pub const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// A shader module from WGSL pieces concatenated in order.
pub fn shader(device: &wgpu::Device, label: &str, parts: &[&str]) -> wgpu::ShaderModule {
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(label),
        source: wgpu::ShaderSource::Wgsl(parts.concat().into()),
    })
}

/// A buffer initialised from `data`; an empty slice gets 16 zero bytes (bindings may not be
/// empty).
pub fn buffer_init(device: &wgpu::Device, label: &str, data: &[u8], usage: wgpu::BufferUsages) -> wgpu::Buffer {
    let zeros = [0u8; 16];
    let contents = if data.is_empty() { &zeros[..] } else { data };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor { label: Some(label), contents, usage })
}

/// A buffer that grows (doubling) to fit `bytes`, keeping its usage.
pub struct GrowBuffer {
    pub buffer: wgpu::Buffer,
    label: &'static str,
    usage: wgpu::BufferUsages,
}

impl GrowBuffer {
    pub fn new(device: &wgpu::Device, label: &'static str, usage: wgpu::BufferUsages, size: u64) -> Self {
        let usage = usage | wgpu::BufferUsages::COPY_DST;
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: size.max(256),
            usage,
            mapped_at_creation: false,
        });
        Self { buffer, label, usage }
    }

    /// Writes `data` at offset 0, growing first if needed; returns whether the buffer was
    /// replaced (bind groups using it must be rebuilt).
    pub fn write(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, data: &[u8]) -> bool {
        let mut grown = false;
        if data.len() as u64 > self.buffer.size() {
            let size = (data.len() as u64).next_power_of_two();
            self.buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size,
                usage: self.usage,
                mapped_at_creation: false,
            });
            grown = true;
        }
        if !data.is_empty() {
            queue.write_buffer(&self.buffer, 0, data);
        }
        grown
    }
}

/// The per-instance vertex layout of every human pipeline: `Instance` (locations 8, 9).
pub const INSTANCE_ATTRIBUTES: [wgpu::VertexAttribute; 2] = wgpu::vertex_attr_array![8 => Float32x4, 9 => Uint32x4];

pub fn instance_layout() -> wgpu::VertexBufferLayout<'static> {
    wgpu::VertexBufferLayout {
        array_stride: 32,
        step_mode: wgpu::VertexStepMode::Instance,
        attributes: &INSTANCE_ATTRIBUTES,
    }
}

// SAFETY: `Instance` is `#[repr(C)]`, 8 × 4-byte fields, no padding, every bit pattern valid.
unsafe impl bytemuck::Zeroable for crate::crowd::frame::Instance {}
unsafe impl bytemuck::Pod for crate::crowd::frame::Instance {}
