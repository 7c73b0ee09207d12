//! Why a library file could not be used ([`LibraryError`]), and SQLite's errors mapped to it.

use std::path::{Path, PathBuf};

use rusqlite::ErrorCode;

/// Why a library file could not be created, opened, read or written. Every message names the
/// file and says what to do.
#[derive(Debug, thiserror::Error)]
pub enum LibraryError {
    #[error("{}: cannot open the library file: {source}; check the path and its permissions", .path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: is a directory, not a library file; give the path of a file written by `crowdpatch bake` (or, to bake, a new file name inside the directory)", .path.display())]
    Directory { path: PathBuf },
    #[error("{}: not a crowdpatch library ({why}); give the path of a file written by `crowdpatch bake`", .path.display())]
    NotALibrary { path: PathBuf, why: String },
    #[error("{}: written by a newer crowdpatch (schema version {found}, this build reads up to {supported}); upgrade crowdpatch to read it", .path.display())]
    NewerSchema { path: PathBuf, found: i32, supported: i32 },
    #[error("{}: the library is damaged ({why}); bake it again or restore a copy", .path.display())]
    Corrupt { path: PathBuf, why: String },
    #[error("{}: patch {id} does not decode ({why}); the file is damaged or from an incompatible build: bake it again", .path.display())]
    Decode { path: PathBuf, id: u64, why: String },
    #[error("{}: patch {id} cannot be encoded ({why}); this is a bug, please report it", .path.display())]
    Encode { path: PathBuf, id: u64, why: String },
    #[error("{}: patch {id} is damaged: its stored checksum {stored} does not match its contents ({computed}); restore the file from a copy or bake it again", .path.display())]
    Checksum { path: PathBuf, id: u64, stored: i64, computed: u32 },
    #[error("{}: patch {id} is not fit to use: {first}{}; run `crowdpatch verify {} --all` to see every problem, and bake the library again", .path.display(), more_text(.more), .path.display())]
    Unfit { path: PathBuf, id: u64, first: String, more: usize },
    #[error("{}: there is no patch {id}; list the ids the library holds with `crowdpatch inspect {} --list`", .path.display(), .path.display())]
    Missing { path: PathBuf, id: u64 },
    #[error("{}: the file already exists; choose another path or delete the file first", .path.display())]
    Exists { path: PathBuf },
    #[error("{}: {what}; use the settings the library was baked with, or bake into a new file", .path.display())]
    Mismatch { path: PathBuf, what: String },
    #[error("{}: schema version {found} has no patch checksums, so this build only reads it; bake into a new file to add patches (the old file stays readable)", .path.display())]
    Unchecked { path: PathBuf, found: i32 },
    #[error("{}: SQLite error: {source}; check that the disk is not full and no other program is writing the file", .path.display())]
    Sql { path: PathBuf, source: rusqlite::Error },
}

/// ", and N more problems" after the first of an unfit patch.
fn more_text(more: &usize) -> String {
    match *more {
        0 => String::new(),
        1 => " (and 1 more problem)".into(),
        n => format!(" (and {n} more problems)"),
    }
}

/// Maps an SQLite error to the typed error it means: a file that is not a database, a damaged
/// one, or some other failure.
pub(super) fn sql_error(path: &Path, source: rusqlite::Error) -> LibraryError {
    let path = path.to_owned();
    match source.sqlite_error_code() {
        Some(ErrorCode::NotADatabase) => LibraryError::NotALibrary { path, why: "not an SQLite database".into() },
        Some(ErrorCode::DatabaseCorrupt) => LibraryError::Corrupt { path, why: source.to_string() },
        _ => LibraryError::Sql { path, source },
    }
}
