//! The frame uniform: camera, light box, lights and shading switches as the shaders read them.

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3};

use super::frame::FrameSettings;
use crate::render::shadow::LightBox;

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(super) struct FrameUniform {
    view_proj: [f32; 16],
    light_view_proj: [f32; 16],
    eye: [f32; 4],
    sun_dir: [f32; 4],
    sun_colour: [f32; 4],
    fill0_dir: [f32; 4],
    fill0_colour: [f32; 4],
    fill1_dir: [f32; 4],
    fill1_colour: [f32; 4],
    ambient: [f32; 4],
    params: [f32; 4],
    elevations: [f32; 4],
    shadow_bias: [f32; 4],
}

fn v4(v: [f32; 3], w: f32) -> [f32; 4] {
    [v[0], v[1], v[2], w]
}

fn unit(v: [f32; 3]) -> [f32; 3] {
    Vec3::from(v).normalize_or(Vec3::Y).to_array()
}

pub(super) fn frame_uniform(
    s: &FrameSettings,
    view_proj: Mat4,
    light: Option<LightBox>,
    shadow_size: u32,
    layout: &crate::crowd::assets::ViewLayout,
) -> FrameUniform {
    let l = &s.lighting;
    let mut elevations = [0.0f32; 4];
    for (e, d) in elevations.iter_mut().zip(&layout.elevations_deg) {
        *e = d.to_radians();
    }
    let shadows_on = light.is_some();
    FrameUniform {
        view_proj: view_proj.to_cols_array(),
        light_view_proj: light.map_or(Mat4::IDENTITY, |b| b.view_proj).to_cols_array(),
        eye: v4(s.camera.eye.to_array(), 0.0),
        sun_dir: v4(unit(l.to_sun), if shadows_on { 1.0 } else { 0.0 }),
        sun_colour: v4(l.sun, s.shadows.samples.clamp(1, 16) as f32),
        fill0_dir: v4(unit(l.fill0_dir), 0.0),
        fill0_colour: v4(l.fill0, 0.0),
        fill1_dir: v4(unit(l.fill1_dir), 0.0),
        fill1_colour: v4(l.fill1, 0.0),
        ambient: v4(l.ambient, 1.0 / shadow_size.max(1) as f32),
        params: [
            if s.lod_debug { 1.0 } else { 0.0 },
            layout.azimuths.max(1) as f32,
            layout.elevations_deg.len().clamp(1, 4) as f32,
            s.shadows.radius.max(0.0),
        ],
        elevations,
        shadow_bias: [0.0015, 0.0005, if s.ground_detail { 1.0 } else { 0.0 }, 0.0],
    }
}
