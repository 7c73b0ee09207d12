//! The crowd's people (book 7.2, 7.4, 7.5), everything the renderer needs from the CPU side:
//! human templates (skeleton, body meshes with skin weights and LODs, appearance sets,
//! accessories), procedural animation, motion kits and the asset database. Pure: no GPU.
//!
//! Layering: `skeleton` → `body` (+ `appearance`, `accessory`) and `animation` →
//! `locomotion` (clips) → `skinning` (CPU reference, rigid keyframes) → `impostor` (views and
//! keyframes to bake) → `motion_kit` (the 4-D table) → `asset_db` (SQLite, Table 7.1 report).
//! `preview` draws a template on the CPU, to look at. The per-frame pipeline's pure stages:
//! `frustum` → `lod` (LOD selector, sorted slots) → `animator` (palettes, keyframes).

pub mod accessory;
pub mod animation;
pub mod animator;
pub mod appearance;
pub mod asset_db;
pub mod bodies;
pub mod body;
pub mod frustum;
pub mod impostor;
pub mod locomotion;
pub mod lod;
pub mod motion_kit;
pub mod preview;
pub mod skeleton;
pub mod skinning;

pub use animation::{Clip, Detail, Keyframe};
pub use asset_db::{AssetDb, AssetDbError};
pub use body::{BodyMesh, HumanTemplate, build_template};
pub use motion_kit::{KitQuery, MotionKit, MotionKitTable};
pub use skeleton::{HumanKind, Joint, Proportions, Skeleton, Transform};
