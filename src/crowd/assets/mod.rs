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

pub mod accessory;
pub mod animation;
pub mod appearance;
pub mod body;
pub mod db;
pub mod impostor;
pub mod landmarks;
pub mod locomotion;
pub mod motion_kit;
pub mod preview;
pub mod regions;
pub mod skeleton;
pub mod skinning;
