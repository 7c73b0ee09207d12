//! The viewer's settings, kept between runs in a RON file (`~/.config/crowdpatch/viewer.ron`
//! unless `--settings` says otherwise). A file that does not parse is reported with its line
//! and column and left untouched (defaults are used); saving writes a temporary file and
//! renames it over the old one, so a crash never leaves half a file.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::camera::CameraMode;
use crate::crowd::frame::LodConfig;
use crate::render::Effects;
use crate::ron_file::{self, RonFileError};

/// Everything the panels change. Unknown fields are refused, so a misspelt hand edit is
/// reported rather than silently replaced by the default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ViewerSettings {
    /// What the frame draws: shadows, LOD tiers, endogenous people, accessories, objects, overlays.
    pub effects: Effects,
    /// The LOD selector's thresholds, metres of score.
    pub lod: LodConfig,
    /// Metres of street shown ahead of the camera.
    pub view_distance: f64,
    /// Street density, 0..1: the fraction of walkers shown, chosen by id so the same people
    /// stay (the world still simulates all of them; endogenous people are not thinned).
    pub density: f32,
    /// Simulated seconds per real second, 0..=100.
    pub time_scale: f64,
    /// The world's clock stands still (the camera still moves).
    pub paused: bool,
    /// Walk, fly or auto-walk, as the viewer starts.
    pub camera_mode: CameraMode,
    /// Fly speed at full stick, m/s, 0..=[`crate::app::MAX_FLY_SPEED`].
    pub fly_speed: f64,
    /// Radians of look per pixel of mouse motion, |s| ≤ 0.1 (negative: inverted).
    pub mouse_sensitivity: f32,
}

impl Default for ViewerSettings {
    fn default() -> Self {
        Self {
            effects: Effects {
                shadows: crate::render::ShadowDesc { size: 1024, samples: 4, ..Default::default() },
                ..Effects::default()
            },
            lod: LodConfig::default(),
            view_distance: 160.0,
            density: 1.0,
            time_scale: 1.0,
            paused: false,
            camera_mode: CameraMode::AutoWalk,
            fly_speed: 12.0,
            mouse_sensitivity: 0.003,
        }
    }
}

/// Why settings could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum SettingsError {
    /// Unreadable, or not RON (`file:line:column`).
    #[error(transparent)]
    File(#[from] RonFileError),
    #[error("{}: {why}", .path.display())]
    Invalid { path: PathBuf, why: String },
    #[error(transparent)]
    Write(#[from] crate::output::OutputError),
}

impl ViewerSettings {
    /// The default place: `$XDG_CONFIG_HOME/crowdpatch/viewer.ron`, else `~/.config/…`, else
    /// `out/viewer.ron`.
    #[must_use]
    pub fn default_path() -> PathBuf {
        let base = std::env::var_os("XDG_CONFIG_HOME")
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".config")));
        base.map_or_else(|| PathBuf::from("out/viewer.ron"), |b| b.join("crowdpatch").join("viewer.ron"))
    }

    /// Reads `path`; `Ok(None)` when there is no file yet.
    pub fn load(path: &Path) -> Result<Option<Self>, SettingsError> {
        let text = match ron_file::read_text(path) {
            Ok(t) => t,
            Err(RonFileError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => return Ok(None),
            Err(e) => return Err(e.into()),
        };
        let s: Self = ron_file::parse(path, &text, "fix it or delete the file to start from the defaults")?;
        s.validate().map_err(|why| SettingsError::Invalid { path: path.to_owned(), why })?;
        Ok(Some(s))
    }

    /// Values a hand-edited file may get wrong.
    pub fn validate(&self) -> Result<(), String> {
        self.effects.validate()?;
        self.lod.validate().map_err(|e| format!("lod: {e}"))?;
        if !(self.view_distance.is_finite() && (16.0..=4000.0).contains(&self.view_distance)) {
            return Err(format!("view_distance = {} must lie in [16, 4000] m", self.view_distance));
        }
        if !(0.0..=1.0).contains(&self.density) {
            return Err(format!("density = {} must lie in [0, 1]", self.density));
        }
        if !(self.time_scale.is_finite() && (0.0..=100.0).contains(&self.time_scale)) {
            return Err(format!("time_scale = {} must lie in [0, 100]", self.time_scale));
        }
        let max_fly = super::camera::MAX_FLY_SPEED;
        if !(self.fly_speed.is_finite() && (0.0..=max_fly).contains(&self.fly_speed)) {
            return Err(format!("fly_speed = {} must lie in [0, {max_fly}] m/s", self.fly_speed));
        }
        if !(self.mouse_sensitivity.is_finite() && self.mouse_sensitivity.abs() <= 0.1) {
            return Err(format!(
                "mouse_sensitivity = {} must lie in [-0.1, 0.1] radians per pixel (negative: inverted)",
                self.mouse_sensitivity
            ));
        }
        Ok(())
    }

    /// Writes `path` atomically (temporary file in the same folder, then a rename).
    pub fn save(&self, path: &Path) -> Result<(), SettingsError> {
        let text = ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default())
            .map_err(|e| SettingsError::Invalid { path: path.to_owned(), why: e.to_string() })?;
        Ok(crate::output::write_atomic(path, text.as_bytes())?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_round_trip_and_bad_files_name_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/viewer.ron");
        assert!(ViewerSettings::load(&path).unwrap().is_none());
        let mut s = ViewerSettings::default();
        s.effects.shadows.enabled = false;
        s.view_distance = 300.0;
        s.save(&path).unwrap();
        assert_eq!(ViewerSettings::load(&path).unwrap(), Some(s));
        assert!(
            std::fs::read_dir(path.parent().unwrap()).unwrap().all(|e| !e
                .unwrap()
                .file_name()
                .to_string_lossy()
                .ends_with(".tmp~"))
        );
        std::fs::write(&path, "(view_distance: 300.0,\n  density: oops)").unwrap();
        let e = ViewerSettings::load(&path).unwrap_err().to_string();
        assert!(e.contains("viewer.ron:2:"), "{e}");
        std::fs::write(&path, "(density: 7.0)").unwrap();
        assert!(ViewerSettings::load(&path).unwrap_err().to_string().contains("density"));
    }
}
