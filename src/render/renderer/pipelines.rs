//! The render pipelines: one main (colour + depth) and one shadow (depth only) pipeline per
//! representation (deformable, rigid, impostor) and for the statics, plus the overlay's lines.

use super::bindings::Layouts;
use crate::render::gpu::{self, COLOUR_FORMAT, DEPTH_FORMAT, instance_layout};
use crate::render::overlay::LineVertex;
use crate::render::template_gpu::MESH_ATTRIBUTES;

pub(super) struct PassPipelines {
    pub main: wgpu::RenderPipeline,
    pub shadow: wgpu::RenderPipeline,
}

/// Every pipeline of a frame.
pub(super) struct Pipelines {
    pub deformable: PassPipelines,
    pub rigid: PassPipelines,
    pub impostor: PassPipelines,
    pub statics: PassPipelines,
    pub overlay: wgpu::RenderPipeline,
}

impl Pipelines {
    /// Compiles the shaders and builds the pipelines on the shared layouts.
    pub(super) fn new(device: &wgpu::Device, layouts: &Layouts) -> Self {
        let layout_with = |second: Option<&wgpu::BindGroupLayout>| {
            let groups: Vec<Option<&wgpu::BindGroupLayout>> = match second {
                Some(s) => vec![Some(&layouts.frame), Some(s)],
                None => vec![Some(&layouts.frame)],
            };
            device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: None,
                bind_group_layouts: &groups,
                immediate_size: 0,
            })
        };
        let storage_pl = layout_with(Some(&layouts.storage));
        let atlas_pl = layout_with(Some(&layouts.atlas));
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
            &[gpu::COMMON_WGSL, gpu::SKIN_WGSL, gpu::HUMAN_FRAGMENT_WGSL, include_str!("../shaders/deformable.wgsl")],
        );
        let m_rig =
            module("rigid", &[gpu::COMMON_WGSL, gpu::HUMAN_FRAGMENT_WGSL, include_str!("../shaders/rigid.wgsl")]);
        let m_imp = module("impostor", &[gpu::COMMON_WGSL, include_str!("../shaders/impostor.wgsl")]);
        let m_sta = module("static", &[gpu::COMMON_WGSL, include_str!("../shaders/static.wgsl")]);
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
        let m_ovl = module("overlay", &[gpu::COMMON_WGSL, include_str!("../shaders/overlay.wgsl")]);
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
        Self { deformable, rigid, impostor, statics, overlay }
    }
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
