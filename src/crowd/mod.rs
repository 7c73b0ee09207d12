//! The crowd's people (book 7.2, 7.4, 7.5), everything the renderer needs from the CPU side.
//! Pure: no GPU. Two folders with two jobs:
//!
//! * [`assets`]: offline. Human templates (skeleton, body meshes with skin weights and LODs,
//!   appearance sets, accessories), procedural animation clips, rigid and impostor bakes,
//!   motion kits and the asset database that stores them all.
//! * [`frame`]: per frame. Walkers to bodies, frustum culling, the LOD selector and the
//!   animator: what is drawn, at which level of detail, in which posture.
//!
//! `frame` uses `assets`; `assets` never uses `frame`. Each folder shows a curated face (the
//! `pub use` list at the end of its `mod.rs`); its files are private.

pub mod assets;
pub mod frame;
mod gltf_crowd;

pub use gltf_crowd::{CrowdGltfError, write_glb_skinned};
