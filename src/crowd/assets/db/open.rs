//! [`AssetDb`]: the database opened and read whole, or built and written when it is missing,
//! outdated or damaged.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use super::build::build_default_assets_with;
use super::contents::Assets;
use super::error::AssetDbError;
use super::read::read;
use super::write::write_atomic;

/// Why an existing file was rebuilt.
#[derive(Clone, Debug, PartialEq, Eq, Serialize)]
pub enum Origin {
    /// Opened as it was.
    Opened,
    /// There was no file.
    BuiltMissing,
    /// The file was outdated (schema or content version), with the details.
    RebuiltOutdated(String),
    /// The file was damaged, with the details.
    RebuiltCorrupt(String),
}

/// An opened (or freshly built) asset database, read whole.
#[derive(Debug)]
pub struct AssetDb {
    /// The database file.
    pub path: PathBuf,
    /// Everything it holds, decoded and validated.
    pub assets: Assets,
    /// Whether it was opened as it was, or built, and why.
    pub origin: Origin,
    /// Seconds to read and decode the file (0 when just built).
    pub load_seconds: f64,
    /// Seconds to generate and write it (0 when opened).
    pub build_seconds: f64,
}

impl AssetDb {
    /// Opens the database at `path`, building it first if there is none, and rebuilding it if
    /// it is outdated or damaged (see [`AssetDb::origin`]). A foreign file is an error and is
    /// not touched.
    ///
    /// A build includes the characters imported into it (`import-human`: the files in
    /// [`imports_folder`](crate::crowd::assets::imports_folder)), read first so that one that
    /// no longer imports is an error before anything is built.
    pub fn open_or_build(path: &Path) -> Result<AssetDb, AssetDbError> {
        let imported = crate::crowd::assets::imported::imported_templates(path)?;
        Self::open_or_build_with(path, || build_default_assets_with(imported))
    }

    /// Builds the database at `path` again (with its imported characters) and replaces it.
    ///
    /// # Errors
    /// An imported character that no longer imports, or the write failing.
    pub fn rebuild(path: &Path) -> Result<AssetDb, AssetDbError> {
        let imported = crate::crowd::assets::imported::imported_templates(path)?;
        let start = Instant::now();
        let assets = build_default_assets_with(imported);
        write_atomic(path, &assets)?;
        Ok(AssetDb {
            path: path.to_owned(),
            assets,
            origin: Origin::BuiltMissing,
            load_seconds: 0.0,
            build_seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// [`Self::open_or_build`] with another generator (tests: a small catalogue).
    pub fn open_or_build_with(path: &Path, build: impl FnOnce() -> Assets) -> Result<AssetDb, AssetDbError> {
        let origin = match Self::open(path) {
            Ok(db) => return Ok(db),
            Err(AssetDbError::Io { source, .. }) if source.kind() == std::io::ErrorKind::NotFound => {
                Origin::BuiltMissing
            }
            Err(AssetDbError::Outdated { what, .. }) => Origin::RebuiltOutdated(what),
            Err(AssetDbError::Corrupt { why, .. }) => Origin::RebuiltCorrupt(why),
            Err(e) => return Err(e),
        };
        let start = Instant::now();
        let assets = build();
        write_atomic(path, &assets)?;
        Ok(AssetDb {
            path: path.to_owned(),
            assets,
            origin,
            load_seconds: 0.0,
            build_seconds: start.elapsed().as_secs_f64(),
        })
    }

    /// Opens and reads an existing database whole; never writes. Outdated or damaged files
    /// are reported as [`AssetDbError::Outdated`] / [`AssetDbError::Corrupt`].
    pub fn open(path: &Path) -> Result<AssetDb, AssetDbError> {
        let start = Instant::now();
        let assets = read(path)?;
        Ok(AssetDb {
            path: path.to_owned(),
            assets,
            origin: Origin::Opened,
            load_seconds: start.elapsed().as_secs_f64(),
            build_seconds: 0.0,
        })
    }
}

#[cfg(test)]
mod tests {
    use rusqlite::Connection;

    use super::super::build::build_assets_from;
    use super::super::build::small::{small_assets, small_catalogue};
    use super::*;
    use crate::crowd::assets::body::test_templates;
    use crate::crowd::assets::motion_kit::ArmAction;
    use crate::crowd::assets::skeleton::HumanKind;

    fn build_small() -> Assets {
        small_assets().clone()
    }

    fn write(path: &Path) {
        write_atomic(path, small_assets()).unwrap();
    }

    #[test]
    fn round_trip_is_byte_identical() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b, c) = (dir.path().join("a.db"), dir.path().join("b.db"), dir.path().join("c.db"));
        write(&a);
        let read = AssetDb::open(&a).unwrap();
        assert_eq!(read.origin, Origin::Opened);
        assert_eq!(&read.assets, small_assets());
        // Every decoded blob serializes back to the same bytes, and so does the whole file.
        write_atomic(&b, &read.assets).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
        // Two independent builds give the same file.
        write_atomic(&c, &build_assets_from(test_templates().to_vec(), &small_catalogue())).unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap());
        // Nothing but the three files is left (no temporary or journal files).
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 3);
        // The kits, accessories and mounts came back.
        let t = &read.assets.templates[2].template;
        assert_eq!(t.kind, HumanKind::Child);
        assert!(!t.accessories.is_empty());
        assert!(read.assets.kits.kits().iter().any(|k| k.right == ArmAction::Phone));
    }

    #[test]
    fn built_once_then_opened() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub").join("assets.db");
        let db = AssetDb::open_or_build_with(&path, build_small).unwrap();
        assert_eq!(db.origin, Origin::BuiltMissing);
        let again = AssetDb::open_or_build_with(&path, || panic!("must not rebuild")).unwrap();
        assert_eq!(again.origin, Origin::Opened);
        assert_eq!(again.assets, db.assets);
        assert_eq!(std::fs::read_dir(path.parent().unwrap()).unwrap().count(), 1);
    }

    fn random_bytes(n: usize) -> Vec<u8> {
        let mut x = 0x2545_f491_4f6c_dd1d_u64;
        (0..n)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                x as u8
            })
            .collect()
    }

    #[test]
    fn foreign_files_are_reported_and_left_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let noise = dir.path().join("noise.db");
        std::fs::write(&noise, random_bytes(10_000)).unwrap();
        let foreign = dir.path().join("foreign.db");
        let conn = Connection::open(&foreign).unwrap();
        conn.execute_batch("CREATE TABLE users (name TEXT); INSERT INTO users VALUES ('ann');").unwrap();
        drop(conn);
        for path in [&noise, &foreign] {
            let before = std::fs::read(path).unwrap();
            let err = AssetDb::open_or_build_with(path, || panic!("must not build over a foreign file")).unwrap_err();
            assert!(matches!(err, AssetDbError::Foreign { .. }), "{err}");
            let msg = err.to_string();
            assert!(msg.contains(path.file_name().unwrap().to_str().unwrap()) && msg.contains("untouched"), "{msg}");
            assert_eq!(std::fs::read(path).unwrap(), before);
        }
    }

    #[test]
    fn truncated_and_empty_files_are_rebuilt() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("assets.db");
        write(&path);
        let good = std::fs::read(&path).unwrap();
        std::fs::write(&path, &good[..good.len() / 2]).unwrap();
        let err = AssetDb::open(&path).unwrap_err();
        assert!(matches!(err, AssetDbError::Corrupt { .. }), "{err}");
        assert!(err.to_string().contains("assets.db") && err.to_string().contains("rebuild"), "{err}");
        let db = AssetDb::open_or_build_with(&path, build_small).unwrap();
        assert!(matches!(db.origin, Origin::RebuiltCorrupt(_)), "{:?}", db.origin);
        assert_eq!(std::fs::read(&path).unwrap(), good);
        std::fs::write(&path, b"").unwrap();
        let db = AssetDb::open_or_build_with(&path, build_small).unwrap();
        assert!(matches!(db.origin, Origin::RebuiltCorrupt(ref why) if why.contains("empty")), "{:?}", db.origin);
        assert_eq!(std::fs::read(&path).unwrap(), good);
    }

    #[test]
    fn outdated_versions_are_rebuilt() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("assets.db");
        write(&path);
        let good = std::fs::read(&path).unwrap();
        for (sql, what) in [
            ("PRAGMA user_version = 0", "schema version 0"),
            ("PRAGMA user_version = 7", "schema version 7"),
            ("UPDATE meta SET value = '0' WHERE key = 'content_version'", "content version 0"),
        ] {
            std::fs::write(&path, &good).unwrap();
            Connection::open(&path).unwrap().execute_batch(sql).unwrap();
            let err = AssetDb::open(&path).unwrap_err();
            assert!(matches!(err, AssetDbError::Outdated { .. }), "{err}");
            assert!(err.to_string().contains(what), "{err}");
            let db = AssetDb::open_or_build_with(&path, build_small).unwrap();
            assert!(matches!(db.origin, Origin::RebuiltOutdated(ref w) if w.contains(what)), "{:?}", db.origin);
            assert_eq!(std::fs::read(&path).unwrap(), good);
        }
    }

    #[test]
    fn damaged_rows_are_never_half_read() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("assets.db");
        write(&path);
        let good = std::fs::read(&path).unwrap();
        for (sql, why) in [
            ("UPDATE rigid_animations SET data = x'ffffffff' WHERE id = 3", "does not decode"),
            ("UPDATE skeletal_animations SET data = CAST(data || x'00' AS BLOB) WHERE id = 0", "left over"),
            ("DELETE FROM impostor_animations WHERE template_id = 2 AND list_index = 1", "template"),
            ("UPDATE motion_kits SET rigid = 0 WHERE name = 'walk_1.0ms'", "nearer"),
            ("UPDATE motion_kits SET action = 9 WHERE id = 0", "unknown type"),
            ("UPDATE template_joints SET parent = 40 WHERE template_id = 1 AND joint = 3", "parent"),
            ("UPDATE template_accessories SET accessory_id = 99 WHERE rowid = 1", "unknown accessory"),
            ("DROP TABLE accessories", "accessories"),
            ("DELETE FROM meta WHERE key = 'content_version'", "content version"),
        ] {
            std::fs::write(&path, &good).unwrap();
            // A careless writer: no foreign-key checks.
            Connection::open(&path).unwrap().execute_batch(&format!("PRAGMA foreign_keys = OFF; {sql}")).unwrap();
            let err = AssetDb::open(&path).unwrap_err();
            assert!(matches!(err, AssetDbError::Corrupt { .. }), "{sql}: {err}");
            assert!(err.to_string().contains(why), "{sql}: {err}");
            let db = AssetDb::open_or_build_with(&path, build_small).unwrap();
            assert!(matches!(db.origin, Origin::RebuiltCorrupt(_)), "{sql}: {:?}", db.origin);
            assert_eq!(std::fs::read(&path).unwrap(), good, "{sql}");
        }
    }

    #[test]
    fn a_flipped_bit_that_still_decodes_is_noticed_and_rebuilt() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("assets.db");
        write(&path);
        let good = std::fs::read(&path).unwrap();
        // The lowest mantissa bit of a joint's bind translation, and of the first vertex x of a
        // body mesh (after the positions' one-byte length varint): both still decode and
        // keep every rule.
        let flips: [fn(&Connection); 2] = [
            |conn| {
                let tx: f64 =
                    conn.query_row("SELECT tx FROM template_joints WHERE rowid = 3", [], |r| r.get(0)).unwrap();
                conn.execute("UPDATE template_joints SET tx = ?1 WHERE rowid = 3", [f64::from_bits(tx.to_bits() ^ 1)])
                    .unwrap();
            },
            |conn| {
                let mut data: Vec<u8> =
                    conn.query_row("SELECT data FROM template_lods WHERE rowid = 1", [], |r| r.get(0)).unwrap();
                let mut at = 0;
                while data[at] & 0x80 != 0 {
                    at += 1;
                }
                data[at + 1] ^= 1;
                conn.execute("UPDATE template_lods SET data = ?1 WHERE rowid = 1", [data]).unwrap();
            },
        ];
        for (i, flip) in flips.into_iter().enumerate() {
            std::fs::write(&path, &good).unwrap();
            flip(&Connection::open(&path).unwrap());
            let err = AssetDb::open(&path).unwrap_err();
            assert!(matches!(err, AssetDbError::Corrupt { .. }), "flip {i}: {err}");
            assert!(err.to_string().contains("checksum") && err.to_string().contains("assets.db"), "flip {i}: {err}");
            let db = AssetDb::open_or_build_with(&path, build_small).unwrap();
            assert!(matches!(db.origin, Origin::RebuiltCorrupt(_)), "flip {i}: {:?}", db.origin);
            assert_eq!(std::fs::read(&path).unwrap(), good);
        }
    }

    #[test]
    fn a_directory_is_an_io_error() {
        let dir = tempfile::tempdir().unwrap();
        let err = AssetDb::open_or_build_with(dir.path(), || panic!("no build over a directory")).unwrap_err();
        assert!(!matches!(err, AssetDbError::Corrupt { .. } | AssetDbError::Outdated { .. }), "{err}");
    }
}
