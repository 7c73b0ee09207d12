//! Reading a library: its counts and ids, the row listing, and patches checked and decoded.

use std::path::Path;

use super::checksum::row_checksum;
use super::error::{LibraryError, sql_error};
use super::key::patch_key;
use super::meta::LibraryMeta;
use super::open::LibraryStore;
use super::schema::CHECKED_SCHEMA;
use crate::patch::Patch;

/// One stored patch as [`LibraryStore::list`] gives it: the row's columns, not the decoded
/// blob.
#[derive(Clone, Debug, PartialEq)]
pub struct PatchEntry {
    /// The patch's id: its bake id in `0..count` (ids whose every draw failed are absent).
    pub id: u64,
    /// Template name stored in the row (the library's template: every write checks it).
    pub template: String,
    /// Its library key ([`patch_key`]): the template and each face's pattern and direction.
    pub key: String,
    /// Mean number of walkers present.
    pub walkers: f64,
}

impl LibraryStore {
    /// Whether the file's patches carry checksums (schema 2 on). A schema-1 library is read
    /// unchecked: bit flips in its patches that still decode go unnoticed.
    #[must_use]
    pub fn has_checksums(&self) -> bool {
        self.schema >= CHECKED_SCHEMA
    }

    /// The file's schema version.
    #[must_use]
    pub fn schema_version(&self) -> i32 {
        self.schema
    }

    /// The `crc` column, or NULL in a schema-1 file.
    fn crc_column(&self) -> &'static str {
        if self.has_checksums() { "crc" } else { "NULL" }
    }

    /// An id or count read from SQLite (an i64); only a foreign writer stores a negative one.
    fn to_id(&self, v: i64) -> Result<u64, LibraryError> {
        u64::try_from(v).map_err(|_| LibraryError::Corrupt {
            path: self.path.clone(),
            why: format!("negative patch id or count {v}"),
        })
    }

    /// The path the library was opened or created at.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The settings the library was baked with (template, seed, period, generation config).
    #[must_use]
    pub fn meta(&self) -> &LibraryMeta {
        &self.meta
    }

    /// [`LibraryError::Mismatch`] naming the first setting where `meta` differs from what this
    /// library was baked with.
    pub fn check_meta(&self, meta: &LibraryMeta) -> Result<(), LibraryError> {
        match self.meta.differs_from(meta) {
            Some(what) => Err(LibraryError::Mismatch { path: self.path.clone(), what }),
            None => Ok(()),
        }
    }

    /// Number of patches stored.
    pub fn count(&self) -> Result<u64, LibraryError> {
        let n: i64 = self
            .conn
            .query_one("SELECT COUNT(*) FROM patches", [], |r| r.get(0))
            .map_err(|e| sql_error(&self.path, e))?;
        self.to_id(n)
    }

    /// One past the largest stored id (0 for an empty library): where a bake resumes.
    pub fn next_id(&self) -> Result<u64, LibraryError> {
        let max: Option<i64> = self
            .conn
            .query_one("SELECT MAX(id) FROM patches", [], |r| r.get(0))
            .map_err(|e| sql_error(&self.path, e))?;
        match max {
            None => Ok(0),
            Some(m) => Ok(self.to_id(m)? + 1),
        }
    }

    /// Mean over the stored patches of the mean number of walkers present (0 when empty).
    pub fn mean_walkers(&self) -> Result<f64, LibraryError> {
        let mean: Option<f64> = self
            .conn
            .query_one("SELECT AVG(walkers) FROM patches", [], |r| r.get(0))
            .map_err(|e| sql_error(&self.path, e))?;
        Ok(mean.unwrap_or(0.0))
    }

    /// The stored ids, ascending.
    pub fn ids(&self) -> Result<Vec<u64>, LibraryError> {
        let err = |e| sql_error(&self.path, e);
        let mut stmt = self.conn.prepare("SELECT id FROM patches ORDER BY id").map_err(err)?;
        let ids = stmt.query_map([], |r| r.get(0)).map_err(err)?.collect::<Result<Vec<i64>, _>>().map_err(err)?;
        ids.into_iter().map(|id| self.to_id(id)).collect()
    }

    /// Every stored patch's id, template, key and walkers, ascending by id: the row's columns
    /// only (cheap, no blob is read), so a damaged blob shows only when the patch is read.
    pub fn list(&self) -> Result<Vec<PatchEntry>, LibraryError> {
        let err = |e| sql_error(&self.path, e);
        let mut stmt = self.conn.prepare("SELECT id, template, key, walkers FROM patches ORDER BY id").map_err(err)?;
        let rows = stmt
            .query_map([], |r| Ok((r.get::<_, i64>(0)?, r.get(1)?, r.get(2)?, r.get(3)?)))
            .map_err(err)?
            .collect::<Result<Vec<(i64, String, String, f64)>, _>>()
            .map_err(err)?;
        rows.into_iter()
            .map(|(id, template, key, walkers)| Ok(PatchEntry { id: self.to_id(id)?, template, key, walkers }))
            .collect()
    }

    /// Patch `id`, its checksum checked (schema 2 on), decoded.
    pub fn get(&self, id: u64) -> Result<Patch, LibraryError> {
        let missing = || LibraryError::Missing { path: self.path.clone(), id };
        let row_id = i64::try_from(id).map_err(|_| missing())?;
        let sql = format!("SELECT template, key, walkers, data, {} FROM patches WHERE id = ?1", self.crc_column());
        let err = |e| sql_error(&self.path, e);
        let mut stmt = self.conn.prepare_cached(&sql).map_err(err)?;
        let mut rows = stmt.query([row_id]).map_err(err)?;
        let row = rows.next().map_err(err)?.ok_or_else(missing)?;
        decode_row(&self.path, row_id, row, 0)
    }

    /// Calls `f` with every patch in id order, checking and decoding one at a time (the
    /// library is never held in memory whole). A patch that is damaged or does not decode is
    /// passed as its error and the walk goes on; an SQLite failure stops it.
    pub fn for_each(&self, mut f: impl FnMut(u64, Result<Patch, LibraryError>)) -> Result<(), LibraryError> {
        let err = |e| sql_error(&self.path, e);
        let sql = format!("SELECT id, template, key, walkers, data, {} FROM patches ORDER BY id", self.crc_column());
        let mut stmt = self.conn.prepare(&sql).map_err(err)?;
        let mut rows = stmt.query([]).map_err(err)?;
        while let Some(row) = rows.next().map_err(err)? {
            let row_id: i64 = row.get(0).map_err(err)?;
            f(self.to_id(row_id)?, decode_row(&self.path, row_id, row, 1));
        }
        Ok(())
    }
}

/// Checks and decodes one patch row whose columns from `first` on are template, key, walkers,
/// data and crc (NULL in a schema-1 file). A column of the wrong type, a checksum that does
/// not match (checked before decoding: damage is then told apart from an incompatible
/// build), trailing bytes or a template that differs from the row's all mean damage.
fn decode_row(path: &Path, row_id: i64, row: &rusqlite::Row<'_>, first: usize) -> Result<Patch, LibraryError> {
    // Stored ids are never negative (`to_id` refused those before the row got here).
    let id = row_id.unsigned_abs();
    let decode_error = |why: String| LibraryError::Decode { path: path.to_owned(), id, why };
    let column = |e: rusqlite::Error| decode_error(e.to_string());
    let template: String = row.get(first).map_err(column)?;
    let key: String = row.get(first + 1).map_err(column)?;
    let walkers: f64 = row.get(first + 2).map_err(column)?;
    let data: Vec<u8> = row.get(first + 3).map_err(column)?;
    if let Some(stored) = row.get::<_, Option<i64>>(first + 4).map_err(column)? {
        let computed = row_checksum(row_id, &template, &key, walkers, &data);
        if stored != i64::from(computed) {
            return Err(LibraryError::Checksum { path: path.to_owned(), id, stored, computed });
        }
    }
    let (patch, rest) = postcard::take_from_bytes::<Patch>(&data).map_err(|e| decode_error(e.to_string()))?;
    if !rest.is_empty() {
        return Err(decode_error(format!("{} bytes left over after the patch", rest.len())));
    }
    if patch.template != template {
        return Err(decode_error(format!("the blob holds template `{}`, the row says `{template}`", patch.template)));
    }
    // Worlds look patches up by key: one that disagrees with its blob would be played in the
    // wrong place (the only check a schema-1 row gets beyond decoding).
    let found = patch_key(&patch);
    if found != key {
        return Err(decode_error(format!("the blob's key is `{found}`, the row says `{key}`")));
    }
    Ok(patch)
}
