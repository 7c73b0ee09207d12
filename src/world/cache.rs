//! A world's patch library kept on disk between runs (`street --library FILE`): the patches
//! a street generated, by key, so that the next start reads them instead of generating them.
//!
//! Never trusted: the file names the identity it was written for (the layout's fingerprint,
//! a hash of the data set, and the build that wrote it); a cache of another identity or
//! schema, or a damaged one, is rebuilt empty, and a patch whose checksum does not match its
//! bytes, or that does not decode, is a miss (generated again). A file that is not a cache
//! (no cache header) is refused, never replaced: it may be someone's data. A patch is a
//! function of its key and the world, so a cache never changes what a world plays, only how
//! soon.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rusqlite::{Connection, OpenFlags, OptionalExtension, params};

use super::error::WorldError;
use super::layout::StreetLayout;
use crate::patch::Patch;
use crate::sqlite_file::{self, Header};

/// SQLite `application_id` of patch caches ("CPPC"; declared with the others in [`crate::output`]).
pub use crate::output::CACHE_APPLICATION_ID;
/// Schema of the cache file.
const CACHE_SCHEMA: i32 = 1;

/// How a cache file was found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum CacheOpen {
    /// A new file.
    Created,
    /// A file of this identity, holding this many patches.
    Reused {
        /// Patches already stored in the file.
        patches: u64,
    },
    /// A file that could not be trusted, emptied: why.
    Rebuilt {
        /// Why it was not trusted: another identity or schema, or damaged.
        why: String,
    },
}

/// Patches by key in an SQLite file, for one identity.
#[derive(Debug)]
pub struct PatchCache {
    conn: Mutex<Connection>,
    path: PathBuf,
}

fn checksum(key: &str, data: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(key.as_bytes());
    h.update(&[0]);
    h.update(data);
    h.finalize()
}

impl PatchCache {
    /// Opens the cache at `path` for `identity`, creating it, or rebuilding it empty when it
    /// cannot be trusted (see the module doc).
    ///
    /// # Errors
    /// [`WorldError::Cache`] when the file can neither be opened nor replaced (a directory, no
    /// permission, a full disk).
    pub fn open(path: &Path, identity: &str) -> Result<(Self, CacheOpen), WorldError> {
        let fail = |why: String| WorldError::Cache { path: path.to_owned(), why };
        if path.is_dir() {
            return Err(fail("is a directory; give a file path".into()));
        }
        // The cache folder of a first run (or a `--library` in a new folder).
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty() && !d.exists()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| fail(format!("cannot create its folder {} ({e})", dir.display())))?;
        }
        let how = if path.exists() {
            // Only a file that says it is a cache is ever replaced: anything else may be
            // someone's data.
            if crate::output::FileKind::of(path) != Some(crate::output::FileKind::Cache) {
                return Err(fail(
                    "it is not a crowdpatch patch cache; give a new file name (or delete it, if it is a cache damaged beyond recognition)"
                        .into(),
                ));
            }
            match Self::check(path, identity) {
                Ok(patches) => CacheOpen::Reused { patches },
                Err(why) => {
                    std::fs::remove_file(path).map_err(|e| fail(format!("cannot replace it ({e})")))?;
                    // SQLite's side files of the old database must not meet the new one.
                    for side in ["-wal", "-shm"] {
                        let mut p = path.as_os_str().to_owned();
                        p.push(side);
                        let _ = std::fs::remove_file(PathBuf::from(p));
                    }
                    CacheOpen::Rebuilt { why }
                }
            }
        } else {
            CacheOpen::Created
        };
        let conn = Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_WRITE | OpenFlags::SQLITE_OPEN_CREATE)
            .map_err(|e| fail(e.to_string()))?;
        conn.busy_timeout(std::time::Duration::from_secs(10)).map_err(|e| fail(e.to_string()))?;
        if !matches!(how, CacheOpen::Reused { .. }) {
            Self::create(&conn, identity).map_err(|e| fail(e.to_string()))?;
        }
        Ok((Self { conn: Mutex::new(conn), path: path.to_owned() }, how))
    }

    /// Whether the file at `path` is a cache of `identity`: its patch count, or why not.
    fn check(path: &Path, identity: &str) -> Result<u64, String> {
        let conn = sqlite_file::open_read_only(path).map_err(|e| e.to_string())?;
        let Header { application_id, user_version: version } = sqlite_file::header(&conn).map_err(|e| e.to_string())?;
        if application_id != CACHE_APPLICATION_ID {
            return Err("not a crowdpatch patch cache".into());
        }
        if version != CACHE_SCHEMA {
            return Err(format!("schema {version}, this build writes {CACHE_SCHEMA}"));
        }
        if let Some(findings) = sqlite_file::quick_check(&conn).map_err(|e| e.to_string())? {
            return Err(format!("damaged ({findings})"));
        }
        let stored: Option<String> = conn
            .query_row("SELECT value FROM meta WHERE key = 'identity'", [], |r| r.get(0))
            .optional()
            .map_err(|e| e.to_string())?;
        if stored.as_deref() != Some(identity) {
            return Err("written for another world, data set or build".into());
        }
        let n: i64 = conn.query_row("SELECT COUNT(*) FROM patches", [], |r| r.get(0)).map_err(|e| e.to_string())?;
        Ok(u64::try_from(n).unwrap_or(0))
    }

    fn create(conn: &Connection, identity: &str) -> rusqlite::Result<()> {
        conn.pragma_update(None, "journal_mode", "WAL")?;
        conn.pragma_update(None, "synchronous", "NORMAL")?;
        conn.execute_batch(&format!(
            "BEGIN;
             PRAGMA application_id = {CACHE_APPLICATION_ID};
             PRAGMA user_version = {CACHE_SCHEMA};
             CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
             CREATE TABLE IF NOT EXISTS patches (key TEXT PRIMARY KEY, data BLOB NOT NULL, crc INTEGER NOT NULL);
             COMMIT;"
        ))?;
        conn.execute("INSERT OR REPLACE INTO meta (key, value) VALUES ('identity', ?1)", params![identity])?;
        Ok(())
    }

    /// The file.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The patch stored under `key`, if its bytes are whole and decode; anything else is a
    /// miss (and the row is dropped).
    #[must_use]
    pub fn get(&self, key: &str) -> Option<Patch> {
        let conn = self.conn.lock().ok()?;
        let row: Option<(Vec<u8>, i64)> = conn
            .query_row("SELECT data, crc FROM patches WHERE key = ?1", params![key], |r| Ok((r.get(0)?, r.get(1)?)))
            .optional()
            .ok()?;
        let (data, crc) = row?;
        let patch =
            (i64::from(checksum(key, &data)) == crc).then(|| postcard::from_bytes::<Patch>(&data).ok()).flatten();
        if patch.is_none() {
            let _ = conn.execute("DELETE FROM patches WHERE key = ?1", params![key]);
        }
        patch
    }

    /// Stores `patch` under `key` (a key already stored keeps its patch: they are equal).
    /// A failed write only loses the saving: the world has the patch in memory.
    pub fn put(&self, key: &str, patch: &Patch) {
        let Ok(data) = postcard::to_stdvec(patch) else { return };
        if let Ok(conn) = self.conn.lock() {
            let crc = i64::from(checksum(key, &data));
            let _ = conn
                .execute("INSERT OR IGNORE INTO patches (key, data, crc) VALUES (?1, ?2, ?3)", params![key, data, crc]);
        }
    }

    /// Patches stored.
    #[must_use]
    pub fn len(&self) -> u64 {
        self.conn
            .lock()
            .ok()
            .and_then(|c| c.query_row("SELECT COUNT(*) FROM patches", [], |r| r.get::<_, i64>(0)).ok())
            .and_then(|n| u64::try_from(n).ok())
            .unwrap_or(0)
    }

    /// Whether no patch is stored.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// What a patch cache of `layout`'s world is written for: the layout's fingerprint (seed,
/// recipe, settings), a hash of its data set, and `build` (the caller's build identity, e.g. a
/// hash of its executable), so that a cache of another world, data set or build is rebuilt.
#[must_use]
pub fn cache_identity(layout: &StreetLayout, build: &str) -> String {
    format!("{:016x}|{:016x}|{}|{build}", layout.fingerprint(), data_hash(layout), env!("CARGO_PKG_VERSION"))
}

/// A hash of the data set `layout` generates from (patterns and templates).
fn data_hash(layout: &StreetLayout) -> u64 {
    crate::pattern::stable_hash(format!("{:?}", layout.data).as_bytes())
}

/// Where the patches of `layout`'s world persist when nobody names a file: the user's cache
/// folder (`$XDG_CACHE_HOME/crowdpatch`, else `~/.cache/crowdpatch`), one file per world — its
/// layout's fingerprint and data set — so that worlds of other seeds or recipes keep files of
/// their own instead of rebuilding one in turn (a new build still rebuilds its world's file:
/// the build is part of [`cache_identity`], not of the name). `None` where neither variable
/// names an absolute folder (the XDG rule: a relative one is ignored).
#[must_use]
pub fn default_cache_path(layout: &StreetLayout) -> Option<PathBuf> {
    let absolute = |v: std::ffi::OsString| Some(PathBuf::from(v)).filter(|p| p.is_absolute());
    let base = std::env::var_os("XDG_CACHE_HOME")
        .and_then(absolute)
        .or_else(|| std::env::var_os("HOME").and_then(absolute).map(|h| h.join(".cache")))?;
    let world =
        crate::pattern::stable_hash(format!("{:016x}|{:016x}", layout.fingerprint(), data_hash(layout)).as_bytes());
    Some(base.join("crowdpatch").join(format!("street-{world:016x}.db")))
}
