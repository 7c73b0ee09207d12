//! One-shot headless rendering of a scene: what `crowdpatch render`, the GPU tests and the
//! render report share.

use glam::Vec3;

use super::context::{RenderContext, RenderError};
use super::humans::{BakeOptions, CrowdAssetsGpu};
use super::overlay::Overlay;
use super::renderer::{Camera, CrowdRenderer, FrameInput, FrameSettings, FrameStats, Skinning};
use super::scene::{SceneDesc, SceneError};
use super::statics::Statics;
use super::target::OffscreenTarget;
use crate::crowd::assets::Assets;
use crate::crowd::frame::{Body, PatchCell};

/// A scene made ready to render: bodies, cells, statics and the frame settings.
#[derive(Clone, Debug)]
pub struct PreparedScene {
    /// The humans at the scene time, cell by cell.
    pub bodies: Vec<Body>,
    /// The bodies sorted into [`crate::render::SCENE_CELL_SIZE`] cells (each a range of `bodies`).
    pub cells: Vec<PatchCell>,
    /// The scene's grounds and objects.
    pub statics: Statics,
    /// Debug lines to draw over the scene; empty for a scene file.
    pub overlay: Overlay,
    /// Camera, lighting, shadows and LOD of the scene, every optional stage on.
    pub settings: FrameSettings,
}

impl PreparedScene {
    /// `time` overrides the scene's clock (seconds) when given.
    ///
    /// # Errors
    /// A placed human names a template `assets` does not hold.
    pub fn new(scene: &SceneDesc, assets: &Assets, time: Option<f64>) -> Result<Self, SceneError> {
        let mut scene = scene.clone();
        if let Some(t) = time {
            scene.time = t;
        }
        let appearances = assets.templates.iter().map(|t| t.template.appearances.len()).min().unwrap_or(1);
        let names: Vec<&str> = assets.templates.iter().map(|t| t.template.name.as_str()).collect();
        let (bodies, cells) = scene.crowd(&assets.kits, &names, appearances)?;
        let camera = Camera {
            eye: Vec3::from(scene.camera.eye),
            target: Vec3::from(scene.camera.target),
            fov_y: scene.camera.fov_y_deg.to_radians(),
            near: 0.1,
            far: scene.lod.impostor.clamp(50.0, 5000.0) + 20.0,
        };
        let settings = FrameSettings {
            camera,
            lighting: scene.lighting.clone(),
            shadows: scene.shadows.clone(),
            lod: scene.lod.clone(),
            lod_debug: scene.lod_debug,
            impostor_shadows: true,
            statics: true,
            accessories: true,
            ground_detail: true,
            clear: [0.55, 0.68, 0.85],
            gpu_timing: false,
        };
        Ok(Self { bodies, cells, statics: scene.statics(), overlay: Overlay::default(), settings })
    }

    /// The distinct motion kits the bodies play (what the GPU upload is limited to).
    #[must_use]
    pub fn kits_in_use(&self) -> Vec<u32> {
        let mut k: Vec<u32> = self.bodies.iter().map(|b| b.kit).collect();
        k.sort_unstable();
        k.dedup();
        k
    }
}

/// A renderer with its target, for repeated frames of one size.
pub struct Headless {
    /// The windowless GPU context.
    pub ctx: RenderContext,
    /// The renderer, holding the uploaded assets.
    pub renderer: CrowdRenderer,
    /// The colour and depth target every frame is drawn into.
    pub target: OffscreenTarget,
}

impl Headless {
    /// Uploads the assets of `kits_in_use` (the impostor atlases as `bake` says) and makes a
    /// `width` × `height` target.
    pub fn new(
        assets: &Assets,
        kits_in_use: &[u32],
        bake: &BakeOptions<'_>,
        skinning: Skinning,
        (width, height): (u32, u32),
    ) -> Result<Self, RenderError> {
        let ctx = RenderContext::headless()?;
        let (renderer, target) = ctx.checked(|| {
            let gpu =
                CrowdAssetsGpu::new(&ctx, &assets.templates, &assets.accessories, &assets.kits, kits_in_use, bake);
            let renderer = CrowdRenderer::new(&ctx, gpu, skinning);
            let target = OffscreenTarget::new(&ctx, width.max(1), height.max(1));
            Ok((renderer, target))
        })?;
        Ok(Self { ctx, renderer, target })
    }

    /// Renders one frame of a prepared scene and waits for it.
    pub fn frame(
        &mut self,
        assets: &Assets,
        scene: &PreparedScene,
        settings: &FrameSettings,
    ) -> Result<FrameStats, RenderError> {
        let input = FrameInput {
            templates: &assets.templates,
            kits: &assets.kits,
            bodies: &scene.bodies,
            cells: &scene.cells,
            statics: &scene.statics,
            overlay: &scene.overlay,
        };
        self.frame_input(&input, settings)
    }

    /// Renders one frame of `input` and waits for it.
    pub fn frame_input(&mut self, input: &FrameInput<'_>, settings: &FrameSettings) -> Result<FrameStats, RenderError> {
        let Self { ctx, renderer, target } = self;
        let stats = ctx.checked(|| {
            renderer.render(
                ctx,
                &target.colour_view,
                &target.depth_view,
                (target.width, target.height),
                input,
                settings,
            )
        })?;
        ctx.wait()?;
        Ok(stats)
    }

    /// Renders one frame and reads it back.
    pub fn shot(
        &mut self,
        assets: &Assets,
        scene: &PreparedScene,
        settings: &FrameSettings,
    ) -> Result<(image::RgbaImage, FrameStats), RenderError> {
        let stats = self.frame(assets, scene, settings)?;
        Ok((self.target.read(&self.ctx)?, stats))
    }
}
