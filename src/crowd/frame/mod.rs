//! The per-frame half of the crowd (book 7.3): the pure stages the renderer runs every frame
//! on the assets, in order: `bodies` (the world's walkers → body entities and patch cells) →
//! `frustum` → `lod` (LOD selector, sorted slots) → `animator` (palettes, keyframes, impostor
//! layers). Allocation-free once warm; depends on `assets`, never the reverse.

pub mod animator;
pub mod bodies;
pub mod frustum;
pub mod lod;
