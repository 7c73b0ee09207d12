//! The endless-street application, in layers: `camera`, `settings` and `script` are pure;
//! `world_scene` joins the world, the crowd and the renderer's inputs (no window); `ui` and
//! `viewer` (feature `window`) add egui and the winit window on top; `window_stats` is what a
//! window run leaves for `street_report` to read.

pub mod camera;
pub mod script;
pub mod settings;
pub mod street_report;
#[cfg(feature = "window")]
pub mod ui;
#[cfg(feature = "window")]
pub mod viewer;
pub mod window_stats;
pub mod world_scene;
