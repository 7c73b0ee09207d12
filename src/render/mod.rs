//! The GPU side (feature `render`): the three-LOD crowd renderer with shadows on wgpu.
//!
//! Layering: `context` (adapter, device) → `target` (offscreen, readback) → `humans` (templates
//! on the GPU, impostor bake) + `statics` (ground, objects) → `shadow` (the book's light box) →
//! `renderer` (per frame: LOD selector → animator → upload → shadow pass → main pass). `scene`
//! reads scene files; `metrics` compares images (PSNR, silhouette IoU); `report` measures
//! accuracy against time. The pure stages (LOD selection, animation) live in `crowd`.

pub mod context;
pub mod effects;
pub mod gpu;
pub mod headless;
pub mod humans;
pub mod metrics;
pub mod overlay;
pub mod present;
pub mod renderer;
pub mod report;
pub mod scene;
pub mod shadow;
pub mod statics;
pub mod target;

pub use context::{RenderContext, RenderError};
pub use humans::CrowdAssetsGpu;
pub use renderer::{Camera, CrowdRenderer, FrameInput, FrameSettings, FrameStats, Skinning, Uploads};
pub use scene::SceneDesc;
pub use target::OffscreenTarget;
