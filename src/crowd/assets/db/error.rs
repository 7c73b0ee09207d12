//! Why the asset database could not be opened, built or read.

use std::path::{Path, PathBuf};

use rusqlite::ErrorCode;

/// Why the asset database could not be opened, built or read. Every message names the file
/// and says what to do.
#[derive(Debug, thiserror::Error)]
pub enum AssetDbError {
    #[error("{}: cannot read or write the asset database: {source}; check the path and its permissions", .path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: not a crowdpatch asset database ({why}); it was left untouched: move it away or give another path", .path.display())]
    Foreign { path: PathBuf, why: String },
    #[error("{}: the asset database is outdated ({what}); it is rebuilt by `AssetDb::open_or_build`", .path.display())]
    Outdated { path: PathBuf, what: String },
    #[error("{}: the asset database is damaged ({why}); delete it or let `AssetDb::open_or_build` rebuild it", .path.display())]
    Corrupt { path: PathBuf, why: String },
    #[error("{}: SQLite error: {source}; check the disk and retry", .path.display())]
    Sql { path: PathBuf, source: rusqlite::Error },
    #[error("{}: the generated assets break a rule ({why}); this is a bug in the generators: report it", .path.display())]
    Invalid { path: PathBuf, why: String },
    #[error(transparent)]
    Output(#[from] crate::output::OutputError),
}

pub(super) fn sql_error(path: &Path, source: rusqlite::Error) -> AssetDbError {
    let path = path.to_owned();
    match source.sqlite_error_code() {
        Some(ErrorCode::NotADatabase) => AssetDbError::Foreign { path, why: "not an SQLite database".into() },
        Some(ErrorCode::DatabaseCorrupt) => AssetDbError::Corrupt { path, why: source.to_string() },
        _ => AssetDbError::Sql { path, source },
    }
}
