//! Patch templates (book 7.7.4): what a patch of a kind may hold — its default shape, which
//! pattern kinds each face accepts, fixed obstacles and portals, and how many objects of the
//! catalogue to draw. Loaded from RON files (`templates/*.ron`, `patterns/*.ron`); the files
//! shipped in the repository are also embedded in the binary.

mod catalogue;
mod dataset;
#[allow(clippy::module_inception)]
mod template;

pub use catalogue::{
    Catalogue, EndogenousBehaviour, EndogenousDef, Footprint, MAX_OBJECT_SIZE, MAX_PERSON_RADIUS, StaticDef,
};
pub use dataset::{DataSet, LoadError, MAX_TEMPLATE_COORDINATE};
pub use template::{FaceRule, KindTag, PatchTemplate, Pick, PortalSpec};
