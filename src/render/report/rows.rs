//! What the render report measures ([`RenderReportOptions`]) and what it found: one row per
//! configuration, shadow setting and skinning path, and the book's Table 7.1 column.

use serde::Serialize;

use super::statistic::Statistic;
use crate::crowd::frame::LEVELS;
use crate::render::renderer::Skinning;

/// What to measure.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderReportOptions {
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Crowd sizes measured (humans); every mode is rendered at each.
    pub counts: Vec<u32>,
    /// Timed frames per configuration (after one warm-up frame).
    pub frames: u32,
    /// Multipliers of the default LOD distances for the mix sweep.
    pub sweep: Vec<f32>,
    /// Shadow-map sides measured, texels (each with every sample count).
    pub shadow_sizes: Vec<u32>,
    /// PCF sample counts measured (1–16).
    pub shadow_samples: Vec<u32>,
    /// Humans in the shadow-quality scene.
    pub shadow_humans: u32,
    /// The main renderer's skinning path; the skinning rows compare it with the other one.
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

/// One measured configuration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RenderRow {
    /// Humans in the measuring crowd.
    pub humans: u32,
    /// `deformable`, `rigid`, `impostor` or `mix ×s`.
    pub mode: String,
    /// LOD distance multiplier of a mix (`None` for the single-representation modes).
    pub scale: Option<f32>,
    /// Humans per level: deformable LOD 0–3, rigid, impostor.
    pub per_level: [u32; LEVELS],
    /// Draws per frame, main and shadow pass together.
    pub draw_calls: u32,
    /// GPU milliseconds per frame (all passes recorded), and per pass: the report's
    /// [`Statistic`] over the frames that measured them; `None` (null): not measured (no
    /// timestamps, or the pass was not recorded).
    pub gpu_ms: Option<f64>,
    /// GPU milliseconds of the shadow pass.
    pub gpu_shadow_ms: Option<f64>,
    /// GPU milliseconds of the main pass.
    pub gpu_main_ms: Option<f64>,
    /// GPU milliseconds of the compute skinning pre-pass.
    pub gpu_skinning_ms: Option<f64>,
    /// CPU milliseconds (the same statistic): LOD selection, animation, upload + recording.
    pub cpu_select_ms: f64,
    /// CPU milliseconds of the animation stage.
    pub cpu_animate_ms: f64,
    /// CPU milliseconds of the light box, upload and recording.
    pub cpu_record_ms: f64,
    /// Against the all-deformable render of the same frame.
    pub psnr_db: f64,
    /// Intersection over union of the humans' silhouettes with the all-deformable render's, in
    /// [0, 1] (1 for the reference itself).
    pub silhouette_iou: f64,
}

/// One shadow-quality configuration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShadowRow {
    /// Shadow-map side, texels.
    pub size: u32,
    /// PCF samples per receiver pixel.
    pub samples: u32,
    /// GPU milliseconds of the shadow pass (`None`: not measured).
    pub gpu_shadow_ms: Option<f64>,
    /// GPU milliseconds of the main pass, where the PCF samples are taken (`None`: not measured).
    pub gpu_main_ms: Option<f64>,
    /// Against the largest map with the most samples (∞ for that one).
    pub psnr_db: f64,
}

/// The book's Table 7.1 "max displayable at 30 Hz", measured.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Displayable {
    /// `deformable`, `rigid` or `impostor`: the all-X rows this column is fitted to.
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
    /// MB (10⁶ bytes) per second of animation where it is used at run time.
    pub mb_per_s: Option<f64>,
    /// Where the animation is kept at run time, in the asset report's words (GPU buffers, textures).
    pub location: Option<String>,
}

/// Fills the other Table 7.1 columns (animation frequency, storage per second of animation,
/// memory location) from the asset database's measured storage.
pub fn attach_storage(report: &mut RenderReport, storage: &[crate::report::RepresentationStorage]) {
    for d in &mut report.displayable {
        if let Some(s) = storage.iter().find(|s| s.representation.starts_with(d.representation.as_str())) {
            d.frequency_hz = Some(s.frequency_hz);
            d.mb_per_s = Some(s.memory_mb_per_s);
            d.location = Some(s.location.clone());
        }
    }
}

/// The render report (`crowdpatch report render`): accuracy against time of every measured
/// configuration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RenderReport {
    /// The adapter measured on: "name (backend, device type)".
    pub adapter: String,
    /// Frame width, pixels.
    pub width: u32,
    /// Frame height, pixels.
    pub height: u32,
    /// Timed frames per configuration, and the statistic their times are given as.
    pub frames: u32,
    /// The statistic of the frames' times ([`Statistic::for_frames`] of `frames`).
    pub statistic: Statistic,
    /// Every crowd size × mode (all deformable, all rigid, all impostor, the LOD mixes).
    pub rows: Vec<RenderRow>,
    /// Every shadow-map size × PCF sample count, sorted by size then samples.
    pub shadows: Vec<ShadowRow>,
    /// The book's Table 7.1 column, one entry per representation.
    pub displayable: Vec<Displayable>,
    /// Width and height of an impostor atlas layer, texels.
    pub atlas: (u32, u32),
    /// Impostor keyframes baked (the walks in use).
    pub impostor_keyframes: u32,
    /// Both atlases of every keyframe, MB (10⁶ bytes) on the GPU.
    pub atlas_mb: f64,
    /// Seconds the impostor bake took.
    pub bake_seconds: f64,
    /// Whether the adapter has GPU timestamp queries (without them every GPU time is `None`).
    pub timestamps: bool,
    /// Vertex-shader skinning against the compute pre-pass, a few crowds.
    pub skinning: Vec<SkinningRow>,
}

/// Vertex-shader skinning against the compute pre-pass, same frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SkinningRow {
    /// Humans in the measuring crowd.
    pub humans: u32,
    /// `deformable`, `mix ×1` or `mix ×2`: the LOD thresholds of the frame.
    pub mode: String,
    /// Humans at a deformable LOD (0–3): those the two paths skin.
    pub deformable: u32,
    /// GPU milliseconds per frame, skinned in the vertex shader (shadow + main).
    pub vertex_shader_ms: Option<f64>,
    /// Compute pass + shadow + main.
    pub compute_ms: Option<f64>,
    /// GPU milliseconds of the compute pre-pass alone.
    pub compute_pass_ms: Option<f64>,
}
