//! The measurements: one renderer per skinning path, every configuration rendered after a
//! warm-up frame, its times taken over the timed frames and its image compared with the
//! all-deformable reference.

use super::rows::{Displayable, RenderReport, RenderReportOptions, RenderRow, ShadowRow, SkinningRow};
use super::statistic::Statistic;
use crate::crowd::assets::Assets;
use crate::crowd::assets::{Action, ArmAction, SubAction};
use crate::crowd::frame::LodConfig;
use crate::render::context::RenderError;
use crate::render::headless::{Headless, PreparedScene};
use crate::render::humans::BakeOptions;
use crate::render::metrics::{iou, mask_not, psnr};
use crate::render::renderer::{FrameSettings, FrameStats, PassTimes, Skinning};
use crate::render::scene::{CameraDesc, CrowdDesc, GroundDesc, SceneDesc, ShadowDesc};
use crate::render::statics::Material;

/// Saves a measured frame under `dir` as `{humans}_{mode}.png` (mode letters and digits only).
fn save_image(
    dir: Option<&std::path::Path>,
    humans: u32,
    mode: &str,
    img: &image::RgbaImage,
) -> Result<(), RenderError> {
    let Some(dir) = dir else { return Ok(()) };
    let name: String = mode.chars().map(|c| if c.is_ascii_alphanumeric() || c == '.' { c } else { '_' }).collect();
    let path = dir.join(format!("{humans}_{name}.png"));
    std::fs::create_dir_all(dir)
        .and_then(|()| img.save(&path).map_err(std::io::Error::other))
        .map_err(|e| RenderError::Scene(format!("{}: cannot write the frame: {e}", path.display())))
}

/// The measuring scene: a crowd of `n` walkers at 0.5 per m² on asphalt, seen from 3 m.
fn crowd_scene(n: u32) -> SceneDesc {
    let area = n as f32 / 0.5;
    let width = (area / 4.0).sqrt().clamp(8.0, 100.0);
    let depth = area / width;
    SceneDesc {
        camera: CameraDesc { eye: [0.0, 3.0, 5.0], target: [0.0, 0.0, -40.0], fov_y_deg: 55.0 },
        time: 1.0,
        lighting: Default::default(),
        shadows: ShadowDesc::default(),
        lod: LodConfig::default(),
        lod_debug: false,
        grounds: vec![GroundDesc {
            min: [-0.5 * width - 10.0, -depth - 10.0],
            max: [0.5 * width + 10.0, 10.0],
            material: Material::Asphalt,
            colour: [0.32, 0.32, 0.34],
        }],
        objects: vec![],
        crowds: vec![CrowdDesc {
            count: n,
            min: [-0.5 * width, -depth],
            max: [0.5 * width, 0.0],
            seed: 7,
            action: Action::Walk,
            speed: None,
            heading: None,
            accessories: 0.0,
        }],
        humans: vec![],
    }
}

fn scaled(s: f32) -> LodConfig {
    let d = LodConfig::default();
    LodConfig { deformable: d.deformable.iter().map(|x| x * s).collect(), rigid: d.rigid * s, ..d }
}

fn modes(sweep: &[f32]) -> Vec<(String, Option<f32>, LodConfig)> {
    let inf = f32::INFINITY;
    let mut m = vec![
        (
            "deformable".to_string(),
            None,
            LodConfig { deformable: vec![inf], rigid: inf, impostor: inf, ..LodConfig::default() },
        ),
        (
            "rigid".to_string(),
            None,
            LodConfig { deformable: vec![], rigid: inf, impostor: inf, ..LodConfig::default() },
        ),
        (
            "impostor".to_string(),
            None,
            LodConfig { deformable: vec![], rigid: 0.0, impostor: inf, ..LodConfig::default() },
        ),
    ];
    for &s in sweep {
        m.push((format!("mix ×{s}"), Some(s), LodConfig { impostor: inf, ..scaled(s) }));
    }
    m
}

struct Measured {
    stats: FrameStats,
    /// Per pass, over the frames that timed it (`None`: no frame did).
    gpu: PassTimes,
    /// All recorded passes, over the frames with GPU times.
    gpu_ms: Option<f64>,
    cpu: [f64; 3],
    image: image::RgbaImage,
}

/// One warm-up frame (hysteresis settles, shaders and buffers are ready), `frames` timed
/// ones, then the read-back image.
fn measure(
    h: &mut Headless,
    assets: &Assets,
    scene: &PreparedScene,
    settings: &FrameSettings,
    frames: u32,
) -> Result<Measured, RenderError> {
    h.renderer.reset_lod();
    h.frame(assets, scene, settings)?;
    let (mut gpu, mut sel, mut ani, mut rec) = (vec![], vec![], vec![], vec![]);
    let (mut shadow, mut main, mut skin) = (vec![], vec![], vec![]);
    let mut last = None;
    for _ in 0..frames.max(1) {
        let s = h.frame(assets, scene, settings)?;
        // A frame without GPU times (no timestamps) or a pass not recorded adds nothing: a
        // missing timing is left out, never counted as 0 ms.
        if let Some(g) = s.gpu {
            let passes = [g.skinning, g.shadow, g.main];
            if passes.iter().any(Option::is_some) {
                gpu.push(passes.iter().flatten().sum());
            }
            shadow.extend(g.shadow);
            main.extend(g.main);
            skin.extend(g.skinning);
        }
        sel.push(s.cpu_select * 1e3);
        ani.push(s.cpu_animate * 1e3);
        rec.push(s.cpu_record * 1e3);
        last = Some(s);
    }
    let image = h.target.read(&h.ctx)?;
    let gpu_times = PassTimes {
        skinning: Statistic::central(&skin),
        shadow: Statistic::central(&shadow),
        main: Statistic::central(&main),
    };
    let cpu = |v: &[f64]| Statistic::central(v).unwrap_or_default();
    let Some(stats) = last else {
        return Err(RenderError::Scene("no frame was measured".into()));
    };
    Ok(Measured {
        stats,
        gpu: gpu_times,
        gpu_ms: Statistic::central(&gpu),
        cpu: [cpu(&sel), cpu(&ani), cpu(&rec)],
        image,
    })
}

/// Silhouette mask of the humans alone (no ground, no shadows, black background).
fn silhouette(
    h: &mut Headless,
    assets: &Assets,
    scene: &PreparedScene,
    settings: &FrameSettings,
) -> Result<Vec<bool>, RenderError> {
    let mut s = settings.clone();
    s.statics = false;
    s.shadows.enabled = false;
    s.clear = [0.0; 3];
    s.gpu_timing = false;
    h.renderer.reset_lod();
    let (img, _) = h.shot(assets, scene, &s)?;
    Ok(mask_not(&img, [0, 0, 0], 0))
}

/// Runs every measurement. `progress` is told what is being measured.
pub fn run_render_report(
    assets: &Assets,
    opts: &RenderReportOptions,
    mut progress: impl FnMut(&str),
) -> Result<RenderReport, RenderError> {
    let walk = assets.kits.lookup(Action::Walk, SubAction::None, ArmAction::None, ArmAction::None).to_vec();
    progress("uploading the templates and baking the impostors");
    let mut h = Headless::new(assets, &walk, &BakeOptions::default(), opts.skinning, (opts.width, opts.height))?;
    let upload = h.renderer.assets.stats.clone();
    let rows = measure_rows(&mut h, assets, opts, &mut progress)?;
    let shadows = measure_shadows(&mut h, assets, opts, &mut progress)?;
    let skinning = measure_skinning(&mut h, assets, &walk, opts, &mut progress)?;
    let displayable = displayable(&rows);
    Ok(RenderReport {
        adapter: h.ctx.adapter_summary(),
        width: opts.width,
        height: opts.height,
        frames: opts.frames.max(1),
        statistic: Statistic::for_frames(opts.frames.max(1) as usize),
        rows,
        shadows,
        displayable,
        atlas: (upload.atlas_width, upload.atlas_height),
        impostor_keyframes: upload.impostor_keyframes,
        atlas_mb: upload.atlas_bytes as f64 / 1e6,
        bake_seconds: upload.bake_seconds,
        timestamps: h.ctx.timestamps,
        skinning,
    })
}

/// Per crowd size, every mode: the all-deformable reference first, then the others against it.
fn measure_rows(
    h: &mut Headless,
    assets: &Assets,
    opts: &RenderReportOptions,
    progress: &mut impl FnMut(&str),
) -> Result<Vec<RenderRow>, RenderError> {
    let mut rows = Vec::new();
    for &n in &opts.counts {
        let desc = crowd_scene(n);
        let scene = PreparedScene::new(&desc, assets, None).map_err(|e| RenderError::Scene(e.to_string()))?;
        let mut reference: Option<(image::RgbaImage, Vec<bool>)> = None;
        for (mode, scale, lod) in modes(&opts.sweep) {
            progress(&format!("{n} humans, {mode}"));
            let mut settings = scene.settings.clone();
            settings.lod = lod;
            settings.gpu_timing = true;
            let m = measure(h, assets, &scene, &settings, opts.frames)?;
            save_image(opts.images.as_deref(), n, &mode, &m.image)?;
            let mask = silhouette(h, assets, &scene, &settings)?;
            let (p, i) = match &reference {
                None => {
                    reference = Some((m.image.clone(), mask));
                    (f64::INFINITY, 1.0)
                }
                Some((img, rmask)) => (psnr(img, &m.image), iou(rmask, &mask)),
            };
            rows.push(RenderRow {
                humans: n,
                mode,
                scale,
                per_level: m.stats.per_level,
                draw_calls: m.stats.draw_calls + m.stats.shadow_draw_calls,
                gpu_ms: m.gpu_ms,
                gpu_shadow_ms: m.gpu.shadow,
                gpu_main_ms: m.gpu.main,
                gpu_skinning_ms: m.gpu.skinning,
                cpu_select_ms: m.cpu[0],
                cpu_animate_ms: m.cpu[1],
                cpu_record_ms: m.cpu[2],
                psnr_db: p,
                silhouette_iou: i,
            });
        }
    }
    Ok(rows)
}

/// Shadow quality: the LOD mix at the default distances; reference = largest × most samples.
fn measure_shadows(
    h: &mut Headless,
    assets: &Assets,
    opts: &RenderReportOptions,
    progress: &mut impl FnMut(&str),
) -> Result<Vec<ShadowRow>, RenderError> {
    let desc = crowd_scene(opts.shadow_humans);
    let scene = PreparedScene::new(&desc, assets, None).map_err(|e| RenderError::Scene(e.to_string()))?;
    let max_size = opts.shadow_sizes.iter().copied().max().unwrap_or(2048);
    let max_samples = opts.shadow_samples.iter().copied().max().unwrap_or(16);
    let mut configs: Vec<(u32, u32)> =
        opts.shadow_sizes.iter().flat_map(|&s| opts.shadow_samples.iter().map(move |&k| (s, k))).collect();
    configs.sort_by_key(|&(s, k)| std::cmp::Reverse((s == max_size && k == max_samples, s, k)));
    let mut shadows = Vec::new();
    let mut reference: Option<image::RgbaImage> = None;
    for (size, samples) in configs {
        progress(&format!("shadows {size}² × {samples} samples"));
        let mut settings = scene.settings.clone();
        settings.gpu_timing = true;
        settings.shadows = ShadowDesc { enabled: true, size, samples, radius: 1.5 };
        let m = measure(h, assets, &scene, &settings, opts.frames)?;
        let p = match &reference {
            None => {
                reference = Some(m.image.clone());
                f64::INFINITY
            }
            Some(r) => psnr(r, &m.image),
        };
        shadows.push(ShadowRow { size, samples, gpu_shadow_ms: m.gpu.shadow, gpu_main_ms: m.gpu.main, psnr_db: p });
    }
    shadows.sort_by_key(|r| (r.size, r.samples));
    Ok(shadows)
}

/// Skinning: the same frames with the other skinning path (a second renderer).
fn measure_skinning(
    h: &mut Headless,
    assets: &Assets,
    walk: &[u32],
    opts: &RenderReportOptions,
    progress: &mut impl FnMut(&str),
) -> Result<Vec<SkinningRow>, RenderError> {
    let other = match opts.skinning {
        Skinning::VertexShader => Skinning::ComputePrepass,
        Skinning::ComputePrepass => Skinning::VertexShader,
    };
    progress("skinning: the other path");
    let mut h2 = Headless::new(assets, walk, &BakeOptions::default(), other, (opts.width, opts.height))?;
    let mut skinning = Vec::new();
    let largest = opts.counts.iter().copied().max().unwrap_or(0);
    let small = opts.counts.iter().copied().filter(|&c| c < largest).max().unwrap_or(largest);
    for (n, mode, scale) in
        [(small, "deformable", None), (largest, "mix ×1", Some(1.0f32)), (largest, "mix ×2", Some(2.0))]
    {
        let scene = PreparedScene::new(&crowd_scene(n), assets, None).map_err(|e| RenderError::Scene(e.to_string()))?;
        let lod =
            modes(&opts.sweep).into_iter().find(|m| m.0 == mode).map_or_else(|| scaled(scale.unwrap_or(1.0)), |m| m.2);
        let mut settings = scene.settings.clone();
        settings.lod = lod;
        settings.gpu_timing = true;
        progress(&format!("skinning: {n} humans, {mode}"));
        let a = measure(h, assets, &scene, &settings, opts.frames)?;
        let b = measure(&mut h2, assets, &scene, &settings, opts.frames)?;
        let (vs, cs) = if opts.skinning == Skinning::VertexShader { (&a, &b) } else { (&b, &a) };
        skinning.push(SkinningRow {
            humans: n,
            mode: mode.to_string(),
            deformable: a.stats.per_level[..4].iter().sum(),
            vertex_shader_ms: vs.gpu_ms,
            compute_ms: cs.gpu_ms,
            compute_pass_ms: cs.gpu.skinning,
        });
    }
    Ok(skinning)
}

/// The book's Table 7.1 column per representation, from the all-X rows.
fn displayable(rows: &[RenderRow]) -> Vec<Displayable> {
    ["deformable", "rigid", "impostor"]
        .iter()
        .filter_map(|&rep| {
            // Only rows with GPU times; a slope needs two different crowd sizes.
            let pts: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| r.mode == rep)
                .filter_map(|r| Some((f64::from(r.per_level.iter().sum::<u32>()), r.gpu_ms?)))
                .collect();
            if !rows.iter().any(|r| r.mode == rep) {
                return None;
            }
            let line = match (pts.first(), pts.last()) {
                (Some(lo), Some(hi)) if hi.0 > lo.0 => {
                    let slope = (hi.1 - lo.1) / (hi.0 - lo.0);
                    Some((slope, (lo.1 - slope * lo.0).max(0.0)))
                }
                _ => None,
            };
            let budget = 1000.0 / 30.0;
            let fits = line
                .filter(|&(slope, _)| slope > 0.0)
                .map(|(slope, fixed)| (((budget - fixed) / slope).max(0.0), budget / slope));
            Some(Displayable {
                representation: rep.to_string(),
                ms_per_human: line.map(|l| l.0),
                fixed_ms: line.map(|l| l.1),
                max_at_30hz: fits.map(|x| x.0),
                max_at_30hz_marginal: fits.map(|x| x.1),
                frequency_hz: None,
                mb_per_s: None,
                location: None,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_measuring_crowd_keeps_its_density() {
        for n in [200, 2_000, 20_000] {
            let s = crowd_scene(n);
            let c = &s.crowds[0];
            let area = (c.max[0] - c.min[0]) * (c.max[1] - c.min[1]);
            assert!((f64::from(n) / f64::from(area) - 0.5).abs() < 1e-3, "{n}: {area} m²");
        }
        assert_eq!(modes(&[1.0]).len(), 4);
    }
}
