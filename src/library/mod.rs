//! Patch libraries (book 7.7.5): many patches per template, stored in SQLite, baked offline
//! in parallel and deterministically.

mod instantiate;

pub use instantiate::{InstantiateError, PATTERN_VARIANTS, pattern, random_input, seed_of_world};
