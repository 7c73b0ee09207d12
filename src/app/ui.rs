//! The egui panels: what the frame cost, stage by stage; what the world holds; and the
//! toggles and sliders of every effect. Returns whether a setting changed (to persist it).

use std::collections::VecDeque;
use std::time::Instant;

use super::camera::CameraMode;
use super::settings::ViewerSettings;
use super::world_scene::{SceneTimings, WorldScene};
use crate::crowd::frame::{LEVELS, LodConfig};
use crate::render::Effects;
use crate::render::{FrameStats, PassTimes};
use crate::report::FrameTimes;

/// One frame's costs, ms.
#[derive(Clone, Copy, Debug, Default)]
pub struct FrameRecord {
    pub frame_ms: f64,
    pub scene: SceneTimings,
    pub select_ms: f64,
    pub animate_ms: f64,
    pub record_ms: f64,
    /// The renderer's call, CPU wall time (includes waiting for GPU timestamps when on).
    pub render_ms: f64,
    pub gpu: Option<PassTimes>,
}

/// What the panels remember between frames.
#[derive(Debug)]
pub struct UiState {
    history: VecDeque<FrameRecord>,
    /// (when, patches generated so far): for "generated this second".
    generated: VecDeque<(Instant, u64)>,
    pub gpu_timing: bool,
    pub settings_dirty: bool,
    pub request_mode: Option<CameraMode>,
}

impl Default for UiState {
    fn default() -> Self {
        Self {
            history: VecDeque::new(),
            generated: VecDeque::new(),
            gpu_timing: true,
            settings_dirty: false,
            request_mode: None,
        }
    }
}

const HISTORY: usize = 240;

impl UiState {
    pub fn push(&mut self, record: FrameRecord, scene: &WorldScene) {
        if self.history.len() == HISTORY {
            self.history.pop_front();
        }
        self.history.push_back(record);
        let now = Instant::now();
        self.generated.push_back((now, scene.street_world().map_or(0, |w| w.stats().generated)));
        while self.generated.front().is_some_and(|(t, _)| (now - *t).as_secs_f64() > 1.0) {
            self.generated.pop_front();
        }
    }

    fn generated_last_second(&self) -> u64 {
        match (self.generated.front(), self.generated.back()) {
            (Some(a), Some(b)) => b.1 - a.1,
            _ => 0,
        }
    }

    fn frame_quantiles(&self) -> (f64, f64, f64) {
        let v: Vec<f64> = self.history.iter().map(|r| r.frame_ms).filter(|m| *m > 0.0).collect();
        FrameTimes::of(&v).map_or((0.0, 0.0, 0.0), |t| (t.median, t.p99, t.worst))
    }
}

fn ms(ui: &mut egui::Ui, label: &str, value: f64) {
    ui.label(label);
    ui.monospace(format!("{value:8.2} ms"));
    ui.end_row();
}

/// Draws the panels; returns whether a setting changed.
pub fn panels(
    root: &mut egui::Ui,
    state: &mut UiState,
    settings: &mut ViewerSettings,
    mode: &mut CameraMode,
    stats: &FrameStats,
    scene: &WorldScene,
) -> bool {
    let mut changed = false;
    egui::Panel::left("stats").resizable(true).default_size(270.0).show(root, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| {
            frame_section(ui, state);
            ui.separator();
            world_section(ui, state, stats, scene);
        });
    });
    egui::Panel::right("controls").resizable(true).default_size(260.0).show(root, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| {
            changed |= controls(ui, settings, mode);
        });
    });
    changed
}

/// The frame's costs: the last frame, the history's quantiles, stage by stage.
fn frame_section(ui: &mut egui::Ui, state: &mut UiState) {
    let last = state.history.back().copied().unwrap_or_default();
    let (median, p99, worst) = state.frame_quantiles();
    ui.heading("Frame");
    ui.label(format!(
        "{:.1} ms ({:.1} fps); last {} frames: median {median:.1}, p99 {p99:.1}, worst {worst:.1} ms",
        last.frame_ms,
        if last.frame_ms > 0.0 { 1e3 / last.frame_ms } else { 0.0 },
        state.history.len()
    ));
    egui::Grid::new("stages").num_columns(2).striped(true).show(ui, |ui| {
        ms(ui, "simulation (streaming, hand-offs)", last.scene.simulation);
        ms(ui, "bodies (walkers → entities)", last.scene.bodies);
        ms(ui, "statics (on patch change)", last.scene.statics);
        ms(ui, "overlay", last.scene.overlay);
        ms(ui, "LOD selection", last.select_ms);
        ms(ui, "animation", last.animate_ms);
        ms(ui, "upload + record", last.record_ms);
        ms(ui, "render call (CPU)", last.render_ms);
        if let Some(gpu) = last.gpu {
            let pass = |ui: &mut egui::Ui, name: &str, t: Option<f64>| match t {
                Some(t) => ms(ui, name, t),
                None => {
                    ui.label(name);
                    ui.monospace("skipped");
                    ui.end_row();
                }
            };
            pass(ui, "GPU skinning pass", gpu.skinning);
            pass(ui, "GPU shadow pass", gpu.shadow);
            pass(ui, "GPU main pass", gpu.main);
        }
    });
    ui.checkbox(&mut state.gpu_timing, "GPU pass timings (waits for the GPU)");
}

/// What the world holds and what the renderer drew.
fn world_section(ui: &mut egui::Ui, state: &UiState, stats: &FrameStats, scene: &WorldScene) {
    ui.heading("World");
    egui::Grid::new("world").num_columns(2).striped(true).show(ui, |ui| {
        let row = |ui: &mut egui::Ui, k: &str, v: String| {
            ui.label(k);
            ui.monospace(v);
            ui.end_row();
        };
        row(ui, "patches visible", format!("{}", stats.visible_cells));
        match scene.street_world() {
            Some(world) => {
                let w = world.stats();
                let loaded = format!("{} ({} in memory)", scene.counts.patches, world.ready_cells().count());
                row(ui, "patches loaded", loaded);
                row(ui, "generated this second", format!("{}", state.generated_last_second()));
                row(ui, "library hits / misses", format!("{} / {}", w.hits, w.misses));
                row(ui, "library size", format!("{}", world.library().len()));
                row(ui, "generation queue", format!("{}", world.pending()));
                row(ui, "late steps (not stalled)", format!("{}", w.late_steps));
            }
            None => row(ui, "patches loaded", format!("{} (the whole city)", scene.counts.patches)),
        }
        row(ui, "walkers evaluated (LOS)", format!("{} of {}", scene.counts.walkers, scene.counts.walkers_existing));
        row(ui, "walkers", format!("{} + {} endogenous", scene.counts.walkers, scene.counts.endogenous));
        let names = ["deformable 0", "deformable 1", "deformable 2", "deformable 3", "rigid", "impostor"];
        for (name, n) in names.iter().zip(stats.per_level.iter()).take(LEVELS) {
            row(ui, name, format!("{n}"));
        }
        row(ui, "draw calls (main + shadow)", format!("{} + {}", stats.draw_calls, stats.shadow_draw_calls));
        let b = scene.crowd.stats();
        row(ui, "behaviour changes / hand-offs", format!("{} / {}", b.changes, b.handoffs));
    });
}

/// The controls: camera, time, street, effects, LOD distances; returns whether a setting
/// changed.
fn controls(ui: &mut egui::Ui, settings: &mut ViewerSettings, mode: &mut CameraMode) -> bool {
    let mut changed = false;
    ui.heading("Camera");
    ui.horizontal(|ui| {
        ui.radio_value(mode, CameraMode::Walk, "walk (1)");
        ui.radio_value(mode, CameraMode::Fly, "fly (2)");
        ui.radio_value(mode, CameraMode::AutoWalk, "auto-walk (3)");
    });
    ui.label("WASD move, Shift run, Space/C up/down, right mouse button to look, F12 screenshot, P pause");
    changed |= ui.add(egui::Slider::new(&mut settings.fly_speed, 1.0..=30.0).text("fly speed m/s")).changed();
    ui.separator();
    ui.heading("Time");
    changed |= ui.checkbox(&mut settings.paused, "pause (P)").changed();
    changed |= ui.add(egui::Slider::new(&mut settings.time_scale, 0.0..=8.0).text("time scale")).changed();
    ui.separator();
    ui.heading("Street");
    changed |= ui.add(egui::Slider::new(&mut settings.view_distance, 16.0..=2000.0).text("view distance m")).changed();
    changed |= ui.add(egui::Slider::new(&mut settings.density, 0.0..=1.0).text("density")).changed();
    ui.separator();
    changed |= effect_controls(ui, &mut settings.effects);
    ui.separator();
    changed |= lod_controls(ui, &mut settings.lod);
    if ui.button("defaults").clicked() {
        *settings = ViewerSettings { camera_mode: settings.camera_mode, ..ViewerSettings::default() };
        changed = true;
    }
    changed
}

/// The effects' toggles and sliders; returns whether one changed.
fn effect_controls(ui: &mut egui::Ui, e: &mut Effects) -> bool {
    let mut changed = false;
    ui.heading("Effects");
    changed |= ui.checkbox(&mut e.shadows.enabled, "shadows").changed();
    ui.add_enabled_ui(e.shadows.enabled, |ui| {
        egui::ComboBox::from_label("shadow map").selected_text(format!("{}²", e.shadows.size)).show_ui(ui, |ui| {
            for size in [512, 1024, 2048, 4096] {
                changed |= ui.selectable_value(&mut e.shadows.size, size, format!("{size}²")).changed();
            }
        });
        changed |= ui.add(egui::Slider::new(&mut e.shadows.samples, 1..=16).text("PCF samples")).changed();
    });
    changed |= ui.checkbox(&mut e.tiers.deformable, "deformable tier").changed();
    changed |= ui.checkbox(&mut e.tiers.rigid, "rigid tier").changed();
    changed |= ui.checkbox(&mut e.tiers.impostor, "impostor tier").changed();
    changed |= ui.checkbox(&mut e.lod_debug, "LOD debug colours (Fig. 7.5)").changed();
    changed |= ui.checkbox(&mut e.endogenous, "endogenous people").changed();
    changed |= ui.add(egui::Slider::new(&mut e.accessories, 0.0..=1.0).text("accessories")).changed();
    changed |= ui.checkbox(&mut e.objects, "static objects").changed();
    changed |= ui.checkbox(&mut e.ground_detail, "ground detail").changed();
    changed |= ui.checkbox(&mut e.overlays.patch_borders, "patch borders (Fig. 7.10)").changed();
    changed |= ui.checkbox(&mut e.overlays.trajectories, "trajectories").changed();
    changed
}

/// The LOD distance sliders, each kept at or beyond the one before; returns whether one
/// changed.
fn lod_controls(ui: &mut egui::Ui, lod: &mut LodConfig) -> bool {
    let mut changed = false;
    ui.heading("LOD distances (m)");
    for i in 0..lod.deformable.len() {
        let lo = if i == 0 { 0.0 } else { lod.deformable[i - 1] };
        changed |=
            ui.add(egui::Slider::new(&mut lod.deformable[i], lo..=200.0).text(format!("deformable {i}"))).changed();
    }
    let last = lod.deformable.last().copied().unwrap_or(0.0);
    lod.rigid = lod.rigid.max(last);
    changed |= ui.add(egui::Slider::new(&mut lod.rigid, last..=400.0).text("rigid")).changed();
    let rigid = lod.rigid;
    lod.impostor = lod.impostor.max(rigid);
    changed |= ui.add(egui::Slider::new(&mut lod.impostor, rigid..=4000.0).text("impostor")).changed();
    // Keep later thresholds ≥ earlier ones as sliders move.
    for i in 1..lod.deformable.len() {
        lod.deformable[i] = lod.deformable[i].max(lod.deformable[i - 1]);
    }
    changed
}
