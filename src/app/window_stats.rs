//! The window's frame statistics as a file: what `report street` needs from a window run
//! (frame intervals, late street steps), written by the window itself as JSON so that the
//! report reads data, never the text the binary prints.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// The environment variable naming where the window writes its [`WindowStats`] when it ends
/// (unset: nothing is written).
pub const STATS_ENV: &str = "CROWDPATCH_WINDOW_STATS_JSON";

/// What a window run measured.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct WindowStats {
    /// Frames the window drew.
    pub frames: u32,
    /// Size of its last frame, pixels.
    pub size: (u32, u32),
    /// The window's adapter: "name (backend, device type)".
    pub adapter: String,
    /// Interval between frames, ms (the first frame excluded).
    pub frame_ms: Vec<f64>,
    /// Street steps that left a cell out because its patch was not generated yet; `None`
    /// (null): not measured — a city's window has no street to count them in.
    pub late_street_steps: Option<u64>,
    /// Seconds from the program's start to its first frame (`None`: no frame drawn, or a
    /// file written before it was measured).
    #[serde(default)]
    pub first_frame_s: Option<f64>,
}

/// Why the statistics could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum WindowStatsError {
    /// The statistics could not be serialised or the file written.
    #[error("{}: cannot write the window's statistics: {source}", .path.display())]
    Write {
        /// The statistics file.
        path: PathBuf,
        /// The I/O (or serialisation) error.
        source: std::io::Error,
    },
    /// The file could not be read.
    #[error("{}: cannot read the window's statistics: {source}", .path.display())]
    Read {
        /// The statistics file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not JSON of [`WindowStats`].
    #[error("{}: the window's statistics are not valid JSON: {source}", .path.display())]
    Parse {
        /// The statistics file.
        path: PathBuf,
        /// Where and why the JSON does not parse.
        source: serde_json::Error,
    },
}

impl WindowStats {
    /// Writes the statistics as JSON to `path`.
    pub fn write(&self, path: &Path) -> Result<(), WindowStatsError> {
        let text = serde_json::to_string(self)
            .map_err(|e| WindowStatsError::Write { path: path.to_owned(), source: std::io::Error::other(e) })?;
        std::fs::write(path, text).map_err(|source| WindowStatsError::Write { path: path.to_owned(), source })
    }

    /// Reads statistics a window wrote to `path`.
    pub fn read(path: &Path) -> Result<Self, WindowStatsError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| WindowStatsError::Read { path: path.to_owned(), source })?;
        serde_json::from_str(&text).map_err(|source| WindowStatsError::Parse { path: path.to_owned(), source })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_statistics_read_back_as_written_and_a_missing_count_stays_unmeasured() {
        let dir = std::env::temp_dir().join(format!("crowdpatch-window-stats-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("stats.json");
        let street = WindowStats {
            frames: 3,
            size: (640, 360),
            adapter: "test".into(),
            frame_ms: vec![16.7, 0.1 + 0.2, 33.3],
            late_street_steps: Some(7),
            first_frame_s: Some(4.25),
        };
        street.write(&path).unwrap();
        assert_eq!(WindowStats::read(&path).unwrap(), street);
        // A city's window: not measured, never 0.
        let city = WindowStats { late_street_steps: None, ..street };
        city.write(&path).unwrap();
        let back = WindowStats::read(&path).unwrap();
        assert_eq!(back.late_street_steps, None);
        assert!(std::fs::read_to_string(&path).unwrap().contains("\"late_street_steps\":null"));
        // A file written before the first frame was timed: read, not measured.
        std::fs::write(&path, r#"{"frames":1,"size":[8,8],"adapter":"a","frame_ms":[],"late_street_steps":null}"#)
            .unwrap();
        assert_eq!(WindowStats::read(&path).unwrap().first_frame_s, None);
        // No file, or not the statistics: an error naming the file.
        std::fs::write(&path, "7 late street steps").unwrap();
        let e = WindowStats::read(&path).unwrap_err();
        assert!(matches!(e, WindowStatsError::Parse { .. }) && e.to_string().contains("stats.json"), "{e}");
        std::fs::remove_file(&path).unwrap();
        assert!(matches!(WindowStats::read(&path), Err(WindowStatsError::Read { .. })));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
