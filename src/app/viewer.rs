//! The window: winit for the window and input, the crowd renderer into an offscreen frame,
//! copied onto the surface, and egui on top (egui-winit for input, egui-wgpu to draw it).
//! The top rung of the ladder: everything below it runs without a window.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use glam::{DVec3, Vec2};
use winit::application::ApplicationHandler;
use winit::event::{DeviceEvent, ElementState, MouseButton, WindowEvent};
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::keyboard::{KeyCode, PhysicalKey};
use winit::window::{Window, WindowId};

use super::camera::{CameraInput, CameraMode, CameraRig};
use super::script::FlyScript;
use super::settings::ViewerSettings;
use super::ui::{self, FrameRecord, UiState};
use super::viewer_report::ViewerReport;
use super::window_stats::{STATS_ENV, WindowStats, WindowStatsError};
use super::world_scene::WorldScene;
use crate::crowd::assets::Assets;
use crate::render::Effects;
use crate::render::OffscreenTarget;
use crate::render::Presenter;
use crate::render::{BakeOptions, CrowdAssetsGpu};
use crate::render::{Camera, CrowdRenderer, FrameSettings, FrameStats, Skinning};
use crate::render::{RenderContext, RenderError};
use crate::world::WorldError;

/// Why the window could not run.
#[derive(Debug, thiserror::Error)]
pub enum ViewerError {
    /// No display (neither `DISPLAY` nor `WAYLAND_DISPLAY`), or winit could not open the event
    /// loop or the window; the text says why.
    #[error(
        "no display to open a window on ({0}); run it in a desktop session or under `xvfb-run -a`, or use the headless commands: `crowdpatch street --headless`, `crowdpatch render --scene FILE`, `crowdpatch report`"
    )]
    NoDisplay(String),
    /// No adapter or surface for the window, or a GPU error while rendering.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// The street or city world refused a step or a view distance.
    #[error(transparent)]
    World(#[from] WorldError),
    /// A screenshot (PNG) could not be encoded or written.
    #[error("{}: cannot write the screenshot: {source}", .path.display())]
    Screenshot {
        /// The screenshot's file.
        path: PathBuf,
        /// Why encoding or writing failed.
        source: image::ImageError,
    },
    /// The window statistics asked for by [`STATS_ENV`] could not be written.
    #[error(transparent)]
    Stats(#[from] WindowStatsError),
}

/// How the window runs.
#[derive(Clone, Debug)]
pub struct ViewerOptions {
    /// Initial window width, pixels (at least 64).
    pub width: u32,
    /// Initial window height, pixels (at least 64).
    pub height: u32,
    /// Where settings persist (`None`: not read, not written).
    pub settings_path: Option<PathBuf>,
    /// A scripted camera path that replaces the user's camera (`None`: the camera rig).
    pub script: Option<FlyScript>,
    /// Render this many frames, then write `screenshot`.
    pub screenshot_after: Option<u32>,
    /// The PNG file `screenshot_after` writes.
    pub screenshot: PathBuf,
    /// Close after the screenshot (or at the script's end).
    pub exit: bool,
    /// Force the LOD debug colouring (book Fig. 7.5) whatever the settings say.
    pub lod_debug: bool,
    /// Absolute world time at start, seconds.
    pub start_time: f64,
    /// The window's title.
    pub title: String,
    /// Where the camera starts (default: auto-walking the street, or the saved mode).
    pub start: Option<CameraRig>,
    /// The scene's effects, replacing the saved ones.
    pub effects: Option<crate::render::Effects>,
    /// When the program started: the time to the first frame is measured from it.
    pub started: std::time::Instant,
    /// Where the impostor atlases are kept between runs (`None`: baked every run).
    pub atlas_cache: Option<crate::render::AtlasCache>,
}

struct Gfx {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    srgb_view: wgpu::TextureFormat,
    ctx: RenderContext,
    renderer: CrowdRenderer,
    target: OffscreenTarget,
    presenter: Presenter,
    egui_state: egui_winit::State,
    egui_renderer: egui_wgpu::Renderer,
}

/// The interface of one frame, tessellated, waiting to be drawn over it.
struct EguiFrame {
    paint: Vec<egui::ClippedPrimitive>,
    screen: egui_wgpu::ScreenDescriptor,
    /// Textures egui freed: released once the frame is drawn (or dropped).
    freed: Vec<egui::TextureId>,
}

struct Viewer<'a> {
    options: ViewerOptions,
    assets: &'a Assets,
    scene: WorldScene,
    settings: ViewerSettings,
    rig: CameraRig,
    gfx: Option<Gfx>,
    error: Option<ViewerError>,
    keys: std::collections::HashSet<KeyCode>,
    looking: bool,
    look: Vec2,
    time: f64,
    script_time: f64,
    last_frame: Option<Instant>,
    ui: UiState,
    report: ViewerReport,
    screenshot_pending: Option<PathBuf>,
    prev_eye: Option<DVec3>,
}

/// Opens the window and runs until it is closed (or the script / screenshot ends it). A
/// settings file that cannot be read or written is a warning on stderr, never an error: the
/// run goes on with the defaults and leaves a broken file as it is.
pub fn run_viewer(mut options: ViewerOptions, assets: &Assets, scene: WorldScene) -> Result<ViewerReport, ViewerError> {
    if std::env::var_os("DISPLAY").is_none() && std::env::var_os("WAYLAND_DISPLAY").is_none() {
        return Err(ViewerError::NoDisplay("DISPLAY is not set".into()));
    }
    let loaded = options.settings_path.as_deref().map(ViewerSettings::load).transpose();
    let mut settings = match loaded {
        Ok(s) => s.flatten().unwrap_or_default(),
        Err(e) => {
            // A broken file is reported and kept as it is: the run uses the defaults and saves
            // nothing over it.
            eprintln!(
                "warning: {e}; using the default settings, and leaving the file as it is (nothing is saved this run)"
            );
            options.settings_path = None;
            ViewerSettings::default()
        }
    };
    if let Some(effects) = &options.effects {
        settings.effects = effects.clone();
    }
    let event_loop = EventLoop::new().map_err(|e| ViewerError::NoDisplay(e.to_string()))?;
    let rig = match options.start.clone() {
        Some(rig) => rig,
        None => {
            let mut rig = CameraRig { fly_speed: settings.fly_speed, ..CameraRig::default() };
            rig.set_mode(settings.camera_mode);
            rig
        }
    };
    let time = options.start_time;
    let mut viewer = Viewer {
        options,
        assets,
        scene,
        settings,
        rig,
        gfx: None,
        error: None,
        keys: Default::default(),
        looking: false,
        look: Vec2::ZERO,
        time,
        script_time: 0.0,
        last_frame: None,
        ui: UiState::default(),
        report: ViewerReport::default(),
        screenshot_pending: None,
        prev_eye: None,
    };
    event_loop.run_app(&mut viewer).map_err(|e| ViewerError::NoDisplay(e.to_string()))?;
    if let Some(e) = viewer.error.take() {
        return Err(e);
    }
    // Whatever ended the run, the settings persist.
    viewer.ui.settings_dirty = true;
    viewer.save_settings_if_due();
    viewer.report.late_steps = viewer.scene.street_world().map_or(0, |w| w.stats().late_steps);
    // Asked for (by `report street`): the statistics as data.
    if let Some(path) = std::env::var_os(STATS_ENV) {
        let stats = WindowStats {
            frames: viewer.report.frames,
            size: viewer.report.size,
            adapter: viewer.report.adapter.clone(),
            frame_ms: viewer.report.frame_ms.clone(),
            late_street_steps: viewer.scene.street_world().map(|w| w.stats().late_steps),
            first_frame_s: viewer.report.first_frame_s,
        };
        stats.write(Path::new(&path))?;
    }
    Ok(viewer.report)
}

impl Viewer<'_> {
    fn fail(&mut self, event_loop: &ActiveEventLoop, e: ViewerError) {
        self.error.get_or_insert(e);
        event_loop.exit();
    }

    fn create_gfx(&self, event_loop: &ActiveEventLoop) -> Result<Gfx, ViewerError> {
        let attributes = Window::default_attributes()
            .with_title(self.options.title.clone())
            .with_inner_size(winit::dpi::PhysicalSize::new(self.options.width.max(64), self.options.height.max(64)));
        let window = Arc::new(event_loop.create_window(attributes).map_err(|e| ViewerError::NoDisplay(e.to_string()))?);
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let surface = instance
            .create_surface(Arc::clone(&window))
            .map_err(|e| RenderError::NoAdapter(format!("cannot make a surface for the window: {e}")))?;
        let ctx = RenderContext::for_surface(instance, &surface)?;
        let size = window.inner_size();
        let (width, height) = (size.width.max(1), size.height.max(1));
        let caps = surface.get_capabilities(&ctx.adapter);
        let format = caps
            .formats
            .iter()
            .copied()
            .find(|f| matches!(f, wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Rgba8Unorm))
            .or_else(|| caps.formats.first().copied())
            .ok_or_else(|| RenderError::NoAdapter("the surface offers no format".into()))?;
        let plain = format.remove_srgb_suffix();
        let srgb_view = plain.add_srgb_suffix();
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
            format: plain,
            color_space: Default::default(),
            width,
            height,
            present_mode: wgpu::PresentMode::AutoVsync,
            desired_maximum_frame_latency: 2,
            alpha_mode: caps.alpha_modes.first().copied().unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: vec![srgb_view],
        };
        let (renderer, target, presenter) = ctx.checked(|| {
            surface.configure(&ctx.device, &config);
            // A bake (no cached one) is minutes of a software rasteriser: shown as it goes.
            let bar = indicatif::ProgressBar::new(0).with_style(
                indicatif::ProgressStyle::with_template("{msg} {bar:30} {pos}/{len} keyframes ({eta} left)")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            bar.set_message("baking the impostor atlases");
            let progress = |done: u32, all: u32| {
                bar.set_length(u64::from(all));
                bar.set_position(u64::from(done));
            };
            let layout = street_impostor_layout();
            let bake = BakeOptions {
                layout: Some(&layout),
                cache: self.options.atlas_cache.as_ref(),
                progress: Some(&progress),
            };
            let kits = self.scene.crowd.kits_in_use();
            let gpu = CrowdAssetsGpu::new(
                &ctx,
                &self.assets.templates,
                &self.assets.accessories,
                &self.assets.kits,
                &kits,
                &bake,
            );
            bar.finish_and_clear();
            let renderer = CrowdRenderer::new(&ctx, gpu, Skinning::VertexShader);
            Ok((renderer, OffscreenTarget::new(&ctx, width, height), Presenter::new(&ctx, srgb_view)))
        })?;
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx,
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(ctx.device.limits().max_texture_dimension_2d as usize),
        );
        let egui_renderer = egui_wgpu::Renderer::new(&ctx.device, plain, egui_wgpu::RendererOptions::default());
        self.report_adapter(&ctx);
        Ok(Gfx { window, surface, config, srgb_view, ctx, renderer, target, presenter, egui_state, egui_renderer })
    }

    fn report_adapter(&self, ctx: &RenderContext) {
        eprintln!("adapter: {}", ctx.adapter_summary());
    }

    fn camera_input(&mut self) -> CameraInput {
        let key = |k: KeyCode| self.keys.contains(&k);
        let axis = |pos: KeyCode, neg: KeyCode| f32::from(u8::from(key(pos))) - f32::from(u8::from(key(neg)));
        let input = CameraInput {
            forward: axis(KeyCode::KeyW, KeyCode::KeyS),
            right: axis(KeyCode::KeyD, KeyCode::KeyA),
            up: axis(KeyCode::Space, KeyCode::KeyC),
            run: key(KeyCode::ShiftLeft) || key(KeyCode::ShiftRight),
            look: self.look * self.settings.mouse_sensitivity,
        };
        self.look = Vec2::ZERO;
        input
    }

    /// One frame: camera, world step, render, screenshot, interface, present.
    fn frame(&mut self, event_loop: &ActiveEventLoop) -> Result<(), ViewerError> {
        let now = Instant::now();
        let real_dt = self.last_frame.map_or(0.0, |t| (now - t).as_secs_f64());
        if self.last_frame.is_some() {
            self.report.frame_ms.push(real_dt * 1e3);
        }
        self.last_frame = Some(now);

        let (eye, target, dt) = self.camera(event_loop, real_dt);
        let effects = self.step_world(eye, target, dt)?;

        let Some((width, height)) = self.fit_to_window() else { return Ok(()) };
        let settings = self.frame_settings(eye, target, &effects);
        let (stats, render_ms) = self.render_scene((width, height), &settings)?;
        self.count_frame(event_loop, (width, height))?;

        let Some(egui_frame) = self.interface(real_dt, render_ms, &stats, (width, height)) else { return Ok(()) };
        if !self.present(egui_frame) {
            return Ok(());
        }
        self.report.last = stats;
        self.save_settings_if_due();
        Ok(())
    }

    /// Camera: the script's, or the user's. Returns the eye, the target and the frame's time
    /// step.
    fn camera(&mut self, event_loop: &ActiveEventLoop, real_dt: f64) -> (DVec3, DVec3, f64) {
        match &self.options.script {
            Some(script) => {
                let dt = script.fixed_step.unwrap_or(real_dt);
                self.script_time += dt;
                let (eye, target) = script.at(self.script_time);
                if self.script_time >= script.duration() && script.exit_at_end {
                    event_loop.exit();
                }
                (eye, target, dt)
            }
            None => {
                let input = self.camera_input();
                self.rig.fly_speed = self.settings.fly_speed;
                // Auto-walk steps around the walkers of the last frame (world (x, y) is the
                // camera's (x, −z)).
                let around: Vec<glam::DVec2> = (self.scene.walkers().iter())
                    .map(|w| {
                        let p = w.world();
                        glam::DVec2::new(p.x, -p.y)
                    })
                    .collect();
                self.rig.keep_clear(&around);
                self.rig.update(&input, real_dt);
                (self.rig.position, self.rig.target(), real_dt)
            }
        }
    }

    /// Advances the clock and steps the world → crowd → statics / overlay for this camera;
    /// returns the effects the frame draws with.
    fn step_world(&mut self, eye: DVec3, target: DVec3, dt: f64) -> Result<Effects, ViewerError> {
        let speed = match self.prev_eye {
            Some(p) if dt > 1e-6 => (eye.x - p.x) / dt,
            _ => 0.0,
        };
        self.prev_eye = Some(eye);
        if !self.settings.paused {
            self.time += dt * self.settings.time_scale;
        }

        // World → crowd → statics / overlay.
        self.scene.set_view_distance(self.settings.view_distance)?;
        let effects = self.settings.effects.clone();
        // What this camera can see: the horizontal half-angle of a 60° vertical field at the
        // window's aspect, out to the last LOD tier or the far plane, whichever is nearer.
        let aspect = self.gfx.as_ref().map_or(16.0 / 9.0, |g| {
            let size = g.window.inner_size();
            f64::from(size.width.max(1)) / f64::from(size.height.max(1))
        });
        let view = super::world_scene::SimulationView {
            eye,
            forward: (target - eye).normalize_or_zero(),
            half_angle: ((30f64).to_radians().tan() * aspect).atan(),
            far: f64::from(self.settings.lod.impostor + self.settings.lod.hysteresis)
                .min(self.settings.view_distance + 60.0),
        };
        let step = super::world_scene::StepOptions { density: self.settings.density, view: Some(view) };
        self.scene.step(eye, speed, self.time, &effects, step, self.assets)?;
        Ok(effects)
    }

    /// Fits the surface and the offscreen target to the window; returns its size (`None`:
    /// no window yet).
    fn fit_to_window(&mut self) -> Option<(u32, u32)> {
        let gfx = self.gfx.as_mut()?;
        let size = gfx.window.inner_size();
        let (width, height) = (size.width.max(1), size.height.max(1));
        if (width, height) != (gfx.config.width, gfx.config.height) {
            gfx.config.width = width;
            gfx.config.height = height;
            gfx.surface.configure(&gfx.ctx.device, &gfx.config);
        }
        if (gfx.target.width, gfx.target.height) != (width, height) {
            gfx.target = OffscreenTarget::new(&gfx.ctx, width, height);
        }
        Some((width, height))
    }

    /// What the renderer draws this frame with.
    fn frame_settings(&self, eye: DVec3, target: DVec3, effects: &Effects) -> FrameSettings {
        FrameSettings {
            camera: Camera {
                eye: self.scene.to_frame(eye),
                target: self.scene.to_frame(target),
                fov_y: 60f32.to_radians(),
                near: 0.1,
                far: (self.settings.view_distance as f32 + 60.0).max(100.0),
            },
            lighting: Default::default(),
            shadows: effects.shadows.clone(),
            lod: effects.tiers.apply(&self.settings.lod),
            lod_debug: effects.lod_debug || self.options.lod_debug,
            impostor_shadows: true,
            statics: true,
            accessories: effects.accessories > 0.0,
            ground_detail: effects.ground_detail,
            clear: [0.55, 0.68, 0.85],
            gpu_timing: self.ui.gpu_timing,
        }
    }

    /// Renders the scene into the offscreen target; returns its stats and the wall time, ms.
    fn render_scene(
        &mut self,
        (width, height): (u32, u32),
        settings: &FrameSettings,
    ) -> Result<(FrameStats, f64), ViewerError> {
        let gfx = self.gfx.as_mut().expect("fitted to the window");
        let render_start = Instant::now();
        let input = self.scene.input(self.assets);
        let stats = gfx.ctx.checked(|| {
            gfx.renderer.render(
                &gfx.ctx,
                &gfx.target.colour_view,
                &gfx.target.depth_view,
                (width, height),
                &input,
                settings,
            )
        })?;
        let render_ms = render_start.elapsed().as_secs_f64() * 1e3;
        Ok((stats, render_ms))
    }

    /// Counts the frame, and writes the screenshot when it is due (closing after it when asked).
    fn count_frame(&mut self, event_loop: &ActiveEventLoop, size: (u32, u32)) -> Result<(), ViewerError> {
        self.report.frames += 1;
        self.report.size = size;
        if self.report.frames == 1 {
            self.report.first_frame_s = Some(self.options.started.elapsed().as_secs_f64());
        }
        if self.options.screenshot_after == Some(self.report.frames) {
            self.screenshot_pending = Some(self.options.screenshot.clone());
            if self.options.exit {
                event_loop.exit();
            }
        }
        if let Some(path) = self.screenshot_pending.take() {
            let gfx = self.gfx.as_ref().expect("fitted to the window");
            let image = gfx.target.read(&gfx.ctx)?;
            save_png(&image, &path)?;
            eprintln!("screenshot: {}", path.display());
            self.report.screenshots.push(path);
        }
        Ok(())
    }

    /// The interface: records the frame, runs the panels (a changed setting is saved later),
    /// takes in egui's textures and tessellates its shapes.
    fn interface(
        &mut self,
        real_dt: f64,
        render_ms: f64,
        stats: &FrameStats,
        (width, height): (u32, u32),
    ) -> Option<EguiFrame> {
        let record = FrameRecord {
            frame_ms: real_dt * 1e3,
            scene: self.scene.timings,
            select_ms: stats.cpu_select * 1e3,
            animate_ms: stats.cpu_animate * 1e3,
            record_ms: stats.cpu_record * 1e3,
            render_ms,
            gpu: stats.gpu,
        };
        self.ui.push(record, &self.scene);
        let gfx = self.gfx.as_mut()?;
        let raw = gfx.egui_state.take_egui_input(&gfx.window);
        let egui_ctx = gfx.egui_state.egui_ctx().clone();
        let mut changed = false;
        let mut mode = self.rig.mode;
        let full = egui_ctx.run_ui(raw, |root| {
            changed |= ui::panels(root, &mut self.ui, &mut self.settings, &mut mode, stats, &self.scene);
        });
        if mode != self.rig.mode {
            self.rig.set_mode(mode);
            self.settings.camera_mode = mode;
            changed = true;
        }
        if changed {
            self.ui.settings_dirty = true;
        }
        let mut full = full;
        // Textures egui sent must be taken in (and the delta emptied) whatever happens next.
        let mut textures = std::mem::take(&mut full.textures_delta);
        for (id, deltas) in textures.set.drain() {
            for d in &deltas {
                gfx.egui_renderer.update_texture(&gfx.ctx.device, &gfx.ctx.queue, id, d);
            }
        }
        let freed: Vec<egui::TextureId> = textures.free.drain().collect();
        textures.clear();
        gfx.egui_state.handle_platform_output(&gfx.window, full.platform_output);
        let ppp = full.pixels_per_point;
        let paint = egui_ctx.tessellate(full.shapes, ppp);
        let screen = egui_wgpu::ScreenDescriptor { size_in_pixels: [width, height], pixels_per_point: ppp };
        Some(EguiFrame { paint, screen, freed })
    }

    /// Copies the frame onto the window's surface, draws the interface over it and presents;
    /// `false` when the surface gave no texture this time (reconfigured when outdated or lost).
    fn present(&mut self, egui_frame: EguiFrame) -> bool {
        let EguiFrame { paint, screen, freed } = egui_frame;
        let Some(gfx) = self.gfx.as_mut() else { return false };
        let surface_texture = match gfx.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(t) | wgpu::CurrentSurfaceTexture::Suboptimal(t) => t,
            other => {
                if matches!(other, wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost) {
                    gfx.surface.configure(&gfx.ctx.device, &gfx.config);
                }
                freed.iter().for_each(|id| gfx.egui_renderer.free_texture(id));
                return false;
            }
        };
        let srgb = surface_texture
            .texture
            .create_view(&wgpu::TextureViewDescriptor { format: Some(gfx.srgb_view), ..Default::default() });
        let plain = surface_texture.texture.create_view(&Default::default());
        let mut encoder =
            gfx.ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("present") });
        gfx.presenter.record(&gfx.ctx, &mut encoder, &gfx.target, &srgb);
        let extra = gfx.egui_renderer.update_buffers(&gfx.ctx.device, &gfx.ctx.queue, &mut encoder, &paint, &screen);
        {
            let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("egui"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &plain,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let mut pass = pass.forget_lifetime();
            gfx.egui_renderer.render(&mut pass, &paint, &screen);
        }
        gfx.ctx.queue.submit(extra.into_iter().chain([encoder.finish()]));
        gfx.window.pre_present_notify();
        gfx.ctx.queue.present(surface_texture);
        freed.iter().for_each(|id| gfx.egui_renderer.free_texture(id));
        true
    }

    fn save_settings_if_due(&mut self) {
        if !self.ui.settings_dirty {
            return;
        }
        if let Some(path) = &self.options.settings_path {
            match self.settings.save(path) {
                Ok(()) => self.ui.settings_dirty = false,
                Err(e) => {
                    eprintln!("warning: {e}");
                    self.ui.settings_dirty = false;
                }
            }
        }
    }
}

/// Impostor views of the street: the book's 16 × 4 views at 32 × 64 texels each. Impostors
/// start at the rigid tier's end (40 m by default), where a person is under 40 pixels tall at
/// 720 lines, so the smaller cells lose nothing visible and the atlas of every walk the
/// street plays (all four behaviours) takes a quarter of the memory.
#[must_use]
pub fn street_impostor_layout() -> crate::crowd::assets::ViewLayout {
    crate::crowd::assets::ViewLayout { cell_width: 32, cell_height: 64, ..Default::default() }
}

/// Writes a PNG next to its final name, then renames it into place.
pub fn save_png(image: &image::RgbaImage, path: &Path) -> Result<(), ViewerError> {
    let err = |source| ViewerError::Screenshot { path: path.to_owned(), source };
    let io = |e: crate::output::OutputError| err(image::ImageError::IoError(std::io::Error::other(e.to_string())));
    // Removed if the encoding fails before the rename.
    let staged = crate::output::Staged::beside(path).map_err(io)?;
    image.save_with_format(staged.path(), image::ImageFormat::Png).map_err(err)?;
    staged.commit().map_err(io)
}

impl ApplicationHandler for Viewer<'_> {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.gfx.is_some() {
            return;
        }
        let setup = std::time::Instant::now();
        match self.create_gfx(event_loop) {
            Ok(gfx) => {
                self.report.gpu_setup_s = setup.elapsed().as_secs_f64();
                self.report.upload = gfx.renderer.assets.stats.clone();
                self.report.adapter = gfx.ctx.adapter_summary();
                self.gfx = Some(gfx);
            }
            Err(e) => self.fail(event_loop, e),
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(gfx) = self.gfx.as_mut() else { return };
        let response = gfx.egui_state.on_window_event(&gfx.window, &event);
        match event {
            WindowEvent::CloseRequested => {
                self.ui.settings_dirty = true;
                self.save_settings_if_due();
                event_loop.exit();
            }
            WindowEvent::RedrawRequested => {
                if let Err(e) = self.frame(event_loop) {
                    self.fail(event_loop, e);
                }
            }
            WindowEvent::KeyboardInput { event, .. } if !response.consumed => {
                if let PhysicalKey::Code(code) = event.physical_key {
                    match event.state {
                        ElementState::Pressed => {
                            self.keys.insert(code);
                            match code {
                                KeyCode::F12 if !event.repeat => {
                                    let secs = std::time::SystemTime::now()
                                        .duration_since(std::time::UNIX_EPOCH)
                                        .map_or(0, |d| d.as_secs());
                                    self.screenshot_pending = Some(PathBuf::from(format!(
                                        "screenshots/crowdpatch-{secs}-{}.png",
                                        self.report.frames
                                    )));
                                }
                                KeyCode::Digit1 => self.ui.request_mode = Some(CameraMode::Walk),
                                KeyCode::Digit2 => self.ui.request_mode = Some(CameraMode::Fly),
                                KeyCode::Digit3 => self.ui.request_mode = Some(CameraMode::AutoWalk),
                                KeyCode::KeyP => self.settings.paused = !self.settings.paused,
                                KeyCode::Escape => {
                                    self.ui.settings_dirty = true;
                                    self.save_settings_if_due();
                                    event_loop.exit();
                                }
                                _ => {}
                            }
                        }
                        ElementState::Released => {
                            self.keys.remove(&code);
                        }
                    }
                }
            }
            WindowEvent::MouseInput { state, button: MouseButton::Right, .. } => {
                self.looking = state == ElementState::Pressed && !response.consumed;
            }
            WindowEvent::Focused(false) => {
                self.keys.clear();
                self.looking = false;
            }
            _ => {}
        }
        if let Some(mode) = self.ui.request_mode.take()
            && mode != self.rig.mode
        {
            self.rig.set_mode(mode);
            self.settings.camera_mode = mode;
            self.ui.settings_dirty = true;
        }
    }

    fn device_event(&mut self, _event_loop: &ActiveEventLoop, _id: winit::event::DeviceId, event: DeviceEvent) {
        if let DeviceEvent::MouseMotion { delta } = event
            && self.looking
        {
            self.look += Vec2::new(delta.0 as f32, delta.1 as f32);
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(gfx) = &self.gfx {
            gfx.window.request_redraw();
        }
    }
}
