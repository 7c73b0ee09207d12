//! A built city on disk (`crowdpatch city --out city.db`): one SQLite file with every cell's
//! patch, its world origin and its neighbours (the links). Written to a temporary file in one
//! transaction and renamed into place, so a crash never leaves half a city where a good one
//! was; opening checks the file is a city of this schema before reading anything.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::DVec2;
use rusqlite::{Connection, OpenFlags, params};

use super::population::Placed;
use crate::patch::Patch;

/// SQLite `application_id` of crowdpatch cities ("CPCY").
pub const CITY_APPLICATION_ID: i32 = 0x4350_4359;
/// Version of the city file layout.
pub const CITY_SCHEMA_VERSION: i32 = 1;

const SCHEMA: &str = "
    CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
    CREATE TABLE cells (
        id INTEGER PRIMARY KEY,
        origin_x REAL NOT NULL,
        origin_y REAL NOT NULL,
        neighbours BLOB NOT NULL,
        data BLOB NOT NULL
    );
";

/// Why a city file could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CityStoreError {
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{path}: SQLite: {source}")]
    Sql { path: PathBuf, source: rusqlite::Error },
    #[error("{path}: not a crowdpatch city (application id {found:#x}); build one with `crowdpatch city`")]
    Foreign { path: PathBuf, found: i32 },
    #[error("{path}: city schema {found}, this build reads {CITY_SCHEMA_VERSION}; rebuild it with `crowdpatch city`")]
    Version { path: PathBuf, found: i32 },
    #[error("{path}: corrupt: {why}; rebuild it with `crowdpatch city`")]
    Corrupt { path: PathBuf, why: String },
}

/// Writes `patches` (with `meta` key/value rows) to `path`, replacing it atomically.
pub fn save_city(path: &Path, patches: &[Placed], meta: &[(&str, String)]) -> Result<(), CityStoreError> {
    let mut name = path.file_name().map(std::ffi::OsString::from).unwrap_or_default();
    name.push(".tmp~");
    let tmp = path.with_file_name(name);
    let _ = std::fs::remove_file(&tmp);
    let written = write_to(&tmp, patches, meta);
    if written.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    written?;
    std::fs::rename(&tmp, path).map_err(|source| CityStoreError::Io { path: path.to_owned(), source })
}

fn write_to(tmp: &Path, patches: &[Placed], meta: &[(&str, String)]) -> Result<(), CityStoreError> {
    let tmp = tmp.to_owned();
    let sql = |source| CityStoreError::Sql { path: tmp.clone(), source };
    {
        let mut conn = Connection::open(&tmp).map_err(sql)?;
        let tx = conn.transaction().map_err(sql)?;
        tx.pragma_update(None, "application_id", CITY_APPLICATION_ID).map_err(sql)?;
        tx.pragma_update(None, "user_version", CITY_SCHEMA_VERSION).map_err(sql)?;
        tx.execute_batch(SCHEMA).map_err(sql)?;
        for (k, v) in meta {
            tx.execute("INSERT INTO meta (key, value) VALUES (?1, ?2)", params![k, v]).map_err(sql)?;
        }
        for p in patches {
            let neighbours = postcard::to_stdvec(&p.neighbours)
                .map_err(|e| CityStoreError::Corrupt { path: tmp.clone(), why: e.to_string() })?;
            let data = postcard::to_stdvec(p.patch.as_ref())
                .map_err(|e| CityStoreError::Corrupt { path: tmp.clone(), why: e.to_string() })?;
            tx.execute(
                "INSERT INTO cells (id, origin_x, origin_y, neighbours, data) VALUES (?1, ?2, ?3, ?4, ?5)",
                params![p.id as i64, p.origin.x, p.origin.y, neighbours, data],
            )
            .map_err(sql)?;
        }
        tx.commit().map_err(sql)?;
    }
    Ok(())
}

/// Reads a city written by [`save_city`], in id order.
pub fn open_city(path: &Path) -> Result<Vec<Placed>, CityStoreError> {
    std::fs::metadata(path).map_err(|source| CityStoreError::Io { path: path.to_owned(), source })?;
    let sql = |source| CityStoreError::Sql { path: path.to_owned(), source };
    let corrupt = |why: String| CityStoreError::Corrupt { path: path.to_owned(), why };
    let conn = Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX)
        .map_err(sql)?;
    let app: i32 = conn.pragma_query_value(None, "application_id", |r| r.get(0)).map_err(|e| corrupt(e.to_string()))?;
    if app != CITY_APPLICATION_ID {
        return Err(CityStoreError::Foreign { path: path.to_owned(), found: app });
    }
    let version: i32 = conn.pragma_query_value(None, "user_version", |r| r.get(0)).map_err(sql)?;
    if version != CITY_SCHEMA_VERSION {
        return Err(CityStoreError::Version { path: path.to_owned(), found: version });
    }
    let check: String =
        conn.pragma_query_value(None, "quick_check", |r| r.get(0)).map_err(|e| corrupt(e.to_string()))?;
    if check != "ok" {
        return Err(corrupt(check));
    }
    let mut stmt = conn
        .prepare("SELECT id, origin_x, origin_y, neighbours, data FROM cells ORDER BY id")
        .map_err(|e| corrupt(e.to_string()))?;
    let rows = stmt
        .query_map([], |r| {
            Ok((
                r.get::<_, i64>(0)?,
                r.get::<_, f64>(1)?,
                r.get::<_, f64>(2)?,
                r.get::<_, Vec<u8>>(3)?,
                r.get::<_, Vec<u8>>(4)?,
            ))
        })
        .map_err(|e| corrupt(e.to_string()))?;
    let mut out = Vec::new();
    for row in rows {
        let (id, x, y, neighbours, data) = row.map_err(|e| corrupt(e.to_string()))?;
        let neighbours: Vec<Option<(u64, u16)>> =
            postcard::from_bytes(&neighbours).map_err(|e| corrupt(format!("cell {id}: neighbours: {e}")))?;
        let patch: Patch = postcard::from_bytes(&data).map_err(|e| corrupt(format!("cell {id}: patch: {e}")))?;
        if !(x.is_finite() && y.is_finite()) || neighbours.len() != patch.polygon.len() {
            return Err(corrupt(format!("cell {id}: origin or neighbour list does not fit its patch")));
        }
        // A patch that decodes is not yet a patch to play: check it as the library does.
        if let Some(v) = crate::patch::verify(&patch).violations.first() {
            return Err(corrupt(format!("cell {id} fails verification: {v}")));
        }
        out.push(Placed { id: id as u64, patch: Arc::new(patch), origin: DVec2::new(x, y), neighbours });
    }
    // Links must point back, or hand-overs would go one way only.
    let index: std::collections::HashMap<u64, &Placed> = out.iter().map(|p| (p.id, p)).collect();
    for p in &out {
        for (f, n) in p.neighbours.iter().enumerate() {
            let Some((other, g)) = *n else { continue };
            let back = index.get(&other).and_then(|o| o.neighbours.get(usize::from(g)).copied().flatten());
            if back != Some((p.id, f as u16)) {
                return Err(corrupt(format!(
                    "cell {} face {f} points to cell {other}, which does not point back",
                    p.id
                )));
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn foreign_and_garbage_files_are_reported() {
        let dir = tempfile::tempdir().unwrap();
        let garbage = dir.path().join("g.db");
        std::fs::write(&garbage, b"not a database at all, not even close").unwrap();
        assert!(open_city(&garbage).is_err());
        let other = dir.path().join("o.db");
        Connection::open(&other).unwrap().execute_batch("CREATE TABLE t (x)").unwrap();
        assert!(matches!(open_city(&other), Err(CityStoreError::Foreign { .. })));
        assert!(matches!(open_city(&dir.path().join("missing.db")), Err(CityStoreError::Io { .. })));
    }
}
