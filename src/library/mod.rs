//! Patch libraries (book 7.7.5): many patches per template, stored in SQLite, baked offline
//! in parallel and deterministically.

mod audit;
mod bake;
mod check;
mod instantiate;
mod merge;
mod shard;
mod store;

pub use audit::{Audit, audit_library};
pub use bake::{BakeError, BakeOptions, BakeSummary, DEFAULT_BATCH, MAX_DRAWS, bake, mix, variant_name};
pub use check::{PatchCheck, Unfit, check_patch};
pub use instantiate::{InstantiateError, PATTERN_VARIANTS, pattern, random_input, seed_of_world};
pub use merge::{MergeError, MergeSummary, merge};
pub use shard::{MAX_SHARDS, Shard, ShardParseError, ShardSpec};
pub use store::{
    APPLICATION_ID, LibraryError, LibraryMeta, LibraryStore, PatchEntry, SCHEMA_VERSION, input_key, meta_checksum,
    patch_key, row_checksum,
};
