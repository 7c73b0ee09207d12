//! Scene effects on demand: what a scene calls for (shadows and their quality, which LOD
//! tiers, endogenous people, accessories, static objects, overlays, ground detail). Every
//! stage and pass nothing asks for is skipped entirely — no pass recorded, no buffer filled —
//! and [`crate::render::renderer::FrameStats`] counts each stage's work so tests can prove it.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use super::scene::MAX_PCF_RADIUS;
use super::scene::ShadowDesc;
use crate::crowd::frame::LodConfig;
use crate::ron_file::{self, RonFileError};

/// Which representations may be used. A tier turned off hands its humans to the next coarser
/// tier that is on (deformable → rigid → impostor); with impostors off, humans beyond the
/// last mesh tier are not drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tiers {
    /// Deformable humans (skinned meshes, the LOD config's `deformable` tiers).
    pub deformable: bool,
    /// Rigid humans (pre-deformed keyframe meshes).
    pub rigid: bool,
    /// Impostors (baked atlas quads), the coarsest tier.
    pub impostor: bool,
}

impl Default for Tiers {
    fn default() -> Self {
        Self { deformable: true, rigid: true, impostor: true }
    }
}

impl Tiers {
    /// `lod` with the tiers that are off removed (see [`LodConfig`]'s threshold rules).
    #[must_use]
    pub fn apply(&self, lod: &LodConfig) -> LodConfig {
        let mut out = lod.clone();
        let last_deformable = lod.deformable.last().copied().unwrap_or(0.0);
        if !self.deformable {
            out.deformable.clear();
        }
        let mesh_end = if self.rigid {
            lod.rigid.max(last_deformable)
        } else {
            // Rigid ends where the deformable tier ends: nobody is rigid.
            out.rigid = if self.deformable { last_deformable } else { 0.0 };
            out.rigid
        };
        if !self.impostor {
            out.impostor = mesh_end;
        }
        out
    }
}

/// Debug overlays (book Fig. 7.10, right).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Overlays {
    /// Each loaded patch's polygon, drawn closed in yellow just above the ground.
    pub patch_borders: bool,
    /// Each patch trajectory's polyline, in a colour hashed from patch and trajectory.
    pub trajectories: bool,
}

impl Overlays {
    /// Whether any overlay is on (off: no overlay lines are built or drawn).
    #[must_use]
    pub fn any(&self) -> bool {
        self.patch_borders || self.trajectories
    }
}

/// The effects a scene calls for (the `effects` of a street scene file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Effects {
    /// The sun's shadow map; `enabled: false` records no shadow pass.
    pub shadows: ShadowDesc,
    /// Which LOD representations may be used.
    pub tiers: Tiers,
    /// The patches' endogenous people (idle, talking, seated).
    pub endogenous: bool,
    /// Probability a walker wears each accessory mount; 0 (or `accessories_on: false`) skips
    /// the accessory stage.
    pub accessories: f32,
    /// Static objects: buildings, benches, lamps, trees, bins.
    pub objects: bool,
    /// The debug overlays (patch borders, trajectories).
    pub overlays: Overlays,
    /// Procedural ground materials (cobblestone, asphalt, grass, paving); off: plain colours.
    pub ground_detail: bool,
    /// The LOD debug colouring (book Fig. 7.5).
    pub lod_debug: bool,
}

impl Default for Effects {
    fn default() -> Self {
        Self {
            shadows: ShadowDesc::default(),
            tiers: Tiers::default(),
            endogenous: true,
            accessories: 0.3,
            objects: true,
            overlays: Overlays::default(),
            ground_detail: true,
            lod_debug: false,
        }
    }
}

/// Why an effects file was refused.
#[derive(Debug, thiserror::Error)]
pub enum EffectsError {
    /// Unreadable, or not RON (`file:line:column`).
    #[error(transparent)]
    File(#[from] RonFileError),
    /// Read, but not effects this renderer can apply.
    #[error("{}: {why}", .path.display())]
    Invalid {
        /// The effects file.
        path: PathBuf,
        /// What is wrong, and what to do.
        why: String,
    },
}

impl Effects {
    /// Reads the effects a scene calls for from a RON file (fields left out keep their
    /// defaults).
    pub fn load(path: &Path) -> Result<Self, EffectsError> {
        Self::parse(path, &ron_file::read_text(path)?)
    }

    /// Parses and validates effects from RON `text`; `path` only names the file in errors.
    pub fn parse(path: &Path, text: &str) -> Result<Self, EffectsError> {
        let e: Self = ron_file::parse(path, text, "see templates/effects/street.ron")?;
        e.validate().map_err(|why| EffectsError::Invalid { path: path.to_owned(), why })?;
        Ok(e)
    }

    /// Everything off: the cheapest frame (what a test varies one effect against).
    #[must_use]
    pub fn none() -> Self {
        Self {
            shadows: ShadowDesc { enabled: false, ..ShadowDesc::default() },
            tiers: Tiers::default(),
            endogenous: false,
            accessories: 0.0,
            objects: false,
            overlays: Overlays::default(),
            ground_detail: false,
            lod_debug: false,
        }
    }

    /// Checks the values a file may get wrong.
    pub fn validate(&self) -> Result<(), String> {
        if !(0.0..=1.0).contains(&self.accessories) {
            return Err(format!("effects.accessories = {} must be a probability in [0, 1]", self.accessories));
        }
        if !(64..=8192).contains(&self.shadows.size) || !(1..=16).contains(&self.shadows.samples) {
            return Err("effects.shadows: size must lie in 64..=8192 and samples in 1..=16".into());
        }
        if !(0.0..=MAX_PCF_RADIUS).contains(&self.shadows.radius) {
            return Err(format!(
                "effects.shadows.radius = {} is out of range: the PCF radius must lie in [0, {MAX_PCF_RADIUS}] texels",
                self.shadows.radius
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn effects_files_parse_and_bad_ones_name_line_and_column() {
        let shipped = concat!(env!("CARGO_MANIFEST_DIR"), "/templates/effects/street.ron");
        let e = Effects::load(Path::new(shipped)).unwrap();
        assert!(e.shadows.enabled && e.tiers == Tiers::default());
        let bad = Effects::parse(Path::new("fx.ron"), "(\n  shadows: (size: 1024),\n  tiers: oops)").unwrap_err();
        assert!(bad.to_string().starts_with("fx.ron:3:"), "{bad}");
        let bad = Effects::parse(Path::new("fx.ron"), "(accessories: 2.0)").unwrap_err();
        assert!(bad.to_string().contains("accessories"), "{bad}");
    }

    #[test]
    fn tiers_off_hand_their_humans_on() {
        let lod = LodConfig::default();
        let all = Tiers::default().apply(&lod);
        assert_eq!(all, lod);
        let no_def = Tiers { deformable: false, ..Tiers::default() }.apply(&lod);
        assert!(no_def.deformable.is_empty());
        assert_eq!(no_def.rigid, lod.rigid);
        let no_rigid = Tiers { rigid: false, ..Tiers::default() }.apply(&lod);
        assert_eq!(no_rigid.rigid, 20.0, "rigid ends where deformable does");
        let no_imp = Tiers { impostor: false, ..Tiers::default() }.apply(&lod);
        assert_eq!(no_imp.impostor, lod.rigid);
        let only_imp = Tiers { deformable: false, rigid: false, impostor: true }.apply(&lod);
        assert_eq!((only_imp.deformable.len(), only_imp.rigid), (0, 0.0));
        for t in [no_def, no_rigid, no_imp, only_imp] {
            t.validate().unwrap();
        }
    }
}
