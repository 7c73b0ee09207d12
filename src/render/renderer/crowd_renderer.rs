//! The renderer itself: its GPU state and the frame's steps in order — prepare on the CPU (LOD
//! selection → animation → light box → skinning jobs), upload, record (compute pre-pass, shadow
//! pass, main pass), submit, read the timestamps.

use std::time::Instant;

use super::bindings::{Layouts, depth_view, frame_group};
use super::frame::{FrameInput, FrameSettings, FrameStats, Skinning};
use super::passes::Recorder;
use super::pipelines::Pipelines;
use super::prepare::{PreparedFrame, frame_light_box};
use super::skinning::ComputeSkinning;
use super::static_meshes::{StaticSet, static_meshes, upload_statics};
use super::timing::Timing;
use super::uniform::{FrameUniform, frame_uniform};
use crate::crowd::frame::Instance;
use crate::crowd::frame::View;
use crate::crowd::frame::{FrameConductor, StageInput};
use crate::render::context::{RenderContext, RenderError};
use crate::render::gpu::GrowBuffer;
use crate::render::humans::CrowdAssetsGpu;
use crate::render::overlay::Overlay;
use crate::render::statics::Statics;

/// The renderer: pipelines, per-frame buffers and the CPU stages' state.
pub struct CrowdRenderer {
    /// The uploaded templates, rigid keyframes and impostor atlases it draws with.
    pub assets: CrowdAssetsGpu,
    /// Where deformable humans are skinned (vertex shader or compute pre-pass).
    pub skinning: Skinning,
    pipelines: Pipelines,
    overlay_lines: GrowBuffer,
    frame_layout: wgpu::BindGroupLayout,
    storage_layout: wgpu::BindGroupLayout,
    frame_uniform: wgpu::Buffer,
    frame_main: Option<(u32, wgpu::BindGroup)>,
    frame_shadow: wgpu::BindGroup,
    comparison: wgpu::Sampler,
    shadow_map: Option<(u32, wgpu::TextureView)>,
    instances: GrowBuffer,
    /// Staging of the instance buffer: humans then accessories.
    upload: Vec<Instance>,
    palette: GrowBuffer,
    palette_group: wgpu::BindGroup,
    rigid_group: wgpu::BindGroup,
    atlas_group: wgpu::BindGroup,
    static_meshes: StaticSet,
    compute: ComputeSkinning,
    timing: Option<Timing>,
    /// The CPU stages (LOD selection, animation) this renderer consumes; after a frame its
    /// `slots` say what was drawn.
    pub conductor: FrameConductor,
}

impl CrowdRenderer {
    /// Builds the pipelines around uploaded assets.
    pub fn new(ctx: &RenderContext, assets: CrowdAssetsGpu, skinning: Skinning) -> Self {
        let device = &ctx.device;
        let layouts = Layouts::new(device);
        let pipelines = Pipelines::new(device, &layouts);
        let Layouts { frame: frame_layout, storage: storage_layout, atlas: atlas_layout } = layouts;
        let overlay_lines = GrowBuffer::new(device, "overlay lines", wgpu::BufferUsages::VERTEX, 4096);

        let frame_uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniform"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let comparison = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow comparison"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        let dummy_depth = depth_view(device, 1, "no shadow map");
        let frame_shadow = frame_group(device, &frame_layout, &frame_uniform, &dummy_depth, &comparison, &assets);
        let instances = GrowBuffer::new(device, "instances", wgpu::BufferUsages::VERTEX, 1 << 16);
        let palette = GrowBuffer::new(device, "palette", wgpu::BufferUsages::STORAGE, 1 << 16);
        let storage_group = |buffer: &wgpu::Buffer| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: None,
                layout: &storage_layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: buffer.as_entire_binding() }],
            })
        };
        let palette_group = storage_group(&palette.buffer);
        let rigid_group = storage_group(&assets.rigid_frames);
        let atlas_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("impostor atlases"),
            layout: &atlas_layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&assets.normal_atlas) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(&assets.uv_atlas) },
            ],
        });
        let static_meshes = static_meshes(device);
        let compute = ComputeSkinning::new(device);
        let timing = ctx.timestamps.then(|| Timing::new(ctx));
        Self {
            assets,
            skinning,
            pipelines,
            overlay_lines,
            frame_layout,
            storage_layout,
            frame_uniform,
            frame_main: None,
            frame_shadow,
            comparison,
            shadow_map: None,
            instances,
            upload: Vec::new(),
            palette,
            palette_group,
            rigid_group,
            atlas_group,
            static_meshes,
            compute,
            timing,
            conductor: FrameConductor::new(),
        }
    }

    /// Forgets LOD hysteresis (after a camera cut or a new scene).
    pub fn reset_lod(&mut self) {
        self.conductor.reset_lod();
    }

    /// Renders one frame into `colour` / `depth` (both `width` × `height`): prepares it on the
    /// CPU, then uploads, records and submits it.
    pub fn render(
        &mut self,
        ctx: &RenderContext,
        colour: &wgpu::TextureView,
        depth: &wgpu::TextureView,
        (width, height): (u32, u32),
        input: &FrameInput<'_>,
        settings: &FrameSettings,
    ) -> Result<FrameStats, RenderError> {
        let aspect = width as f32 / height.max(1) as f32;
        let frame = self.prepare(ctx.device.limits().max_buffer_size, input, settings, aspect);
        self.record(ctx, (colour, depth), input, settings, frame)
    }

    /// The CPU stages: LOD selection, animation, the light-box fit and the compute pre-pass's
    /// jobs (when the frame's skinned vertices fit in `max_buffer_size`).
    fn prepare(
        &mut self,
        max_buffer_size: u64,
        input: &FrameInput<'_>,
        settings: &FrameSettings,
        aspect: f32,
    ) -> PreparedFrame {
        let FrameInput { templates, kits, bodies, cells, statics, overlay: _ } = *input;
        let mut stats = FrameStats::default();
        let view_proj = settings.camera.view_proj(aspect);

        // The book's stages: LOD selection, then animation.
        let view = View { eye: settings.camera.eye, view_proj };
        let stage = StageInput {
            lod: &settings.lod,
            view: &view,
            cells,
            bodies,
            templates,
            kits,
            table: &self.assets.table,
            accessories: settings.accessories,
        };
        let times = self.conductor.run(&stage);
        let t2 = Instant::now();
        let (slots, animator) = (&self.conductor.slots, &mut self.conductor.animator);
        stats.per_level = slots.per_level;
        stats.visible_cells = slots.visible_cells;
        stats.culled_cells = slots.culled_cells;
        stats.groups = slots.groups.len() as u32;
        stats.cpu_select = times.select;
        stats.palettes = animator.palettes;
        stats.accessory_palettes = animator.accessory_palettes;
        stats.cpu_animate = times.animate;

        let light_box = frame_light_box(settings, &slots.order, bodies, statics);
        stats.light_box = light_box;

        // Compute pre-pass jobs (rewrites the deformable instances to point at their output).
        let mut compute_mode = self.skinning == Skinning::ComputePrepass && animator.palettes > 0;
        if compute_mode {
            // The pre-pass stores every skinned vertex: beyond the device's buffer limit the
            // frame falls back to vertex-shader skinning (and says so in its stats).
            let needed = ComputeSkinning::needed_bytes(&slots.groups, &self.assets.templates);
            if needed > max_buffer_size {
                compute_mode = false;
                stats.compute_fallback = true;
            }
        }
        let mut skinned_bytes = 0;
        if compute_mode {
            skinned_bytes = self.compute.plan(&slots.groups, &mut animator.instances, &self.assets.templates);
        }
        PreparedFrame { view_proj, light_box, compute_mode, skinned_bytes, stats, record_start: t2 }
    }

    /// Writes the frame's buffers: the pre-pass output, the shadow map and frame uniform, the
    /// instances (humans, then their accessories), the palettes, the statics and the overlay.
    /// Returns where the accessories start in the instance buffer.
    fn upload(
        &mut self,
        ctx: &RenderContext,
        (statics, overlay): (&Statics, &Overlay),
        settings: &FrameSettings,
        frame: &mut PreparedFrame,
    ) -> u32 {
        let device = &ctx.device;
        let stats = &mut frame.stats;
        if frame.compute_mode {
            self.compute.ensure_output(device, frame.skinned_bytes, &self.storage_layout);
        }
        let shadow_size = settings.shadows.size.clamp(64, 8192);
        if self.shadow_map.as_ref().is_none_or(|(s, _)| *s != shadow_size) {
            self.shadow_map = Some((shadow_size, depth_view(device, shadow_size, "shadow map")));
            self.frame_main = None;
        }
        if self.frame_main.is_none() {
            let (s, v) = self.shadow_map.as_ref().expect("made above");
            self.frame_main = Some((
                *s,
                frame_group(device, &self.frame_layout, &self.frame_uniform, v, &self.comparison, &self.assets),
            ));
        }
        let u = frame_uniform(settings, frame.view_proj, frame.light_box, shadow_size, &self.assets.layout);
        ctx.queue.write_buffer(&self.frame_uniform, 0, bytemuck::bytes_of(&u));
        // Humans, then their accessories, in one instance buffer.
        let accessory_base = self.conductor.animator.instances.len() as u32;
        self.upload.clear();
        self.upload.extend_from_slice(&self.conductor.animator.instances);
        self.upload.extend_from_slice(&self.conductor.animator.accessory_instances);
        self.instances.write(device, &ctx.queue, bytemuck::cast_slice(&self.upload));
        let instance_bytes = std::mem::size_of::<Instance>() as u64;
        stats.uploads.instances = self.conductor.animator.instances.len() as u64 * instance_bytes;
        stats.uploads.accessories = self.conductor.animator.accessory_instances.len() as u64 * instance_bytes;
        stats.accessories = self.conductor.animator.accessory_instances.len() as u32;
        stats.accessory_groups = self.conductor.animator.accessory_groups.len() as u32;
        stats.uploads.palettes = std::mem::size_of_val(self.conductor.animator.joints.as_slice()) as u64;
        if self.palette.write(device, &ctx.queue, bytemuck::cast_slice(&self.conductor.animator.joints)) {
            self.palette_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("palette"),
                layout: &self.storage_layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: self.palette.buffer.as_entire_binding() }],
            });
        }
        upload_statics(&mut self.static_meshes, device, &ctx.queue, statics, settings, stats);
        self.overlay_lines.write(device, &ctx.queue, bytemuck::cast_slice(&overlay.vertices));
        stats.uploads.overlay = std::mem::size_of_val(overlay.vertices.as_slice()) as u64;
        accessory_base
    }

    /// Uploads the prepared frame, records its passes (compute pre-pass, shadow, main), submits
    /// them and reads the GPU timestamps.
    fn record(
        &mut self,
        ctx: &RenderContext,
        target: (&wgpu::TextureView, &wgpu::TextureView),
        input: &FrameInput<'_>,
        settings: &FrameSettings,
        mut frame: PreparedFrame,
    ) -> Result<FrameStats, RenderError> {
        let accessory_base = self.upload(ctx, (input.statics, input.overlay), settings, &mut frame);
        let PreparedFrame { light_box, compute_mode, mut stats, record_start, .. } = frame;
        let timing = settings.gpu_timing.then_some(self.timing.as_ref()).flatten();
        let mut enc = ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        let mut recorded = [false; 3];
        if compute_mode {
            let (palette, groups, templates) =
                (&self.palette.buffer, &self.conductor.slots.groups, &self.assets.templates);
            self.compute.record(ctx, &mut enc, timing, palette, groups, templates, &mut stats);
            recorded[0] = true;
        }
        let recorder = self.recorder(compute_mode, timing);
        if let Some(_lb) = light_box {
            let (_, shadow_view) = self.shadow_map.as_ref().expect("made above");
            stats.shadow_draw_calls = recorder.shadow_pass(&mut enc, shadow_view, &self.frame_shadow, settings);
            recorded[1] = true;
        }
        {
            let (_, main_group) = self.frame_main.as_ref().expect("made above");
            let lines = (input.overlay.vertices.len() / 2) as u32;
            recorder.main_pass(&mut enc, target, main_group, accessory_base, lines, settings, &mut stats);
            recorded[2] = true;
        }
        if let Some(t) = timing {
            t.resolve(&mut enc);
        }
        ctx.queue.submit([enc.finish()]);
        stats.cpu_record = record_start.elapsed().as_secs_f64();
        if let Some(t) = timing {
            stats.gpu = Some(t.read(ctx, recorded)?);
        }
        Ok(stats)
    }

    /// What the passes draw with, borrowed after the upload.
    fn recorder<'p>(&'p self, compute_mode: bool, timing: Option<&'p Timing>) -> Recorder<'p> {
        Recorder {
            pipelines: &self.pipelines,
            static_meshes: &self.static_meshes.meshes,
            templates: &self.assets.templates,
            groups: &self.conductor.slots.groups,
            accessory_groups: &self.conductor.animator.accessory_groups,
            skinned_groups: &self.compute.draw_groups,
            palette_group: &self.palette_group,
            rigid_group: &self.rigid_group,
            atlas_group: &self.atlas_group,
            instances: self.instances.buffer.slice(..),
            overlay_lines: &self.overlay_lines.buffer,
            compute_mode,
            timing,
        }
    }

    /// The compute pre-pass output of the last frame (positions and normals per vertex, two
    /// vec4 each), read back — for the skinning test.
    pub fn read_skinned(&self, ctx: &RenderContext, vertices: u32) -> Result<Vec<[f32; 8]>, RenderError> {
        self.compute.read_back(ctx, vertices)
    }
}
