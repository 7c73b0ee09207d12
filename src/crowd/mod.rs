//! The crowd's people (book 7.2, 7.4, 7.5), everything the renderer needs from the CPU side.
//! Pure: no GPU. Two folders with two jobs:
//!
//! * [`assets`]: offline. Human templates (skeleton, body meshes with skin weights and LODs,
//!   appearance sets, accessories), procedural animation clips, rigid and impostor bakes,
//!   motion kits and the asset database that stores them all.
//! * [`frame`]: per frame. Walkers to bodies, frustum culling, the LOD selector and the
//!   animator: what is drawn, at which level of detail, in which posture.
//!
//! `frame` uses `assets`; `assets` never uses `frame`. The modules are also re-exported here
//! under their old names (`crowd::lod`, `crowd::asset_db`, …), which is how the rest of the
//! crate reaches them.

pub mod assets;
pub mod frame;

pub use assets::db as asset_db;
pub use assets::{
    accessory, animation, appearance, body, impostor, locomotion, motion_kit, preview, skeleton, skinning,
};
pub use frame::{animator, bodies, frustum, lod};

pub use animation::{Clip, Detail, Keyframe};
pub use asset_db::{AssetDb, AssetDbError};
pub use body::{BodyMesh, HumanTemplate, build_template};
pub use motion_kit::{KitQuery, MotionKit, MotionKitTable};
pub use skeleton::{HumanKind, Joint, Proportions, Skeleton, Transform};
