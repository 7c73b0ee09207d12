//! The library file: one SQLite database per baked library.
//!
//! Layout (schema version [`SCHEMA_VERSION`]):
//! * `PRAGMA application_id` = [`APPLICATION_ID`], `PRAGMA user_version` = schema version;
//! * `meta(key, value)`: `template`, `seed`, `period`, `config` (JSON of the
//!   [`GenerationConfig`](crate::patch::GenerationConfig)) and `checksum` (CRC-32 of the other four rows, see [`meta_checksum`]),
//!   all as text;
//! * `patches(id, template, key, walkers, data, crc)`: `data` is the postcard encoding of the
//!   whole [`Patch`](crate::patch::Patch), `key` its [`patch_key`], `walkers` its mean number of walkers present and
//!   `crc` the CRC-32 of the row's other columns ([`row_checksum`]).
//!
//! Nothing run-dependent (time, host, thread count) is written, so the same inserts in the same
//! transactions give byte-identical files. Opening validates the file before anything is read
//! from it (application id, version, SQLite's `quick_check`, the tables, every meta value's
//! range): a damaged, foreign or newer file is reported as a typed error, never half-read. Every read of a patch ([`LibraryStore::get`],
//! [`LibraryStore::for_each`]) checks its checksum first, so flipped bits that still decode are
//! reported as [`LibraryError::Checksum`], never handed on.
//!
//! Schema 1 (before checksums) is still read, unchecked: its patches are as trustworthy as
//! they ever were, and refusing them would lose nothing but the user's time.
//! [`LibraryStore::has_checksums`] says which kind is open (`crowdpatch verify` prints it), and
//! adding patches to a schema-1 file is refused ([`LibraryError::Unchecked`]) so that no file
//! mixes checked and unchecked rows.
//!
//! Split by job: [`schema`] (the layout's constants and tables), [`open`] (creating, opening
//! and validating a file), [`meta`] (the meta rows and their range checks), [`read`] and
//! [`write`] (patch rows), [`checksum`], [`key`] and [`error`].

mod checksum;
mod error;
mod key;
mod meta;
mod open;
mod read;
mod schema;
#[cfg(test)]
mod tests;
mod write;

pub use checksum::{meta_checksum, row_checksum};
pub use error::LibraryError;
pub use key::{input_key, patch_key};
pub use meta::LibraryMeta;
pub(in crate::library) use meta::{check_config, check_period};
pub use open::LibraryStore;
pub use read::PatchEntry;
pub use schema::{APPLICATION_ID, SCHEMA_VERSION};
