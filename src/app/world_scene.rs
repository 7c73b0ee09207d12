//! A world as one frame sees it — the endless street streamed around the camera, or a city
//! with every patch loaded — its walkers turned into bodies and cells, the patches' ground and
//! objects, and the debug overlay, each built only when the scene's effects ask for it. Shared
//! by the window, the headless measurements and the effects test, so all three draw the same
//! thing.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use glam::{DVec2, DVec3, Vec2, Vec3};

use crate::crowd::assets::Assets;
use crate::crowd::frame::{BodiesError, BodyOptions, CrowdBodies, PatchRef, TemplateMix, to_render};
use crate::patch::{Outline, Patch};
use crate::render::Effects;
use crate::render::FrameInput;
use crate::render::Overlay;
use crate::render::{Material, Statics};
use crate::seed::mix;
pub use crate::world::SimulationView;
use crate::world::city::{CityDrawing, GroundKind};
use crate::world::{
    CityStream, PatchLibrary, Placed, Population, StreetConfig, StreetLayout, StreetWorld, WalkerView, WorldError,
};

/// Why a street scene could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SceneBuildError {
    /// The world behind the scene (street, city).
    #[error(transparent)]
    World(#[from] WorldError),
    /// The crowd's bodies (templates, motion kits).
    #[error(transparent)]
    Bodies(#[from] BodiesError),
}

/// CPU milliseconds of the scene's stages in the last step (0: the stage did not run).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SceneTimings {
    /// Streaming and walker hand-offs (`StreetWorld::update`).
    pub simulation: f64,
    /// Walker positions and body entities.
    pub bodies: f64,
    /// Ground and objects (rebuilt only when the set of patches changes).
    pub statics: f64,
    pub overlay: f64,
}

/// What the scene holds this step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SceneCounts {
    pub patches: u32,
    /// Walkers evaluated this step (in view, shown by the density), of `walkers_existing`.
    pub walkers: u32,
    pub walkers_existing: u32,
    pub endogenous: u32,
    /// Times the statics were rebuilt so far.
    pub statics_builds: u64,
}

/// Settings of one step that are not effects.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOptions {
    /// Fraction of walkers shown (by id).
    pub density: f32,
    /// What the camera can see; `None`: every walker is evaluated.
    pub view: Option<SimulationView>,
}

/// A city: every patch placed and loaded at once (the top-down world), with the map's
/// look (footprints, heights, courtyards, the ground of each cell).
pub struct CityWorld {
    pub population: Population,
    /// The loaded patches, by id.
    pub placed: BTreeMap<u64, Placed>,
    pub drawing: CityDrawing,
    /// The streaming worker of a streamed city (`None`: every patch was loaded at once).
    pub stream: Option<CityStream>,
}

/// A streamed city lets a loaded patch go when the spot the camera looks at is this much
/// (m) farther from it than the stream's radius: hysteresis against loading and letting go
/// the same cells as the camera turns.
pub const CITY_KEEP_MARGIN: f64 = 80.0;

/// Where a streamed city generates around: this far (m) ahead of the eye along its view,
/// on the ground, so that the cells the camera looks at come first.
pub const CITY_LOOK_AHEAD: f64 = 60.0;

/// Where the walkers come from.
pub enum Source {
    /// The endless street, streamed around the camera.
    Street(Box<StreetWorld>),
    City(Box<CityWorld>),
}

/// A world, ready to be drawn.
pub struct WorldScene {
    /// The world the walkers come from: the streamed street or a city.
    pub source: Source,
    /// The last step's bodies and patch cells (render frame), built from the walkers and the
    /// patches' endogenous people.
    pub crowd: CrowdBodies,
    /// The patches' ground and objects, render frame; rebuilt only when the loaded patches,
    /// the origin or the effects asking for them change.
    pub statics: Statics,
    /// The debug overlay's lines, rebuilt each step the effects ask for an overlay (else empty).
    pub overlay: Overlay,
    /// Render-frame origin in the world plane: positions handed on are relative to it.
    pub origin: DVec2,
    walkers: Vec<WalkerView>,
    statics_key: Option<u64>,
    /// CPU milliseconds of the last step's stages.
    pub timings: SceneTimings,
    /// Patches, walkers and endogenous people of the last step.
    pub counts: SceneCounts,
    /// Each human template's share of the people (`None`: every template alike).
    template_mix: Option<TemplateMix>,
    /// A city's map meshes and the key (origin, effects) they were made for.
    city_meshes: Option<(u64, Arc<Vec<crate::render::PolyMesh>>)>,
}

/// Render origins snap to this grid (m), so f32 positions stay small and only jump rarely.
const ORIGIN_GRID: f64 = 256.0;

impl WorldScene {
    /// The endless street of `layout`.
    pub fn street(
        layout: Arc<StreetLayout>,
        library: Arc<PatchLibrary>,
        config: StreetConfig,
        time: f64,
        assets: &Assets,
    ) -> Result<Self, SceneBuildError> {
        let crowd = CrowdBodies::new(&layout.recipe.behaviour, &assets.kits)?;
        let world = StreetWorld::new(layout, library, config, time)?;
        Ok(Self::with(Source::Street(Box::new(world)), crowd))
    }

    /// A city of `placed` patches (period `period`) drawn as `drawing` says; walkers behave
    /// as the shipped street recipe says.
    pub fn city(
        placed: Vec<Placed>,
        drawing: CityDrawing,
        period: f64,
        time: f64,
        behaviour: &crate::world::BehaviourRecipe,
        assets: &Assets,
    ) -> Result<Self, SceneBuildError> {
        Self::streamed_city(placed, None, drawing, period, time, behaviour, assets)
    }

    /// A city streamed around the camera by `stream` (`None`: `placed` is the whole city),
    /// starting with `placed` loaded.
    ///
    /// # Errors
    /// A period or time that is not finite (or a period ≤ 0), or a behaviour the motion kits
    /// cannot play.
    pub fn streamed_city(
        placed: Vec<Placed>,
        stream: Option<CityStream>,
        drawing: CityDrawing,
        period: f64,
        time: f64,
        behaviour: &crate::world::BehaviourRecipe,
        assets: &Assets,
    ) -> Result<Self, SceneBuildError> {
        if !(period.is_finite() && period > 0.0 && time.is_finite()) {
            return Err(WorldError::Recipe(format!(
                "city period {period} s and time {time} s must be finite, period > 0"
            ))
            .into());
        }
        let crowd = CrowdBodies::new(behaviour, &assets.kits)?;
        let mut population = Population::new(period, time);
        for p in &placed {
            population.load(p.clone());
        }
        let placed = placed.into_iter().map(|p| (p.id, p)).collect();
        Ok(Self::with(Source::City(Box::new(CityWorld { population, placed, drawing, stream })), crowd))
    }

    fn with(source: Source, crowd: CrowdBodies) -> Self {
        Self {
            source,
            crowd,
            statics: Statics::default(),
            overlay: Overlay::default(),
            origin: DVec2::ZERO,
            walkers: Vec::new(),
            statics_key: None,
            timings: SceneTimings::default(),
            counts: SceneCounts::default(),
            template_mix: None,
            city_meshes: None,
        }
    }

    /// Draws people from the templates by `mix` (made against the assets' template names, in
    /// their order, e.g. with [`TemplateMix::parse`]) instead of every template alike. A mix of
    /// another number of templates than the assets a step is given hold is not used there
    /// (every template alike), so a template index never points past the assets.
    pub fn set_template_mix(&mut self, mix: TemplateMix) {
        self.template_mix = Some(mix);
    }

    /// The streamed street, when this is one.
    #[must_use]
    pub fn street_world(&self) -> Option<&StreetWorld> {
        match &self.source {
            Source::Street(w) => Some(w),
            Source::City(_) => None,
        }
    }

    #[must_use]
    /// The walkers evaluated by the last [`WorldScene::step`] (those a view needed).
    pub fn walkers(&self) -> &[WalkerView] {
        &self.walkers
    }

    /// The population of patches and walkers: the street world's, or the city's.
    pub fn population(&self) -> &Population {
        population_of(&self.source)
    }

    /// Sets the street's view distance (a city shows everything).
    pub fn set_view_distance(&mut self, metres: f64) -> Result<(), WorldError> {
        match &mut self.source {
            Source::Street(w) => w.set_view_ahead(metres),
            Source::City(_) => Ok(()),
        }
    }

    /// The render-frame position of a world point (x east, y up, z = −north).
    #[must_use]
    pub fn to_frame(&self, p: DVec3) -> Vec3 {
        Vec3::new((p.x - self.origin.x) as f32, p.y as f32, (p.z + self.origin.y) as f32)
    }

    /// Moves the camera to world `eye` (moving at `speed` m/s along the street) and the
    /// world to absolute `time`, then rebuilds what `effects` asks for.
    pub fn step(
        &mut self,
        eye: DVec3,
        speed: f64,
        time: f64,
        effects: &Effects,
        options: StepOptions,
        assets: &Assets,
    ) -> Result<(), WorldError> {
        let t0 = Instant::now();
        match &mut self.source {
            Source::Street(w) => w.update(eye.x, speed, time)?,
            Source::City(c) => {
                if !time.is_finite() {
                    return Err(WorldError::Recipe(format!("time {time} s must be finite")));
                }
                if let Some(stream) = &mut c.stream {
                    let ahead = options.view.map_or(DVec2::ZERO, |v| {
                        let f = DVec2::new(v.forward.x, -v.forward.z);
                        f.try_normalize().unwrap_or(DVec2::ZERO) * CITY_LOOK_AHEAD
                    });
                    let at = DVec2::new(eye.x, -eye.z) + ahead;
                    for p in stream.take_ready()? {
                        // Made again (a neighbour's failure emptied an edge): replaced.
                        c.population.evict(p.id);
                        c.population.load(p.clone());
                        c.placed.insert(p.id, p);
                    }
                    let keep = stream.radius + CITY_KEEP_MARGIN;
                    let far: Vec<u64> =
                        c.placed.values().filter(|p| p.bounding_circle().0.distance(at) > keep).map(|p| p.id).collect();
                    for id in far {
                        c.population.evict(id);
                        c.placed.remove(&id);
                        stream.release(id);
                    }
                    stream.request(at);
                }
                c.population.advance(time);
            }
        }
        let t1 = Instant::now();
        let snap = |v: f64| if v.is_finite() { (v / ORIGIN_GRID).floor() * ORIGIN_GRID } else { 0.0 };
        self.origin = DVec2::new(snap(eye.x), snap(-eye.z));
        // Only what a view needs is evaluated (LOS): patches out of view or beyond the last
        // tier, and walkers the density hides, cost nothing here.
        let density = options.density.clamp(0.0, 1.0);
        let shown = |id: u64| density >= 1.0 || ((mix(id, 0xde75) >> 40) as f32 / (1u64 << 24) as f32) < density;
        let cone = options.view.map(|v| v.cone());
        let needed = |p: &Placed| {
            cone.is_none_or(|c| {
                let (centre, radius) = p.bounding_circle();
                c.may_see(centre, radius)
            })
        };
        self.counts.walkers_existing = match &mut self.source {
            Source::Street(w) => w.evaluate_needed(needed, shown, &mut self.walkers),
            Source::City(c) => c.population.evaluate_needed(needed, shown, &mut self.walkers),
        } as u32;
        let in_population = loaded(&self.source);
        let patches = in_population.iter().map(|&(id, origin, _, patch)| PatchRef { id, origin, patch });
        let appearances = assets.templates.iter().map(|t| t.template.appearances.len()).min().unwrap_or(1);
        let body_options = BodyOptions {
            templates: match &self.template_mix {
                Some(mix) if mix.len() == assets.templates.len() => mix.clone(),
                _ => TemplateMix::uniform(assets.templates.len()),
            },
            appearances: appearances.min(usize::from(u16::MAX)) as u16,
            accessories: effects.accessories,
            endogenous: effects.endogenous,
        };
        self.crowd.update(&self.walkers, patches, self.origin, time, &body_options);
        drop(in_population);
        let t2 = Instant::now();
        self.counts.patches = self.crowd.cells.len() as u32;
        self.counts.walkers = self.walkers.len() as u32;
        self.counts.endogenous =
            self.crowd.bodies.len() as u32 - self.counts.walkers.min(self.crowd.bodies.len() as u32);

        // Statics: only when the patches (or what is asked of them) change.
        let mut key = mix(
            mix(self.origin.x.to_bits(), self.origin.y.to_bits()),
            u64::from(effects.objects) | u64::from(effects.ground_detail) << 1,
        );
        for (id, ..) in loaded(&self.source) {
            key = mix(key, id);
        }
        if self.statics_key != Some(key) {
            self.rebuild_statics(effects);
            self.statics_key = Some(key);
            self.counts.statics_builds += 1;
        }
        let t3 = Instant::now();
        self.overlay.clear();
        if effects.overlays.any() {
            self.rebuild_overlay(effects);
        }
        let t4 = Instant::now();
        let ms = |a: Instant, b: Instant| (b - a).as_secs_f64() * 1e3;
        self.timings = SceneTimings {
            simulation: ms(t0, t1),
            bodies: ms(t1, t2),
            statics: ms(t2, t3),
            overlay: if effects.overlays.any() { ms(t3, t4) } else { 0.0 },
        };
        Ok(())
    }

    /// The frame's input for the renderer.
    #[must_use]
    pub fn input<'a>(&'a self, assets: &'a Assets) -> FrameInput<'a> {
        FrameInput {
            templates: &assets.templates,
            kits: &assets.kits,
            bodies: &self.crowd.bodies,
            cells: &self.crowd.cells,
            statics: &self.statics,
            overlay: &self.overlay,
        }
    }

    fn rebuild_statics(&mut self, effects: &Effects) {
        let mut s = Statics::default();
        let origin = self.origin;
        let frame = |p: Vec2, patch_origin: DVec2| to_render(patch_origin + p.as_dvec2(), origin);
        if let Source::City(c) = &self.source {
            // The map's meshes depend on the origin and the effects only, not on which cells
            // are loaded (a streamed city loads cells all the time): made once per key and
            // shared, so the renderer uploads them once.
            let key = mix(
                mix(origin.x.to_bits(), origin.y.to_bits()),
                u64::from(effects.objects) | u64::from(effects.ground_detail) << 1,
            );
            let meshes = match &self.city_meshes {
                Some((k, m)) if *k == key => Arc::clone(m),
                _ => {
                    let mut drawn = Statics::default();
                    draw_city(&mut drawn, &c.drawing, origin, effects);
                    drawn.meshes
                }
            };
            self.city_meshes = Some((key, Arc::clone(&meshes)));
            s.meshes = meshes;
        }
        let street = matches!(self.source, Source::Street(_));
        for (id, patch_origin, base, patch) in loaded(&self.source) {
            let (lo, hi) = bounds(patch.polygon.vertices());
            let (a, b) = (frame(lo, patch_origin), frame(hi, patch_origin));
            let (material, colour) = match base {
                "street" | "crossing" => (Material::Asphalt, [0.32, 0.32, 0.34]),
                "pocket_park" => (Material::Grass, [0.3, 0.5, 0.22]),
                "building" => (Material::Paving, [0.62, 0.6, 0.56]),
                _ => (Material::Cobblestone, [0.55, 0.52, 0.48]),
            };
            let material = if effects.ground_detail { material } else { Material::Plain };
            if street {
                s.ground([a.x.min(b.x), a.z.min(b.z)], [a.x.max(b.x), a.z.max(b.z)], colour, material);
            }
            if !effects.objects {
                continue;
            }
            for (j, object) in patch.statics.iter().enumerate() {
                let h = mix(mix(id, 0x57a7), j as u64);
                let u = (h >> 40) as f32 / (1u64 << 24) as f32;
                match &object.shape {
                    Outline::Polygon(points) => {
                        let (lo, hi) = bounds(points);
                        let (a, b) = (frame(lo, patch_origin), frame(hi, patch_origin));
                        let (height, colour) = match object.kind.as_str() {
                            "building" => (7.0 + 14.0 * u, [0.55 + 0.3 * u, 0.5 + 0.2 * u, 0.45 + 0.1 * (1.0 - u)]),
                            "hedge" => (1.1, [0.2, 0.4, 0.16]),
                            _ => (1.0, [0.5, 0.5, 0.5]),
                        };
                        s.block([a.x.min(b.x), a.z.min(b.z)], [a.x.max(b.x), a.z.max(b.z)], height, colour);
                    }
                    Outline::Circle { centre, radius } => {
                        let at = frame(*centre, patch_origin);
                        match object.kind.as_str() {
                            "lamp" => s.lamp(at),
                            "tree" => s.tree(at, 5.0 + 3.0 * u),
                            "bench" => s.bench(at, u * std::f32::consts::TAU),
                            _ => {
                                let r = radius.clamp(0.1, 2.0);
                                s.block([at.x - r, at.z - r], [at.x + r, at.z + r], 0.9, [0.25, 0.3, 0.25]);
                            }
                        }
                    }
                }
            }
        }
        self.statics = s;
    }

    fn rebuild_overlay(&mut self, effects: &Effects) {
        let origin = self.origin;
        let mut overlay = std::mem::take(&mut self.overlay);
        for (id, patch_origin, _, patch) in loaded(&self.source) {
            let lift = |p: Vec2, y: f32| to_render(patch_origin + p.as_dvec2(), origin) + Vec3::Y * y;
            if effects.overlays.patch_borders {
                overlay.polyline(patch.polygon.vertices().iter().map(|&p| lift(p, 0.05)), [1.0, 0.85, 0.1, 1.0], true);
            }
            if effects.overlays.trajectories {
                for (k, t) in patch.trajectories.iter().enumerate() {
                    let h = mix(id, k as u64);
                    let c = |s: u32| 0.3 + 0.7 * ((h >> s) & 0xff) as f32 / 255.0;
                    overlay.polyline(t.points.iter().map(|&p| lift(p, 0.08)), [c(0), c(8), c(16), 1.0], false);
                }
            }
        }
        self.overlay = overlay;
    }
}

/// Building colours (linear RGB): brick, ochre, sand, terracotta, cream, red-brown. A few,
/// so that a city's buildings are a few merged meshes.
const FACADES: [[f32; 3]; 6] = [
    [0.55, 0.27, 0.2],
    [0.7, 0.52, 0.3],
    [0.76, 0.68, 0.52],
    [0.66, 0.38, 0.26],
    [0.82, 0.76, 0.62],
    [0.48, 0.25, 0.2],
];

/// Height (m) of a building the map gives none: 2 to 6 storeys, seeded by its index.
fn default_height(i: usize) -> f64 {
    let u = (mix(i as u64, 0x6e16) >> 40) as f64 / (1u64 << 24) as f64;
    crate::world::city::STOREY_HEIGHT * (2.0 + (5.0 * u).floor())
}

/// The city's look into `s`: a ground beyond the map (so the horizon is not sky), every cell's
/// ground by its kind, the courtyards' ground, and (with objects on) the buildings extruded.
/// A ring the triangulator refuses is left out, never a panic.
fn draw_city(s: &mut Statics, drawing: &CityDrawing, origin: DVec2, effects: &Effects) {
    let plan = |ring: &[DVec2]| -> Vec<Vec2> {
        ring.iter()
            .map(|p| {
                let r = to_render(*p, origin);
                Vec2::new(r.x, r.z)
            })
            .collect()
    };
    let material = |m: Material| if effects.ground_detail { m } else { Material::Plain };
    let (lo, hi) = drawing.boundary.iter().fold((DVec2::MAX, DVec2::MIN), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    if lo.x <= hi.x {
        let (lo, hi) = (lo - 400.0, hi + 400.0);
        let around = [lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)];
        // 3 cm below the cells: no depth fight where they overlap.
        let _ = s.ground_polygon(&plan(&around), &[], -0.03, [0.36, 0.4, 0.3], Material::Plain);
    }
    for (ring, kind) in &drawing.grounds {
        let (colour, m) = match kind {
            GroundKind::Pavement => ([0.62, 0.6, 0.56], Material::Paving),
            GroundKind::Road => ([0.32, 0.32, 0.34], Material::Asphalt),
            GroundKind::Square => ([0.55, 0.52, 0.48], Material::Cobblestone),
        };
        let _ = s.ground_polygon(&plan(ring), &[], 0.0, colour, material(m));
    }
    for b in &drawing.buildings {
        for yard in &b.detail.courtyards {
            let _ = s.ground_polygon(&plan(yard), &[], 0.0, [0.3, 0.5, 0.22], material(Material::Grass));
        }
    }
    if effects.objects {
        for (i, b) in drawing.buildings.iter().enumerate() {
            let height = b.detail.height.unwrap_or_else(|| default_height(i)) as f32;
            let colour = FACADES[(mix(i as u64, 0xb1d9) % FACADES.len() as u64) as usize];
            let yards: Vec<Vec<Vec2>> = b.detail.courtyards.iter().map(|y| plan(y)).collect();
            let _ = s.extruded(&plan(&b.footprint), &yards, height, colour);
        }
    }
}

fn population_of(source: &Source) -> &Population {
    match source {
        Source::Street(w) => w.population(),
        Source::City(c) => &c.population,
    }
}

/// The patches in the population: (id, origin, template name, patch).
fn loaded(source: &Source) -> Vec<(u64, DVec2, &str, &Patch)> {
    match source {
        Source::Street(w) => {
            let population = w.population();
            w.ready_cells()
                .filter(|(c, _, _)| population.contains(c.key()))
                .map(|(c, plan, patch)| (c.key(), plan.origin, plan.base.as_str(), patch.as_ref()))
                .collect()
        }
        Source::City(c) => {
            c.placed.values().map(|p| (p.id, p.origin, p.patch.template.as_str(), p.patch.as_ref())).collect()
        }
    }
}

fn bounds(points: &[Vec2]) -> (Vec2, Vec2) {
    points.iter().fold((Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
}
