//! A built city on disk (`crowdpatch city --out city.db`): one SQLite file with every cell's
//! patch, its world origin and its neighbours (the links). Written to a temporary file in one
//! transaction and renamed into place, so a crash never leaves half a city where a good one
//! was; opening checks the file is a city of this schema before reading anything.
//!
//! Each cell row carries `crc`, the CRC-32 of its other columns ([`cell_checksum`]; schema 2
//! on), checked on open before the patch is decoded: flipped bits that still decode are
//! reported, never played. A schema-1 city (no checksums) is still read, unchecked.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::DVec2;
use rusqlite::{Connection, params};

use super::population::Placed;
use crate::output::{OutputError, Staged};
use crate::patch::Patch;
use crate::sqlite_file::{self, Header};

/// SQLite `application_id` of crowdpatch cities ("CPCY"; declared with the others in [`crate::output`]).
pub use crate::output::CITY_APPLICATION_ID;
/// Version of the city file layout (2: per-cell checksums; 1 is still read, unchecked).
pub const CITY_SCHEMA_VERSION: i32 = 2;

const SCHEMA: &str = "
    CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
    CREATE TABLE cells (
        id INTEGER PRIMARY KEY,
        origin_x REAL NOT NULL,
        origin_y REAL NOT NULL,
        neighbours BLOB NOT NULL,
        data BLOB NOT NULL,
        crc INTEGER NOT NULL
    );
";

/// CRC-32 (IEEE) of one cell row: id, origin (bit patterns), then the neighbour and patch
/// blobs, each length-prefixed. CRC-32 catches every burst of up to 32 flipped bits.
#[must_use]
pub fn cell_checksum(id: i64, origin_x: f64, origin_y: f64, neighbours: &[u8], data: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(&id.to_le_bytes());
    h.update(&origin_x.to_bits().to_le_bytes());
    h.update(&origin_y.to_bits().to_le_bytes());
    for blob in [neighbours, data] {
        h.update(&(blob.len() as u64).to_le_bytes());
        h.update(blob);
    }
    h.finalize()
}

/// Why a city file could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum CityStoreError {
    /// The city file to open is missing or cannot be inspected; check the path.
    #[error("{path}: {source}")]
    Io {
        /// The city file.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// SQLite could not open, read or write the file.
    #[error("{path}: SQLite: {source}")]
    Sql {
        /// The file SQLite worked on (when writing, the temporary file beside the target).
        path: PathBuf,
        /// SQLite's error.
        source: rusqlite::Error,
    },
    /// The file is an SQLite database but not a city (another `application_id`).
    #[error("{path}: not a crowdpatch city (application id {found:#x}); build one with `crowdpatch city`")]
    Foreign {
        /// The file opened.
        path: PathBuf,
        /// Its `application_id`.
        found: i32,
    },
    /// A city of a schema this build cannot read (not 1 to [`CITY_SCHEMA_VERSION`]).
    #[error(
        "{path}: city schema {found}, this build reads 1 to {CITY_SCHEMA_VERSION}; rebuild it with `crowdpatch city`"
    )]
    Version {
        /// The city file.
        path: PathBuf,
        /// Its schema version (SQLite `user_version`).
        found: i32,
    },
    /// The city is damaged: an integrity-check finding, a cell whose checksum does not match,
    /// that does not decode or fails verification, or a link that does not point back.
    #[error("{path}: corrupt: {why}; rebuild it with `crowdpatch city`")]
    Corrupt {
        /// The city file (when writing, the temporary file beside the target).
        path: PathBuf,
        /// What is wrong, naming the cell where one is to blame.
        why: String,
    },
    /// The output path was refused, or staging or committing the file failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Writes `patches` (with `meta` key/value rows) to `path`, replacing it atomically.
pub fn save_city(path: &Path, patches: &[Placed], meta: &[(&str, String)]) -> Result<(), CityStoreError> {
    // Dropped uncommitted on an error, the temporary file is removed.
    let staged = Staged::beside(path)?;
    write_to(staged.path(), patches, meta)?;
    Ok(staged.commit()?)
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
            let id = p.id as i64;
            let crc = cell_checksum(id, p.origin.x, p.origin.y, &neighbours, &data);
            tx.execute(
                "INSERT INTO cells (id, origin_x, origin_y, neighbours, data, crc) VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                params![id, p.origin.x, p.origin.y, neighbours, data, i64::from(crc)],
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
    let conn = sqlite_file::open_read_only(path).map_err(sql)?;
    let Header { application_id: app, user_version: version } =
        sqlite_file::header(&conn).map_err(|e| corrupt(e.to_string()))?;
    if app != CITY_APPLICATION_ID {
        return Err(CityStoreError::Foreign { path: path.to_owned(), found: app });
    }
    if !(1..=CITY_SCHEMA_VERSION).contains(&version) {
        return Err(CityStoreError::Version { path: path.to_owned(), found: version });
    }
    if let Some(findings) = sqlite_file::quick_check(&conn).map_err(|e| corrupt(e.to_string()))? {
        return Err(corrupt(findings));
    }
    let crc = if version >= 2 { "crc" } else { "NULL" };
    let mut stmt = conn
        .prepare(&format!("SELECT id, origin_x, origin_y, neighbours, data, {crc} FROM cells ORDER BY id"))
        .map_err(|e| corrupt(e.to_string()))?;
    let rows = stmt
        .query_map([], |r| {
            Ok((
                r.get::<_, i64>(0)?,
                r.get::<_, f64>(1)?,
                r.get::<_, f64>(2)?,
                r.get::<_, Vec<u8>>(3)?,
                r.get::<_, Vec<u8>>(4)?,
                r.get::<_, Option<i64>>(5)?,
            ))
        })
        .map_err(|e| corrupt(e.to_string()))?;
    let mut out = Vec::new();
    for row in rows {
        let (id, x, y, neighbours, data, stored) = row.map_err(|e| corrupt(e.to_string()))?;
        if let Some(stored) = stored {
            let computed = cell_checksum(id, x, y, &neighbours, &data);
            if stored != i64::from(computed) {
                return Err(corrupt(format!(
                    "cell {id}: stored checksum {stored} does not match its contents ({computed})"
                )));
            }
        }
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

    /// A city of two cells cut from one real patch (links are not needed to test the store).
    fn city(path: &Path) -> Vec<Placed> {
        let data = crate::template::DataSet::embedded().unwrap();
        let template = &data.templates["street"];
        let opts = crate::library::BakeOptions::new("street", 1, 3, 10.0);
        let mut patch = None;
        for seed in 0..8 {
            let config = crate::patch::GenerationConfig::default();
            let Ok(input) = crate::library::random_input(template, &data, opts.seed, seed, opts.period, &config) else {
                continue;
            };
            if let Ok(p) = crate::patch::generate(&input, template, &data, &config) {
                patch = Some(p);
                break;
            }
        }
        let patch = Arc::new(patch.expect("a street patch generates"));
        let cells: Vec<Placed> = (0..2)
            .map(|i| Placed {
                id: i,
                patch: Arc::clone(&patch),
                origin: DVec2::new(10.0 * i as f64, 0.0),
                neighbours: vec![None; patch.polygon.len()],
            })
            .collect();
        save_city(path, &cells, &[("seed", "3".into())]).unwrap();
        cells
    }

    #[test]
    fn a_flipped_bit_in_a_cell_is_a_checksum_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("city.db");
        let cells = city(&path);
        assert_eq!(open_city(&path).unwrap().len(), cells.len());
        // The lowest bit of the patch seed (after the length-prefixed template name): the blob
        // still decodes and verifies.
        let conn = Connection::open(&path).unwrap();
        let mut data: Vec<u8> = conn.query_row("SELECT data FROM cells WHERE id = 1", [], |r| r.get(0)).unwrap();
        data[1 + cells[1].patch.template.len()] ^= 1;
        assert!(postcard::from_bytes::<Patch>(&data).is_ok());
        conn.execute("UPDATE cells SET data = ?1 WHERE id = 1", [data]).unwrap();
        drop(conn);
        let err = open_city(&path).unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, CityStoreError::Corrupt { .. }), "{text}");
        assert!(text.contains("city.db") && text.contains("cell 1") && text.contains("checksum"), "{text}");
    }

    #[test]
    fn schema_1_is_read_unchecked() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("old.db");
        let cells = city(&path);
        let conn = Connection::open(&path).unwrap();
        conn.execute_batch("ALTER TABLE cells DROP COLUMN crc; PRAGMA user_version = 1;").unwrap();
        drop(conn);
        assert_eq!(open_city(&path).unwrap().len(), cells.len());
    }
}
