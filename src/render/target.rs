//! Offscreen render targets and PNG readback.

use super::context::{RenderContext, RenderError};
use super::gpu::{COLOUR_FORMAT, DEPTH_FORMAT};

/// A colour (sRGB RGBA8) and depth target of a fixed size.
pub struct OffscreenTarget {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// The colour texture (`Rgba8UnormSrgb`; render attachment, copy source and sampled).
    pub colour: wgpu::Texture,
    /// The view of `colour` the passes render into.
    pub colour_view: wgpu::TextureView,
    /// The view of the depth texture (`Depth32Float`, same size).
    pub depth_view: wgpu::TextureView,
}

impl OffscreenTarget {
    /// # Panics
    /// If `width` or `height` is 0 or above the device's texture limit (wgpu validation).
    #[must_use]
    pub fn new(ctx: &RenderContext, width: u32, height: u32) -> Self {
        let tex = |label, format, usage| {
            ctx.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let colour = tex(
            "offscreen colour",
            COLOUR_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT
                | wgpu::TextureUsages::COPY_SRC
                | wgpu::TextureUsages::TEXTURE_BINDING,
        );
        let depth = tex("offscreen depth", DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT);
        Self {
            width,
            height,
            colour_view: colour.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            colour,
        }
    }

    /// Reads the colour target back (sRGB-encoded RGBA8, rows top to bottom).
    pub fn read(&self, ctx: &RenderContext) -> Result<image::RgbaImage, RenderError> {
        let bytes = read_texture_rgba8(ctx, &self.colour, self.width, self.height, 0..1)?;
        image::RgbaImage::from_raw(self.width, self.height, bytes)
            .ok_or_else(|| RenderError::Readback("image size mismatch".into()))
    }
}

/// Reads `layers` of a 4-byte-per-texel texture (in one copy) into tightly packed rows, layer
/// after layer.
pub fn read_texture_rgba8(
    ctx: &RenderContext,
    texture: &wgpu::Texture,
    width: u32,
    height: u32,
    layers: std::ops::Range<u32>,
) -> Result<Vec<u8>, RenderError> {
    let row = width * 4;
    let padded = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let count = layers.len() as u32;
    let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback"),
        size: u64::from(padded) * u64::from(height) * u64::from(count),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    enc.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: 0,
            origin: wgpu::Origin3d { x: 0, y: 0, z: layers.start },
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d { width, height, depth_or_array_layers: count },
    );
    ctx.queue.submit([enc.finish()]);
    let data = map_read(ctx, &buffer)?;
    let mut out = Vec::with_capacity(row as usize * height as usize * count as usize);
    for y in 0..height as usize * count as usize {
        let start = y * padded as usize;
        out.extend_from_slice(&data[start..start + row as usize]);
    }
    Ok(out)
}

/// Maps a `MAP_READ` buffer after the queued work and copies its bytes out.
pub fn map_read(ctx: &RenderContext, buffer: &wgpu::Buffer) -> Result<Vec<u8>, RenderError> {
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    ctx.wait()?;
    rx.recv().map_err(|e| RenderError::Readback(e.to_string()))?.map_err(|e| RenderError::Readback(e.to_string()))?;
    let bytes = buffer.get_mapped_range(..).map_err(|e| RenderError::Readback(e.to_string()))?.to_vec();
    buffer.unmap();
    Ok(bytes)
}
