//! Writing patches into a library: one transaction per batch.

use rusqlite::params;

use super::checksum::row_checksum;
use super::error::{LibraryError, sql_error};
use super::key::patch_key;
use super::open::LibraryStore;
use crate::patch::Patch;

impl LibraryStore {
    /// Inserts `patches` (id, patch) in ONE transaction: either all rows land or none do.
    /// Every patch must be of the library's template; an id already stored is an error.
    pub fn insert_batch(&mut self, patches: &[(u64, &Patch)]) -> Result<(), LibraryError> {
        if !self.has_checksums() {
            return Err(LibraryError::Unchecked { path: self.path.clone(), found: self.schema });
        }
        let path = self.path.clone();
        let err = |e| sql_error(&path, e);
        let tx = self.conn.transaction().map_err(err)?;
        {
            let mut insert = tx
                .prepare_cached(
                    "INSERT INTO patches (id, template, key, walkers, data, crc) \
                     VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                )
                .map_err(err)?;
            for &(id, patch) in patches {
                if patch.template != self.meta.template {
                    return Err(LibraryError::Mismatch {
                        path,
                        what: format!(
                            "patch {id} is of template `{}` but the library holds `{}`",
                            patch.template, self.meta.template
                        ),
                    });
                }
                let encode_error = |why: String| LibraryError::Encode { path: path.clone(), id, why };
                let row_id =
                    i64::try_from(id).map_err(|_| encode_error("ids stop at 2^63 - 1 (SQLite integers)".into()))?;
                let data = postcard::to_stdvec(patch).map_err(|e| encode_error(e.to_string()))?;
                let (key, walkers) = (patch_key(patch), patch.mean_walkers_present());
                let crc = row_checksum(row_id, &patch.template, &key, walkers, &data);
                insert.execute(params![row_id, patch.template, key, walkers, data, i64::from(crc)]).map_err(err)?;
            }
        }
        // Dropping `tx` on an early return above rolls the whole batch back.
        tx.commit().map_err(err)
    }
}
