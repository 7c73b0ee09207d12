//! Why a library file could not be used ([`LibraryError`]), and SQLite's errors mapped to it.

use std::path::{Path, PathBuf};

use rusqlite::ErrorCode;

/// Why a library file could not be created, opened, read or written. Every message names the
/// file and says what to do.
#[derive(Debug, thiserror::Error)]
pub enum LibraryError {
    /// The file could not be reached or made: missing, unreadable, no permission (when opening,
    /// creating, or measuring it after a bake).
    #[error("{}: cannot open the library file: {source}; check the path and its permissions", .path.display())]
    Io {
        /// The library file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// The path is a directory, not a file.
    #[error("{}: is a directory, not a library file; give the path of a file written by `crowdpatch bake` (or, to bake, a new file name inside the directory)", .path.display())]
    Directory {
        /// The path given.
        path: PathBuf,
    },
    /// The file is not an SQLite database, or not one of crowdpatch's (wrong application id).
    #[error("{}: not a crowdpatch library ({why}); give the path of a file written by `crowdpatch bake`", .path.display())]
    NotALibrary {
        /// The library file.
        path: PathBuf,
        /// What was found instead.
        why: String,
    },
    /// The file's schema version is newer than this build reads; upgrade crowdpatch.
    #[error("{}: written by a newer crowdpatch (schema version {found}, this build reads up to {supported}); upgrade crowdpatch to read it", .path.display())]
    NewerSchema {
        /// The library file.
        path: PathBuf,
        /// The file's schema version.
        found: i32,
        /// The newest version this build reads, [`SCHEMA_VERSION`](super::SCHEMA_VERSION).
        supported: i32,
    },
    /// The file is damaged: SQLite's `quick_check` failed, a table or meta row is missing, a meta
    /// value does not parse or is out of range, the meta checksum does not match, a stored id is
    /// negative, or the file was never finished (schema version below 1).
    #[error("{}: the library is damaged ({why}); bake it again or restore a copy", .path.display())]
    Corrupt {
        /// The library file.
        path: PathBuf,
        /// What is damaged.
        why: String,
    },
    /// A patch row does not decode: a column of the wrong type, a blob that is not a patch or
    /// has bytes left over, or a template or key that disagrees with the blob.
    #[error("{}: patch {id} does not decode ({why}); the file is damaged or from an incompatible build: bake it again", .path.display())]
    Decode {
        /// The library file.
        path: PathBuf,
        /// The patch's id.
        id: u64,
        /// What failed to decode.
        why: String,
    },
    /// A patch could not be encoded for storing (an id past 2^63 − 1, or a postcard failure):
    /// a bug.
    #[error("{}: patch {id} cannot be encoded ({why}); this is a bug, please report it", .path.display())]
    Encode {
        /// The library file.
        path: PathBuf,
        /// The patch's id.
        id: u64,
        /// Why encoding failed.
        why: String,
    },
    /// A patch row's stored CRC-32 does not match its contents: bits flipped on disk, or the row
    /// was edited.
    #[error("{}: patch {id} is damaged: its stored checksum {stored} does not match its contents ({computed}); restore the file from a copy or bake it again", .path.display())]
    Checksum {
        /// The library file.
        path: PathBuf,
        /// The patch's id.
        id: u64,
        /// The `crc` column as stored.
        stored: i64,
        /// The CRC-32 of the row as read ([`row_checksum`](super::row_checksum)).
        computed: u32,
    },
    /// A patch reads and decodes but is not fit to use ([`check_patch`](crate::library::check_patch)):
    /// it differs from the library's settings or fails `verify`.
    #[error("{}: patch {id} is not fit to use: {first}{}; run `crowdpatch verify {} --all` to see every problem, and bake the library again", .path.display(), more_text(.more), .path.display())]
    Unfit {
        /// The library file.
        path: PathBuf,
        /// The patch's id.
        id: u64,
        /// Its first problem, as text.
        first: String,
        /// How many problems follow the first.
        more: usize,
    },
    /// The library holds no patch of that id.
    #[error("{}: there is no patch {id}; list the ids the library holds with `crowdpatch inspect {} --list`", .path.display(), .path.display())]
    Missing {
        /// The library file.
        path: PathBuf,
        /// The id asked for.
        id: u64,
    },
    /// Creating a library at a path that already exists: a library is never overwritten.
    #[error("{}: the file already exists; choose another path or delete the file first", .path.display())]
    Exists {
        /// The path given.
        path: PathBuf,
    },
    /// The settings asked for differ from those the library was baked with (template, seed,
    /// period, generation config or shard), or a patch to insert is of another template.
    #[error("{}: {what}; use the settings the library was baked with, or bake into a new file", .path.display())]
    Mismatch {
        /// The library file.
        path: PathBuf,
        /// The first difference, as "the library was baked with KEY A, not B".
        what: String,
    },
    /// Adding patches to a schema-1 file (no checksums) is refused, so no file mixes checked and
    /// unchecked rows; bake into a new file.
    #[error("{}: schema version {found} has no patch checksums, so this build only reads it; bake into a new file to add patches (the old file stays readable)", .path.display())]
    Unchecked {
        /// The library file.
        path: PathBuf,
        /// The file's schema version.
        found: i32,
    },
    /// Any other SQLite failure (disk full, file locked by another writer, …).
    #[error("{}: SQLite error: {source}; check that the disk is not full and no other program is writing the file", .path.display())]
    Sql {
        /// The library file.
        path: PathBuf,
        /// SQLite's error.
        source: rusqlite::Error,
    },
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
