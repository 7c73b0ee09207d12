//! The per-frame half of the crowd (book 7.3): the pure stages run every frame on the assets,
//! in order: `bodies` (the world's walkers → body entities and patch cells) → `frustum` →
//! `lod` (LOD selector, sorted slots) → `animator` (palettes, keyframes, impostor layers);
//! `conductor` runs the selector and the animator in that order for the renderer.
//! Allocation-free once warm; depends on `assets`, never the reverse.
//!
//! * **LOD selector** (`lod`). Input: body entities and cells (patches: a bounding
//!   sphere and a contiguous body range). Empty cells are skipped; the rest are frustum-culled
//!   (culled cells get the lowest LOS, as in the book, so off-screen walkers keep moving); visible
//!   cells get a LOS from their score. Each body of a visible cell gets a level — deformable mesh
//!   LOD 0–3, rigid, impostor or hidden — from score = distance × (1 + k · eccentricity), the
//!   eccentricity being max(|x|, |y|) of its NDC position. Hysteresis: the level only changes when
//!   the score leaves a ±h band around the threshold (the previous level is clamped between the
//!   levels of score − h and score + h). Invariants: `Slots::order` holds every visible body once,
//!   grouped by (template, level, appearance) ascending; group ranges tile `order`; no allocation
//!   once warm (tested by capacity); NaN positions are hidden and never poison the sort.
//! * **Animator** (`animator`). One `Instance` (32 bytes) per drawn body in slot
//!   order. Deformable: the kit's skeletal clip evaluated with the four-step algorithm (face and
//!   fingers only at mesh LOD 0), the palette appended as quaternion + translation (two vec4, book
//!   7.2.2) to one joint array. Rigid and impostor animations play in phase with the kit's
//!   skeletal clip (they may be of the nearest speed, another duration): the nearest keyframe.
//!   Impostors are counting-sorted by atlas layer inside their slot (the book's
//!   \[appearance\]\[animation\]\[keyframe\] list). A missing kit or animation falls back to the bind
//!   pose / first uploaded keyframe — visible, never a panic.

mod animator;
mod bodies;
mod conductor;
mod frustum;
mod lod;
mod template_mix;

// The face: what the rest of the crate and its users reach.
pub use self::animator::{AccessoryGroup, AnimationTable, Animator, Instance, MAX_MOUNTS};
pub use self::bodies::{BodiesError, BodyOptions, CrowdBodies, PatchRef, to_render};
pub use self::conductor::{FrameConductor, StageInput};
pub use self::lod::{
    Body, DEFORMABLE_LODS, LEVELS, LodConfig, LodSelector, PatchCell, Representation, SlotGroup, Slots, View, bin_cells,
};
pub use self::template_mix::{MAX_TEMPLATES, MixError, TemplateMix};
