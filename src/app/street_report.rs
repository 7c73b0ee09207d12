//! `crowdpatch report street`: the endless street as the window draws it, measured — frame
//! rates for the book's scene (about 500 visible patches and 750 visible walkers) at
//! 1280 × 720 and 640 × 360, headless and in the real window under Xvfb; and frame pacing
//! over a scripted two-minute fly-through at 30 m/s, with generation on worker threads that
//! never blocks a frame, next to a world that waits for its patches.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use super::script::FlyScript;
use super::settings::ViewerSettings;
use super::window_stats::WindowStats;
use super::world_scene::{StepOptions, WorldScene};
use crate::crowd::assets::Assets;
use crate::crowd::assets::ViewLayout;
use crate::crowd::frame::LodConfig;
use crate::render::Effects;
use crate::render::{BakeOptions, Headless};
use crate::render::{Camera, FrameSettings, FrameStats, Skinning};
use crate::render::{MEDIAN_MIN_FRAMES, Statistic};
use crate::report::FrameTimes;
use crate::stats::quantile_sorted;
use crate::world::{PatchLibrary, StreetConfig, StreetLayout};

/// One run of the real window the report asks for: its size, the files it reads (viewer
/// settings, fly-through script, asset database) and the file it writes its statistics to
/// (JSON, read back as [`WindowStats`]).
#[derive(Clone, Copy, Debug)]
pub struct WindowJob<'a> {
    /// Window width and height, pixels.
    pub size: (u32, u32),
    /// The viewer settings file (RON) the window starts with.
    pub settings: &'a Path,
    /// The fly-through script (RON) the window plays, then exits.
    pub script: &'a Path,
    /// The asset database the window opens.
    pub assets: &'a Path,
    /// Where the window writes its [`WindowStats`] (JSON).
    pub stats: &'a Path,
}

/// Whether and how the report runs the real window. The library spawns no process: the
/// caller (the binary runs it under `xvfb-run`) does, and returns what the window printed
/// (kept in the report, never parsed) or why it failed.
pub enum WindowRunner<'a> {
    /// The window is not measured ("not asked for").
    NotAsked,
    /// The window cannot run here; the report says why.
    Unavailable(String),
    /// Runs one job to its end.
    Run(&'a mut dyn FnMut(&WindowJob<'_>) -> Result<String, String>),
}

/// What the street report measures.
#[derive(Clone, Debug)]
pub struct StreetReportOptions {
    /// Frame sizes (width, height), pixels; pacing runs at the last.
    pub sizes: Vec<(u32, u32)>,
    /// View distance of the book's scene, metres, and the walkers it shows.
    pub book_view: f64,
    /// Walkers in view the book's scene is thinned to (the density is chosen to show them).
    pub book_walkers: u32,
    /// Measured headless frames per size (after warm-up).
    pub frames: u32,
    /// The fly-through: seconds and speed.
    pub fly_seconds: f64,
    /// Speed of the fly-through, m/s.
    pub fly_speed: f64,
    /// The stress fly-through (generation falls behind): seconds and speed.
    pub stress_seconds: f64,
    /// Speed of the stress fly-through, m/s.
    pub stress_speed: f64,
    /// The asset database the window opens.
    pub db: PathBuf,
    /// The impostor view layout of the headless bakes (smaller than the templates' by default).
    pub impostor_layout: ViewLayout,
}

impl Default for StreetReportOptions {
    fn default() -> Self {
        Self {
            sizes: vec![(1280, 720), (640, 360)],
            book_view: 1000.0,
            book_walkers: 750,
            frames: 20,
            fly_seconds: 120.0,
            fly_speed: 30.0,
            stress_seconds: 30.0,
            stress_speed: 150.0,
            db: PathBuf::from("out/assets.db"),
            impostor_layout: ViewLayout { cell_width: 32, cell_height: 64, ..ViewLayout::default() },
        }
    }
}

/// Milliseconds per stage over the measured frames (the report's [`Statistic`]); a GPU pass
/// no frame timed (no timestamps) is `None` (null), never 0.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct StageTimes {
    pub simulation: f64,
    pub bodies: f64,
    pub select: f64,
    pub animate: f64,
    pub record: f64,
    #[serde(default)]
    pub gpu_shadow: Option<f64>,
    #[serde(default)]
    pub gpu_main: Option<f64>,
}

/// Fewest frames whose 90th percentile the report gives (with fewer it is the slowest one).
pub const P90_MIN_FRAMES: usize = 10;

/// One headless measurement of the book's scene.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BookFrame {
    pub size: (u32, u32),
    pub patches_visible: u32,
    pub patches_loaded: u32,
    pub humans_drawn: u32,
    pub per_level: [u32; 6],
    /// The frame time: the median of at least 5 frames, else their mean (see [`Statistic`]).
    pub median_ms: f64,
    /// `None` with fewer than [`P90_MIN_FRAMES`] frames.
    #[serde(default)]
    pub p90_ms: Option<f64>,
    /// `None` for a frame time of 0.
    #[serde(default)]
    pub fps: Option<f64>,
    pub stages: StageTimes,
}

/// Frame intervals of a run. `None` (null in JSON, "—" in the tables): not measured — the
/// window's runs do not see the world's counters, and a median needs at least
/// [`MEDIAN_MIN_FRAMES`] frames.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Pacing {
    pub what: String,
    pub frames: usize,
    pub median_ms: Option<f64>,
    pub p99_ms: Option<f64>,
    pub worst_ms: Option<f64>,
    /// Frames longer than twice the median.
    pub hitches: Option<usize>,
    /// World steps that waited for a patch (blocking) or left one out for a later frame.
    pub waited_steps: Option<u64>,
    pub late_steps: Option<u64>,
    /// The worst world step (streaming + hand-offs), ms.
    pub worst_simulation_ms: Option<f64>,
    pub median_simulation_ms: Option<f64>,
    pub generated: Option<u64>,
}

/// A run of the real window under Xvfb.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct WindowRun {
    pub size: (u32, u32),
    pub pacing: Pacing,
    pub summary: String,
}

/// What `crowdpatch report street` found (also written as JSON).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct StreetReport {
    /// The headless adapter: "name (backend, device type)".
    pub adapter: String,
    /// Street density (fraction of walkers shown, 0..1) that shows the book's walker count.
    pub density: f32,
    /// Walkers in view at full density, and endogenous people in view (not thinned).
    pub walkers_in_view: u32,
    /// Endogenous people in view (idle, talking, seated; density does not thin them).
    pub endogenous_in_view: u32,
    /// The book's scene headless, one row per size.
    pub book: Vec<BookFrame>,
    /// Headless frame pacing: the fly-through and the stress run, each with a world that
    /// waits for its patches and one that never blocks.
    pub pacing: Vec<Pacing>,
    /// The real window's runs: the book's scene at every size, then the fly-through (empty
    /// when it was not measured).
    pub window: Vec<WindowRun>,
    /// Why the window was not measured, when it was not.
    pub window_note: Option<String>,
    /// Measured headless frames per size of the book's scene (`None` in files written before
    /// it was recorded: the command line's `--frames` is assumed).
    #[serde(default)]
    pub frames: Option<u32>,
}

/// The pacing of frame intervals `ms`: a median, p99 and hitches from
/// [`MEDIAN_MIN_FRAMES`] frames on, the worst from one; `None` below.
fn pacing_of(what: &str, ms: Vec<f64>) -> Pacing {
    let times = FrameTimes::of(&ms);
    let enough = ms.len() >= MEDIAN_MIN_FRAMES;
    let median = times.filter(|_| enough).map(|t| t.median);
    Pacing {
        what: what.into(),
        frames: ms.len(),
        median_ms: median,
        p99_ms: times.filter(|_| enough).map(|t| t.p99),
        worst_ms: times.map(|t| t.worst),
        hitches: median.map(|m| ms.iter().filter(|&&x| x > 2.0 * m).count()),
        ..Pacing::default()
    }
}

/// The effects of the measured scenes: the viewer's defaults.
fn effects() -> Effects {
    ViewerSettings::default().effects
}

fn frame_settings(scene: &WorldScene, eye: DVec3, target: DVec3, view: f64, effects: &Effects) -> FrameSettings {
    let s = ViewerSettings::default();
    FrameSettings {
        camera: Camera {
            eye: scene.to_frame(eye),
            target: scene.to_frame(target),
            fov_y: 60f32.to_radians(),
            near: 0.1,
            far: (view as f32 + 60.0).max(100.0),
        },
        lighting: Default::default(),
        shadows: effects.shadows.clone(),
        // Impostors reach the end of the view (the viewer's default stops them at 400 m).
        lod: effects.tiers.apply(&LodConfig { impostor: s.lod.impostor.max(view as f32), ..s.lod }),
        lod_debug: false,
        impostor_shadows: true,
        statics: true,
        accessories: effects.accessories > 0.0,
        ground_detail: effects.ground_detail,
        clear: [0.55, 0.68, 0.85],
        gpu_timing: true,
    }
}

/// A headless renderer for the street's kits in the report's impostor layout.
fn street_headless(
    assets: &Assets,
    kits: &[u32],
    opts: &StreetReportOptions,
    size: (u32, u32),
) -> Result<Headless, String> {
    let bake = BakeOptions { layout: Some(&opts.impostor_layout), ..BakeOptions::default() };
    Headless::new(assets, kits, &bake, Skinning::VertexShader, size).map_err(|e| e.to_string())
}

fn scene(layout: &Arc<StreetLayout>, assets: &Assets, view: f64, wait: bool) -> Result<WorldScene, String> {
    scene_with(
        layout,
        assets,
        StreetConfig { view_ahead: view, threads: 0, wait_for_view: wait, ..StreetConfig::default() },
    )
}

fn scene_with(layout: &Arc<StreetLayout>, assets: &Assets, config: StreetConfig) -> Result<WorldScene, String> {
    WorldScene::street(Arc::clone(layout), Arc::new(PatchLibrary::new()), config, 0.0, assets)
        .map_err(|e| e.to_string())
}

/// One frame: step the world, render, wait for the GPU. Returns the wall time, ms.
#[allow(clippy::too_many_arguments)]
fn frame(
    street: &mut WorldScene,
    gpu: &mut Headless,
    assets: &Assets,
    (eye, target): (DVec3, DVec3),
    speed: f64,
    time: f64,
    density: f32,
    view: f64,
) -> Result<(f64, FrameStats), String> {
    let started = Instant::now();
    let fx = effects();
    street.step(eye, speed, time, &fx, StepOptions { density, view: None }, assets).map_err(|e| e.to_string())?;
    let settings = frame_settings(street, eye, target, view, &fx);
    let stats = gpu.frame_input(&street.input(assets), &settings).map_err(|e| e.to_string())?;
    Ok((started.elapsed().as_secs_f64() * 1e3, stats))
}

/// Frames at the start of a run left out of its pacing (first view, pipeline compilation).
const WARM_UP: usize = 3;

/// One measured frame.
struct Sample {
    ms: f64,
    stats: FrameStats,
    timings: super::world_scene::SceneTimings,
    counts: super::world_scene::SceneCounts,
}

/// Runs every street measurement; `progress` hears what is being measured.
pub fn run_street_report(
    layout: &Arc<StreetLayout>,
    assets: &Assets,
    opts: &StreetReportOptions,
    window: WindowRunner<'_>,
    mut progress: impl FnMut(&str),
) -> Result<StreetReport, String> {
    // The density that shows the book's 750 walkers in view: one frame with everybody,
    // counting the humans drawn (in the frustum, within the impostors' reach).
    if opts.frames == 0 {
        return Err("no frame to measure: ask for at least one (--frames)".into());
    }
    let probe = probe_book_scene(layout, assets, opts, &mut progress)?;
    let (adapter, book) = measure_book(layout, assets, opts, &probe, &mut progress)?;
    let pacing = measure_pacing(layout, assets, opts, &probe.kits, &mut progress)?;
    let (window, window_note) = measure_window(opts, window, probe.density, &mut progress)?;
    Ok(StreetReport {
        adapter,
        density: probe.density,
        walkers_in_view: probe.walkers_in_view,
        endogenous_in_view: probe.endogenous_in_view,
        book,
        pacing,
        window,
        window_note,
        frames: Some(opts.frames),
    })
}

/// The camera of the book's scene at `t` seconds: walking along the sidewalk at 1.4 m/s.
fn walk(t: f64) -> (DVec3, DVec3) {
    (DVec3::new(1.4 * t, 1.7, -6.0), DVec3::new(1.4 * t + 30.0, 1.2, -8.0))
}

/// What the probe of the book's scene found: the kits in use, the walkers and endogenous
/// people in view, and the walkers' density that shows the book's count.
struct BookProbe {
    kits: Vec<u32>,
    walkers_in_view: u32,
    endogenous_in_view: u32,
    density: f32,
}

/// One frame of the book's scene with every walker, then one with none.
fn probe_book_scene(
    layout: &Arc<StreetLayout>,
    assets: &Assets,
    opts: &StreetReportOptions,
    progress: &mut impl FnMut(&str),
) -> Result<BookProbe, String> {
    progress("the book's scene: counting the walkers in view");
    let mut probe = scene(layout, assets, opts.book_view, true)?;
    let kits = probe.crowd.kits_in_use();
    let (pw0, ph0) = opts.sizes.first().copied().unwrap_or((640, 360));
    let mut gpu = street_headless(assets, &kits, opts, (pw0, ph0))?;
    // Walkers only (endogenous people are not the book's walkers): every walker, then none.
    let (_, all) = frame(&mut probe, &mut gpu, assets, walk(0.0), 1.4, 0.0, 1.0, opts.book_view)?;
    let (_, endogenous) = frame(&mut probe, &mut gpu, assets, walk(0.0), 1.4, 0.0, 0.0, opts.book_view)?;
    let endogenous_in_view = endogenous.per_level.iter().sum::<u32>();
    let walkers_in_view = all.per_level.iter().sum::<u32>().saturating_sub(endogenous_in_view);
    let density = (opts.book_walkers as f32 / walkers_in_view.max(1) as f32).min(1.0);
    drop((probe, gpu));
    Ok(BookProbe { kits, walkers_in_view, endogenous_in_view, density })
}

/// The book's scene headless at every size; returns the adapter and one row per size.
fn measure_book(
    layout: &Arc<StreetLayout>,
    assets: &Assets,
    opts: &StreetReportOptions,
    probe: &BookProbe,
    progress: &mut impl FnMut(&str),
) -> Result<(String, Vec<BookFrame>), String> {
    let (kits, density) = (&probe.kits, probe.density);
    let mut adapter = String::new();
    let mut book = Vec::new();
    for &(w, h) in &opts.sizes {
        progress(&format!("the book's scene at {w}×{h}"));
        let mut gpu = street_headless(assets, kits, opts, (w, h))?;
        adapter = gpu.ctx.adapter_summary();
        let mut street = scene(layout, assets, opts.book_view, true)?;
        let mut samples = Vec::new();
        let warm = 3;
        for i in 0..warm + opts.frames {
            let t = f64::from(i) / 30.0;
            let (ms, stats) = frame(&mut street, &mut gpu, assets, walk(t), 1.4, t, density, opts.book_view)?;
            if i >= warm {
                samples.push(Sample { ms, stats, timings: street.timings, counts: street.counts });
            }
        }
        book.push(book_frame((w, h), &samples)?);
    }
    Ok((adapter, book))
}

/// The row of one size from its measured frames.
fn book_frame(size: (u32, u32), samples: &[Sample]) -> Result<BookFrame, String> {
    // The median of 5 frames or more, else the mean; a GPU pass over the frames that
    // timed it (none: not measured).
    let central =
        |f: &dyn Fn(&Sample) -> Option<f64>| Statistic::central(&samples.iter().filter_map(f).collect::<Vec<f64>>());
    let cpu = |f: &dyn Fn(&Sample) -> f64| central(&|s| Some(f(s))).unwrap_or_default();
    let Some(last) = samples.last() else {
        return Err("no frame was measured".into());
    };
    let frame_ms = cpu(&|s| s.ms);
    let p90 = (samples.len() >= P90_MIN_FRAMES).then(|| {
        let mut v: Vec<f64> = samples.iter().map(|s| s.ms).collect();
        v.sort_by(f64::total_cmp);
        quantile_sorted(&v, 0.9)
    });
    Ok(BookFrame {
        size,
        patches_visible: last.stats.visible_cells,
        patches_loaded: last.counts.patches,
        humans_drawn: last.stats.per_level.iter().sum(),
        per_level: last.stats.per_level,
        median_ms: frame_ms,
        p90_ms: p90,
        fps: (frame_ms > 0.0).then(|| 1e3 / frame_ms),
        stages: StageTimes {
            simulation: cpu(&|s| s.timings.simulation),
            bodies: cpu(&|s| s.timings.bodies),
            select: cpu(&|s| s.stats.cpu_select * 1e3),
            animate: cpu(&|s| s.stats.cpu_animate * 1e3),
            record: cpu(&|s| s.stats.cpu_record * 1e3),
            gpu_shadow: central(&|s| s.stats.gpu.and_then(|g| g.shadow)),
            gpu_main: central(&|s| s.stats.gpu.and_then(|g| g.main)),
        },
    })
}

/// Frame pacing, headless, real time: a world that waits for its patches against one that
/// never blocks.
fn measure_pacing(
    layout: &Arc<StreetLayout>,
    assets: &Assets,
    opts: &StreetReportOptions,
    kits: &[u32],
    progress: &mut impl FnMut(&str),
) -> Result<Vec<Pacing>, String> {
    let (pw, ph) = opts.sizes.last().copied().unwrap_or((640, 360));
    let mut pacing = Vec::new();
    // The asked-for fly-through, then a stress run where generation falls behind (prefetch
    // cut to a quarter second of travel, one worker thread), where the two worlds differ: one
    // waits, the other leaves cells for later.
    let runs = [(opts.fly_seconds, opts.fly_speed, false), (opts.stress_seconds, opts.stress_speed, true)];
    for (seconds, speed, stress) in runs {
        for wait in [true, false] {
            let what = format!(
                "headless, {speed} m/s{}, {}",
                if stress { ", stress (prefetch 0.25 s, 1 worker)" } else { "" },
                if wait { "world waits for patches" } else { "generation never blocks" }
            );
            progress(&format!("{what}: {seconds:.0} s fly-through, {pw}×{ph}"));
            let gpu = street_headless(assets, kits, opts, (pw, ph))?;
            let view = ViewerSettings::default().view_distance;
            let config = StreetConfig {
                view_ahead: view,
                threads: if stress { 1 } else { 0 },
                lead_time: if stress { 0.25 } else { StreetConfig::default().lead_time },
                wait_for_view: wait,
                ..StreetConfig::default()
            };
            let street = scene_with(layout, assets, config)?;
            pacing.push(fly_run(street, gpu, assets, &what, (seconds, speed), view)?);
        }
    }
    Ok(pacing)
}

/// One real-time fly-through of `seconds` at `speed` m/s: its frame intervals and world steps
/// after the warm-up, and the world's counters.
fn fly_run(
    mut street: WorldScene,
    mut gpu: Headless,
    assets: &Assets,
    what: &str,
    (seconds, speed): (f64, f64),
    view: f64,
) -> Result<Pacing, String> {
    let fly = FlyScript::along_street(seconds, speed, 20.0, None);
    let started = Instant::now();
    let mut t = 0.0;
    let mut last = Instant::now();
    let (mut ms, mut sim) = (Vec::new(), Vec::new());
    let mut prev_x = 0.0;
    while t < seconds {
        let now = Instant::now();
        let dt = (now - last).as_secs_f64();
        last = now;
        if !ms.is_empty() || t > 0.0 {
            ms.push(dt * 1e3);
        }
        t = started.elapsed().as_secs_f64();
        let (eye, target) = fly.at(t);
        let v = if dt > 0.0 { (eye.x - prev_x) / dt } else { speed };
        prev_x = eye.x;
        frame(&mut street, &mut gpu, assets, (eye, target), v, t, 1.0, view)?;
        sim.push(street.timings.simulation);
    }
    // The first frames load the first view and compile the pipelines: a loading
    // screen, not pacing.
    let (ms, mut sim) = (ms.split_off(WARM_UP.min(ms.len())), sim.split_off(WARM_UP.min(sim.len())));
    let mut p = pacing_of(what, ms);
    sim.sort_by(f64::total_cmp);
    p.worst_simulation_ms = sim.last().copied();
    p.median_simulation_ms = (sim.len() >= MEDIAN_MIN_FRAMES).then(|| quantile_sorted(&sim, 0.5));
    // The world's counters; a scene without a street world has none to give.
    let s = street.street_world().map(|w| w.stats().clone());
    p.waited_steps = s.as_ref().map(|s| s.not_ready_steps);
    p.late_steps = s.as_ref().map(|s| s.late_steps);
    p.generated = s.as_ref().map(|s| s.generated);
    Ok(p)
}

/// The real window under Xvfb: the book's scene at every size, then the fly-through; or why
/// it was not run.
fn measure_window(
    opts: &StreetReportOptions,
    runner: WindowRunner<'_>,
    density: f32,
    progress: &mut impl FnMut(&str),
) -> Result<(Vec<WindowRun>, Option<String>), String> {
    let (pw, ph) = opts.sizes.last().copied().unwrap_or((640, 360));
    let fly = FlyScript::along_street(opts.fly_seconds, opts.fly_speed, 20.0, None);
    let mut window = Vec::new();
    let mut window_note = None;
    match runner {
        WindowRunner::NotAsked => window_note = Some("not asked for".into()),
        WindowRunner::Unavailable(why) => window_note = Some(why),
        WindowRunner::Run(run) => {
            let dir = std::env::temp_dir().join(format!("crowdpatch-street-report-{}", std::process::id()));
            std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
            for &(w, h) in &opts.sizes {
                progress(&format!("the window at {w}×{h}, the book's scene, 20 s walking"));
                let d = ViewerSettings::default();
                let lod = LodConfig { impostor: opts.book_view as f32, ..d.lod.clone() };
                let settings = ViewerSettings { view_distance: opts.book_view, density, lod, ..d };
                let script = FlyScript {
                    keys: vec![
                        super::script::ScriptKey { t: 0.0, eye: walk(0.0).0.into(), target: walk(0.0).1.into() },
                        super::script::ScriptKey { t: 20.0, eye: walk(20.0).0.into(), target: walk(20.0).1.into() },
                    ],
                    fixed_step: None,
                    exit_at_end: true,
                };
                let run = window_run(
                    &mut *run,
                    &dir,
                    (w, h),
                    &settings,
                    &script,
                    &opts.db,
                    &format!("window, book's scene, {w}×{h}"),
                )?;
                window.push(run);
            }
            progress(&format!(
                "the window at {pw}×{ph}: {:.0} s fly-through at {} m/s",
                opts.fly_seconds, opts.fly_speed
            ));
            let fly_run =
                window_run(run, &dir, (pw, ph), &ViewerSettings::default(), &fly, &opts.db, "window, fly-through")?;
            window.push(fly_run);
            let _ = std::fs::remove_dir_all(&dir);
        }
    }
    Ok((window, window_note))
}

fn window_run(
    run: &mut dyn FnMut(&WindowJob<'_>) -> Result<String, String>,
    dir: &Path,
    (w, h): (u32, u32),
    settings: &ViewerSettings,
    script: &FlyScript,
    db: &Path,
    what: &str,
) -> Result<WindowRun, String> {
    let settings_path = dir.join("viewer.ron");
    settings.save(&settings_path).map_err(|e| e.to_string())?;
    let script_path = dir.join("script.ron");
    let text = ron::ser::to_string_pretty(script, Default::default()).map_err(|e| e.to_string())?;
    std::fs::write(&script_path, text).map_err(|e| e.to_string())?;
    let stats_path = dir.join("window-stats.json");
    // A file from an earlier run must not pass for this one's.
    let _ = std::fs::remove_file(&stats_path);
    let stdout = run(&WindowJob {
        size: (w, h),
        settings: &settings_path,
        script: &script_path,
        assets: db,
        stats: &stats_path,
    })?;
    // The window writes its statistics as data (its printed summary is kept for the report,
    // never parsed).
    let stats = WindowStats::read(&stats_path).map_err(|e| e.to_string())?;
    let mut ms = stats.frame_ms;
    let ms = ms.split_off(WARM_UP.min(ms.len()));
    let mut pacing = pacing_of(what, ms);
    // The window counts late steps; it never sees the waits, the world step's time or the
    // generation counters (left `None`).
    pacing.late_steps = stats.late_street_steps;
    Ok(WindowRun { size: (w, h), pacing, summary: stdout.trim().replace('\n', "; ") })
}

/// The report as Markdown.
#[must_use]
pub fn street_markdown(r: &StreetReport, opts: &StreetReportOptions) -> String {
    use std::fmt::Write;
    let dash = |x: Option<String>| x.unwrap_or_else(|| "—".into());
    let ms = |x: Option<f64>, digits: usize| dash(x.map(|x| format!("{x:.digits$}")));
    let count = |x: Option<u64>| dash(x.map(|x| x.to_string()));
    let frames = r.frames.unwrap_or(opts.frames) as usize;
    let mut md = String::new();
    let _ = writeln!(md, "Adapter: {}.\n", r.adapter);
    let _ = writeln!(
        md,
        "## The book's endless street: ~500 visible patches, ~750 visible walkers\n\n\
         View {:.0} m ahead; {:.0} % of the walkers shown (by id) so that about {} of the {} in view are \
         drawn, plus the {} endogenous people (idle, talking, seated) in view. \
         Viewer defaults otherwise (shadows 1024² × 4 PCF, LOD 6/10/15/20 m, rigid 40 m, impostors \
         32 × 64 texels per view). Headless: the window's frame without the window (world step, \
         renderer, GPU wait), {} walking at 1.4 m/s (p90 from {P90_MIN_FRAMES} frames on; \"—\": not measured).\n",
        opts.book_view,
        r.density * 100.0,
        opts.book_walkers,
        r.walkers_in_view,
        r.endogenous_in_view,
        Statistic::describe(frames).replace("timed frame", "frame")
    );
    let central = match Statistic::for_frames(frames) {
        Statistic::Median => "median ms",
        Statistic::Mean => "mean ms",
    };
    let _ = writeln!(
        md,
        "| size | patches visible (loaded) | humans drawn: walkers + endogenous (def / rigid / imp) | {central} | p90 ms | fps | simulation | bodies | LOD select | animate | record | GPU shadow | GPU main |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for b in &r.book {
        let l = &b.per_level;
        let _ = writeln!(
            md,
            "| {}×{} | {} ({}) | {} ({} / {} / {}) | {:.1} | {} | **{}** | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} |",
            b.size.0,
            b.size.1,
            b.patches_visible,
            b.patches_loaded,
            b.humans_drawn,
            l[..4].iter().sum::<u32>(),
            l[4],
            l[5],
            b.median_ms,
            ms(b.p90_ms, 1),
            ms(b.fps, 2),
            b.stages.simulation,
            b.stages.bodies,
            b.stages.select,
            b.stages.animate,
            b.stages.record,
            ms(b.stages.gpu_shadow, 1),
            ms(b.stages.gpu_main, 1)
        );
    }
    md.push_str("\n## Frame pacing: a scripted fly-through\n\n");
    let _ = writeln!(
        md,
        "{:.0} s along the street at {} m/s (and a stress run: {:.0} s at {} m/s with the prefetch cut to 0.25 s of travel and \
         one worker, to try to make generation fall behind), 20 m up, real time, the first {WARM_UP} frames (first view, pipeline \
         compilation) left out. \"Hitches\": frames longer than twice the median. \
         \"Waited\": world steps that blocked on a patch still being generated; \"late\": steps that left a cell \
         out for a later frame instead (generation never blocks). \"—\": not measured (the window's runs see \
         neither the waits nor the world step's time nor the generation counters; a median needs \
         {MEDIAN_MIN_FRAMES} frames).\n",
        opts.fly_seconds, opts.fly_speed, opts.stress_seconds, opts.stress_speed
    );
    md.push_str("| run | frames | median ms | p99 ms | worst ms | worst / median | hitches | waited steps | late steps | world step median / worst ms | patches generated |\n|---|---|---|---|---|---|---|---|---|---|---|\n");
    for p in r.pacing.iter().chain(r.window.iter().map(|w| &w.pacing)) {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} / {} | {} |",
            p.what,
            p.frames,
            ms(p.median_ms, 1),
            ms(p.p99_ms, 1),
            ms(p.worst_ms, 1),
            ms(p.worst_ms.zip(p.median_ms.filter(|&m| m > 0.0)).map(|(w, m)| w / m), 2),
            dash(p.hitches.map(|h| h.to_string())),
            count(p.waited_steps),
            count(p.late_steps),
            ms(p.median_simulation_ms, 2),
            ms(p.worst_simulation_ms, 2),
            count(p.generated)
        );
    }
    if !r.window.is_empty() {
        md.push_str("\n## The window (winit + egui, under Xvfb)\n\n| run | size | frames | median ms | fps | p99 ms | worst ms |\n|---|---|---|---|---|---|---|\n");
        for w in &r.window {
            let p = &w.pacing;
            let _ = writeln!(
                md,
                "| {} | {}×{} | {} | {} | **{}** | {} | {} |",
                p.what,
                w.size.0,
                w.size.1,
                p.frames,
                ms(p.median_ms, 1),
                ms(p.median_ms.filter(|&m| m > 0.0).map(|m| 1e3 / m), 2),
                ms(p.p99_ms, 1),
                ms(p.worst_ms, 1)
            );
        }
        md.push('\n');
        for w in &r.window {
            let _ = writeln!(md, "* {}: `{}`", w.pacing.what, w.summary);
        }
    }
    if let Some(note) = &r.window_note {
        let _ = writeln!(md, "\nWindow: {note}.");
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unmeasured_numbers_print_a_dash() {
        let window = WindowRun {
            size: (640, 360),
            pacing: Pacing { late_steps: Some(2), ..pacing_of("window, fly-through", vec![10.0; 8]) },
            summary: String::new(),
        };
        let book = BookFrame {
            size: (640, 360),
            patches_visible: 1,
            patches_loaded: 1,
            humans_drawn: 1,
            per_level: [0, 0, 0, 0, 0, 1],
            median_ms: 10.0,
            p90_ms: None,
            fps: Some(100.0),
            stages: StageTimes::default(),
        };
        let r = StreetReport {
            adapter: "test".into(),
            density: 1.0,
            walkers_in_view: 1,
            endogenous_in_view: 0,
            book: vec![book],
            pacing: vec![pacing_of("headless, too short", vec![5.0, 6.0])],
            window: vec![window],
            window_note: None,
            frames: Some(2),
        };
        let opts = StreetReportOptions::default();
        let md = street_markdown(&r, &opts);
        // Two frames: their mean, said so; no p90; no GPU times.
        assert!(md.contains("**mean** of 2 frames"), "{md}");
        assert!(md.contains("| 640×360 | 1 (1) | 1 (0 / 0 / 1) | 10.0 | — | **100.00** |"), "{md}");
        assert!(md.contains("| 0.00 | — | — |"), "{md}");
        // The window never measured waits, world steps or generation: dashes, not zeros.
        assert!(md.contains("| window, fly-through | 8 | 10.0 | 10.0 | 10.0 | 1.00 | 0 | — | 2 | — / — | — |"), "{md}");
        // Two frames have no median.
        assert!(md.contains("| headless, too short | 2 | — | — | 6.0 | — | — |"), "{md}");
        let json = serde_json::to_value(&r).unwrap();
        assert!(json["window"][0]["pacing"]["waited_steps"].is_null());
        assert!(json["book"][0]["stages"]["gpu_main"].is_null());
        // A file written before these were optional still reads.
        let old = r#"{"what":"x","frames":3,"median_ms":1.0,"p99_ms":2.0,"worst_ms":2.0,"hitches":0,
            "waited_steps":0,"late_steps":0,"worst_simulation_ms":0.1,"median_simulation_ms":0.1,"generated":4}"#;
        let p: Pacing = serde_json::from_str(old).unwrap();
        assert_eq!(p.generated, Some(4));
    }
}
