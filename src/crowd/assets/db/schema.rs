//! The versions and tables of the asset database and the CRC-32 every row carries.

use std::path::Path;

use glam::Mat4;
use rusqlite::{Connection, params};

use super::error::AssetDbError;

/// Version of the table layout (2: a `crc` column in every table).
pub const SCHEMA_VERSION: i32 = 2;

/// Version of the generated content; bump whenever a generator (bodies, clips, kits, rigid
/// or impostor baking, accessories) changes its output, so cached files are rebuilt (4: an
/// imported character bound in another posture is turned onto the rig's).
pub const CONTENT_VERSION: u32 = 4;

/// SQLite `application_id` of crowdpatch asset databases ("CPAS"; declared with the others in
/// [`crate::output`], which reads a file's kind from it).
pub use crate::output::ASSETS_APPLICATION_ID as APPLICATION_ID;

pub(super) const SCHEMA: &str = "
    CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL, crc INTEGER NOT NULL DEFAULT 0);
    CREATE TABLE templates (
        id INTEGER PRIMARY KEY,
        kind TEXT NOT NULL,
        name TEXT NOT NULL UNIQUE,
        height REAL NOT NULL,
        shoulder_half_width REAL NOT NULL,
        hip_half_width REAL NOT NULL,
        head_radius REAL NOT NULL,
        girth REAL NOT NULL,
        leg_fraction REAL NOT NULL,
        segmentation BLOB NOT NULL,
        appearances BLOB NOT NULL,
        crc INTEGER NOT NULL DEFAULT 0
    );
    CREATE TABLE template_joints (
        template_id INTEGER NOT NULL REFERENCES templates (id),
        joint INTEGER NOT NULL,
        name TEXT NOT NULL,
        parent INTEGER,
        tx REAL NOT NULL, ty REAL NOT NULL, tz REAL NOT NULL,
        rx REAL NOT NULL, ry REAL NOT NULL, rz REAL NOT NULL, rw REAL NOT NULL,
        crc INTEGER NOT NULL DEFAULT 0,
        PRIMARY KEY (template_id, joint)
    );
    CREATE TABLE template_lods (
        template_id INTEGER NOT NULL REFERENCES templates (id),
        lod INTEGER NOT NULL,
        vertices INTEGER NOT NULL,
        triangles INTEGER NOT NULL,
        data BLOB NOT NULL,
        crc INTEGER NOT NULL DEFAULT 0,
        PRIMARY KEY (template_id, lod)
    );
    CREATE TABLE motion_kits (
        id INTEGER PRIMARY KEY,
        name TEXT NOT NULL UNIQUE,
        duration REAL NOT NULL,
        speed REAL NOT NULL,
        action INTEGER NOT NULL,
        subaction INTEGER NOT NULL,
        left_arm INTEGER NOT NULL,
        right_arm INTEGER NOT NULL,
        skeletal INTEGER NOT NULL,
        rigid INTEGER NOT NULL,
        impostor INTEGER NOT NULL,
        rigid_kit_id INTEGER NOT NULL,
        impostor_kit_id INTEGER NOT NULL,
        crc INTEGER NOT NULL DEFAULT 0
    );
    CREATE INDEX motion_kits_type ON motion_kits (action, subaction, left_arm, right_arm);
    CREATE TABLE skeletal_animations (
        id INTEGER PRIMARY KEY, motion_kit_id INTEGER NOT NULL, template_id INTEGER NOT NULL,
        list_index INTEGER NOT NULL, name TEXT NOT NULL, data BLOB NOT NULL,
        crc INTEGER NOT NULL DEFAULT 0,
        UNIQUE (template_id, list_index)
    );
    CREATE TABLE rigid_animations (
        id INTEGER PRIMARY KEY, motion_kit_id INTEGER NOT NULL, template_id INTEGER NOT NULL,
        list_index INTEGER NOT NULL, name TEXT NOT NULL, data BLOB NOT NULL,
        crc INTEGER NOT NULL DEFAULT 0,
        UNIQUE (template_id, list_index)
    );
    CREATE TABLE impostor_animations (
        id INTEGER PRIMARY KEY, motion_kit_id INTEGER NOT NULL, template_id INTEGER NOT NULL,
        list_index INTEGER NOT NULL, name TEXT NOT NULL, data BLOB NOT NULL,
        crc INTEGER NOT NULL DEFAULT 0,
        UNIQUE (template_id, list_index)
    );
    CREATE TABLE accessories (
        id INTEGER PRIMARY KEY, name TEXT NOT NULL, kind TEXT NOT NULL, data BLOB NOT NULL,
        crc INTEGER NOT NULL DEFAULT 0
    );
    CREATE TABLE template_accessories (
        template_id INTEGER NOT NULL REFERENCES templates (id),
        accessory_id INTEGER NOT NULL REFERENCES accessories (id),
        joint INTEGER NOT NULL,
        m00 REAL NOT NULL, m10 REAL NOT NULL, m20 REAL NOT NULL, m30 REAL NOT NULL,
        m01 REAL NOT NULL, m11 REAL NOT NULL, m21 REAL NOT NULL, m31 REAL NOT NULL,
        m02 REAL NOT NULL, m12 REAL NOT NULL, m22 REAL NOT NULL, m32 REAL NOT NULL,
        m03 REAL NOT NULL, m13 REAL NOT NULL, m23 REAL NOT NULL, m33 REAL NOT NULL,
        crc INTEGER NOT NULL DEFAULT 0,
        PRIMARY KEY (template_id, accessory_id)
    );
";

/// Every table, each with a `crc` column last.
const TABLES: [&str; 10] = [
    "meta",
    "templates",
    "template_joints",
    "template_lods",
    "motion_kits",
    "skeletal_animations",
    "rigid_animations",
    "impostor_animations",
    "accessories",
    "template_accessories",
];

/// CRC-32 (IEEE) of one row's values, each as a type tag and its bytes (texts and blobs
/// length-prefixed, numbers by bit pattern): any flipped bit in any column changes it.
/// CRC-32 catches every burst of up to 32 flipped bits; damage, not tampering, is the threat.
#[must_use]
pub fn row_checksum<'a>(values: impl IntoIterator<Item = rusqlite::types::ValueRef<'a>>) -> u32 {
    use rusqlite::types::ValueRef;
    let mut h = crc32fast::Hasher::new();
    for v in values {
        match v {
            ValueRef::Null => h.update(&[0]),
            ValueRef::Integer(i) => {
                h.update(&[1]);
                h.update(&i.to_le_bytes());
            }
            ValueRef::Real(x) => {
                h.update(&[2]);
                h.update(&x.to_bits().to_le_bytes());
            }
            ValueRef::Text(b) | ValueRef::Blob(b) => {
                h.update(&[if matches!(v, ValueRef::Text(_)) { 3 } else { 4 }]);
                h.update(&(b.len() as u64).to_le_bytes());
                h.update(b);
            }
        }
    }
    h.finalize()
}

/// For every row of `table`: its rowid, the checksum of its columns but the last (`crc`), and
/// the stored `crc`.
fn row_checksums(conn: &Connection, table: &str) -> rusqlite::Result<Vec<(i64, u32, i64)>> {
    let mut stmt = conn.prepare(&format!("SELECT rowid, * FROM {table} ORDER BY rowid"))?;
    let columns = stmt.column_count();
    let mut rows = stmt.query([])?;
    let mut out = Vec::new();
    while let Some(row) = rows.next()? {
        let values = (1..columns - 1).map(|i| row.get_ref(i)).collect::<rusqlite::Result<Vec<_>>>()?;
        out.push((row.get(0)?, row_checksum(values), row.get(columns - 1)?));
    }
    Ok(out)
}

/// Fills every row's `crc` (the inserts leave it 0): done once, after every insert, so that
/// the insert code stays about the assets and the sums cannot miss a column.
pub(super) fn write_checksums(tx: &rusqlite::Transaction<'_>) -> rusqlite::Result<()> {
    for table in TABLES {
        let sums = row_checksums(tx, table)?;
        let mut update = tx.prepare(&format!("UPDATE {table} SET crc = ?1 WHERE rowid = ?2"))?;
        for (rowid, crc, _) in sums {
            update.execute(params![i64::from(crc), rowid])?;
        }
    }
    Ok(())
}

/// The first row whose stored `crc` differs from its contents, as [`AssetDbError::Corrupt`].
pub(super) fn check_checksums(conn: &Connection, path: &Path) -> Result<(), AssetDbError> {
    for table in TABLES {
        let sums = row_checksums(conn, table)
            .map_err(|e| AssetDbError::Corrupt { path: path.to_owned(), why: format!("table `{table}`: {e}") })?;
        if let Some((rowid, computed, stored)) = sums.into_iter().find(|(_, c, s)| i64::from(*c) != *s) {
            return Err(AssetDbError::Corrupt {
                path: path.to_owned(),
                why: format!(
                    "table `{table}` row {rowid}: stored checksum {stored} does not match its contents ({computed})"
                ),
            });
        }
    }
    Ok(())
}

/// The three animation tables, in the order of [`AnimationKind`].
pub(super) const ANIMATION_TABLES: [&str; 3] = ["skeletal_animations", "rigid_animations", "impostor_animations"];

/// Where an accessory sits on one template (a row of `template_accessories`).
#[derive(Clone, Debug, PartialEq)]
pub(super) struct MountRecord {
    pub(super) accessory_id: u32,
    pub(super) joint: u16,
    pub(super) offset: Mat4,
}
