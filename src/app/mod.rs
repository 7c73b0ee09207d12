//! The endless-street application, in layers: `camera`, `settings` and `script` are pure;
//! `street_scene` joins the world, the crowd and the renderer's inputs (no window); `ui` and
//! `viewer` (feature `window`) add egui and the winit window on top.

pub mod camera;
pub mod script;
pub mod settings;
pub mod street_report;
pub mod street_scene;
#[cfg(feature = "window")]
pub mod ui;
#[cfg(feature = "window")]
pub mod viewer;
