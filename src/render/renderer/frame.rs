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
    /// Eye position, metres in the render frame.
    pub eye: Vec3,
    /// The point looked at, metres in the render frame (up is +Y).
    pub target: Vec3,
    /// Vertical field of view, radians.
    pub fov_y: f32,
    /// Near clip distance, metres (at least 0.001).
    pub near: f32,
    /// Far clip distance, metres (at least `near` + 1).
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
    /// The camera the frame is seen from.
    pub camera: Camera,
    /// The sun, the two fill lights and the ambient term.
    pub lighting: LightingDesc,
    /// The sun's shadow map; `enabled: false` records no shadow pass.
    pub shadows: ShadowDesc,
    /// The LOD selector's thresholds (metres of score) and hysteresis.
    pub lod: LodConfig,
    /// Colour humans by their LOD level instead of their appearance (book Fig. 7.5).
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
    /// The compute skinning pre-pass.
    pub skinning: Option<f64>,
    /// The shadow pass (into the shadow map).
    pub shadow: Option<f64>,
    /// The main pass (humans, statics, accessories, overlay).
    pub main: Option<f64>,
}

impl PassTimes {
    /// The recorded passes' times summed, milliseconds (a pass not recorded counts 0).
    #[must_use]
    pub fn total(&self) -> f64 {
        self.skinning.unwrap_or(0.0) + self.shadow.unwrap_or(0.0) + self.main.unwrap_or(0.0)
    }
}

/// What a frame did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameStats {
    /// Draws in the main pass: slot groups, static shapes, accessory groups and the overlay.
    pub draw_calls: u32,
    /// Draws in the shadow pass (0: no shadow pass).
    pub shadow_draw_calls: u32,
    /// Compute skinning dispatches: one per deformable slot group in compute mode.
    pub compute_dispatches: u32,
    /// Compute skinning was asked for but this frame's vertices exceed the device's buffer
    /// limit, so the vertex shader skinned them.
    pub compute_fallback: bool,
    /// Humans selected per level: deformable LOD 0–3, rigid, impostor.
    pub per_level: [u32; LEVELS],
    /// Occupied patch cells inside the view frustum.
    pub visible_cells: u32,
    /// Occupied patch cells outside the view frustum (their humans are not drawn).
    pub culled_cells: u32,
    /// Slot groups (template × representation × appearance): one draw each per pass.
    pub groups: u32,
    /// Deformable humans' palettes (the accessory palettes of rigid humans are counted in
    /// `accessory_palettes`).
    pub palettes: u32,
    /// Palettes evaluated for rigid humans' accessories: one per rigid keyframe shown to a wearer.
    pub accessory_palettes: u32,
    /// Accessory instances drawn (hats, glasses, backpacks on deformable and rigid humans).
    pub accessories: u32,
    /// Their groups (template × mount worn): one draw each per pass.
    pub accessory_groups: u32,
    /// The fitted shadow light box (`None`: shadows off or nothing to fit it to, no shadow pass).
    pub light_box: Option<LightBox>,
    /// Overlay line segments drawn.
    pub overlay_lines: u32,
    /// Ground and object instances drawn with a procedural material.
    pub procedural_grounds: u32,
    /// Bytes written to each per-frame GPU buffer this frame.
    pub uploads: Uploads,
    /// CPU seconds: LOD selection, animation, upload + recording.
    pub cpu_select: f64,
    /// CPU seconds of the animation stage.
    pub cpu_animate: f64,
    /// CPU seconds from the end of animation to the submit: light box, upload and recording.
    pub cpu_record: f64,
    /// GPU time of each pass (`None`: `gpu_timing` off or no timestamp queries on the adapter).
    pub gpu: Option<PassTimes>,
}

/// Bytes a frame wrote to each of its buffers (0: that stage filled nothing).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Uploads {
    /// The humans' instances (one per drawn human).
    pub instances: u64,
    /// The accessories' instances (one per accessory worn by a deformable or rigid human).
    pub accessories: u64,
    /// The joint palettes (deformable humans and accessory-wearing rigid keyframes).
    pub palettes: u64,
    /// The ground and static object instances.
    pub statics: u64,
    /// The overlay's line vertices.
    pub overlay: u64,
    /// The compute pre-pass's skinning jobs.
    pub skin_jobs: u64,
}

/// What one frame draws.
#[derive(Clone, Copy, Debug)]
pub struct FrameInput<'a> {
    /// The human templates, in the order the renderer's assets were uploaded from.
    pub templates: &'a [TemplateAssets],
    /// The motion kits the bodies' `kit` ids name.
    pub kits: &'a MotionKitTable,
    /// Every human of the frame, patch cell by patch cell.
    pub bodies: &'a [Body],
    /// The patch cells: bounding spheres over contiguous ranges of `bodies`.
    pub cells: &'a [PatchCell],
    /// The ground and static objects.
    pub statics: &'a Statics,
    /// Debug lines drawn over the scene.
    pub overlay: &'a Overlay,
}
