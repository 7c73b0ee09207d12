//! `crowdpatch report render`: what rendering accuracy costs in time, measured on this
//! machine's GPU. For 200, 2,000 and 20,000 humans: all deformable (the reference), all rigid,
//! all impostor, and the LOD mix over a sweep of LOD distances — GPU time per frame (timestamp
//! queries), CPU time per stage, PSNR and silhouette IoU against the all-deformable render of
//! the same frame; then shadow-map size × PCF samples against shadow error and time; and the
//! book's Table 7.1 column "max displayable at 30 Hz" per representation, from the measured
//! cost per human.

use serde::{Deserialize, Serialize};

use super::context::RenderError;
use super::headless::{Headless, PreparedScene};
use super::metrics::{iou, mask_not, psnr};
use super::renderer::{FrameSettings, FrameStats, PassTimes, Skinning};
use super::scene::{CameraDesc, CrowdDesc, GroundDesc, SceneDesc, ShadowDesc};
use super::statics::Material;
use crate::crowd::asset_db::Assets;
use crate::crowd::lod::{LEVELS, LodConfig};
use crate::crowd::motion_kit::{Action, ArmAction, SubAction};
use crate::report::{Panel, Series, markdown_table};
use crate::stats::quantile;

/// What to measure.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderReportOptions {
    pub width: u32,
    pub height: u32,
    pub counts: Vec<u32>,
    /// Timed frames per configuration (after one warm-up frame).
    pub frames: u32,
    /// Multipliers of the default LOD distances for the mix sweep.
    pub sweep: Vec<f32>,
    pub shadow_sizes: Vec<u32>,
    pub shadow_samples: Vec<u32>,
    /// Humans in the shadow-quality scene.
    pub shadow_humans: u32,
    pub skinning: Skinning,
    /// Where to save every measured frame as PNG (`None`: not saved).
    pub images: Option<std::path::PathBuf>,
}

impl Default for RenderReportOptions {
    fn default() -> Self {
        Self {
            width: 640,
            height: 360,
            counts: vec![200, 2_000, 20_000],
            frames: 2,
            sweep: vec![0.25, 0.5, 1.0, 2.0, 4.0],
            shadow_sizes: vec![512, 1024, 2048, 4096],
            shadow_samples: vec![1, 4, 8, 16],
            shadow_humans: 2_000,
            skinning: Skinning::VertexShader,
            images: None,
        }
    }
}

/// Fewest timed frames whose median the reports give; with fewer, their mean.
pub const MEDIAN_MIN_FRAMES: usize = 5;

/// Which central value of timed frames a report gives: the median of at least
/// [`MEDIAN_MIN_FRAMES`], else the mean (the "median" of two frames would be the slower one).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Statistic {
    Median,
    Mean,
}

impl Statistic {
    /// The statistic for `n` timed frames.
    #[must_use]
    pub fn for_frames(n: usize) -> Self {
        if n >= MEDIAN_MIN_FRAMES { Self::Median } else { Self::Mean }
    }

    /// The central value of `values` (the statistic for their number); `None` for none:
    /// what was not measured is never 0.
    #[must_use]
    pub fn central(values: &[f64]) -> Option<f64> {
        if values.is_empty() {
            return None;
        }
        Some(match Self::for_frames(values.len()) {
            Self::Median => {
                let mut v = values.to_vec();
                quantile(&mut v, 0.5)
            }
            Self::Mean => values.iter().sum::<f64>() / values.len() as f64,
        })
    }

    /// "median of 20 timed frames", or "mean of 2 timed frames (a median needs at least 5)".
    #[must_use]
    pub fn describe(n: usize) -> String {
        match Self::for_frames(n) {
            Self::Median => format!("median of {n} timed frames"),
            Self::Mean => format!(
                "**mean** of {n} timed frame{} (fewer than {MEDIAN_MIN_FRAMES}: no median is given; ask for more with --frames)",
                if n == 1 { "" } else { "s" }
            ),
        }
    }
}

/// A measured number, or "—" for one that was not measured.
fn opt(x: Option<f64>, digits: usize) -> String {
    crate::stats::measured(x, digits)
}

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

/// One measured configuration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RenderRow {
    pub humans: u32,
    /// `deformable`, `rigid`, `impostor` or `mix ×s`.
    pub mode: String,
    /// LOD distance multiplier of a mix (`None` for the single-representation modes).
    pub scale: Option<f32>,
    pub per_level: [u32; LEVELS],
    pub draw_calls: u32,
    /// GPU milliseconds per frame (all passes recorded), and per pass: the report's
    /// [`Statistic`] over the frames that measured them; `None` (null): not measured (no
    /// timestamps, or the pass was not recorded).
    pub gpu_ms: Option<f64>,
    pub gpu_shadow_ms: Option<f64>,
    pub gpu_main_ms: Option<f64>,
    pub gpu_skinning_ms: Option<f64>,
    /// CPU milliseconds (the same statistic): LOD selection, animation, upload + recording.
    pub cpu_select_ms: f64,
    pub cpu_animate_ms: f64,
    pub cpu_record_ms: f64,
    /// Against the all-deformable render of the same frame.
    pub psnr_db: f64,
    pub silhouette_iou: f64,
}

/// One shadow-quality configuration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShadowRow {
    pub size: u32,
    pub samples: u32,
    pub gpu_shadow_ms: Option<f64>,
    pub gpu_main_ms: Option<f64>,
    /// Against the largest map with the most samples (∞ for that one).
    pub psnr_db: f64,
}

/// The book's Table 7.1 "max displayable at 30 Hz", measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Displayable {
    pub representation: String,
    /// GPU milliseconds per human (slope between the smallest and largest count); `None`
    /// without GPU times or with one crowd size only.
    pub ms_per_human: Option<f64>,
    /// Fixed cost per frame (intercept), ms.
    pub fixed_ms: Option<f64>,
    /// Humans that fit 33.3 ms; `None` when the slope is not positive (not measurable).
    pub max_at_30hz: Option<f64>,
    /// The same without the fixed cost: 33.3 ms over the cost per human.
    pub max_at_30hz_marginal: Option<f64>,
    /// The book's other Table 7.1 columns, from the asset database's report (when attached).
    pub frequency_hz: Option<f64>,
    pub mb_per_s: Option<f64>,
    pub location: Option<String>,
}

/// Fills the other Table 7.1 columns (animation frequency, storage per second of animation,
/// memory location) from the asset database's measured storage.
pub fn attach_storage(report: &mut RenderReport, storage: &[crate::crowd::asset_db::RepresentationStorage]) {
    for d in &mut report.displayable {
        if let Some(s) = storage.iter().find(|s| s.representation.starts_with(d.representation.as_str())) {
            d.frequency_hz = Some(s.frequency_hz);
            d.mb_per_s = Some(s.memory_mb_per_s);
            d.location = Some(s.location.clone());
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RenderReport {
    pub adapter: String,
    pub width: u32,
    pub height: u32,
    /// Timed frames per configuration, and the statistic their times are given as.
    pub frames: u32,
    pub statistic: Statistic,
    pub rows: Vec<RenderRow>,
    pub shadows: Vec<ShadowRow>,
    pub displayable: Vec<Displayable>,
    pub atlas: (u32, u32),
    pub impostor_keyframes: u32,
    pub atlas_mb: f64,
    pub bake_seconds: f64,
    pub timestamps: bool,
    pub skinning: Vec<SkinningRow>,
}

/// Vertex-shader skinning against the compute pre-pass, same frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SkinningRow {
    pub humans: u32,
    pub mode: String,
    pub deformable: u32,
    pub vertex_shader_ms: Option<f64>,
    /// Compute pass + shadow + main.
    pub compute_ms: Option<f64>,
    pub compute_pass_ms: Option<f64>,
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
    let mut h = Headless::new(assets, &walk, None, opts.skinning, (opts.width, opts.height))?;
    let upload = h.renderer.assets.stats.clone();
    let mut rows = Vec::new();
    for &n in &opts.counts {
        let desc = crowd_scene(n);
        let scene = PreparedScene::new(&desc, assets, None);
        let mut reference: Option<(image::RgbaImage, Vec<bool>)> = None;
        for (mode, scale, lod) in modes(&opts.sweep) {
            progress(&format!("{n} humans, {mode}"));
            let mut settings = scene.settings.clone();
            settings.lod = lod;
            settings.gpu_timing = true;
            let m = measure(&mut h, assets, &scene, &settings, opts.frames)?;
            save_image(opts.images.as_deref(), n, &mode, &m.image)?;
            let mask = silhouette(&mut h, assets, &scene, &settings)?;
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

    // Shadow quality: the LOD mix at the default distances; reference = largest × most samples.
    let desc = crowd_scene(opts.shadow_humans);
    let scene = PreparedScene::new(&desc, assets, None);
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
        let m = measure(&mut h, assets, &scene, &settings, opts.frames)?;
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

    // Skinning: the same frames with the other skinning path.
    let other = match opts.skinning {
        Skinning::VertexShader => Skinning::ComputePrepass,
        Skinning::ComputePrepass => Skinning::VertexShader,
    };
    progress("skinning: the other path");
    let mut h2 = Headless::new(assets, &walk, None, other, (opts.width, opts.height))?;
    let mut skinning = Vec::new();
    let largest = opts.counts.iter().copied().max().unwrap_or(0);
    let small = opts.counts.iter().copied().filter(|&c| c < largest).max().unwrap_or(largest);
    for (n, mode, scale) in
        [(small, "deformable", None), (largest, "mix ×1", Some(1.0f32)), (largest, "mix ×2", Some(2.0))]
    {
        let scene = PreparedScene::new(&crowd_scene(n), assets, None);
        let lod =
            modes(&opts.sweep).into_iter().find(|m| m.0 == mode).map_or_else(|| scaled(scale.unwrap_or(1.0)), |m| m.2);
        let mut settings = scene.settings.clone();
        settings.lod = lod;
        settings.gpu_timing = true;
        progress(&format!("skinning: {n} humans, {mode}"));
        let a = measure(&mut h, assets, &scene, &settings, opts.frames)?;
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

    let displayable = ["deformable", "rigid", "impostor"]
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
        .collect();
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

fn f(x: f64, digits: usize) -> String {
    if x.is_infinite() { "ref".into() } else { format!("{x:.digits$}") }
}

/// The report as markdown.
#[must_use]
pub fn render_markdown(r: &RenderReport) -> String {
    let mut s = format!(
        "# Rendering: accuracy against time\n\nMeasured by `crowdpatch report render` on **{}** at {} × {} \
         (GPU times from timestamp queries: {}). Every time is the {} per configuration, after one \
         warm-up frame; \"—\" is a time not measured (a pass not recorded, or no GPU timestamps). PSNR and \
         silhouette IoU are against the all-deformable render (finest mesh LOD for everyone) of the same frame; \
         \"mix ×s\" multiplies the default LOD distances (deformable 6/10/15/20 m, rigid 40 m) by s, \
         impostors beyond.\n\n",
        r.adapter,
        r.width,
        r.height,
        if r.timestamps { "yes" } else { "no — the adapter has none; GPU columns are \"—\"" },
        Statistic::describe(r.frames as usize)
    );
    s.push_str(&markdown_table(
        &[
            "humans",
            "mode",
            "deformable",
            "rigid",
            "impostor",
            "draws",
            "GPU ms",
            "speed-up",
            "shadow ms",
            "main ms",
            "CPU select ms",
            "CPU animate ms",
            "CPU record ms",
            "PSNR dB",
            "silhouette IoU",
        ],
        2,
        r.rows.iter().map(|row| {
            let base = r.rows.iter().find(|b| b.humans == row.humans && b.mode == "deformable").and_then(|b| b.gpu_ms);
            let l = row.per_level;
            vec![
                row.humans.to_string(),
                row.mode.clone(),
                (l[0] + l[1] + l[2] + l[3]).to_string(),
                l[4].to_string(),
                l[5].to_string(),
                row.draw_calls.to_string(),
                opt(row.gpu_ms, 1),
                match (base, row.gpu_ms) {
                    (Some(b), Some(g)) if g > 0.0 => format!("{:.1}×", b / g),
                    _ => "—".into(),
                },
                opt(row.gpu_shadow_ms, 1),
                opt(row.gpu_main_ms, 1),
                f(row.cpu_select_ms, 2),
                f(row.cpu_animate_ms, 2),
                f(row.cpu_record_ms, 2),
                f(row.psnr_db, 1),
                f(row.silhouette_iou, 3),
            ]
        }),
    ));
    s.push_str("\n## The book's Table 7.1, \"max displayable at 30 Hz\", measured\n\nGPU cost per human from the all-X rows (slope between the smallest and the largest crowd), the fixed cost per frame, and the crowd that fits 33.3 ms — with the fixed cost (ground, shadow map clear and fill at this resolution) and without it, the book's sense of the column. The last three columns are the book's others, measured on the asset database (`report assets`).\n\n");
    s.push_str(&markdown_table(
        &[
            "representation",
            "ms per human",
            "fixed ms",
            "max at 30 Hz",
            "max at 30 Hz without the fixed cost",
            "animation Hz",
            "animation MB/s",
            "memory",
        ],
        1,
        r.displayable.iter().map(|d| {
            vec![
                d.representation.clone(),
                opt(d.ms_per_human, 5),
                opt(d.fixed_ms, 1),
                opt(d.max_at_30hz, 0),
                opt(d.max_at_30hz_marginal, 0),
                opt(d.frequency_hz, 0),
                opt(d.mb_per_s, 3),
                d.location.clone().unwrap_or_else(|| "—".into()),
            ]
        }),
    ));
    let most = |v: Option<u32>| v.map_or_else(|| "—".to_string(), |x| x.to_string());
    s.push_str(&format!(
        "\n## Shadow quality\n\nThe LOD mix at the default distances; PSNR against the {}² map with {} samples.\n\n",
        most(r.shadows.iter().map(|x| x.size).max()),
        most(r.shadows.iter().map(|x| x.samples).max())
    ));
    s.push_str(&markdown_table(
        &["shadow map", "PCF samples", "shadow pass ms", "main pass ms", "PSNR dB"],
        0,
        r.shadows.iter().map(|x| {
            vec![
                format!("{}²", x.size),
                x.samples.to_string(),
                opt(x.gpu_shadow_ms, 1),
                opt(x.gpu_main_ms, 1),
                f(x.psnr_db, 1),
            ]
        }),
    ));
    s.push_str("\n## Skinning: vertex shader or compute pre-pass\n\nThe same frame with deformable meshes skinned in the vertex shader of every pass (shadow and main) or once in a compute pass whose output both passes draw.\n\n");
    s.push_str(&markdown_table(
        &[
            "humans",
            "mode",
            "deformable",
            "vertex shader GPU ms",
            "compute pre-pass GPU ms",
            "of which compute pass ms",
        ],
        2,
        r.skinning.iter().map(|x| {
            vec![
                x.humans.to_string(),
                x.mode.clone(),
                x.deformable.to_string(),
                opt(x.vertex_shader_ms, 1),
                opt(x.compute_ms, 1),
                opt(x.compute_pass_ms, 1),
            ]
        }),
    ));
    s.push_str(&format!(
        "\n## Impostor atlases\n\n{} keyframes baked (the plain walks in use), each a {} × {} normal map and a {} × {} UV map (RGBA8): {:.1} MB on the GPU, baked in {:.2} s.\n",
        r.impostor_keyframes, r.atlas.0, r.atlas.1, r.atlas.0, r.atlas.1, r.atlas_mb, r.bake_seconds
    ));
    s
}

/// The plots: speed-up over all-deformable against crowd size per mode; PSNR against GPU time for the sweep; shadow
/// error against shadow time.
#[must_use]
pub fn render_panels(r: &RenderReport) -> Vec<Panel> {
    // Speed-up over all-deformable (a linear axis of GPU ms would show only the reference).
    // Rows without GPU times are left out of the plots (no point at 0).
    let reference = |n: u32| r.rows.iter().find(|x| x.humans == n && x.mode == "deformable").and_then(|x| x.gpu_ms);
    let mut by_mode: Vec<Series> = Vec::new();
    for mode in ["rigid", "impostor", "mix ×1", "mix ×2"] {
        let points = r
            .rows
            .iter()
            .filter(|x| x.mode == mode)
            .filter_map(|x| Some((f64::from(x.humans), reference(x.humans)? / x.gpu_ms.filter(|&g| g > 0.0)?)))
            .collect();
        by_mode.push(Series { label: mode.into(), points });
    }
    let mut counts: Vec<u32> = r.rows.iter().map(|x| x.humans).collect();
    counts.dedup();
    let sweep = counts
        .iter()
        .map(|&n| Series {
            label: format!("{n} humans"),
            points: r
                .rows
                .iter()
                .filter(|x| x.humans == n && x.scale.is_some())
                .filter_map(|x| Some((x.gpu_ms?, x.psnr_db.min(99.0))))
                .collect(),
        })
        .collect();
    let mut samples: Vec<u32> = r.shadows.iter().map(|x| x.samples).collect();
    samples.sort_unstable();
    samples.dedup();
    let shadows = samples
        .iter()
        .map(|&k| Series {
            label: format!("{k} PCF samples"),
            points: r
                .shadows
                .iter()
                .filter(|x| x.samples == k && x.psnr_db.is_finite())
                .map(|x| (f64::from(x.size), x.psnr_db))
                .collect(),
        })
        .collect();
    vec![
        Panel {
            title: "Speed-up over all-deformable vs humans".into(),
            x_label: "humans".into(),
            log_x: true,
            series: by_mode,
        },
        Panel {
            title: "LOD sweep: PSNR dB vs GPU ms".into(),
            x_label: "GPU ms per frame".into(),
            log_x: false,
            series: sweep,
        },
        Panel {
            title: "Shadows: PSNR dB vs map size".into(),
            x_label: "shadow map side".into(),
            log_x: true,
            series: shadows,
        },
    ]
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

    #[test]
    fn few_frames_give_their_mean_and_none_give_nothing() {
        assert_eq!(Statistic::central(&[]), None);
        // Two frames: the mean, not the slower one.
        assert_eq!(Statistic::central(&[1.0, 3.0]), Some(2.0));
        assert_eq!(Statistic::for_frames(2), Statistic::Mean);
        assert!(Statistic::describe(2).contains("**mean** of 2 timed frames"));
        // Five or more: the median.
        assert_eq!(Statistic::central(&[9.0, 1.0, 2.0, 3.0, 100.0]), Some(3.0));
        assert!(Statistic::describe(20).starts_with("median of 20"));
    }

    fn row(mode: &str, humans: u32, gpu_ms: Option<f64>) -> RenderRow {
        RenderRow {
            humans,
            mode: mode.into(),
            scale: None,
            per_level: [0, 0, 0, 0, 0, humans],
            draw_calls: 1,
            gpu_ms,
            gpu_shadow_ms: None,
            gpu_main_ms: gpu_ms,
            gpu_skinning_ms: None,
            cpu_select_ms: 0.1,
            cpu_animate_ms: 0.1,
            cpu_record_ms: 0.1,
            psnr_db: f64::INFINITY,
            silhouette_iou: 1.0,
        }
    }

    #[test]
    fn missing_gpu_times_print_a_dash_not_zero() {
        let r = RenderReport {
            adapter: "test".into(),
            width: 64,
            height: 36,
            frames: 2,
            statistic: Statistic::Mean,
            rows: vec![row("deformable", 200, None), row("impostor", 200, Some(2.0))],
            shadows: vec![ShadowRow { size: 512, samples: 1, gpu_shadow_ms: None, gpu_main_ms: None, psnr_db: 30.0 }],
            displayable: vec![Displayable {
                representation: "impostor".into(),
                ms_per_human: None,
                fixed_ms: None,
                max_at_30hz: None,
                max_at_30hz_marginal: None,
                frequency_hz: None,
                mb_per_s: None,
                location: None,
            }],
            atlas: (1, 1),
            impostor_keyframes: 1,
            atlas_mb: 0.0,
            bake_seconds: 0.0,
            timestamps: false,
            skinning: vec![],
        };
        let md = render_markdown(&r);
        assert!(md.contains("**mean** of 2 timed frames"), "{md}");
        assert!(md.contains("| 200 | deformable | 0 | 0 | 200 | 1 | — | — | — | — |"), "{md}");
        assert!(md.contains("| 512² | 1 | — | — | 30.0 |"), "{md}");
        assert!(!md.contains("| 0.0 |"), "{md}");
        let json = serde_json::to_value(&r).unwrap();
        assert!(json["rows"][0]["gpu_ms"].is_null());
        assert_eq!(json["statistic"], "mean");
        // No point at 0 in the plots.
        assert!(render_panels(&r)[0].series.iter().all(|s| s.points.is_empty()));
    }
}
