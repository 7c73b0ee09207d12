//! The asset database (book 7.5): everything about the people that never changes at run time,
//! generated once, stored in one SQLite file and loaded whole at start-up.
//!
//! Layout (schema version [`SCHEMA_VERSION`], `PRAGMA application_id` = [`APPLICATION_ID`]):
//! * `meta(key, value)`: `content_version` ([`CONTENT_VERSION`], bumped whenever a generator's
//!   output changes) and `impostor_layout` (JSON of the [`ViewLayout`]);
//! * `templates(id, kind, name, height, shoulder_half_width, hip_half_width, head_radius,
//!   girth, leg_fraction, segmentation, appearances)`: proportions as columns, the
//!   segmentation map and appearance sets as postcard blobs;
//! * `template_joints(template_id, joint, name, parent, tx, ty, tz, rx, ry, rz, rw)`: the
//!   skeleton hierarchy and bind posture, one row per joint (the book's two strings);
//! * `template_lods(template_id, lod, vertices, triangles, data)`: the body meshes (postcard);
//! * `motion_kits(id, name, duration, speed, action, subaction, left_arm, right_arm,
//!   skeletal, rigid, impostor, rigid_kit_id, impostor_kit_id)`: fields, not blobs;
//! * `skeletal_animations`, `rigid_animations`, `impostor_animations` (id, motion_kit_id,
//!   template_id, list_index, name, data): the serialized clips; `motion_kit_id` is the kit
//!   whose skeletal clip the animation is (or is baked from);
//! * `accessories(id, name, kind, data)` and `template_accessories(template_id, accessory_id,
//!   joint, m00 … m33)`: the meshes and, per template, the joint and offset matrix
//!   (column-major, `mRC` = row R, column C).
//!
//! Every table's last column, `crc`, is the CRC-32 of the row's other columns
//! ([`row_checksum`]; since schema 2): every asset, and every number about it, is checked on
//! open, so flipped bits that still decode are noticed (the file is then rebuilt like any
//! damaged one). A schema-1 file is outdated and rebuilt: it is a cache, nothing is lost.
//!
//! The file is built in one transaction into a temporary file beside it and renamed into
//! place, so a reader never sees half a database. Nothing run-dependent is written: two builds
//! are byte-identical. Opening validates before reading and decodes everything before
//! returning: an outdated or damaged file is rebuilt (the reason is reported), a foreign one
//! is reported and left untouched.
//!
//! Files: `schema` (tables and row checksums), `write` and `read` (the storing halves),
//! `build` (generating the assets: clips, rigid and impostor bakes, kits), `report` (the
//! book's Table 7.1 measured on the database). Everything public is re-exported here.

mod build;
mod read;
mod report;
mod schema;
mod write;

use std::path::{Path, PathBuf};
use std::time::Instant;

use rusqlite::ErrorCode;
use serde::Serialize;

pub use self::build::{
    RIGID_FREQUENCY, build_assets, build_assets_from, build_default_assets, impostor_animation, resample,
    rigid_animation, rigid_lod, skeletal_clip,
};
pub use self::report::{AssetsReport, LodSize, RepresentationStorage, assets_markdown, assets_report};
pub use self::schema::row_checksum;
pub use self::write::write_atomic;
use crate::crowd::assets::accessory::Accessory;
use crate::crowd::assets::animation::Clip;
use crate::crowd::assets::body::HumanTemplate;
use crate::crowd::assets::impostor::{ImpostorAnimation, ViewLayout};
use crate::crowd::assets::motion_kit::{Catalogue, MotionKitTable, TemplateAnimations};
use crate::crowd::assets::skinning::RigidAnimation;

/// Version of the table layout (2: a `crc` column in every table).
pub const SCHEMA_VERSION: i32 = 2;

/// Version of the generated content; bump whenever a generator (bodies, clips, kits, rigid
/// or impostor baking, accessories) changes its output, so cached files are rebuilt.
pub const CONTENT_VERSION: u32 = 2;

/// SQLite `application_id` of crowdpatch asset databases ("CPAS").
pub const APPLICATION_ID: i32 = 0x4350_4153;

/// One template with its three animation lists, in the catalogue's order.
#[derive(Clone, Debug, PartialEq)]
pub struct TemplateAssets {
    pub template: HumanTemplate,
    pub skeletal: Vec<Clip>,
    pub rigid: Vec<RigidAnimation>,
    pub impostor: Vec<ImpostorAnimation>,
}

/// Everything the database holds, decoded.
#[derive(Clone, Debug, PartialEq)]
pub struct Assets {
    pub kits: MotionKitTable,
    /// The animation lists every template holds (derived from the kits and the rows).
    pub catalogue: Catalogue,
    pub templates: Vec<TemplateAssets>,
    /// The accessory meshes; an accessory's id is its index here.
    pub accessories: Vec<Accessory>,
    pub impostor_layout: ViewLayout,
}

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

fn sql_error(path: &Path, source: rusqlite::Error) -> AssetDbError {
    let path = path.to_owned();
    match source.sqlite_error_code() {
        Some(ErrorCode::NotADatabase) => AssetDbError::Foreign { path, why: "not an SQLite database".into() },
        Some(ErrorCode::DatabaseCorrupt) => AssetDbError::Corrupt { path, why: source.to_string() },
        _ => AssetDbError::Sql { path, source },
    }
}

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
    pub path: PathBuf,
    pub assets: Assets,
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
    pub fn open_or_build(path: &Path) -> Result<AssetDb, AssetDbError> {
        Self::open_or_build_with(path, build_default_assets)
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
        let assets = read::read(path)?;
        Ok(AssetDb {
            path: path.to_owned(),
            assets,
            origin: Origin::Opened,
            load_seconds: start.elapsed().as_secs_f64(),
            build_seconds: 0.0,
        })
    }
}

/// The names of a template's three lists (for rule 1).
#[must_use]
pub fn template_names(t: &TemplateAssets) -> TemplateAnimations<'_> {
    TemplateAnimations {
        template: &t.template.name,
        skeletal: t.skeletal.iter().map(|c| c.name.as_str()).collect(),
        rigid: t.rigid.iter().map(|c| c.clip_name.as_str()).collect(),
        impostor: t.impostor.iter().map(|c| c.clip_name.as_str()).collect(),
    }
}

#[cfg(test)]
mod tests {
    use std::sync::OnceLock;

    use rusqlite::Connection;

    use super::*;
    use crate::crowd::assets::body::test_templates;
    use crate::crowd::assets::motion_kit::{Action, ArmAction};
    use crate::crowd::assets::skeleton::HumanKind;

    /// A small catalogue that keeps the rules: slow walks, three runs, two still clips.
    pub(super) fn small_catalogue() -> Catalogue {
        let mut c = Catalogue::default_set(|_, _| 1.0);
        c.skeletal.retain(|a| {
            let free = (a.category.left, a.category.right) == (ArmAction::None, ArmAction::None);
            match a.category.action {
                Action::Walk => free && a.speed <= 1.0 || a.name == "walk_1.3ms_none_phone",
                Action::Run => a.speed <= 3.0,
                _ => a.name == "stand_idle" || a.name == "sit_idle",
            }
        });
        let names: Vec<String> = c.skeletal.iter().map(|a| a.name.clone()).collect();
        c.rigid.retain(|a| names.contains(&a.name));
        c.impostor.retain(|a| names.contains(&a.name));
        // The phone walk needs its own rigid and impostor clip: the nearest is itself.
        let phone = c.skeletal.iter().find(|a| a.name == "walk_1.3ms_none_phone").unwrap().clone();
        c.rigid.push(phone.clone());
        c.impostor.push(phone);
        c
    }

    pub(super) fn small_assets() -> &'static Assets {
        static A: OnceLock<Assets> = OnceLock::new();
        A.get_or_init(|| build_assets_from(test_templates().to_vec(), &small_catalogue()))
    }

    fn build_small() -> Assets {
        small_assets().clone()
    }

    pub(super) fn write(path: &Path) {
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
