//! The offline half of the crowd (book 7.2, 7.4, 7.5): everything about the people that is
//! generated once and never changes at run time, and the asset database that stores it.
//!
//! Layering (each file imports only those before it): `skeleton` → `regions`, `landmarks` →
//! `appearance`, `accessory` → `body` (template meshes, LODs, segmentation) and `animation`
//! (clips and their evaluation) → `locomotion` (procedural clips) → `skinning` (CPU
//! reference, rigid keyframes) → `impostor` (views and keyframes to bake) → `motion_kit` (the
//! 4-D table) → `db` (SQLite, Table 7.1 report). `preview` draws a template on the CPU, to
//! look at. Skinning and impostors live here because what they make is baked into the
//! database; the renderer reuses their types and the skinning reference.
//!
//! * **Templates** are pure functions of `HumanKind`: the skeleton from `Proportions`, the body as
//!   a smooth union of shaped primitives placed from the bind pose, meshed by marching tetrahedra
//!   (closed and consistently oriented by construction: every cube is split into the same six
//!   tetrahedra, winding from integer determinants), LODs by `meshopt::simplify_decoder` with
//!   zero-volume fins removed. Weights: ≤ 4 per vertex, summing to 1. Tested: LOD 0 closed,
//!   oriented, finite; LOD triangle counts decreasing; weights sensible at fingertip, shin, jaw.
//! * **Animation**: a `Clip` is joint rotations (+ a pelvis offset) per keyframe, in place (the
//!   trajectory moves the walker; the clip's stance feet move back at exactly its speed, so they
//!   are still in the world). `evaluate` = sample and blend keyframes → copy bind joints →
//!   overwrite animated joints (face and fingers only at `Detail::Full`) → concatenate to world ×
//!   inverse bind, into reused buffers (no allocation per call). The CPU skinning in `skinning.rs`
//!   is the reference the GPU will be tested against; rigid keyframes are produced by that same
//!   function, so they equal skinned skeletal keyframes.
//! * **Motion kits**: the table is built from the animation catalogue; rule 1 (every kit has its
//!   animations for every template, same lists in the same order) and rule 2 (each kit links one
//!   skeletal and the nearest-speed rigid and impostor of its type) are checked on build and on
//!   load.
//! * **Asset database**: application id "CPAS", schema version and a content version (bumped when
//!   a generator changes); templates with joints as rows, LOD meshes and animations as postcard
//!   blobs, motion kits as columns, accessories and the accessory↔template table with joint and
//!   offset matrix. Written to a temporary file in one transaction and renamed; opened read-only,
//!   decoded whole inside one read transaction and re-validated before anything is returned.

mod accessory;
mod animation;
mod appearance;
pub mod body;
pub mod db;
mod gltf_import;
pub(crate) mod gltf_template;
mod imported;
mod impostor;
mod landmarks;
pub mod locomotion;
mod motion_kit;
mod preview;
mod regions;
mod skeleton;
mod skinning;

// The face: what the rest of the crate and its users reach (the three folders show their own).
pub use self::accessory::{Accessory, AccessoryMount};
pub use self::animation::{
    AnimationCache, BodySide, Clip, Detail, JointMask, Keyframe, PoseOutput, angle_between, blend_poses, evaluate,
    evaluate_blend, evaluate_layered, layer_clip, layer_pose, sample,
};
pub use self::appearance::{AppearanceSet, PrintPattern};
#[cfg(test)]
pub(crate) use self::body::test_templates;
pub use self::body::{BodyMesh, HumanTemplate, LOD_TRIANGLES, build_template};
#[cfg(test)]
pub(crate) use self::db::small_assets;
pub use self::db::{AssetDb, AssetDbError, Assets, Origin, TemplateAssets, build_assets, rigid_lod, write_atomic};
pub use self::gltf_import::{
    ImportError, ImportedHuman, REPOSE_MIN_DEGREES, Reposed, RigMapping, import_human, import_human_glb,
};
pub use self::gltf_template::{TemplateGlbError, TemplateGlbSummary, write_template_glb};
pub use self::imported::{ImportRecord, imported_templates, imports_folder, keep_import};
pub use self::impostor::{IMPOSTOR_FREQUENCY, ImpostorAnimation, ViewLayout};
pub use self::motion_kit::{
    Action, ArmAction, Catalogue, IMPOSTOR_CM, KitQuery, MotionKit, MotionKitTable, RIGID_CM, RUN_SKELETAL_CM, STILL,
    SubAction, WALK_ARMS, WALK_SKELETAL_CM,
};
pub use self::preview::render_preview;
pub use self::skeleton::{HumanKind, Joint, Proportions, Skeleton, Transform};
pub use self::skinning::{
    RigidAnimation, SkinnedMesh, normalize_weights, palette_matrices, skin_linear, skin_matrices,
};
