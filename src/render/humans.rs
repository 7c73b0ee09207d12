//! The human templates on the GPU (book Fig. 7.3, shared resources): deformable mesh LODs with
//! skin weights (their types in `template_gpu`), the rigid LOD's texture coordinates and
//! indices with every pre-deformed keyframe in one storage buffer, appearance sets,
//! segmentation maps, and the impostor atlases (baked by `impostor_bake`, or read from the
//! atlas cache). Only the animations of the motion kits a scene uses are uploaded and baked.

use std::time::Instant;

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

use super::atlas_cache::{AtlasCache, AtlasCacheUse, AtlasSize};
use super::context::RenderContext;
use super::gpu::buffer_init;
use super::impostor_bake::{Atlases, Bake, atlas_texture, bake_impostors, cached_bake};
use super::template_gpu::{MeshGpu, MeshVertex, TemplateGpu};
use crate::crowd::assets::Accessory;
use crate::crowd::assets::MotionKitTable;
use crate::crowd::assets::TemplateAssets;
use crate::crowd::assets::ViewLayout;
use crate::crowd::assets::{AppearanceSet, PrintPattern};
use crate::crowd::frame::{AnimationTable, MAX_MOUNTS};

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct AppearanceGpu {
    colours: [[f32; 4]; 5],
    pattern: [f32; 4],
    pattern_colour: [f32; 4],
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct TemplateInfoGpu {
    impostor: [f32; 4],
    counts: [u32; 4],
    /// Colour of each accessory mount (UV x = −1 − mount marks accessory vertices).
    accessory_colours: [[f32; 4]; MAX_MOUNTS],
}

/// Sizes and times of the upload, for the report.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UploadStats {
    /// Rigid animations uploaded, summed over templates (only those the kits in use play).
    pub rigid_animations: u32,
    /// Rigid keyframes uploaded, summed over those animations.
    pub rigid_frames: u32,
    /// Bytes of the rigid keyframe storage buffer (32 a vertex: position and normal).
    pub rigid_bytes: u64,
    /// Impostor animations baked, summed over templates.
    pub impostor_animations: u32,
    /// Impostor keyframes baked: the layers of each atlas.
    pub impostor_keyframes: u32,
    /// Width of an atlas layer in texels.
    pub atlas_width: u32,
    /// Height of an atlas layer in texels.
    pub atlas_height: u32,
    /// Both atlases of every keyframe, bytes on the GPU (RGBA8 each).
    pub atlas_bytes: u64,
    /// Seconds to fill the atlases: the bake, or the read of a cached one.
    pub bake_seconds: f64,
    /// Whether the atlases came from an [`AtlasCache`] file.
    pub atlas_cache: AtlasCacheUse,
}

/// How [`CrowdAssetsGpu::new`] fills the impostor atlases.
#[derive(Clone, Copy, Default)]
pub struct BakeOptions<'a> {
    /// The impostor view layout, replacing the templates' (smaller atlases for tests).
    pub layout: Option<&'a ViewLayout>,
    /// A bake already in this cache is read instead of baked; a new bake is written to it.
    pub cache: Option<&'a AtlasCache>,
    /// Called with (keyframes baked, keyframes to bake) while a bake runs (not on a cache hit).
    pub progress: Option<&'a (dyn Fn(u32, u32) + Sync)>,
}

/// Everything human the renderer draws with.
pub struct CrowdAssetsGpu {
    /// Per template: its mesh LODs, rigid LOD, impostor extent and accessory meshes.
    pub templates: Vec<TemplateGpu>,
    /// Where each uploaded rigid animation and impostor animation starts, and each template's
    /// first appearance.
    pub table: AnimationTable,
    /// Every template's appearance sets in one storage buffer (colours and print pattern).
    pub appearances: wgpu::Buffer,
    /// Appearance sets in `appearances`, over all templates.
    pub appearance_count: u32,
    /// Storage buffer of one record per template: impostor extent, joint and rigid vertex
    /// counts, accessory colours.
    pub template_info: wgpu::Buffer,
    /// The segmentation maps: an `R8Uint` array view, one layer per template.
    pub segmentation: wgpu::TextureView,
    /// All rigid keyframes of all templates: per vertex (position, 1), (normal, 0).
    pub rigid_frames: wgpu::Buffer,
    /// The impostor normal atlas (array view, one layer per keyframe): normals in RGB, alpha
    /// = coverage.
    pub normal_atlas: wgpu::TextureView,
    /// The impostor UV atlas (array view, one layer per keyframe): body UVs in RG, alpha =
    /// coverage.
    pub uv_atlas: wgpu::TextureView,
    /// The impostor view layout the atlases were baked with.
    pub layout: ViewLayout,
    /// Sizes and times of this upload.
    pub stats: UploadStats,
}

fn appearance_gpu(a: &AppearanceSet) -> AppearanceGpu {
    let c = |x: [f32; 3]| [x[0], x[1], x[2], 1.0];
    let (pattern, colour) = match a.pattern {
        PrintPattern::Plain => ([0.0; 4], [0.0; 4]),
        PrintPattern::Stripes { region, period, colour } => ([1.0, f32::from(region), period, 0.0], c(colour)),
        PrintPattern::Checks { region, period, colour } => ([2.0, f32::from(region), period, 0.0], c(colour)),
    };
    AppearanceGpu { colours: a.colours.map(c), pattern, pattern_colour: colour }
}

impl CrowdAssetsGpu {
    /// Uploads `templates` and bakes the impostors of the kits in `kits_in_use` (every kit when
    /// empty), as `bake` says (`stats.atlas_cache` says whether a cache served).
    pub fn new(
        ctx: &RenderContext,
        templates: &[TemplateAssets],
        accessories: &[Accessory],
        kits: &MotionKitTable,
        kits_in_use: &[u32],
        bake: &BakeOptions<'_>,
    ) -> Self {
        let device = &ctx.device;
        let BakeOptions { layout, cache, progress } = bake;
        let (layout, cache) = (layout.cloned(), *cache);
        let all: Vec<u32> = kits.kits().iter().map(|k| k.id).collect();
        let in_use = if kits_in_use.is_empty() { &all[..] } else { kits_in_use };
        let layout = layout
            .or_else(|| templates.iter().find_map(|t| t.impostor.first().map(|a| a.layout.clone())))
            .unwrap_or_default();
        let mut stats = UploadStats::default();
        let mut table = AnimationTable::default();

        // Appearances and template infos.
        let mut appearance_data = Vec::new();
        for t in templates {
            table.appearance_base.push(appearance_data.len() as u32);
            appearance_data.extend(t.template.appearances.iter().map(appearance_gpu));
        }
        let appearance_count = appearance_data.len() as u32;
        let appearances =
            buffer_init(device, "appearances", bytemuck::cast_slice(&appearance_data), wgpu::BufferUsages::STORAGE);

        // Meshes and rigid frames.
        let mut gpu_templates = Vec::new();
        let mut rigid_data: Vec<[f32; 4]> = Vec::new();
        for t in templates {
            let lods = t.template.lods.iter().map(|m| upload_mesh(device, m)).collect::<Vec<_>>();
            let rigid_lod = crate::crowd::assets::rigid_lod(&t.template);
            let rl = &t.template.lods[rigid_lod];
            let rigid_uvs = buffer_init(device, "rigid uvs", bytemuck::cast_slice(&rl.uvs), wgpu::BufferUsages::VERTEX);
            let rigid_indices =
                buffer_init(device, "rigid indices", bytemuck::cast_slice(&rl.indices), wgpu::BufferUsages::INDEX);
            table.rigid_base.push(rigid_keyframes(t, kits, in_use, &mut rigid_data, &mut stats));
            table.rigid_vertices.push(rl.positions.len() as u32);
            table.rigid_source.push(
                t.rigid
                    .iter()
                    .map(|r| t.skeletal.iter().position(|c| c.name == r.clip_name).map(|i| i as u32))
                    .collect(),
            );
            let (accessories, accessory_colours) = accessory_meshes(device, t, accessories);
            table.accessory_mounts.push(accessories.len() as u8);
            let (lo, hi) = t.template.lods[0].bounds();
            let height = (hi.y - lo.y).max(0.1);
            let half_h = 0.56 * height;
            let half_w = half_h * layout.cell_width.max(1) as f32 / layout.cell_height.max(1) as f32;
            gpu_templates.push(TemplateGpu {
                lods,
                rigid_uvs,
                rigid_indices,
                rigid_index_count: rl.indices.len() as u32,
                rigid_vertex_count: rl.positions.len() as u32,
                joints: t.template.skeleton.len() as u32,
                impostor_extent: [lo.y + 0.5 * height, half_w, half_h],
                accessories,
                accessory_colours,
            });
        }
        stats.rigid_bytes = (rigid_data.len() * 16) as u64;
        let rigid_frames =
            buffer_init(device, "rigid frames", bytemuck::cast_slice(&rigid_data), wgpu::BufferUsages::STORAGE);
        let infos = template_infos(&gpu_templates);
        let template_info =
            buffer_init(device, "template infos", bytemuck::cast_slice(&infos), wgpu::BufferUsages::STORAGE);
        let segmentation = upload_segmentation(ctx, templates);

        // Impostors: allocate layers animation by animation, then bake.
        let jobs = impostor_jobs(templates, kits, in_use, &mut table, &mut stats);
        let (aw, ah) = layout.atlas_size();
        stats.impostor_keyframes = jobs.len() as u32;
        stats.atlas_width = aw;
        stats.atlas_height = ah;
        stats.atlas_bytes = 2 * 4 * u64::from(aw) * u64::from(ah) * jobs.len().max(1) as u64;
        let started = Instant::now();
        let size = AtlasSize { width: aw.max(1), height: ah.max(1), layers: jobs.len().max(1) as u32 };
        let normal_tex = atlas_texture(device, "impostor normal atlas", size);
        let uv_tex = atlas_texture(device, "impostor uv atlas", size);
        let atlases = Atlases { normal: &normal_tex, uv: &uv_tex, size, progress: *progress };
        let bake = Bake { ctx, templates, gpu: &gpu_templates, layout: &layout, jobs: &jobs, atlases };
        stats.atlas_cache = match cache.filter(|_| !jobs.is_empty() && aw > 0 && ah > 0) {
            None => {
                bake_impostors(&bake);
                AtlasCacheUse::Off
            }
            Some(cache) => cached_bake(&bake, cache),
        };
        stats.bake_seconds = started.elapsed().as_secs_f64();
        let array_view = |t: &wgpu::Texture| {
            t.create_view(&wgpu::TextureViewDescriptor {
                dimension: Some(wgpu::TextureViewDimension::D2Array),
                ..Default::default()
            })
        };
        let (normal_atlas, uv_atlas) = (array_view(&normal_tex), array_view(&uv_tex));

        Self {
            templates: gpu_templates,
            table,
            appearances,
            appearance_count,
            template_info,
            segmentation,
            rigid_frames,
            normal_atlas,
            uv_atlas,
            layout,
            stats,
        }
    }
}

/// Appends the rigid keyframes of the animations the kits in use need to `rigid_data` (per
/// vertex: (position, 1), (normal, 0)); returns where each animation starts there, in vertices
/// (`None`: not in use).
fn rigid_keyframes(
    t: &TemplateAssets,
    kits: &MotionKitTable,
    in_use: &[u32],
    rigid_data: &mut Vec<[f32; 4]>,
    stats: &mut UploadStats,
) -> Vec<Option<u32>> {
    let mut bases = vec![None; t.rigid.len()];
    for &kit in in_use {
        let Some(k) = kits.get(kit) else { continue };
        let a = k.rigid as usize;
        if a >= t.rigid.len() || bases[a].is_some() {
            continue;
        }
        bases[a] = Some((rigid_data.len() / 2) as u32);
        for (p, n) in &t.rigid[a].frames {
            for (p, n) in p.iter().zip(n) {
                rigid_data.push([p.x, p.y, p.z, 1.0]);
                rigid_data.push([n.x, n.y, n.z, 0.0]);
            }
            stats.rigid_frames += 1;
        }
        stats.rigid_animations += 1;
    }
    bases
}

/// The shader's per-template record: impostor extent, joint and rigid vertex counts, accessory
/// colours.
fn template_infos(gpu_templates: &[TemplateGpu]) -> Vec<TemplateInfoGpu> {
    gpu_templates
        .iter()
        .map(|t| {
            let mut accessory_colours = [[0.0; 4]; MAX_MOUNTS];
            for (slot, c) in accessory_colours.iter_mut().zip(&t.accessory_colours) {
                *slot = [c[0], c[1], c[2], 1.0];
            }
            TemplateInfoGpu {
                impostor: [t.impostor_extent[0], t.impostor_extent[1], t.impostor_extent[2], 0.0],
                counts: [t.joints, t.rigid_vertex_count, 0, 0],
                accessory_colours,
            }
        })
        .collect()
}

/// The impostor bake's jobs (template, animation, keyframe index in the skeletal clip) of the
/// animations the kits in use need; records each template's first layer per animation in
/// `table`.
fn impostor_jobs(
    templates: &[TemplateAssets],
    kits: &MotionKitTable,
    in_use: &[u32],
    table: &mut AnimationTable,
    stats: &mut UploadStats,
) -> Vec<(usize, usize, u32)> {
    let mut jobs = Vec::new(); // (template, animation, keyframe index in the skeletal clip)
    for (ti, t) in templates.iter().enumerate() {
        let mut bases = vec![None; t.impostor.len()];
        for &kit in in_use {
            let Some(k) = kits.get(kit) else { continue };
            let a = k.impostor as usize;
            if a >= t.impostor.len() || bases[a].is_some() {
                continue;
            }
            bases[a] = Some(jobs.len() as u32);
            jobs.extend(t.impostor[a].keyframes.iter().map(|&kf| (ti, a, kf)));
            stats.impostor_animations += 1;
        }
        table.impostor_base.push(bases);
    }
    jobs
}

/// The accessory meshes of a template's mounts (at most [`MAX_MOUNTS`]; a mount naming an
/// unknown accessory gets an empty mesh, so mount indices stay those of the template).
fn accessory_meshes(device: &wgpu::Device, t: &TemplateAssets, library: &[Accessory]) -> (Vec<MeshGpu>, Vec<[f32; 3]>) {
    let bind = t.template.skeleton.bind_world();
    let (mut meshes, mut colours) = (Vec::new(), Vec::new());
    for (k, mount) in t.template.accessories.iter().take(MAX_MOUNTS).enumerate() {
        let Some(a) = library.iter().find(|a| a.name == mount.accessory) else {
            meshes.push(upload_mesh(device, &crate::crowd::assets::BodyMesh::default()));
            colours.push([0.5; 3]);
            continue;
        };
        let model = mount.model_matrix(&bind);
        let normal_matrix = model.inverse().transpose();
        let (p, n, i) = &a.mesh;
        let count = p.len();
        let mesh = crate::crowd::assets::BodyMesh {
            positions: p.iter().map(|&v| model.transform_point3(v)).collect(),
            normals: n.iter().map(|&v| normal_matrix.transform_vector3(v).normalize_or(Vec3::Y)).collect(),
            uvs: vec![glam::Vec2::new(-1.0 - k as f32, 0.0); count],
            joints: vec![[mount.joint; 4]; count],
            weights: vec![[1.0, 0.0, 0.0, 0.0]; count],
            regions: vec![0; count],
            indices: i.clone(),
        };
        meshes.push(upload_mesh(device, &mesh));
        colours.push(a.colour);
    }
    (meshes, colours)
}

fn upload_mesh(device: &wgpu::Device, m: &crate::crowd::assets::BodyMesh) -> MeshGpu {
    let verts: Vec<MeshVertex> = (0..m.positions.len())
        .map(|i| MeshVertex {
            position: m.positions[i].to_array(),
            normal: m.normals[i].to_array(),
            uv: m.uvs[i].to_array(),
            joints: m.joints[i],
            weights: m.weights[i],
        })
        .collect();
    let storage: Vec<[f32; 16]> = (0..m.positions.len())
        .map(|i| {
            let (p, n, j, w) = (m.positions[i], m.normals[i], m.joints[i], m.weights[i]);
            let j = j.map(|x| f32::from_bits(u32::from(x)));
            [p.x, p.y, p.z, 1.0, n.x, n.y, n.z, 0.0, j[0], j[1], j[2], j[3], w[0], w[1], w[2], w[3]]
        })
        .collect();
    MeshGpu {
        vertices: buffer_init(device, "mesh vertices", bytemuck::cast_slice(&verts), wgpu::BufferUsages::VERTEX),
        indices: buffer_init(device, "mesh indices", bytemuck::cast_slice(&m.indices), wgpu::BufferUsages::INDEX),
        index_count: m.indices.len() as u32,
        vertex_count: m.positions.len() as u32,
        uvs: buffer_init(device, "mesh uvs", bytemuck::cast_slice(&m.uvs), wgpu::BufferUsages::VERTEX),
        storage: buffer_init(device, "mesh storage", bytemuck::cast_slice(&storage), wgpu::BufferUsages::STORAGE),
    }
}

fn upload_segmentation(ctx: &RenderContext, templates: &[TemplateAssets]) -> wgpu::TextureView {
    let (w, h) = templates.first().map_or((1, 1), |t| (t.template.segmentation.width, t.template.segmentation.height));
    let layers = templates.len().max(1) as u32;
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("segmentation"),
        size: wgpu::Extent3d { width: w.max(1), height: h.max(1), depth_or_array_layers: layers },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::R8Uint,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (i, t) in templates.iter().enumerate() {
        let s = &t.template.segmentation;
        // Templates share the map size (the body generator's); another size is resampled nearest.
        let labels: Vec<u8> = (0..w * h)
            .map(|k| {
                let (x, y) = (k % w, k / w);
                let sx = (x * s.width.max(1) / w.max(1)).min(s.width.saturating_sub(1));
                let sy = (y * s.height.max(1) / h.max(1)).min(s.height.saturating_sub(1));
                s.labels.get((sy * s.width + sx) as usize).copied().unwrap_or(0)
            })
            .collect();
        ctx.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: 0,
                origin: wgpu::Origin3d { x: 0, y: 0, z: i as u32 },
                aspect: wgpu::TextureAspect::All,
            },
            &labels,
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(w), rows_per_image: Some(h) },
            wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
        );
    }
    texture.create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    })
}
