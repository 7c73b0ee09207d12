//! The impostor bake (book 7.4): every keyframe of the motion kits a scene uses drawn from
//! every view of the layout into the normal and UV atlas arrays on the GPU, or read from the
//! atlas cache when a bake of the same inputs was kept.

use glam::{Mat4, Vec3, Vec4};

use super::atlas_cache::{AtlasCache, AtlasCacheUse, AtlasSize, bake_key};
use super::context::RenderContext;
use super::gpu::{self, DEPTH_FORMAT, buffer_init};
use super::template_gpu::{MeshGpu, TemplateGpu};
use crate::crowd::assets::{AnimationCache, Detail, PoseOutput, TemplateAssets, ViewLayout, evaluate, skin_linear};

/// Impostor atlas texel format: RGBA8, alpha = coverage (normals in RGB, UVs in RG).
pub const ATLAS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// The orthographic matrix of one impostor view: the quad the runtime draws is the plane
/// perpendicular to `d` through the centre, `half_w` × `half_h`; depth spans ±3 m.
pub(crate) fn bake_view_matrix(d: Vec3, centre: Vec3, half_w: f32, half_h: f32) -> Mat4 {
    let right = Vec3::Y.cross(d).try_normalize().unwrap_or(Vec3::X);
    let up = d.cross(right);
    let depth = 3.0;
    // Rows: x = right·(p − c)/w, y = up·(p − c)/h, z = 0.5 − d·(p − c)/(2·depth), w = 1.
    let row = |v: Vec3, s: f32, o: f32| Vec4::new(v.x * s, v.y * s, v.z * s, o - v.dot(centre) * s);
    Mat4::from_cols_array_2d(&[
        row(right, 1.0 / half_w, 0.0).to_array(),
        row(up, 1.0 / half_h, 0.0).to_array(),
        row(-d, 0.5 / depth, 0.5).to_array(),
        [0.0, 0.0, 0.0, 1.0],
    ])
    .transpose()
}

/// Bakes every job (template, impostor animation, skeletal keyframe) into one layer of the
/// normal and the UV atlas array, all views of the layout per layer.
pub(super) fn bake_impostors(bake: &Bake<'_>) {
    let Bake { ctx, templates, gpu, layout, jobs, ref atlases } = *bake;
    let device = &ctx.device;
    let (aw, ah) = layout.atlas_size();
    if jobs.is_empty() || aw == 0 || ah == 0 {
        return;
    }
    let (pipeline, bgl) = bake_pipeline(device);
    let depth = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("bake depth"),
        size: wgpu::Extent3d { width: aw, height: ah, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: DEPTH_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let depth_view = depth.create_view(&Default::default());

    // View matrices per template (extents differ).
    let view_buffers = bake_views(device, gpu, layout, &bgl);

    let mut caches: Vec<AnimationCache> = templates.iter().map(|t| AnimationCache::new(&t.template.skeleton)).collect();
    let mut pose = PoseOutput::default();
    let (mut p, mut n) = (Vec::new(), Vec::new());
    for (layer, &(ti, anim, kf)) in jobs.iter().enumerate() {
        let t = &templates[ti];
        let mesh = &t.template.lods[0];
        let name = &t.impostor[anim].clip_name;
        if let Some(clip) = t.skeletal.iter().find(|c| &c.name == name) {
            let time = if clip.frequency > 0.0 { kf as f32 / clip.frequency } else { 0.0 };
            evaluate(&t.template.skeleton, clip, time, Detail::Body, &mut caches[ti], &mut pose);
            skin_linear(&mesh.positions, &mesh.normals, &mesh.joints, &mesh.weights, &pose.palette, &mut p, &mut n);
        } else {
            p.clone_from(&mesh.positions);
            n.clone_from(&mesh.normals);
        }
        let verts: Vec<[f32; 8]> = (0..p.len())
            .map(|i| [p[i].x, p[i].y, p[i].z, n[i].x, n[i].y, n[i].z, mesh.uvs[i].x, mesh.uvs[i].y])
            .collect();
        let vb = buffer_init(device, "bake vertices", bytemuck::cast_slice(&verts), wgpu::BufferUsages::VERTEX);
        let target = BakeTarget { normal: atlases.normal, uv: atlases.uv, depth: &depth_view, layer: layer as u32 };
        bake_layer(ctx, &pipeline, &view_buffers[ti], &vb, &gpu[ti].lods[0], layout, &target);
        if let Some(progress) = atlases.progress {
            progress(layer as u32 + 1, jobs.len() as u32);
        }
    }
}

/// What a bake reads and where it draws.
#[derive(Clone, Copy)]
pub(super) struct Bake<'a> {
    pub(super) ctx: &'a RenderContext,
    pub(super) templates: &'a [TemplateAssets],
    pub(super) gpu: &'a [TemplateGpu],
    pub(super) layout: &'a ViewLayout,
    /// (template, impostor animation, skeletal keyframe), one per atlas layer.
    pub(super) jobs: &'a [(usize, usize, u32)],
    pub(super) atlases: Atlases<'a>,
}

/// The two atlas textures of a bake (every keyframe a layer).
#[derive(Clone, Copy)]
pub(super) struct Atlases<'a> {
    pub(super) normal: &'a wgpu::Texture,
    pub(super) uv: &'a wgpu::Texture,
    pub(super) size: AtlasSize,
    pub(super) progress: Option<&'a (dyn Fn(u32, u32) + Sync)>,
}

/// An atlas array: rendered by the bake, read back for the cache, written from it.
pub(super) fn atlas_texture(device: &wgpu::Device, label: &str, size: AtlasSize) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width: size.width, height: size.height, depth_or_array_layers: size.layers },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: ATLAS_FORMAT,
        usage: wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    })
}

/// Fills the atlases from `cache` when it holds this bake; else bakes them and writes them
/// there (a cache that cannot be written only costs the next run a bake).
pub(super) fn cached_bake(bake: &Bake<'_>, cache: &AtlasCache) -> AtlasCacheUse {
    let Bake { ctx, templates, layout, jobs, ref atlases, .. } = *bake;
    let key = atlas_key(ctx, templates, layout, jobs, &cache.build);
    let size = atlases.size;
    let upload = |atlas: usize, first: u32, texels: &[u8]| {
        let layers = (texels.len() / (4 * size.width as usize * size.height as usize)) as u32;
        ctx.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: if atlas == 0 { atlases.normal } else { atlases.uv },
                mip_level: 0,
                origin: wgpu::Origin3d { x: 0, y: 0, z: first },
                aspect: wgpu::TextureAspect::All,
            },
            texels,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(4 * size.width),
                rows_per_image: Some(size.height),
            },
            wgpu::Extent3d { width: size.width, height: size.height, depth_or_array_layers: layers },
        );
        // Each batch's staging memory goes to the GPU now, not all of it at the first frame.
        ctx.queue.submit([]);
    };
    let why = match cache.read(key, size, upload) {
        Ok(path) => return AtlasCacheUse::Read(path),
        // Whatever was uploaded is baked over.
        Err(why) => why,
    };
    bake_impostors(bake);
    let read_back = |texture: &wgpu::Texture| -> Result<Vec<u8>, String> {
        let mut all = Vec::with_capacity(size.atlas_bytes());
        // A few layers a copy: one copy of all would double the atlases' memory at once.
        for first in (0..size.layers).step_by(32) {
            let layers = first..(first + 32).min(size.layers);
            let bytes = super::target::read_texture_rgba8(ctx, texture, size.width, size.height, layers)
                .map_err(|e| format!("the bake could not be read back ({e})"))?;
            all.extend_from_slice(&bytes);
        }
        Ok(all)
    };
    let written = read_back(atlases.normal)
        .and_then(|normal| Ok((normal, read_back(atlases.uv)?)))
        .and_then(|(normal, uv)| cache.write(key, size, &normal, &uv));
    match written {
        Ok(path) => AtlasCacheUse::Written { path, why },
        Err(e) => AtlasCacheUse::NotWritten { path: cache.path(key), why: e },
    }
}

/// The key of a bake: everything [`bake_impostors`] reads — the build, the adapter that
/// rasterises, the bake shader, the atlas format and layout, the keyframe list, and the meshes,
/// skeletons and clips of the templates it bakes.
pub(super) fn atlas_key(
    ctx: &RenderContext,
    templates: &[TemplateAssets],
    layout: &ViewLayout,
    jobs: &[(usize, usize, u32)],
    build: &str,
) -> u64 {
    let mut text: Vec<String> = vec![
        build.to_owned(),
        ctx.adapter_summary(),
        include_str!("shaders/bake.wgsl").to_owned(),
        format!("{ATLAS_FORMAT:?}|{layout:?}|{jobs:?}"),
    ];
    let mut baked: Vec<(usize, usize)> = jobs.iter().map(|&(t, a, _)| (t, a)).collect();
    baked.dedup();
    let mut used: Vec<usize> = baked.iter().map(|&(t, _)| t).collect();
    used.dedup();
    for &ti in &used {
        let t = &templates[ti].template;
        text.push(format!("{}|{:?}", t.name, t.skeleton));
    }
    for &(ti, anim) in &baked {
        let t = &templates[ti];
        let name = &t.impostor[anim].clip_name;
        text.push(format!("{name}|{:?}", t.skeletal.iter().find(|c| &c.name == name)));
    }
    let meshes = used.iter().map(|&ti| &templates[ti].template.lods[0]);
    let mesh_bytes = meshes.flat_map(|m| {
        [
            bytemuck::cast_slice::<_, u8>(&m.positions),
            bytemuck::cast_slice(&m.normals),
            bytemuck::cast_slice(&m.uvs),
            bytemuck::cast_slice(&m.joints),
            bytemuck::cast_slice(&m.weights),
            bytemuck::cast_slice(&m.indices),
        ]
    });
    bake_key(text.iter().map(String::as_bytes).chain(mesh_bytes))
}

/// The bake's pipeline (two colour targets: normals and UVs, plus depth) and its bind-group layout
/// (the view matrices).
pub(super) fn bake_pipeline(device: &wgpu::Device) -> (wgpu::RenderPipeline, wgpu::BindGroupLayout) {
    let module = gpu::shader(device, "impostor bake", &[include_str!("shaders/bake.wgsl")]);
    let bgl = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("bake"),
        entries: &[wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        }],
    });
    let pl = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("bake"),
        bind_group_layouts: &[Some(&bgl)],
        immediate_size: 0,
    });
    let attrs = wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2];
    let target = Some(wgpu::ColorTargetState { format: ATLAS_FORMAT, blend: None, write_mask: wgpu::ColorWrites::ALL });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("bake"),
        layout: Some(&pl),
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs_main"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: 32,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &attrs,
            })],
        },
        primitive: wgpu::PrimitiveState { cull_mode: Some(wgpu::Face::Back), ..Default::default() },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs_main"),
            compilation_options: Default::default(),
            targets: &[target.clone(), target],
        }),
        multiview_mask: None,
        cache: None,
    });
    (pipeline, bgl)
}

/// Per template, the bind group of its view matrices (every elevation × azimuth of the layout).
pub(super) fn bake_views(
    device: &wgpu::Device,
    gpu: &[TemplateGpu],
    layout: &ViewLayout,
    bgl: &wgpu::BindGroupLayout,
) -> Vec<wgpu::BindGroup> {
    let elevations = layout.elevations_deg.len() as u32;
    gpu.iter()
        .map(|t| {
            let centre = Vec3::new(0.0, t.impostor_extent[0], 0.0);
            let m: Vec<[f32; 16]> = (0..elevations)
                .flat_map(|e| (0..layout.azimuths).map(move |a| (a, e)))
                .map(|(a, e)| {
                    bake_view_matrix(layout.view_direction(a, e), centre, t.impostor_extent[1], t.impostor_extent[2])
                        .to_cols_array()
                })
                .collect();
            let buf = buffer_init(device, "bake views", bytemuck::cast_slice(&m), wgpu::BufferUsages::STORAGE);
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("bake views"),
                layout: bgl,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: buf.as_entire_binding() }],
            })
        })
        .collect()
}

/// Where one job is baked: its layer of both atlases, and the shared depth.
pub(super) struct BakeTarget<'a> {
    normal: &'a wgpu::Texture,
    uv: &'a wgpu::Texture,
    depth: &'a wgpu::TextureView,
    layer: u32,
}

/// Records and submits one job: its posed mesh (`vb`) drawn once per view into that view's cell.
pub(super) fn bake_layer(
    ctx: &RenderContext,
    pipeline: &wgpu::RenderPipeline,
    views: &wgpu::BindGroup,
    vb: &wgpu::Buffer,
    mesh: &MeshGpu,
    layout: &ViewLayout,
    target: &BakeTarget<'_>,
) {
    let device = &ctx.device;
    let elevations = layout.elevations_deg.len() as u32;
    let layer_view = |tex: &wgpu::Texture| {
        tex.create_view(&wgpu::TextureViewDescriptor {
            dimension: Some(wgpu::TextureViewDimension::D2),
            base_array_layer: target.layer,
            array_layer_count: Some(1),
            ..Default::default()
        })
    };
    let (nv, uvv) = (layer_view(target.normal), layer_view(target.uv));
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let clear = |view| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })
        };
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("impostor bake"),
            color_attachments: &[clear(&nv), clear(&uvv)],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: target.depth,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Discard }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, views, &[]);
        pass.set_vertex_buffer(0, vb.slice(..));
        pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
        for e in 0..elevations {
            for a in 0..layout.azimuths {
                let (x, y, w, h) = layout.cell_rect(a, e);
                pass.set_viewport(x as f32, y as f32, w as f32, h as f32, 0.0, 1.0);
                pass.set_scissor_rect(x, y, w, h);
                let view = e * layout.azimuths + a;
                pass.draw_indexed(0..mesh.index_count, 0, view..view + 1);
            }
        }
    }
    ctx.queue.submit([enc.finish()]);
}
