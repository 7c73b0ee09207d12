//! The renderer's public frame types: what a frame asks for ([`FrameSettings`], [`Camera`],
//! [`FrameInput`]) and what it did ([`FrameStats`], [`PassTimes`], [`Uploads`]).

use glam::camera::rh::{proj::directx::perspective, view::look_at_mat4};
use glam::{Mat4, Vec3};

use crate::crowd::assets::MotionKitTable;
use crate::crowd::assets::TemplateAssets;
use crate::crowd::frame::{Body, LEVELS, LodConfig, PatchCell};
use crate::render::overlay::Overlay;
use crate::render::scene::{LightingDesc, ShadowDesc};
use crate::render::shadow::LightBox;
use crate::render::statics::Statics;

/// Where deformable meshes are skinned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Skinning {
    /// In the vertex shader, every pass (the book's way).
    #[default]
    VertexShader,
    /// Once per frame in a compute pass; the passes then draw the skinned vertices like rigid
    /// keyframes.
    ComputePrepass,
}

/// The camera of a frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    pub target: Vec3,
    pub fov_y: f32,
    pub near: f32,
    pub far: f32,
}

impl Camera {
    /// View-projection for an aspect ratio (WebGPU depth 0..1).
    #[must_use]
    pub fn view_proj(&self, aspect: f32) -> Mat4 {
        let view = look_at_mat4(self.eye, self.target, Vec3::Y);
        perspective(self.fov_y, aspect.max(1e-3), self.near.max(1e-3), self.far.max(self.near + 1.0)) * view
    }
}

/// What one frame asks for.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameSettings {
    pub camera: Camera,
    pub lighting: LightingDesc,
    pub shadows: ShadowDesc,
    pub lod: LodConfig,
    pub lod_debug: bool,
    /// Impostors cast shadows (beyond the book).
    pub impostor_shadows: bool,
    /// Draw the ground and static objects.
    pub statics: bool,
    /// Draw the humans' accessories (off: the accessory stage does no work).
    pub accessories: bool,
    /// Procedural ground materials (off: every ground is drawn plain).
    pub ground_detail: bool,
    /// Background colour (linear RGB).
    pub clear: [f64; 3],
    /// Measure the passes with GPU timestamps (when the adapter has them).
    pub gpu_timing: bool,
}

/// GPU time of each pass, milliseconds (`None`: the pass was not recorded).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassTimes {
    pub skinning: Option<f64>,
    pub shadow: Option<f64>,
    pub main: Option<f64>,
}

impl PassTimes {
    #[must_use]
    pub fn total(&self) -> f64 {
        self.skinning.unwrap_or(0.0) + self.shadow.unwrap_or(0.0) + self.main.unwrap_or(0.0)
    }
}

/// What a frame did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameStats {
    pub draw_calls: u32,
    pub shadow_draw_calls: u32,
    pub compute_dispatches: u32,
    /// Compute skinning was asked for but this frame's vertices exceed the device's buffer
    /// limit, so the vertex shader skinned them.
    pub compute_fallback: bool,
    pub per_level: [u32; LEVELS],
    pub visible_cells: u32,
    pub culled_cells: u32,
    pub groups: u32,
    /// Deformable humans' palettes, and rigid keyframes' palettes evaluated for accessories.
    pub palettes: u32,
    pub accessory_palettes: u32,
    /// Accessory instances drawn (hats, glasses, backpacks on deformable and rigid humans).
    pub accessories: u32,
    /// Their groups (template × mount worn): one draw each per pass.
    pub accessory_groups: u32,
    pub light_box: Option<LightBox>,
    /// Overlay line segments drawn.
    pub overlay_lines: u32,
    /// Ground and object instances drawn with a procedural material.
    pub procedural_grounds: u32,
    /// Bytes written to each per-frame GPU buffer this frame.
    pub uploads: Uploads,
    /// CPU seconds: LOD selection, animation, upload + recording.
    pub cpu_select: f64,
    pub cpu_animate: f64,
    pub cpu_record: f64,
    pub gpu: Option<PassTimes>,
}

/// Bytes a frame wrote to each of its buffers (0: that stage filled nothing).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Uploads {
    pub instances: u64,
    pub accessories: u64,
    pub palettes: u64,
    pub statics: u64,
    pub overlay: u64,
    pub skin_jobs: u64,
}

/// What one frame draws.
#[derive(Clone, Copy, Debug)]
pub struct FrameInput<'a> {
    pub templates: &'a [TemplateAssets],
    pub kits: &'a MotionKitTable,
    pub bodies: &'a [Body],
    pub cells: &'a [PatchCell],
    pub statics: &'a Statics,
    pub overlay: &'a Overlay,
}
