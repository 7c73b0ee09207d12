//! Patch libraries (book 7.7.5): many patches per template, stored in SQLite, baked offline
//! in parallel and deterministically.

mod bake;
mod instantiate;
mod store;

pub use bake::{BakeError, BakeOptions, BakeSummary, DEFAULT_BATCH, MAX_DRAWS, bake, mix, variant_name};
pub use instantiate::{InstantiateError, PATTERN_VARIANTS, pattern, random_input, seed_of_world};
pub use store::{APPLICATION_ID, LibraryError, LibraryMeta, LibraryStore, SCHEMA_VERSION, input_key, patch_key};
