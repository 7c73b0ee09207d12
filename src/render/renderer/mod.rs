//! The crowd renderer (book Fig. 7.4 and Algorithms 7.5–7.7): per frame it runs the LOD
//! selector and the animator, uploads one instance buffer and one joint buffer, fits the sun's
//! shadow box, and records a shadow pass and a main pass with one instanced draw per slot group
//! (template × representation × appearance), plus the ground and static objects.
//!
//! Only what the frame calls for is done: no shadow pass without shadows, no compute pass
//! without deformable humans in compute mode, no draw for an empty group; [`FrameStats`]
//! counts what was done.
//!
//! Files: `frame` (the public frame types) → `prepare` (the CPU side of a frame) → `uniform`,
//! `bindings`, `pipelines`, `static_meshes`, `skinning` (compute pre-pass), `timing` (GPU
//! timestamps) → `passes` (shadow and main pass) → `crowd_renderer` (the renderer and its steps).

mod bindings;
mod crowd_renderer;
mod frame;
mod passes;
mod pipelines;
mod prepare;
mod skinning;
mod static_meshes;
mod timing;
mod uniform;

pub use crowd_renderer::CrowdRenderer;
pub use frame::{Camera, FrameInput, FrameSettings, FrameStats, PassTimes, Skinning, Uploads};
