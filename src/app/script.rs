//! Scripted camera paths (`--script path.ron`) for repeatable measurements: keyframes of eye
//! and target in world metres (render axes: x along the street, y up, z = −north), linearly
//! interpolated, and optionally a fixed time step so a run simulates the same instants
//! whatever the machine's speed.

use std::path::{Path, PathBuf};

use crate::ron_file::{self, RonFileError};
use glam::DVec3;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptKey {
    /// Seconds from the start.
    pub t: f64,
    pub eye: [f64; 3],
    pub target: [f64; 3],
}

/// A fly-through. Unknown fields are refused (here and in its keys), so a misspelt
/// `fixed_step` is an error rather than a silent real-time run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlyScript {
    /// Keyframes of eye and target, at least one, times strictly increasing.
    pub keys: Vec<ScriptKey>,
    /// Simulated seconds per frame; `None`: real time.
    #[serde(default)]
    pub fixed_step: Option<f64>,
    /// Close the window when the script ends.
    #[serde(default = "yes")]
    pub exit_at_end: bool,
}

fn yes() -> bool {
    true
}

/// A fly-through script that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ScriptError {
    /// Unreadable, or not RON (`file:line:column`).
    #[error(transparent)]
    File(#[from] RonFileError),
    /// Read, but not a script this viewer can play.
    #[error("{}: {why}", .path.display())]
    Invalid {
        /// The script file.
        path: PathBuf,
        /// What is wrong, and what to do.
        why: String,
    },
}

impl FlyScript {
    /// Reads and checks a script file (RON).
    pub fn load(path: &Path) -> Result<Self, ScriptError> {
        Self::parse(path, &ron_file::read_text(path)?)
    }

    /// Parses and checks script text (`path` names it in errors): finite keys, eye apart from
    /// target, increasing times, `fixed_step` in (0, 1] s.
    pub fn parse(path: &Path, text: &str) -> Result<Self, ScriptError> {
        let s: Self = ron_file::parse(path, text, "see templates/scripts/ for working scripts")?;
        let invalid = |why: String| ScriptError::Invalid { path: path.to_owned(), why };
        if s.keys.is_empty() {
            return Err(invalid("a script needs at least one key".into()));
        }
        let finite = |v: [f64; 3]| v.iter().all(|c| c.is_finite() && c.abs() < 1e12);
        for (i, k) in s.keys.iter().enumerate() {
            if !(k.t.is_finite() && finite(k.eye) && finite(k.target)) {
                return Err(invalid(format!("key {i}: t, eye and target must be finite")));
            }
            if (DVec3::from(k.eye) - DVec3::from(k.target)).length() < 1e-6 {
                return Err(invalid(format!("key {i}: eye and target must be apart")));
            }
        }
        if s.keys.windows(2).any(|w| w[1].t <= w[0].t) {
            return Err(invalid("key times must increase".into()));
        }
        if let Some(dt) = s.fixed_step
            && !(dt.is_finite() && dt > 0.0 && dt <= 1.0)
        {
            return Err(invalid(format!("fixed_step = {dt} must lie in (0, 1] s")));
        }
        Ok(s)
    }

    /// A straight fly-through along the street: `seconds` at `speed` m/s, `height` m up,
    /// looking ahead and down.
    #[must_use]
    pub fn along_street(seconds: f64, speed: f64, height: f64, fixed_step: Option<f64>) -> Self {
        let at = |t: f64| ScriptKey { t, eye: [speed * t, height, -16.0], target: [speed * t + 40.0, 0.0, -16.0] };
        Self { keys: vec![at(0.0), at(seconds)], fixed_step, exit_at_end: true }
    }

    /// Seconds from the first key to the last.
    #[must_use]
    pub fn duration(&self) -> f64 {
        self.keys.last().map_or(0.0, |k| k.t) - self.keys.first().map_or(0.0, |k| k.t)
    }

    /// Eye and target at `t` seconds from the start (clamped to the ends).
    #[must_use]
    pub fn at(&self, t: f64) -> (DVec3, DVec3) {
        let t = t + self.keys[0].t;
        let i = self.keys.partition_point(|k| k.t <= t);
        let pair = |k: &ScriptKey| (DVec3::from(k.eye), DVec3::from(k.target));
        match (i.checked_sub(1).map(|j| &self.keys[j]), self.keys.get(i)) {
            (Some(a), Some(b)) => {
                let f = ((t - a.t) / (b.t - a.t).max(1e-9)).clamp(0.0, 1.0);
                let (ea, ta) = pair(a);
                let (eb, tb) = pair(b);
                (ea.lerp(eb, f), ta.lerp(tb, f))
            }
            (Some(a), None) => pair(a),
            (None, Some(b)) => pair(b),
            (None, None) => (DVec3::ZERO, DVec3::X),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scripts_interpolate_and_refuse_bad_files() {
        let s = FlyScript::along_street(120.0, 30.0, 20.0, Some(1.0 / 30.0));
        assert_eq!(s.duration(), 120.0);
        let (eye, _) = s.at(60.0);
        assert!((eye.x - 1800.0).abs() < 1e-9);
        assert_eq!(s.at(1e9).0.x, 3600.0);
        let text = ron::to_string(&s).unwrap();
        assert_eq!(FlyScript::parse(Path::new("a.ron"), &text).unwrap(), s);
        let e = FlyScript::parse(Path::new("a.ron"), "(keys: [\n (t: 0, eye: (0,0,0)) ])").unwrap_err().to_string();
        assert!(e.starts_with("a.ron:2:"), "{e}");
        let e = FlyScript::parse(Path::new("a.ron"), "(keys: [])").unwrap_err().to_string();
        assert!(e.contains("at least one key"), "{e}");
    }
}
