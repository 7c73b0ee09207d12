//! Scene files (RON, `templates/scenes/`): camera, sun, shadows, LOD thresholds, grounds,
//! static objects and crowds. A scene turns into what one frame draws: bodies binned into
//! 8 m cells (the patches the LOD selector culls), and static instances.

use std::path::{Path, PathBuf};

use glam::Vec3;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};

use super::statics::{Material, Statics};
use crate::crowd::assets::{Action, ArmAction, KitQuery, MotionKitTable, SubAction};
use crate::crowd::frame::{Body, LodConfig, PatchCell};
use crate::ron_file::{self, RonFileError};

/// Why a scene file was refused.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// Unreadable, or not RON (`file:line:column`).
    #[error(transparent)]
    File(#[from] RonFileError),
    /// A value out of its range (a negative size, an empty crowd box, …).
    #[error("{}: {why}", .path.display())]
    Invalid {
        /// The scene file.
        path: PathBuf,
        /// What is wrong and where.
        why: String,
    },
    /// A placed human names a template the asset database does not hold.
    #[error("the scene names template {name:?}, which the asset database does not hold; it has {known}")]
    UnknownTemplate {
        /// The name the scene gives.
        name: String,
        /// The templates there are, comma-separated.
        known: String,
    },
}

/// Which template a placed human is: its index in the asset database (`template: 3`; an index
/// past the last template is the last), or its name (`template: "dancer"`, e.g. a character
/// `import-human` brought in).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum TemplateRef {
    /// The template's index (built-ins first, imported characters after).
    Index(u16),
    /// The template's name.
    Name(String),
}

impl Default for TemplateRef {
    fn default() -> Self {
        Self::Index(0)
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraDesc {
    pub eye: [f32; 3],
    pub target: [f32; 3],
    #[serde(default = "default_fov")]
    pub fov_y_deg: f32,
}

fn default_fov() -> f32 {
    55.0
}

/// The sun (casts the shadows) and the two fill lights of the book's three-light setup.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LightingDesc {
    pub to_sun: [f32; 3],
    pub sun: [f32; 3],
    pub fill0_dir: [f32; 3],
    pub fill0: [f32; 3],
    pub fill1_dir: [f32; 3],
    pub fill1: [f32; 3],
    pub ambient: [f32; 3],
}

impl Default for LightingDesc {
    fn default() -> Self {
        Self {
            to_sun: [0.45, 0.8, 0.35],
            sun: [1.0, 0.95, 0.85],
            fill0_dir: [-0.6, 0.4, -0.5],
            fill0: [0.22, 0.25, 0.32],
            fill1_dir: [0.2, 0.3, -0.9],
            fill1: [0.1, 0.1, 0.1],
            ambient: [0.16, 0.17, 0.2],
        }
    }
}

/// Widest PCF radius of a shadow lookup, texels (effects and scene files; here, beside the
/// shadow settings it bounds, so that `effects` depends on `scene` and not the other way).
pub const MAX_PCF_RADIUS: f32 = 16.0;

/// Shadow-map quality.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShadowDesc {
    /// Whether the sun casts shadows (off: no shadow pass is recorded).
    pub enabled: bool,
    /// Shadow-map side, texels.
    pub size: u32,
    /// PCF samples (1 = a single hardware-compared tap; up to 16 rotated Poisson taps).
    pub samples: u32,
    /// PCF radius, texels.
    pub radius: f32,
}

impl Default for ShadowDesc {
    fn default() -> Self {
        Self { enabled: true, size: 2048, samples: 8, radius: 1.5 }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundDesc {
    pub min: [f32; 2],
    pub max: [f32; 2],
    pub material: Material,
    pub colour: [f32; 3],
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum ObjectDesc {
    Block { min: [f32; 2], max: [f32; 2], height: f32, colour: [f32; 3] },
    Bench { at: [f32; 3], heading: f32 },
    Lamp { at: [f32; 3] },
    Tree { at: [f32; 3], height: f32 },
}

/// A random crowd in a rectangle: templates and appearance sets drawn uniformly, a motion kit
/// of `action` (nearest `speed` when given), headings along ±`heading` or random.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CrowdDesc {
    pub count: u32,
    pub min: [f32; 2],
    pub max: [f32; 2],
    #[serde(default)]
    pub seed: u64,
    #[serde(default = "default_action")]
    pub action: Action,
    #[serde(default)]
    pub speed: Option<f32>,
    /// `Some(h)`: half face `h`, half `h + π` (two-way street); `None`: random.
    #[serde(default)]
    pub heading: Option<f32>,
    /// Probability that a walker wears each of its template's accessories (hat, glasses,
    /// backpack), drawn independently.
    #[serde(default)]
    pub accessories: f32,
}

fn default_action() -> Action {
    Action::Walk
}

/// One placed human.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HumanDesc {
    pub at: [f32; 3],
    #[serde(default)]
    pub heading: f32,
    #[serde(default)]
    pub template: TemplateRef,
    #[serde(default)]
    pub appearance: u16,
    /// Motion kit id (default: the first walk kit).
    #[serde(default)]
    pub kit: Option<u32>,
    #[serde(default)]
    pub time: f32,
    /// Bit i: wears the template's i-th accessory (0 hat, 1 glasses, 2 backpack).
    #[serde(default)]
    pub accessories: u8,
}

/// A scene file. Unknown fields are refused here and in the scene types it holds, so a
/// misspelt optional field is an error rather than a silent default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneDesc {
    /// Eye, target and vertical field of view (eye and target finite and apart).
    pub camera: CameraDesc,
    /// Seconds (animation clock).
    #[serde(default)]
    pub time: f64,
    /// The sun, the two fill lights and ambient (default: the book's three-light setup).
    #[serde(default)]
    pub lighting: LightingDesc,
    /// Shadow-map quality: size 64..=8192 texels, 1–16 samples, radius 0 to `MAX_PCF_RADIUS` texels.
    #[serde(default)]
    pub shadows: ShadowDesc,
    /// The LOD selector's thresholds, metres of score.
    #[serde(default)]
    pub lod: LodConfig,
    /// Colour humans by their LOD level (book Fig. 7.5).
    #[serde(default)]
    pub lod_debug: bool,
    /// Ground rectangles, each with its colour and material.
    #[serde(default)]
    pub grounds: Vec<GroundDesc>,
    /// Static objects: blocks, benches, lamps and trees.
    #[serde(default)]
    pub objects: Vec<ObjectDesc>,
    /// Random crowds, each in its rectangle (within ±`MAX_SCENE_EXTENT` m of the origin).
    #[serde(default)]
    pub crowds: Vec<CrowdDesc>,
    /// Humans placed one by one (with the crowds, at most 1,000,000 humans).
    #[serde(default)]
    pub humans: Vec<HumanDesc>,
}

/// How far from the origin a scene's crowds and humans may stand, metres.
pub const MAX_SCENE_EXTENT: f32 = 100_000.0;

/// Cell side for binning scene bodies (the street's patch size).
pub const SCENE_CELL_SIZE: f32 = 8.0;

impl SceneDesc {
    /// Reads and checks a scene file.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        Self::parse(path, &ron_file::read_text(path)?)
    }

    /// Parses and checks scene text (`path` names it in errors).
    pub fn parse(path: &Path, text: &str) -> Result<Self, SceneError> {
        let scene: SceneDesc = ron_file::parse(path, text, "see templates/scenes/ for working scenes")?;
        let invalid = |why: String| SceneError::Invalid { path: path.to_owned(), why };
        scene.lod.validate().map_err(|e| invalid(format!("lod: {e}")))?;
        let eye = Vec3::from(scene.camera.eye);
        let target = Vec3::from(scene.camera.target);
        if !(eye.is_finite() && target.is_finite() && (target - eye).length() > 1e-4) {
            return Err(invalid("camera: eye and target must be finite and apart".into()));
        }
        if !(scene.camera.fov_y_deg > 1.0 && scene.camera.fov_y_deg < 170.0) {
            return Err(invalid(format!("camera: fov_y_deg = {} must lie in (1, 170)", scene.camera.fov_y_deg)));
        }
        if !(64..=8192).contains(&scene.shadows.size) || !(1..=16).contains(&scene.shadows.samples) {
            return Err(invalid("shadows: size must lie in 64..=8192 and samples in 1..=16".into()));
        }
        let max_radius = MAX_PCF_RADIUS;
        if !(0.0..=max_radius).contains(&scene.shadows.radius) {
            return Err(invalid(format!(
                "shadows.radius = {} must lie in [0, {max_radius}] texels",
                scene.shadows.radius
            )));
        }
        if !(scene.time.is_finite() && (0.0..=86_400.0).contains(&scene.time)) {
            return Err(invalid(format!("time = {} must lie in [0, 86400] s", scene.time)));
        }
        let on_ground = |p: [f32; 2]| p.iter().all(|c| c.is_finite() && c.abs() <= MAX_SCENE_EXTENT);
        for (i, c) in scene.crowds.iter().enumerate() {
            if !(on_ground(c.min) && on_ground(c.max) && c.min[0] <= c.max[0] && c.min[1] <= c.max[1]) {
                return Err(invalid(format!(
                    "crowds[{i}]: min and max must be finite, min ≤ max, within ±{MAX_SCENE_EXTENT} m"
                )));
            }
            if !(0.0..=1.0).contains(&c.accessories) {
                return Err(invalid(format!(
                    "crowds[{i}].accessories = {} must be a probability in [0, 1]",
                    c.accessories
                )));
            }
            if c.speed.is_some_and(|v| !(v.is_finite() && (0.0..=10.0).contains(&v))) {
                return Err(invalid(format!("crowds[{i}].speed must lie in [0, 10] m/s")));
            }
            if c.heading.is_some_and(|h| !h.is_finite()) {
                return Err(invalid(format!("crowds[{i}].heading must be a finite angle (radians)")));
            }
        }
        for (i, h) in scene.humans.iter().enumerate() {
            let at_ok = h.at.iter().all(|c| c.is_finite() && c.abs() <= MAX_SCENE_EXTENT);
            if !(at_ok && h.heading.is_finite() && h.time.is_finite()) {
                return Err(invalid(format!(
                    "humans[{i}]: at must lie within ±{MAX_SCENE_EXTENT} m, heading and time be finite"
                )));
            }
        }
        let total: u64 = scene.crowds.iter().map(|c| u64::from(c.count)).sum::<u64>() + scene.humans.len() as u64;
        if total > 1_000_000 {
            return Err(invalid(format!("{total} humans: at most 1,000,000")));
        }
        Ok(scene)
    }

    /// The static instances of the grounds and objects.
    #[must_use]
    pub fn statics(&self) -> Statics {
        let mut s = Statics::default();
        for g in &self.grounds {
            s.ground(g.min, g.max, g.colour, g.material);
        }
        for o in &self.objects {
            match *o {
                ObjectDesc::Block { min, max, height, colour } => s.block(min, max, height, colour),
                ObjectDesc::Bench { at, heading } => s.bench(Vec3::from(at), heading),
                ObjectDesc::Lamp { at } => s.lamp(Vec3::from(at)),
                ObjectDesc::Tree { at, height } => s.tree(Vec3::from(at), height),
            }
        }
        s
    }

    /// The bodies at the scene time, sorted into [`SCENE_CELL_SIZE`] cells. Deterministic in the
    /// seeds. `templates` (the asset database's template names, in order) resolve the placed
    /// humans' templates and bound the random draws with `appearances` (≥ 1).
    ///
    /// # Errors
    /// [`SceneError::UnknownTemplate`] for a name `templates` lacks.
    pub fn crowd(
        &self,
        kits: &MotionKitTable,
        names: &[&str],
        appearances: usize,
    ) -> Result<(Vec<Body>, Vec<PatchCell>), SceneError> {
        let (templates, appearances) = (names.len().clamp(1, usize::from(u16::MAX)) as u16, appearances.max(1) as u16);
        let walk = kits.lookup(Action::Walk, SubAction::None, ArmAction::None, ArmAction::None).first().copied();
        let mut bodies = Vec::new();
        for h in &self.humans {
            let template = match &h.template {
                TemplateRef::Index(i) => (*i).min(templates - 1),
                TemplateRef::Name(name) => names
                    .iter()
                    .position(|n| n == name)
                    .map(|i| i as u16)
                    .ok_or_else(|| SceneError::UnknownTemplate { name: name.clone(), known: names.join(", ") })?,
            };
            bodies.push(Body {
                position: Vec3::from(h.at),
                heading: h.heading,
                template,
                appearance: h.appearance.min(appearances - 1),
                kit: h.kit.or(walk).unwrap_or(0),
                time: h.time + self.time as f32,
                accessories: h.accessories,
            });
        }
        for c in &self.crowds {
            let mut rng = ChaCha8Rng::seed_from_u64(c.seed);
            let query = KitQuery {
                action: c.action,
                subaction: SubAction::None,
                left: ArmAction::None,
                right: ArmAction::None,
                speed: c.speed,
            };
            let (lo, hi) =
                ([c.min[0].min(c.max[0]), c.min[1].min(c.max[1])], [c.min[0].max(c.max[0]), c.min[1].max(c.max[1])]);
            for i in 0..c.count {
                let x = lo[0] + (hi[0] - lo[0]) * rng.random::<f32>();
                let z = lo[1] + (hi[1] - lo[1]) * rng.random::<f32>();
                let heading = match c.heading {
                    Some(h) => h + if i % 2 == 0 { 0.0 } else { std::f32::consts::PI },
                    None => rng.random::<f32>() * std::f32::consts::TAU,
                };
                let kit = kits.choose(query, &mut rng).or_else(|| kits.choose_any(&mut rng)).map_or(0, |k| k.id);
                let p = c.accessories.clamp(0.0, 1.0);
                // No draws at p = 0, so a crowd without accessories is the same crowd as before.
                let accessories = if p > 0.0 {
                    (0..3).fold(0u8, |m, i| if rng.random::<f32>() < p { m | 1 << i } else { m })
                } else {
                    0
                };
                bodies.push(Body {
                    position: Vec3::new(x, 0.0, z),
                    heading,
                    template: rng.random_range(0..templates),
                    appearance: rng.random_range(0..appearances),
                    kit,
                    time: self.time as f32 + 10.0 * rng.random::<f32>(),
                    accessories,
                });
            }
        }
        Ok(bin_cells(bodies))
    }
}

/// Sorts bodies into [`SCENE_CELL_SIZE`] cells ([`crate::crowd::frame::bin_cells`]).
#[must_use]
pub fn bin_cells(bodies: Vec<Body>) -> (Vec<Body>, Vec<PatchCell>) {
    crate::crowd::frame::bin_cells(bodies, SCENE_CELL_SIZE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_scenes_parse() {
        for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/scenes")).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "ron") {
                SceneDesc::load(&path).unwrap_or_else(|e| panic!("{e}"));
            }
        }
    }

    #[test]
    fn syntax_errors_name_the_line_and_column() {
        let e = SceneDesc::parse(Path::new("bad.ron"), "SceneDesc(\n  camera: (eye: [0, 1], ),\n)").unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("bad.ron:2:"), "{msg}");
    }

    #[test]
    fn bad_values_are_refused_with_what_to_fix() {
        let text = "(camera: (eye: (0, 1, 0), target: (0, 1, 0)))";
        assert!(SceneDesc::parse(Path::new("s.ron"), text).unwrap_err().to_string().contains("apart"));
        let text = "(camera: (eye: (0, 1, 5), target: (0, 1, 0)), shadows: (size: 3))";
        assert!(SceneDesc::parse(Path::new("s.ron"), text).unwrap_err().to_string().contains("shadows"));
    }

    #[test]
    fn binning_keeps_every_body_once_and_cells_contiguous() {
        let bodies: Vec<Body> = (0..200)
            .map(|i| Body {
                position: Vec3::new((i * 37 % 50) as f32 - 25.0, 0.0, -(i as f32) * 0.7),
                ..Body::default()
            })
            .collect();
        let (sorted, cells) = bin_cells(bodies);
        assert_eq!(cells.iter().map(|c| c.bodies.len()).sum::<usize>(), 200);
        for c in &cells {
            for b in &sorted[c.bodies.start as usize..c.bodies.end as usize] {
                assert!((b.position - c.centre).length() <= c.radius, "body {} outside its cell", b.position);
            }
        }
    }
}
