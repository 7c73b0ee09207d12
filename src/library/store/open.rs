//! Creating and opening a library file: the schema written on creation, and the checks a
//! file passes before anything is read from it.

use std::fs::OpenOptions;
use std::path::{Path, PathBuf};

use rusqlite::{Connection, OpenFlags, params};

use super::checksum::meta_checksum;
use super::error::{LibraryError, sql_error};
use super::meta::{LibraryMeta, read_meta};
use super::schema::{APPLICATION_ID, CHECKED_SCHEMA, META_CHECKSUM, SCHEMA, SCHEMA_VERSION};
use crate::sqlite_file::{self, Header};

/// An open library file.
#[derive(Debug)]
pub struct LibraryStore {
    pub(super) conn: Connection,
    pub(super) path: PathBuf,
    pub(super) meta: LibraryMeta,
    /// The file's schema version (`PRAGMA user_version`).
    pub(super) schema: i32,
}

/// A directory at `path` is reported as one: SQLite would say "disk I/O error", which sends
/// the user to check the disk.
fn refuse_directory(path: &Path) -> Result<(), LibraryError> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(LibraryError::Directory { path: path.to_owned() }),
        _ => Ok(()),
    }
}

impl LibraryStore {
    /// Creates a new, empty library at `path`. Fails with [`LibraryError::Exists`] if the file
    /// exists: a library is never overwritten.
    pub fn create(path: &Path, meta: &LibraryMeta) -> Result<Self, LibraryError> {
        refuse_directory(path)?;
        // `create_new` is atomic: of two bakes racing for one path, one gets `Exists`.
        match OpenOptions::new().write(true).create_new(true).open(path) {
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                return Err(LibraryError::Exists { path: path.to_owned() });
            }
            Err(source) => {
                return Err(LibraryError::Io { path: path.to_owned(), source });
            }
        }
        let made = Self::write_schema(path, meta);
        if made.is_err() {
            // The empty file is ours; leave nothing half-made that a retry would refuse.
            let _ = std::fs::remove_file(path);
        }
        made
    }

    /// Fills the (empty) file at `path` with the schema and meta rows, in one transaction.
    fn write_schema(path: &Path, meta: &LibraryMeta) -> Result<Self, LibraryError> {
        let err = |e| sql_error(path, e);
        let mut conn = Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_WRITE).map_err(err)?;
        set_journal_mode(&conn).map_err(err)?;
        let tx = conn.transaction().map_err(err)?;
        tx.pragma_update(None, "application_id", APPLICATION_ID).map_err(err)?;
        tx.pragma_update(None, "user_version", SCHEMA_VERSION).map_err(err)?;
        tx.execute_batch(SCHEMA).map_err(err)?;
        let rows = meta.rows();
        let checksum = meta_checksum(rows.iter().map(|(k, v)| (*k, v.as_str()))).to_string();
        for (key, value) in rows.iter().map(|(k, v)| (*k, v.as_str())).chain([(META_CHECKSUM, checksum.as_str())]) {
            tx.execute("INSERT INTO meta (key, value) VALUES (?1, ?2)", params![key, value]).map_err(err)?;
        }
        tx.commit().map_err(err)?;
        Ok(Self { conn, path: path.to_owned(), meta: meta.clone(), schema: SCHEMA_VERSION })
    }

    /// Opens an existing library for reading and writing (never creates one).
    pub fn open(path: &Path) -> Result<Self, LibraryError> {
        Self::open_with(path, OpenFlags::SQLITE_OPEN_READ_WRITE)
    }

    /// Opens an existing library for reading only.
    pub fn open_read_only(path: &Path) -> Result<Self, LibraryError> {
        Self::open_with(path, OpenFlags::SQLITE_OPEN_READ_ONLY)
    }

    fn open_with(path: &Path, flags: OpenFlags) -> Result<Self, LibraryError> {
        // SQLite's own "unable to open" says less than the OS does about a missing file.
        match std::fs::metadata(path) {
            Err(source) => return Err(LibraryError::Io { path: path.to_owned(), source }),
            Ok(m) if m.is_dir() => return Err(LibraryError::Directory { path: path.to_owned() }),
            Ok(_) => {}
        }
        let err = |e| sql_error(path, e);
        // No SQLITE_OPEN_CREATE: opening never makes a file.
        let conn = Connection::open_with_flags(path, flags | OpenFlags::SQLITE_OPEN_NO_MUTEX).map_err(err)?;
        let schema = validate(&conn, path)?;
        if !flags.contains(OpenFlags::SQLITE_OPEN_READ_ONLY) {
            set_journal_mode(&conn).map_err(err)?;
        }
        let meta = read_meta(&conn, path, schema >= CHECKED_SCHEMA)?;
        Ok(Self { conn, path: path.to_owned(), meta, schema })
    }
}

/// Rollback journal deleted after each transaction (SQLite's default, set explicitly so that a
/// library never leaves a `-wal` file beside it).
fn set_journal_mode(conn: &Connection) -> rusqlite::Result<()> {
    let _mode: String = conn.pragma_update_and_check(None, "journal_mode", "DELETE", |r| r.get(0))?;
    Ok(())
}

/// Checks, before anything else is read, that the file is a crowdpatch library this build can
/// read and that SQLite finds it intact; returns its schema version.
fn validate(conn: &Connection, path: &Path) -> Result<i32, LibraryError> {
    let err = |e| sql_error(path, e);
    // The first read of the header: a file of random bytes fails here as NotADatabase.
    let Header { application_id: app, user_version: version } = sqlite_file::header(conn).map_err(err)?;
    if app != APPLICATION_ID {
        return Err(LibraryError::NotALibrary {
            path: path.to_owned(),
            why: format!("SQLite application id {app:#010x}, not crowdpatch's {APPLICATION_ID:#010x}"),
        });
    }
    if version > SCHEMA_VERSION {
        return Err(LibraryError::NewerSchema { path: path.to_owned(), found: version, supported: SCHEMA_VERSION });
    }
    if version < 1 {
        return Err(LibraryError::Corrupt {
            path: path.to_owned(),
            why: format!("schema version {version}: the library was never finished"),
        });
    }
    quick_check(conn, path)?;
    // Preparing a statement fails if a table or column is missing.
    let patches = if version >= CHECKED_SCHEMA {
        "SELECT id, template, key, walkers, data, crc FROM patches LIMIT 0"
    } else {
        "SELECT id, template, key, walkers, data FROM patches LIMIT 0"
    };
    for sql in ["SELECT key, value FROM meta LIMIT 0", patches] {
        conn.prepare(sql).map_err(|e| LibraryError::Corrupt {
            path: path.to_owned(),
            why: format!("missing table or column: {e}"),
        })?;
    }
    Ok(version)
}

/// `PRAGMA quick_check`: one row "ok", or rows describing the damage.
fn quick_check(conn: &Connection, path: &Path) -> Result<(), LibraryError> {
    match sqlite_file::quick_check(conn).map_err(|e| sql_error(path, e))? {
        None => Ok(()),
        Some(findings) => {
            Err(LibraryError::Corrupt { path: path.to_owned(), why: format!("SQLite quick_check: {findings}") })
        }
    }
}
