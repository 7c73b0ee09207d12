//! The crowd renderer (book Fig. 7.4 and Algorithms 7.5–7.7): per frame it runs the LOD
//! selector and the animator, uploads one instance buffer and one joint buffer, fits the sun's
//! shadow box, and records a shadow pass and a main pass with one instanced draw per slot group
//! (template × representation × appearance), plus the ground and static objects.
//!
//! Only what the frame calls for is done: no shadow pass without shadows, no compute pass
//! without deformable humans in compute mode, no draw for an empty group; [`FrameStats`]
//! counts what was done.

use std::time::Instant;

use bytemuck::{Pod, Zeroable};
use glam::camera::rh::{proj::directx::perspective, view::look_at_mat4};
use glam::{Mat4, Vec3};

use super::context::{RenderContext, RenderError};
use super::gpu::{self, COLOUR_FORMAT, DEPTH_FORMAT, GrowBuffer, instance_layout};
use super::humans::{CrowdAssetsGpu, MESH_ATTRIBUTES};
use super::overlay::{LineVertex, Overlay};
use super::scene::{LightingDesc, ShadowDesc};
use super::shadow::{LightBox, fit_light_box};
use super::statics::{SHAPES, Statics, unit_mesh};
use super::target::map_read;
use crate::crowd::animator::Animator;
use crate::crowd::asset_db::TemplateAssets;
use crate::crowd::lod::{Body, Cell, LEVELS, LodConfig, LodSelector, Representation, Slots, View};
use crate::crowd::motion_kit::MotionKitTable;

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
    pub cells: &'a [Cell],
    pub statics: &'a Statics,
    pub overlay: &'a Overlay,
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct FrameUniform {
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

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct SkinJob {
    palette_base: u32,
    output_base: u32,
    vertex_count: u32,
    pad: u32,
}

/// Jobs per 256 bytes, the storage-buffer offset alignment WebGPU guarantees.
const JOBS_PER_ALIGNMENT: usize = 16;

struct PassPipelines {
    main: wgpu::RenderPipeline,
    shadow: wgpu::RenderPipeline,
}

struct StaticMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    instances: GrowBuffer,
    /// Instances uploaded this frame.
    count: u32,
}

/// The renderer: pipelines, per-frame buffers and the CPU stages' state.
pub struct CrowdRenderer {
    pub assets: CrowdAssetsGpu,
    pub skinning: Skinning,
    deformable: PassPipelines,
    rigid: PassPipelines,
    impostor: PassPipelines,
    statics: PassPipelines,
    overlay: wgpu::RenderPipeline,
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
    upload: Vec<crate::crowd::animator::Instance>,
    palette: GrowBuffer,
    palette_group: wgpu::BindGroup,
    rigid_group: wgpu::BindGroup,
    atlas_group: wgpu::BindGroup,
    static_meshes: Vec<StaticMesh>,
    compute: ComputeSkinning,
    timing: Option<Timing>,
    selector: LodSelector,
    pub slots: Slots,
    pub animator: Animator,
}

struct ComputeSkinning {
    pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    jobs: GrowBuffer,
    output: GrowBuffer,
    job_data: Vec<SkinJob>,
    /// First job of each deformable group.
    group_jobs: Vec<u32>,
    /// Per deformable group: its (offset, size) in the output, and the draw passes' bind group
    /// of that region.
    regions: Vec<(u64, u64)>,
    draw_groups: Vec<wgpu::BindGroup>,
}

struct Timing {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    read: wgpu::Buffer,
    period_ns: f64,
}

fn storage_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn texture_entry(
    binding: u32,
    sample_type: wgpu::TextureSampleType,
    dim: wgpu::TextureViewDimension,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT,
        ty: wgpu::BindingType::Texture { sample_type, view_dimension: dim, multisampled: false },
        count: None,
    }
}

fn depth_view(device: &wgpu::Device, size: u32, label: &str) -> wgpu::TextureView {
    device
        .create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d { width: size, height: size, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: DEPTH_FORMAT,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
        .create_view(&Default::default())
}

/// One render pipeline, main (colour + depth) or shadow (depth only, no culling, biased).
#[allow(clippy::too_many_arguments)]
fn pipeline(
    device: &wgpu::Device,
    label: &str,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    vs: &str,
    fs: Option<&str>,
    buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
    topology: wgpu::PrimitiveTopology,
    shadow: bool,
) -> wgpu::RenderPipeline {
    let targets =
        [Some(wgpu::ColorTargetState { format: COLOUR_FORMAT, blend: None, write_mask: wgpu::ColorWrites::ALL })];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        vertex: wgpu::VertexState { module, entry_point: Some(vs), compilation_options: Default::default(), buffers },
        primitive: wgpu::PrimitiveState {
            topology,
            cull_mode: if shadow || topology == wgpu::PrimitiveTopology::TriangleStrip {
                None
            } else {
                Some(wgpu::Face::Back)
            },
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: if shadow {
                wgpu::DepthBiasState { constant: 2, slope_scale: 2.0, clamp: 0.0 }
            } else {
                Default::default()
            },
        }),
        multisample: Default::default(),
        fragment: fs.map(|entry| wgpu::FragmentState {
            module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            targets: if shadow { &[] } else { &targets },
        }),
        multiview_mask: None,
        cache: None,
    })
}

impl CrowdRenderer {
    /// Builds the pipelines around uploaded assets.
    pub fn new(ctx: &RenderContext, assets: CrowdAssetsGpu, skinning: Skinning) -> Self {
        let device = &ctx.device;
        let vf = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
        let frame_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: vf,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                texture_entry(1, wgpu::TextureSampleType::Depth, wgpu::TextureViewDimension::D2),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
                storage_entry(3, wgpu::ShaderStages::FRAGMENT),
                texture_entry(4, wgpu::TextureSampleType::Uint, wgpu::TextureViewDimension::D2Array),
                storage_entry(5, vf),
            ],
        });
        let storage_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("per-representation storage"),
            entries: &[storage_entry(0, wgpu::ShaderStages::VERTEX)],
        });
        let atlas_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("impostor atlases"),
            entries: &[
                texture_entry(
                    0,
                    wgpu::TextureSampleType::Float { filterable: false },
                    wgpu::TextureViewDimension::D2Array,
                ),
                texture_entry(
                    1,
                    wgpu::TextureSampleType::Float { filterable: false },
                    wgpu::TextureViewDimension::D2Array,
                ),
            ],
        });
        let layout_with = |second: Option<&wgpu::BindGroupLayout>| {
            let groups: Vec<Option<&wgpu::BindGroupLayout>> = match second {
                Some(s) => vec![Some(&frame_layout), Some(s)],
                None => vec![Some(&frame_layout)],
            };
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: &groups,
                immediate_size: 0,
            })
        };
        let storage_pl = layout_with(Some(&storage_layout));
        let atlas_pl = layout_with(Some(&atlas_layout));
        let static_pl = layout_with(None);

        let tri = wgpu::PrimitiveTopology::TriangleList;
        let mesh_layout = wgpu::VertexBufferLayout {
            array_stride: 56,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &MESH_ATTRIBUTES,
        };
        let uv_attr = wgpu::vertex_attr_array![2 => Float32x2];
        let uv_layout =
            wgpu::VertexBufferLayout { array_stride: 8, step_mode: wgpu::VertexStepMode::Vertex, attributes: &uv_attr };
        let static_attr = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3];
        let static_layout = wgpu::VertexBufferLayout {
            array_stride: 24,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &static_attr,
        };
        let static_inst_attr =
            wgpu::vertex_attr_array![8 => Float32x4, 9 => Float32x4, 10 => Float32x4, 11 => Float32x4, 12 => Float32x4];
        let static_inst_layout = wgpu::VertexBufferLayout {
            array_stride: 80,
            step_mode: wgpu::VertexStepMode::Instance,
            attributes: &static_inst_attr,
        };

        let module = |label, parts: &[&str]| gpu::shader(device, label, parts);
        let m_def = module(
            "deformable",
            &[gpu::COMMON_WGSL, gpu::SKIN_WGSL, gpu::HUMAN_FRAGMENT_WGSL, include_str!("shaders/deformable.wgsl")],
        );
        let m_rig = module("rigid", &[gpu::COMMON_WGSL, gpu::HUMAN_FRAGMENT_WGSL, include_str!("shaders/rigid.wgsl")]);
        let m_imp = module("impostor", &[gpu::COMMON_WGSL, include_str!("shaders/impostor.wgsl")]);
        let m_sta = module("static", &[gpu::COMMON_WGSL, include_str!("shaders/static.wgsl")]);
        let pair = |label: &str,
                    m: &wgpu::ShaderModule,
                    pl,
                    buffers: &[Option<wgpu::VertexBufferLayout<'_>>],
                    topo,
                    shadow_fs| PassPipelines {
            main: pipeline(device, label, m, pl, "vs_main", Some("fs_main"), buffers, topo, false),
            shadow: pipeline(device, label, m, pl, "vs_shadow", shadow_fs, buffers, topo, true),
        };
        let deformable =
            pair("deformable", &m_def, &storage_pl, &[Some(mesh_layout), Some(instance_layout())], tri, None);
        let rigid = pair("rigid", &m_rig, &storage_pl, &[Some(uv_layout), Some(instance_layout())], tri, None);
        let impostor = pair(
            "impostor",
            &m_imp,
            &atlas_pl,
            &[Some(instance_layout())],
            wgpu::PrimitiveTopology::TriangleStrip,
            Some("fs_shadow"),
        );
        let statics = pair("static", &m_sta, &static_pl, &[Some(static_layout), Some(static_inst_layout)], tri, None);
        let m_ovl = module("overlay", &[gpu::COMMON_WGSL, include_str!("shaders/overlay.wgsl")]);
        let line_attr = wgpu::vertex_attr_array![0 => Float32x4, 1 => Float32x4];
        let line_layout = wgpu::VertexBufferLayout {
            array_stride: std::mem::size_of::<LineVertex>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &line_attr,
        };
        let overlay = pipeline(
            device,
            "overlay",
            &m_ovl,
            &static_pl,
            "vs_main",
            Some("fs_main"),
            &[Some(line_layout)],
            wgpu::PrimitiveTopology::LineList,
            false,
        );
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
        let static_meshes = SHAPES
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
            .collect();
        let compute = ComputeSkinning::new(device);
        let timing = ctx.timestamps.then(|| Timing::new(ctx));
        Self {
            assets,
            skinning,
            deformable,
            rigid,
            impostor,
            statics,
            overlay,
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
            selector: LodSelector::new(),
            slots: Slots::default(),
            animator: Animator::new(),
        }
    }

    /// Forgets LOD hysteresis (after a camera cut or a new scene).
    pub fn reset_lod(&mut self) {
        self.selector.reset();
    }

    /// Renders one frame into `colour` / `depth` (both `width` × `height`).
    #[allow(clippy::too_many_arguments)]
    pub fn render(
        &mut self,
        ctx: &RenderContext,
        colour: &wgpu::TextureView,
        depth: &wgpu::TextureView,
        (width, height): (u32, u32),
        input: &FrameInput<'_>,
        settings: &FrameSettings,
    ) -> Result<FrameStats, RenderError> {
        let FrameInput { templates, kits, bodies, cells, statics, overlay } = *input;
        let device = &ctx.device;
        let mut stats = FrameStats::default();
        let aspect = width as f32 / height.max(1) as f32;
        let view_proj = settings.camera.view_proj(aspect);

        // Stage 1: LOD selection.
        let t0 = Instant::now();
        let appearances = templates.iter().map(|t| t.template.appearances.len()).max().unwrap_or(1);
        let view = View { eye: settings.camera.eye, view_proj };
        self.selector.select(&settings.lod, &view, cells, bodies, templates.len(), appearances, &mut self.slots);
        stats.per_level = self.slots.per_level;
        stats.visible_cells = self.slots.visible_cells;
        stats.culled_cells = self.slots.culled_cells;
        stats.groups = self.slots.groups.len() as u32;
        let t1 = Instant::now();
        stats.cpu_select = (t1 - t0).as_secs_f64();

        // Stage 2: animation.
        self.animator.accessories = settings.accessories;
        self.animator.animate(&self.slots, bodies, templates, kits, &self.assets.table);
        stats.palettes = self.animator.palettes;
        stats.accessory_palettes = self.animator.accessory_palettes;
        let t2 = Instant::now();
        stats.cpu_animate = (t2 - t1).as_secs_f64();

        // Shadow box fitted to the drawn humans (book 7.6); none drawn: fitted to the statics
        // near the camera so the ground still gets the objects' shadows.
        let to_sun = Vec3::from(settings.lighting.to_sun).normalize_or(Vec3::Y);
        let light_box = if settings.shadows.enabled {
            let feet = self.slots.order.iter().map(|&i| bodies[i as usize].position);
            fit_light_box(feet, to_sun, 1.0, 20.0).or_else(|| {
                let near = SHAPES
                    .iter()
                    .flat_map(|&s| statics.of(s))
                    .map(|i| Vec3::new(i.model[12], 0.0, i.model[14]))
                    .filter(|p| (*p - settings.camera.eye).length() < 60.0);
                fit_light_box(near, to_sun, 1.0, 20.0)
            })
        } else {
            None
        };
        stats.light_box = light_box;

        // Compute pre-pass jobs (rewrites the deformable instances to point at their output).
        let mut compute_mode = self.skinning == Skinning::ComputePrepass && self.animator.palettes > 0;
        if compute_mode {
            // The pre-pass stores every skinned vertex: beyond the device's buffer limit the
            // frame falls back to vertex-shader skinning (and says so in its stats).
            let needed: u64 = self
                .slots
                .groups
                .iter()
                .filter_map(|g| match g.representation {
                    Representation::Deformable(lod) => {
                        let t = &self.assets.templates[usize::from(g.template)];
                        let v = t.lods[usize::from(lod).min(t.lods.len() - 1)].vertex_count;
                        Some((u64::from(v) * u64::from(g.len) * 32).next_multiple_of(256))
                    }
                    _ => None,
                })
                .sum();
            if needed > device.limits().max_buffer_size {
                compute_mode = false;
                stats.compute_fallback = true;
            }
        }
        if compute_mode {
            self.compute.job_data.clear();
            self.compute.group_jobs.clear();
            self.compute.regions.clear();
            // Each group writes its own region of the output, bound alone (a whole crowd's
            // vertices may exceed the storage binding limit; one group does not).
            let mut region_start = 0u64;
            for g in &self.slots.groups {
                if let Representation::Deformable(lod) = g.representation {
                    // Each group's jobs start at a 256-byte boundary (storage offset alignment).
                    while !self.compute.job_data.len().is_multiple_of(JOBS_PER_ALIGNMENT) {
                        self.compute.job_data.push(SkinJob::zeroed());
                    }
                    self.compute.group_jobs.push(self.compute.job_data.len() as u32);
                    let t = &self.assets.templates[usize::from(g.template)];
                    let mesh = &t.lods[usize::from(lod).min(t.lods.len() - 1)];
                    let mut out_base = 0u32;
                    for inst in &mut self.animator.instances[g.start as usize..(g.start + g.len) as usize] {
                        self.compute.job_data.push(SkinJob {
                            palette_base: inst.data,
                            output_base: out_base,
                            vertex_count: mesh.vertex_count,
                            pad: 0,
                        });
                        inst.data = out_base;
                        out_base += mesh.vertex_count;
                    }
                    let bytes = (u64::from(out_base) * 32).max(32);
                    self.compute.regions.push((region_start, bytes));
                    region_start = (region_start + bytes).next_multiple_of(256);
                }
            }
            self.compute.ensure_output(device, region_start, &self.storage_layout);
        }

        // Upload.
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
        let u = frame_uniform(settings, view_proj, light_box, shadow_size, &self.assets.layout);
        ctx.queue.write_buffer(&self.frame_uniform, 0, bytemuck::bytes_of(&u));
        // Humans, then their accessories, in one instance buffer.
        let accessory_base = self.animator.instances.len() as u32;
        self.upload.clear();
        self.upload.extend_from_slice(&self.animator.instances);
        self.upload.extend_from_slice(&self.animator.accessory_instances);
        self.instances.write(device, &ctx.queue, bytemuck::cast_slice(&self.upload));
        let instance_bytes = std::mem::size_of::<crate::crowd::animator::Instance>() as u64;
        stats.uploads.instances = self.animator.instances.len() as u64 * instance_bytes;
        stats.uploads.accessories = self.animator.accessory_instances.len() as u64 * instance_bytes;
        stats.accessories = self.animator.accessory_instances.len() as u32;
        stats.accessory_groups = self.animator.accessory_groups.len() as u32;
        stats.uploads.palettes = std::mem::size_of_val(self.animator.joints.as_slice()) as u64;
        if self.palette.write(device, &ctx.queue, bytemuck::cast_slice(&self.animator.joints)) {
            self.palette_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("palette"),
                layout: &self.storage_layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: self.palette.buffer.as_entire_binding() }],
            });
        }
        for (mesh, &shape) in self.static_meshes.iter_mut().zip(&SHAPES) {
            let instances = if settings.statics { statics.of(shape) } else { &[] };
            mesh.instances.write(device, &ctx.queue, bytemuck::cast_slice(instances));
            mesh.count = instances.len() as u32;
            stats.uploads.statics += std::mem::size_of_val(instances) as u64;
            if settings.ground_detail {
                stats.procedural_grounds += instances.iter().filter(|i| i.colour[3] > 0.5).count() as u32;
            }
        }
        self.overlay_lines.write(device, &ctx.queue, bytemuck::cast_slice(&overlay.vertices));
        stats.uploads.overlay = std::mem::size_of_val(overlay.vertices.as_slice()) as u64;

        // Record.
        let timing = settings.gpu_timing.then_some(self.timing.as_ref()).flatten();
        let mut enc = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("frame") });
        let mut recorded = [false; 3];
        if compute_mode {
            self.compute.jobs.write(device, &ctx.queue, bytemuck::cast_slice(&self.compute.job_data));
            stats.uploads.skin_jobs = std::mem::size_of_val(self.compute.job_data.as_slice()) as u64;
            let max_vertices = self.compute.job_data.iter().map(|j| j.vertex_count).max().unwrap_or(0);
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("skinning"),
                timestamp_writes: timing.map(|t| wgpu::ComputePassTimestampWrites {
                    query_set: &t.queries,
                    beginning_of_pass_write_index: Some(0),
                    end_of_pass_write_index: Some(1),
                }),
            });
            pass.set_pipeline(&self.compute.pipeline);
            // One dispatch per group (each group has one mesh); jobs are contiguous per group.
            for ((g, &job), &region) in self
                .slots
                .groups
                .iter()
                .filter(|g| matches!(g.representation, Representation::Deformable(_)))
                .zip(&self.compute.group_jobs)
                .zip(&self.compute.regions)
            {
                let Representation::Deformable(lod) = g.representation else { continue };
                let t = &self.assets.templates[usize::from(g.template)];
                let mesh = &t.lods[usize::from(lod).min(t.lods.len() - 1)];
                let bg = device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("compute skinning"),
                    layout: &self.compute.layout,
                    entries: &[
                        wgpu::BindGroupEntry { binding: 0, resource: self.palette.buffer.as_entire_binding() },
                        wgpu::BindGroupEntry { binding: 1, resource: mesh.storage.as_entire_binding() },
                        wgpu::BindGroupEntry {
                            binding: 2,
                            resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                                buffer: &self.compute.jobs.buffer,
                                offset: u64::from(job) * 16,
                                size: None,
                            }),
                        },
                        wgpu::BindGroupEntry { binding: 3, resource: self.compute.region(region) },
                    ],
                });
                pass.set_bind_group(0, &bg, &[]);
                pass.dispatch_workgroups(max_vertices.div_ceil(64).max(1), g.len, 1);
                stats.compute_dispatches += 1;
            }
            recorded[0] = true;
        }

        let instance_slice = self.instances.buffer.slice(..);
        let deformable_group = &self.palette_group;
        if let Some(_lb) = light_box {
            let (_, shadow_view) = self.shadow_map.as_ref().expect("made above");
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("shadow"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: shadow_view,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: timing.map(|t| wgpu::RenderPassTimestampWrites {
                    query_set: &t.queries,
                    beginning_of_pass_write_index: Some(2),
                    end_of_pass_write_index: Some(3),
                }),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, &self.frame_shadow, &[]);
            let draws = self.draw_all(&mut pass, instance_slice, deformable_group, compute_mode, true, settings);
            stats.shadow_draw_calls = draws;
            recorded[1] = true;
        }
        {
            let clear = wgpu::Color { r: settings.clear[0], g: settings.clear[1], b: settings.clear[2], a: 1.0 };
            let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("main"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: colour,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Clear(clear), store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: depth,
                    depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                    stencil_ops: None,
                }),
                timestamp_writes: timing.map(|t| wgpu::RenderPassTimestampWrites {
                    query_set: &t.queries,
                    beginning_of_pass_write_index: Some(4),
                    end_of_pass_write_index: Some(5),
                }),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let (_, main_group) = self.frame_main.as_ref().expect("made above");
            pass.set_bind_group(0, main_group, &[]);
            stats.draw_calls =
                self.draw_all(&mut pass, instance_slice, deformable_group, compute_mode, false, settings)
                    + self.draw_accessories(&mut pass, instance_slice, accessory_base, false);
            let lines = (overlay.vertices.len() / 2) as u32;
            if lines > 0 {
                pass.set_pipeline(&self.overlay);
                pass.set_vertex_buffer(0, self.overlay_lines.buffer.slice(..));
                pass.draw(0..2 * lines, 0..1);
                stats.draw_calls += 1;
                stats.overlay_lines = lines;
            }
            recorded[2] = true;
        }
        if let Some(t) = timing {
            enc.resolve_query_set(&t.queries, 0..6, &t.resolve, 0);
            enc.copy_buffer_to_buffer(&t.resolve, 0, &t.read, 0, 48);
        }
        ctx.queue.submit([enc.finish()]);
        stats.cpu_record = t2.elapsed().as_secs_f64();
        if let Some(t) = timing {
            let bytes = map_read(ctx, &t.read)?;
            let ts: Vec<u64> =
                bytes.chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes"))).collect();
            let ms =
                |i: usize| recorded[i].then(|| ts[2 * i + 1].saturating_sub(ts[2 * i]) as f64 * t.period_ns * 1e-6);
            stats.gpu = Some(PassTimes { skinning: ms(0), shadow: ms(1), main: ms(2) });
        }
        Ok(stats)
    }

    /// Records the accessory draws of one pass (deformable pipeline, the wearers' palettes): one
    /// per template × mount worn; returns how many.
    fn draw_accessories<'p>(
        &'p self,
        pass: &mut wgpu::RenderPass<'p>,
        instances: wgpu::BufferSlice<'p>,
        base: u32,
        shadow: bool,
    ) -> u32 {
        let groups = &self.animator.accessory_groups;
        if groups.is_empty() {
            return 0;
        }
        pass.set_pipeline(if shadow { &self.deformable.shadow } else { &self.deformable.main });
        pass.set_bind_group(1, &self.palette_group, &[]);
        pass.set_vertex_buffer(1, instances);
        let mut draws = 0;
        for g in groups {
            let Some(mesh) = self
                .assets
                .templates
                .get(usize::from(g.template))
                .and_then(|t| t.accessories.get(usize::from(g.mount)))
            else {
                continue;
            };
            if mesh.index_count == 0 {
                continue;
            }
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..mesh.index_count, 0, base + g.start..base + g.start + g.len);
            draws += 1;
        }
        draws
    }

    /// Records the draws of one pass; returns how many.
    #[allow(clippy::too_many_arguments)]
    fn draw_all<'p>(
        &'p self,
        pass: &mut wgpu::RenderPass<'p>,
        instances: wgpu::BufferSlice<'p>,
        deformable_group: &'p wgpu::BindGroup,
        compute_mode: bool,
        shadow: bool,
        settings: &FrameSettings,
    ) -> u32 {
        let pick = |p: &'p PassPipelines| if shadow { &p.shadow } else { &p.main };
        let mut draws = 0;
        if settings.statics {
            pass.set_pipeline(pick(&self.statics));
            for mesh in &self.static_meshes {
                let count = mesh.count;
                if count == 0 {
                    continue;
                }
                pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                pass.set_vertex_buffer(1, mesh.instances.buffer.slice(..));
                pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..mesh.index_count, 0, 0..count);
                draws += 1;
            }
        }
        let mut current: Option<u8> = None;
        let mut deformable_index = 0;
        for g in &self.slots.groups {
            let range = g.start..g.start + g.len;
            let t = &self.assets.templates[usize::from(g.template)];
            match g.representation {
                Representation::Deformable(lod) => {
                    let mesh = &t.lods[usize::from(lod).min(t.lods.len() - 1)];
                    if compute_mode {
                        if current != Some(1) {
                            pass.set_pipeline(pick(&self.rigid));
                            current = Some(1);
                        }
                        // This group's region of the skinned output.
                        pass.set_bind_group(1, &self.compute.draw_groups[deformable_index], &[]);
                        deformable_index += 1;
                        pass.set_vertex_buffer(0, mesh.uvs.slice(..));
                    } else {
                        if current != Some(0) {
                            pass.set_pipeline(pick(&self.deformable));
                            pass.set_bind_group(1, deformable_group, &[]);
                            current = Some(0);
                        }
                        pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                    }
                    pass.set_vertex_buffer(1, instances);
                    pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..mesh.index_count, 0, range);
                }
                Representation::Rigid => {
                    if current != Some(2) {
                        pass.set_pipeline(pick(&self.rigid));
                        pass.set_bind_group(1, &self.rigid_group, &[]);
                        current = Some(2);
                    }
                    pass.set_vertex_buffer(0, t.rigid_uvs.slice(..));
                    pass.set_vertex_buffer(1, instances);
                    pass.set_index_buffer(t.rigid_indices.slice(..), wgpu::IndexFormat::Uint32);
                    pass.draw_indexed(0..t.rigid_index_count, 0, range);
                }
                Representation::Impostor => {
                    if shadow && !settings.impostor_shadows {
                        continue;
                    }
                    if current != Some(3) {
                        pass.set_pipeline(pick(&self.impostor));
                        pass.set_bind_group(1, &self.atlas_group, &[]);
                        current = Some(3);
                    }
                    pass.set_vertex_buffer(0, instances);
                    pass.draw(0..4, range);
                }
            }
            draws += 1;
        }
        draws
    }
}

impl ComputeSkinning {
    fn new(device: &wgpu::Device) -> Self {
        let module =
            gpu::shader(device, "compute skinning", &[gpu::SKIN_WGSL, include_str!("shaders/skin_compute.wgsl")]);
        let cs = wgpu::ShaderStages::COMPUTE;
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("compute skinning"),
            entries: &[
                storage_entry(0, cs),
                storage_entry(1, cs),
                storage_entry(2, cs),
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: cs,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: false },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("compute skinning"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("compute skinning"),
            layout: Some(&pl),
            module: &module,
            entry_point: Some("cs_main"),
            compilation_options: Default::default(),
            cache: None,
        });
        Self {
            pipeline,
            layout,
            jobs: GrowBuffer::new(device, "skin jobs", wgpu::BufferUsages::STORAGE, 4096),
            output: GrowBuffer::new(
                device,
                "skinned vertices",
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                1 << 20,
            ),
            job_data: Vec::new(),
            group_jobs: Vec::new(),
            regions: Vec::new(),
            draw_groups: Vec::new(),
        }
    }

    /// Grows the output to `bytes` and makes one draw bind group per group region.
    fn ensure_output(&mut self, device: &wgpu::Device, bytes: u64, storage_layout: &wgpu::BindGroupLayout) {
        if bytes > self.output.buffer.size() {
            let limit = device.limits().max_buffer_size;
            self.output.buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("skinned vertices"),
                size: bytes.checked_next_power_of_two().filter(|&b| b <= limit).unwrap_or(bytes),
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
        }
        self.draw_groups.clear();
        for &region in &self.regions {
            let group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("skinned vertices"),
                layout: storage_layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: self.region(region) }],
            });
            self.draw_groups.push(group);
        }
    }

    fn region(&self, (offset, size): (u64, u64)) -> wgpu::BindingResource<'_> {
        wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: &self.output.buffer,
            offset,
            size: std::num::NonZeroU64::new(size),
        })
    }
}

impl CrowdRenderer {
    /// The compute pre-pass output of the last frame (positions and normals per vertex, two
    /// vec4 each), read back — for the skinning test.
    pub fn read_skinned(&self, ctx: &RenderContext, vertices: u32) -> Result<Vec<[f32; 8]>, RenderError> {
        let bytes = u64::from(vertices) * 32;
        let read = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("skinned readback"),
            size: bytes.max(32),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut enc = ctx.device.create_command_encoder(&Default::default());
        enc.copy_buffer_to_buffer(
            &self.compute.output.buffer,
            0,
            &read,
            0,
            bytes.min(self.compute.output.buffer.size()),
        );
        ctx.queue.submit([enc.finish()]);
        let data = map_read(ctx, &read)?;
        Ok(bytemuck::cast_slice::<u8, [f32; 8]>(&data[..bytes as usize]).to_vec())
    }
}

impl Timing {
    fn new(ctx: &RenderContext) -> Self {
        let queries = ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("pass timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: 6,
        });
        let buffer = |usage| {
            ctx.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("timestamps"),
                size: 48,
                usage,
                mapped_at_creation: false,
            })
        };
        Self {
            queries,
            resolve: buffer(wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC),
            read: buffer(wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ),
            period_ns: f64::from(ctx.queue.get_timestamp_period()),
        }
    }
}

fn frame_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    uniform: &wgpu::Buffer,
    shadow: &wgpu::TextureView,
    sampler: &wgpu::Sampler,
    assets: &CrowdAssetsGpu,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("frame"),
        layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: uniform.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(shadow) },
            wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(sampler) },
            wgpu::BindGroupEntry { binding: 3, resource: assets.appearances.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 4, resource: wgpu::BindingResource::TextureView(&assets.segmentation) },
            wgpu::BindGroupEntry { binding: 5, resource: assets.template_info.as_entire_binding() },
        ],
    })
}

fn v4(v: [f32; 3], w: f32) -> [f32; 4] {
    [v[0], v[1], v[2], w]
}

fn unit(v: [f32; 3]) -> [f32; 3] {
    Vec3::from(v).normalize_or(Vec3::Y).to_array()
}

fn frame_uniform(
    s: &FrameSettings,
    view_proj: Mat4,
    light: Option<LightBox>,
    shadow_size: u32,
    layout: &crate::crowd::impostor::ViewLayout,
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
