//! The endless-street application, in layers: `camera`, `settings` and `script` are pure;
//! `world_scene` joins the world, the crowd and the renderer's inputs (no window); `ui` and
//! `viewer` (feature `window`) add egui and the winit window on top; `window_stats` is what a
//! window run leaves for `street_report` to read.
//!
//! * **World scene** (`world_scene`, `Source::Street` or `Source::City`): each step moves
//!   the `StreetWorld` to the camera (a city's population just advances: all its patches are
//!   loaded),
//!   evaluates the walkers, turns them into bodies and cells (`crowd::bodies`), rebuilds the
//!   statics (a ground rectangle per patch with its template's material; buildings, hedges,
//!   lamps, trees, benches, bins from the patches' static objects) only when the set of patches
//!   changes, and the overlay only when asked. A city gets one ground under the map and its
//!   buildings as blocks (bounding boxes of the footprints: exact for the shipped axis-aligned map,
//!   an overestimate for rotated ones). Render origin: the camera's plane position snapped to 256 m,
//!   so f32 positions near the camera stay small.
//! * **Effects files** (`templates/effects/*.ron`, `render::effects::Effects`, `--effects`): what a
//!   scene calls for, replacing the saved effects for a run; parse errors name `file:line:column`.
//! * **Streaming in the window** uses `wait_for_view = false`: a cell whose patch is still being
//!   generated is left out of the view for a few frames (a *late step*) instead of blocking; the
//!   headless runs and tests keep `true`, which makes the population a function of the camera's
//!   path only.
//! * **Behaviour** (the book's last stage): `StreetRecipe::behaviour` (`change` probability and
//!   behaviour weights: free, pockets, phone, phone + pocket) in the world recipe; at a hand-off a
//!   walker redraws with probability `change`; between hand-offs nothing changes.
//! * **Viewer** (`viewer`): a winit 0.30 `ApplicationHandler`; the window, surface and GPU
//!   objects are made in `resumed`; each redraw steps the camera (or the script), the world and the
//!   renderer, draws egui, presents. Errors inside the event loop end it and come back as
//!   `ViewerError`; there is no `unwrap` on the way. Without a display: one line, exit 2.

mod camera;
mod script;
mod settings;
mod street_report;
#[cfg(feature = "window")]
mod ui;
#[cfg(feature = "window")]
mod viewer;
mod viewer_report;
mod window_stats;
mod world_scene;

// The face: what the rest of the crate and its users reach.
pub use self::camera::{CLEAR, CameraMode, CameraRig, EYE_HEIGHT, MAX_FLY_SPEED};
pub use self::script::{FlyScript, ScriptError};
pub use self::settings::ViewerSettings;
pub use self::street_report::{
    StreetReport, StreetReportOptions, WindowJob, WindowRunner, run_street_report, street_markdown,
};
#[cfg(feature = "window")]
pub use self::viewer::{ViewerError, ViewerOptions, run_viewer, street_impostor_layout};
pub use self::viewer_report::ViewerReport;
pub use self::window_stats::{STATS_ENV, WindowStats, WindowStatsError};
pub use self::world_scene::{SceneBuildError, StepOptions, WorldScene};
