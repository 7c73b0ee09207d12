//! What a window run did: frames and their intervals, the last frame's work, late street
//! steps and the first frame's set-up, and how that reads for people.

use std::path::PathBuf;

use crate::render::FrameStats;

/// What a run did (its [`ViewerReport::summary`] printed by the command line).
#[derive(Clone, Debug, Default)]
pub struct ViewerReport {
    /// The window's adapter: "name (backend, device type)".
    pub adapter: String,
    /// Frames drawn.
    pub frames: u32,
    /// Interval between frames, ms (the first frame excluded).
    pub frame_ms: Vec<f64>,
    /// What the last frame did.
    pub last: FrameStats,
    /// Screenshots written, in order (`screenshot_after` and F12).
    pub screenshots: Vec<PathBuf>,
    /// Street steps that left a cell out because its patch was not generated yet.
    pub late_steps: u64,
    /// Size of the last frame drawn, pixels.
    pub size: (u32, u32),
    /// Seconds from the viewer options' `started` to the end of the first frame (`None`: no
    /// frame was drawn).
    pub first_frame_s: Option<f64>,
    /// Seconds the window's GPU set-up took: the assets' upload and the impostor bake.
    pub gpu_setup_s: f64,
    /// The upload's sizes and times, and whether the impostor atlases came from the cache.
    pub upload: crate::render::UploadStats,
}

impl ViewerReport {
    /// What the window measured, for people (two or three lines): frames and their
    /// intervals, late street steps (`is_street`; "—" for a city, which has none), the last
    /// frame's humans and draws, and how the first frame came `first_view_s` after the start.
    /// What was not measured prints "—", never 0. `report street` reads
    /// [`WindowStats`](super::WindowStats) instead.
    #[must_use]
    pub fn summary(&self, is_street: bool, first_view_s: f64) -> String {
        use crate::render::AtlasCacheUse;
        use crate::report::FrameTimes;
        let late = if is_street { self.late_steps.to_string() } else { "—".to_string() };
        let l = &self.last.per_level;
        let mut text = format!(
            "{} frames at {}×{} on {}: {}; {late} late street steps\n",
            self.frames,
            self.size.0,
            self.size.1,
            self.adapter,
            FrameTimes::describe(FrameTimes::of(&self.frame_ms)),
        );
        text += &format!(
            "last frame: {} humans drawn (deformable {}, rigid {}, impostor {}), {} patches visible, {} draw calls + {} shadow draws",
            l.iter().sum::<u32>(),
            l[..4].iter().sum::<u32>(),
            l[4],
            l[5],
            self.last.visible_cells,
            self.last.draw_calls,
            self.last.shadow_draw_calls
        );
        if let Some(first) = self.first_frame_s {
            let u = &self.upload;
            let atlases = format!("{} keyframes, {:.0} MB", u.impostor_keyframes, u.atlas_bytes as f64 / 1e6);
            let how = match &u.atlas_cache {
                AtlasCacheUse::Off => format!("baked ({atlases}), not cached"),
                AtlasCacheUse::Read(path) => format!("read from {} ({atlases})", path.display()),
                AtlasCacheUse::Written { path, why } => {
                    format!("baked ({atlases}) and cached in {} ({why})", path.display())
                }
                AtlasCacheUse::NotWritten { why, .. } => format!("baked ({atlases}), not cached: {why}"),
            };
            text += &format!(
                "\nfirst frame {first:.2} s after start: the first view ready at {first_view_s:.2} s, then the GPU set-up {:.2} s, of which the impostor atlases {:.2} s ({how})",
                self.gpu_setup_s, u.bake_seconds
            );
        }
        text
    }
}
