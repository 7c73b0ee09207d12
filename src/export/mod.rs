//! Getting patches out for other tools and for people: the JSON export schema
//! (`crowdpatch-export` v1) and an SVG drawing in the style of the book's Fig. 7.11.

mod json;
mod svg;

pub use json::{
    ExportDocument, ExportError, ExportLink, ExportStream, MAX_EXPORT_BYTES, export_document, export_world,
};
pub use svg::patch_svg;
