//! Why the asset database could not be opened, built or read.

use std::path::{Path, PathBuf};

use rusqlite::ErrorCode;

/// Why the asset database could not be opened, built or read. Every message names the file
/// and says what to do.
#[derive(Debug, thiserror::Error)]
pub enum AssetDbError {
    /// The file could not be read or written; a missing file (`NotFound`) is what
    /// [`AssetDb::open_or_build`](super::AssetDb::open_or_build) builds.
    #[error("{}: cannot read or write the asset database: {source}; check the path and its permissions", .path.display())]
    Io {
        /// The database file.
        path: PathBuf,
        /// What the system said.
        source: std::io::Error,
    },
    /// Another program's file (another SQLite application id, or not SQLite at all): never
    /// rebuilt, never written.
    #[error("{}: not a crowdpatch asset database ({why}); it was left untouched: move it away or give another path", .path.display())]
    Foreign {
        /// The database file.
        path: PathBuf,
        /// What gave it away.
        why: String,
    },
    /// Our file, but of another schema or content version: rebuilt by `open_or_build`.
    #[error("{}: the asset database is outdated ({what}); it is rebuilt by `AssetDb::open_or_build`", .path.display())]
    Outdated {
        /// The database file.
        path: PathBuf,
        /// Which version it has and which this build wants.
        what: String,
    },
    /// Our file, but damaged (empty, failing SQLite's check, a row checksum or a decode, or breaking
    /// a motion-kit rule): rebuilt by `open_or_build`.
    #[error("{}: the asset database is damaged ({why}); delete it or let `AssetDb::open_or_build` rebuild it", .path.display())]
    Corrupt {
        /// The database file.
        path: PathBuf,
        /// What is damaged: the table, row or check that failed.
        why: String,
    },
    /// Any other SQLite failure (disk full, locked file, …).
    #[error("{}: SQLite error: {source}; check the disk and retry", .path.display())]
    Sql {
        /// The database file.
        path: PathBuf,
        /// What SQLite said.
        source: rusqlite::Error,
    },
    /// A character imported into this database (`import-human`) can no longer be read: its
    /// file beside the database was changed or removed.
    #[error("{}: imported character {why}; import it again, or delete its files to drop it", .path.display())]
    Import {
        /// The imported file (in the folder beside the database).
        path: PathBuf,
        /// What failed.
        why: String,
    },
    /// The assets to write break a rule (a kit without its source, an unknown accessory, a
    /// value that does not serialize): a generator bug, found before anything is renamed into place.
    #[error("{}: the generated assets break a rule ({why}); this is a bug in the generators: report it", .path.display())]
    Invalid {
        /// The database file being written.
        path: PathBuf,
        /// The rule broken.
        why: String,
    },
    /// The output path was refused, or the temporary file beside it could not be made or renamed.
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
