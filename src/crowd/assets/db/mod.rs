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

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::{Mat4, Quat, Vec3};
use rusqlite::{Connection, ErrorCode, OpenFlags, params};
use serde::Serialize;

use rayon::prelude::*;

use crate::crowd::assets::accessory::{self, Accessory, AccessoryMount};
use crate::crowd::assets::animation::{Clip, Detail, Keyframe, Side, layer_clip, sample};
use crate::crowd::assets::body::{BodyMesh, HumanTemplate, SegmentationMap, build_template};
use crate::crowd::assets::impostor::{IMPOSTOR_FREQUENCY, ImpostorAnimation, ViewLayout};
use crate::crowd::assets::locomotion::{self, PhoneHold};
use crate::crowd::assets::motion_kit::{
    Action, AnimSpec, ArmAction, Catalogue, MotionKit, MotionKitTable, SubAction, TemplateAnimations,
};
use crate::crowd::assets::skeleton::{HumanKind, Joint, Proportions, Skeleton, Transform};
use crate::crowd::assets::skinning::{RigidAnimation, SkinnedMesh, rigid_keyframes};
use crate::output::Staged;

/// Version of the table layout (2: a `crc` column in every table).
pub const SCHEMA_VERSION: i32 = 2;

/// Version of the generated content; bump whenever a generator (bodies, clips, kits, rigid
/// or impostor baking, accessories) changes its output, so cached files are rebuilt.
pub const CONTENT_VERSION: u32 = 2;

/// SQLite `application_id` of crowdpatch asset databases ("CPAS").
pub const APPLICATION_ID: i32 = 0x4350_4153;

const SCHEMA: &str = "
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
fn write_checksums(tx: &rusqlite::Transaction<'_>) -> rusqlite::Result<()> {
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
fn check_checksums(conn: &Connection, path: &Path) -> Result<(), AssetDbError> {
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
const ANIMATION_TABLES: [&str; 3] = ["skeletal_animations", "rigid_animations", "impostor_animations"];

/// Which LOD rigid animations pre-deform: the last (coarsest) one. Rigid meshes are shown
/// farther than deformable ones (book 7.2.3).
#[must_use]
pub fn rigid_lod(template: &HumanTemplate) -> usize {
    template.lods.len().saturating_sub(1)
}

/// Keyframes per second of the rigid animations (book Table 7.1: 20 Hz).
pub const RIGID_FREQUENCY: f32 = 20.0;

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

/// Where an accessory sits on one template (a row of `template_accessories`).
#[derive(Clone, Debug, PartialEq)]
struct MountRecord {
    accessory_id: u32,
    joint: u16,
    offset: Mat4,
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

/// Writes `assets` to a temporary file beside `path` in one transaction, then renames it over
/// `path` (atomic on one file system).
pub fn write_atomic(path: &Path, assets: &Assets) -> Result<(), AssetDbError> {
    // Unique per process and per call (concurrent builders never share a temporary file), and
    // removed if anything fails before the rename.
    let staged = Staged::beside(path)?;
    write_new(staged.path(), assets)?;
    Ok(staged.commit()?)
}

fn blob<T: Serialize>(path: &Path, what: &str, value: &T) -> Result<Vec<u8>, AssetDbError> {
    postcard::to_stdvec(value)
        .map_err(|e| AssetDbError::Invalid { path: path.to_owned(), why: format!("{what} does not serialize: {e}") })
}

/// One animation list ready to insert: blobs, names, catalogue specs.
type AnimationBlobs<'a> = (Vec<Vec<u8>>, Vec<&'a str>, &'a [AnimSpec]);

/// Writes a new database file at `path` (which must not exist) in one transaction.
fn write_new(path: &Path, assets: &Assets) -> Result<(), AssetDbError> {
    let err = |e| sql_error(path, e);
    let invalid = |why: String| AssetDbError::Invalid { path: path.to_owned(), why };
    let mut conn = Connection::open(path).map_err(err)?;
    let _mode: String = conn.pragma_update_and_check(None, "journal_mode", "DELETE", |r| r.get(0)).map_err(err)?;
    let tx = conn.transaction().map_err(err)?;
    tx.pragma_update(None, "application_id", APPLICATION_ID).map_err(err)?;
    tx.pragma_update(None, "user_version", SCHEMA_VERSION).map_err(err)?;
    tx.execute_batch(SCHEMA).map_err(err)?;
    let layout = serde_json::to_string(&assets.impostor_layout).map_err(|e| invalid(e.to_string()))?;
    for (k, v) in [("content_version", CONTENT_VERSION.to_string()), ("impostor_layout", layout)] {
        tx.execute("INSERT INTO meta (key, value) VALUES (?1, ?2)", params![k, v]).map_err(err)?;
    }
    for k in assets.kits.kits() {
        let rigid_kit = source_kit_id(&assets.kits, &assets.catalogue.rigid, k.rigid)
            .ok_or_else(|| invalid(format!("kit `{}`: its rigid animation has no source kit", k.name)))?;
        let impostor_kit = source_kit_id(&assets.kits, &assets.catalogue.impostor, k.impostor)
            .ok_or_else(|| invalid(format!("kit `{}`: its impostor animation has no source kit", k.name)))?;
        tx.execute(
            "INSERT INTO motion_kits (id, name, duration, speed, action, subaction, left_arm, right_arm, \
             skeletal, rigid, impostor, rigid_kit_id, impostor_kit_id) \
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)",
            params![
                k.id,
                k.name,
                f64::from(k.duration),
                f64::from(k.speed),
                k.action.id(),
                k.subaction.id(),
                k.left.id(),
                k.right.id(),
                k.skeletal,
                k.rigid,
                k.impostor,
                rigid_kit,
                impostor_kit
            ],
        )
        .map_err(err)?;
    }
    for (id, a) in assets.accessories.iter().enumerate() {
        tx.execute(
            "INSERT INTO accessories (id, name, kind, data) VALUES (?1, ?2, ?3, ?4)",
            params![id as i64, a.name, a.name, blob(path, "accessory", a)?],
        )
        .map_err(err)?;
    }
    let mut anim_ids = [0_i64; 3];
    for (tid, t) in assets.templates.iter().enumerate() {
        let tpl = &t.template;
        let p = &tpl.proportions;
        tx.execute(
            "INSERT INTO templates (id, kind, name, height, shoulder_half_width, hip_half_width, head_radius, \
             girth, leg_fraction, segmentation, appearances) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
            params![
                tid as i64,
                tpl.kind.name(),
                tpl.name,
                f64::from(p.height),
                f64::from(p.shoulder_half_width),
                f64::from(p.hip_half_width),
                f64::from(p.head_radius),
                f64::from(p.girth),
                f64::from(p.leg_fraction),
                blob(path, "segmentation", &tpl.segmentation)?,
                blob(path, "appearances", &tpl.appearances)?
            ],
        )
        .map_err(err)?;
        {
            let mut ins = tx
                .prepare_cached(
                    "INSERT INTO template_joints (template_id, joint, name, parent, tx, ty, tz, rx, ry, rz, rw) \
                     VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
                )
                .map_err(err)?;
            for (j, joint) in tpl.skeleton.joints.iter().enumerate() {
                let (tr, r) = (joint.bind.translation, joint.bind.rotation);
                ins.execute(params![
                    tid as i64,
                    j as i64,
                    joint.name,
                    joint.parent,
                    f64::from(tr.x),
                    f64::from(tr.y),
                    f64::from(tr.z),
                    f64::from(r.x),
                    f64::from(r.y),
                    f64::from(r.z),
                    f64::from(r.w)
                ])
                .map_err(err)?;
            }
            let mut ins = tx
                .prepare_cached(
                    "INSERT INTO template_lods (template_id, lod, vertices, triangles, data) \
                     VALUES (?1, ?2, ?3, ?4, ?5)",
                )
                .map_err(err)?;
            for (l, mesh) in tpl.lods.iter().enumerate() {
                ins.execute(params![
                    tid as i64,
                    l as i64,
                    mesh.positions.len() as i64,
                    mesh.triangle_count() as i64,
                    blob(path, "body mesh", mesh)?
                ])
                .map_err(err)?;
            }
            write_mounts(&tx, path, tid, tpl, &assets.accessories)?;
        }
        let lists: [AnimationBlobs<'_>; 3] = [
            (
                t.skeletal.iter().map(|c| blob(path, "clip", c)).collect::<Result<_, _>>()?,
                t.skeletal.iter().map(|c| c.name.as_str()).collect(),
                &assets.catalogue.skeletal,
            ),
            (
                t.rigid.iter().map(|c| blob(path, "rigid animation", c)).collect::<Result<_, _>>()?,
                t.rigid.iter().map(|c| c.clip_name.as_str()).collect(),
                &assets.catalogue.rigid,
            ),
            (
                t.impostor.iter().map(|c| blob(path, "impostor animation", c)).collect::<Result<_, _>>()?,
                t.impostor.iter().map(|c| c.clip_name.as_str()).collect(),
                &assets.catalogue.impostor,
            ),
        ];
        for (kind, (blobs, names, specs)) in lists.into_iter().enumerate() {
            let mut ins = tx
                .prepare_cached(&format!(
                    "INSERT INTO {} (id, motion_kit_id, template_id, list_index, name, data) \
                     VALUES (?1, ?2, ?3, ?4, ?5, ?6)",
                    ANIMATION_TABLES[kind]
                ))
                .map_err(err)?;
            for (i, (data, name)) in blobs.iter().zip(&names).enumerate() {
                let spec = specs.get(i).ok_or_else(|| {
                    invalid(format!("template `{}`: {} animation {i} is not in the catalogue", tpl.name, kind))
                })?;
                let kit = assets
                    .kits
                    .source_kit(spec)
                    .ok_or_else(|| invalid(format!("`{}` has no source kit", spec.name)))?;
                ins.execute(params![anim_ids[kind], kit.id, tid as i64, i as i64, name, data]).map_err(err)?;
                anim_ids[kind] += 1;
            }
        }
    }
    write_checksums(&tx).map_err(err)?;
    tx.commit().map_err(err)?;
    conn.close().map_err(|(_, e)| err(e))?;
    Ok(())
}

fn source_kit_id(kits: &MotionKitTable, list: &[AnimSpec], index: u32) -> Option<u32> {
    list.get(index as usize).and_then(|a| kits.source_kit(a)).map(|k| k.id)
}

fn write_mounts(
    tx: &rusqlite::Transaction<'_>,
    path: &Path,
    tid: usize,
    tpl: &HumanTemplate,
    accessories: &[Accessory],
) -> Result<(), AssetDbError> {
    let err = |e| sql_error(path, e);
    let mut ins = tx
        .prepare_cached(
            "INSERT INTO template_accessories (template_id, accessory_id, joint, \
             m00, m10, m20, m30, m01, m11, m21, m31, m02, m12, m22, m32, m03, m13, m23, m33) \
             VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, ?18, ?19)",
        )
        .map_err(err)?;
    for m in mounts_of(path, tpl, accessories)? {
        let c = m.offset.to_cols_array().map(f64::from);
        ins.execute(params![
            tid as i64,
            m.accessory_id,
            m.joint,
            c[0],
            c[1],
            c[2],
            c[3],
            c[4],
            c[5],
            c[6],
            c[7],
            c[8],
            c[9],
            c[10],
            c[11],
            c[12],
            c[13],
            c[14],
            c[15]
        ])
        .map_err(err)?;
    }
    Ok(())
}

/// The accessory mounts of a template as rows (accessories by id).
fn mounts_of(path: &Path, tpl: &HumanTemplate, accessories: &[Accessory]) -> Result<Vec<MountRecord>, AssetDbError> {
    tpl.accessories
        .iter()
        .map(|m| {
            let id = accessories.iter().position(|a| a.name == m.accessory).ok_or_else(|| AssetDbError::Invalid {
                path: path.to_owned(),
                why: format!("template `{}` mounts unknown accessory `{}`", tpl.name, m.accessory),
            })?;
            Ok(MountRecord { accessory_id: id as u32, joint: m.joint, offset: m.offset })
        })
        .collect()
}

/// Checks the header and integrity before anything else is read.
fn validate(conn: &Connection, path: &Path) -> Result<(), AssetDbError> {
    let err = |e| sql_error(path, e);
    let app: i32 = conn.pragma_query_one(None, "application_id").map_err(err)?;
    if app != APPLICATION_ID {
        let tables: i64 = conn.query_one("SELECT COUNT(*) FROM sqlite_schema", [], |r| r.get(0)).map_err(err)?;
        if app == 0 && tables == 0 {
            // An empty file (or an empty database): nothing to lose, ours to build.
            return Err(AssetDbError::Corrupt { path: path.to_owned(), why: "the file is empty".into() });
        }
        return Err(AssetDbError::Foreign {
            path: path.to_owned(),
            why: format!("SQLite application id {app:#010x}, not crowdpatch assets' {APPLICATION_ID:#010x}"),
        });
    }
    let version: i32 = conn.pragma_query_one(None, "user_version").map_err(err)?;
    if version != SCHEMA_VERSION {
        return Err(AssetDbError::Outdated {
            path: path.to_owned(),
            what: format!("schema version {version}, this build uses {SCHEMA_VERSION}"),
        });
    }
    let mut problems = Vec::new();
    conn.pragma_query(None, "quick_check", |r| {
        problems.push(r.get::<_, String>(0)?);
        Ok(())
    })
    .map_err(err)?;
    if problems != ["ok"] {
        problems.truncate(3);
        return Err(AssetDbError::Corrupt {
            path: path.to_owned(),
            why: format!("SQLite quick_check: {}", problems.join("; ")),
        });
    }
    let content: Option<String> = conn
        .query_row("SELECT value FROM meta WHERE key = 'content_version'", [], |r| r.get(0))
        .map_err(|e| AssetDbError::Corrupt { path: path.to_owned(), why: format!("no content version: {e}") })
        .ok();
    match content.as_deref().map(str::parse::<u32>) {
        Some(Ok(v)) if v == CONTENT_VERSION => Ok(()),
        Some(Ok(v)) => Err(AssetDbError::Outdated {
            path: path.to_owned(),
            what: format!("content version {v}, this build generates {CONTENT_VERSION}"),
        }),
        _ => Err(AssetDbError::Corrupt { path: path.to_owned(), why: "the content version is missing".into() }),
    }
}

/// A typed reader of rows that turns every surprise into [`AssetDbError::Corrupt`].
struct Reader<'a> {
    conn: &'a Connection,
    path: &'a Path,
}

impl Reader<'_> {
    fn corrupt(&self, why: impl Into<String>) -> AssetDbError {
        AssetDbError::Corrupt { path: self.path.to_owned(), why: why.into() }
    }

    /// All rows of `sql`, each mapped by `f`; any SQLite or type error is damage.
    fn rows<T>(
        &self,
        sql: &str,
        f: impl Fn(&rusqlite::Row<'_>) -> rusqlite::Result<T>,
    ) -> Result<Vec<T>, AssetDbError> {
        let bad = |e: rusqlite::Error| self.corrupt(format!("{e} (in `{sql}`)"));
        let mut stmt = self.conn.prepare(sql).map_err(bad)?;
        let rows = stmt.query_map([], |r| f(r)).map_err(bad)?.collect::<Result<Vec<T>, _>>().map_err(bad)?;
        Ok(rows)
    }

    fn decode<T: serde::de::DeserializeOwned>(&self, what: &str, data: &[u8]) -> Result<T, AssetDbError> {
        let (value, rest) =
            postcard::take_from_bytes::<T>(data).map_err(|e| self.corrupt(format!("{what} does not decode: {e}")))?;
        if !rest.is_empty() {
            return Err(self.corrupt(format!("{what}: {} bytes left over", rest.len())));
        }
        Ok(value)
    }

    fn index(&self, what: &str, v: i64) -> Result<u32, AssetDbError> {
        u32::try_from(v).map_err(|_| self.corrupt(format!("{what} {v} out of range")))
    }
}

fn f32_of(v: f64) -> f32 {
    v as f32
}

/// Reads and decodes the whole database; validates it first and checks the kit rules after.
fn read(path: &Path) -> Result<Assets, AssetDbError> {
    if let Err(source) = std::fs::metadata(path) {
        return Err(AssetDbError::Io { path: path.to_owned(), source });
    }
    let err = |e| sql_error(path, e);
    let conn = Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX)
        .map_err(err)?;
    validate(&conn, path)?;
    // One read transaction: a consistent snapshot even if another process renames over it.
    conn.execute_batch("BEGIN").map_err(err)?;
    let r = Reader { conn: &conn, path };
    let assets = read_all(&r)?;
    // After decoding, so that damage a decoder names is reported as what it is; the sums then
    // catch what still decodes.
    check_checksums(&conn, path)?;
    conn.execute_batch("COMMIT").map_err(err)?;
    Ok(assets)
}

struct KitRow {
    kit: MotionKit,
    rigid_kit: u32,
    impostor_kit: u32,
}

struct AnimRow {
    id: i64,
    kit: u32,
    template: u32,
    index: u32,
    name: String,
    data: Vec<u8>,
}

fn read_all(r: &Reader<'_>) -> Result<Assets, AssetDbError> {
    let meta = r.rows("SELECT key, value FROM meta ORDER BY key", |row| {
        Ok((row.get::<_, String>(0)?, row.get::<_, String>(1)?))
    })?;
    let layout_json = meta
        .iter()
        .find(|(k, _)| k == "impostor_layout")
        .map(|(_, v)| v)
        .ok_or_else(|| r.corrupt("no impostor layout"))?;
    let impostor_layout: ViewLayout =
        serde_json::from_str(layout_json).map_err(|e| r.corrupt(format!("impostor layout: {e}")))?;

    // Motion kits, by id.
    let kit_rows = r.rows(
        "SELECT id, name, duration, speed, action, subaction, left_arm, right_arm, skeletal, rigid, impostor, \
         rigid_kit_id, impostor_kit_id FROM motion_kits ORDER BY id",
        |row| {
            Ok((
                row.get::<_, i64>(0)?,
                row.get::<_, String>(1)?,
                row.get::<_, f64>(2)?,
                row.get::<_, f64>(3)?,
                [row.get::<_, i64>(4)?, row.get(5)?, row.get(6)?, row.get(7)?],
                [row.get::<_, i64>(8)?, row.get(9)?, row.get(10)?, row.get(11)?, row.get(12)?],
            ))
        },
    )?;
    let mut kits = Vec::with_capacity(kit_rows.len());
    for (id, name, duration, speed, ty, links) in kit_rows {
        let bad_type = || r.corrupt(format!("kit {id}: unknown type ids {ty:?}"));
        let kit = MotionKit {
            id: r.index("kit id", id)?,
            name,
            duration: f32_of(duration),
            speed: f32_of(speed),
            action: Action::from_id(ty[0]).ok_or_else(bad_type)?,
            subaction: SubAction::from_id(ty[1]).ok_or_else(bad_type)?,
            left: ArmAction::from_id(ty[2]).ok_or_else(bad_type)?,
            right: ArmAction::from_id(ty[3]).ok_or_else(bad_type)?,
            skeletal: r.index("skeletal link", links[0])?,
            rigid: r.index("rigid link", links[1])?,
            impostor: r.index("impostor link", links[2])?,
        };
        kits.push(KitRow {
            kit,
            rigid_kit: r.index("rigid kit", links[3])?,
            impostor_kit: r.index("impostor kit", links[4])?,
        });
    }

    // Templates.
    let template_rows = r.rows(
        "SELECT id, kind, name, height, shoulder_half_width, hip_half_width, head_radius, girth, leg_fraction, \
         segmentation, appearances FROM templates ORDER BY id",
        |row| {
            Ok((
                row.get::<_, i64>(0)?,
                row.get::<_, String>(1)?,
                row.get::<_, String>(2)?,
                [row.get::<_, f64>(3)?, row.get(4)?, row.get(5)?, row.get(6)?, row.get(7)?, row.get(8)?],
                row.get::<_, Vec<u8>>(9)?,
                row.get::<_, Vec<u8>>(10)?,
            ))
        },
    )?;
    let joint_rows = r.rows(
        "SELECT template_id, joint, name, parent, tx, ty, tz, rx, ry, rz, rw FROM template_joints \
         ORDER BY template_id, joint",
        |row| {
            Ok((
                row.get::<_, i64>(0)?,
                row.get::<_, i64>(1)?,
                row.get::<_, String>(2)?,
                row.get::<_, Option<i64>>(3)?,
                [row.get::<_, f64>(4)?, row.get(5)?, row.get(6)?, row.get(7)?, row.get(8)?, row.get(9)?, row.get(10)?],
            ))
        },
    )?;
    let lod_rows = r.rows("SELECT template_id, lod, data FROM template_lods ORDER BY template_id, lod", |row| {
        Ok((row.get::<_, i64>(0)?, row.get::<_, i64>(1)?, row.get::<_, Vec<u8>>(2)?))
    })?;
    let mount_rows = r.rows(
        "SELECT template_id, accessory_id, joint, m00, m10, m20, m30, m01, m11, m21, m31, m02, m12, m22, m32, \
         m03, m13, m23, m33 FROM template_accessories ORDER BY template_id, rowid",
        |row| {
            let mut m = [0.0_f32; 16];
            for (k, v) in m.iter_mut().enumerate() {
                *v = f32_of(row.get::<_, f64>(3 + k)?);
            }
            Ok((row.get::<_, i64>(0)?, row.get::<_, i64>(1)?, row.get::<_, i64>(2)?, m))
        },
    )?;
    let accessories = r.rows("SELECT id, name, kind, data FROM accessories ORDER BY id", |row| {
        Ok((row.get::<_, i64>(0)?, row.get::<_, String>(1)?, row.get::<_, String>(2)?, row.get::<_, Vec<u8>>(3)?))
    })?;
    let accessories = accessories
        .into_iter()
        .enumerate()
        .map(|(i, (id, name, kind, data))| {
            let a: Accessory = r.decode(&format!("accessory {id}"), &data)?;
            if id != i as i64 || a.name != name || kind != name {
                return Err(r.corrupt(format!("accessory row {id} (`{name}`, `{kind}`) disagrees with its blob")));
            }
            Ok(a)
        })
        .collect::<Result<Vec<_>, AssetDbError>>()?;

    let mut templates = Vec::with_capacity(template_rows.len());
    for (i, (id, kind, name, p, segmentation, appearances)) in template_rows.into_iter().enumerate() {
        if id != i as i64 {
            return Err(r.corrupt(format!("template ids are not 0, 1, 2, … (found {id} at {i})")));
        }
        let kind = HumanKind::ALL
            .into_iter()
            .find(|k| k.name() == kind)
            .ok_or_else(|| r.corrupt(format!("template {id}: unknown kind `{kind}`")))?;
        let joints = joint_rows
            .iter()
            .filter(|j| j.0 == id)
            .enumerate()
            .map(|(k, (_, joint, name, parent, v))| {
                if *joint != k as i64 {
                    return Err(r.corrupt(format!("template {id}: joint {joint} out of order")));
                }
                let parent = match parent {
                    None => None,
                    Some(p) if (0..k as i64).contains(p) => Some(*p as u16),
                    Some(p) => return Err(r.corrupt(format!("template {id}: joint {k} has parent {p}"))),
                };
                let v = v.map(f32_of);
                Ok(Joint {
                    name: name.clone(),
                    parent,
                    bind: Transform {
                        translation: Vec3::new(v[0], v[1], v[2]),
                        rotation: Quat::from_xyzw(v[3], v[4], v[5], v[6]),
                    },
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let lods = lod_rows
            .iter()
            .filter(|l| l.0 == id)
            .enumerate()
            .map(|(k, (_, lod, data))| {
                if *lod != k as i64 {
                    return Err(r.corrupt(format!("template {id}: LOD {lod} out of order")));
                }
                r.decode::<BodyMesh>(&format!("template {id} LOD {lod}"), data)
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mounts = mount_rows
            .iter()
            .filter(|m| m.0 == id)
            .map(|(_, a, joint, m)| {
                Ok(MountRecord {
                    accessory_id: r.index("accessory id", *a)?,
                    joint: u16::try_from(*joint).map_err(|_| r.corrupt(format!("mount joint {joint}")))?,
                    offset: Mat4::from_cols_array(m),
                })
            })
            .collect::<Result<Vec<_>, AssetDbError>>()?;
        let template = HumanTemplate {
            kind,
            name,
            proportions: Proportions {
                height: f32_of(p[0]),
                shoulder_half_width: f32_of(p[1]),
                hip_half_width: f32_of(p[2]),
                head_radius: f32_of(p[3]),
                girth: f32_of(p[4]),
                leg_fraction: f32_of(p[5]),
            },
            skeleton: Skeleton { joints },
            lods,
            segmentation: r.decode::<SegmentationMap>(&format!("template {id} segmentation"), &segmentation)?,
            appearances: r.decode(&format!("template {id} appearances"), &appearances)?,
            accessories: Vec::new(),
        };
        let template = with_mounts(r, template, &mounts, &accessories)?;
        templates.push(TemplateAssets { template, skeletal: Vec::new(), rigid: Vec::new(), impostor: Vec::new() });
    }

    // Animations.
    let mut rows: [Vec<AnimRow>; 3] = Default::default();
    for (kind, table) in ANIMATION_TABLES.iter().enumerate() {
        let raw = r.rows(
            &format!("SELECT id, motion_kit_id, template_id, list_index, name, data FROM {table} ORDER BY template_id, list_index"),
            |row| {
                Ok((
                    row.get::<_, i64>(0)?,
                    row.get::<_, i64>(1)?,
                    row.get::<_, i64>(2)?,
                    row.get::<_, i64>(3)?,
                    row.get::<_, String>(4)?,
                    row.get::<_, Vec<u8>>(5)?,
                ))
            },
        )?;
        for (id, kit, template, index, name, data) in raw {
            rows[kind].push(AnimRow {
                id,
                kit: r.index("motion kit id", kit)?,
                template: r.index("template id", template)?,
                index: r.index("list index", index)?,
                name,
                data,
            });
        }
    }
    let kit_list: Vec<MotionKit> = kits.iter().map(|k| k.kit.clone()).collect();
    let catalogue = catalogue_from_rows(r, &kit_list, &rows)?;
    for (kind, list) in rows.iter().enumerate() {
        for a in list {
            let t = templates
                .get_mut(a.template as usize)
                .ok_or_else(|| r.corrupt(format!("animation {} of unknown template {}", a.id, a.template)))?;
            let what = format!("{} `{}` of template {}", ANIMATION_TABLES[kind], a.name, a.template);
            let len = [t.skeletal.len(), t.rigid.len(), t.impostor.len()][kind];
            if a.index as usize != len {
                return Err(r.corrupt(format!("{what}: list index {} where {len} was expected", a.index)));
            }
            match kind {
                0 => {
                    let clip: Clip = r.decode(&what, &a.data)?;
                    check_name(r, &what, &clip.name, &a.name)?;
                    t.skeletal.push(clip);
                }
                1 => {
                    let anim: RigidAnimation = r.decode(&what, &a.data)?;
                    check_name(r, &what, &anim.clip_name, &a.name)?;
                    t.rigid.push(anim);
                }
                _ => {
                    let anim: ImpostorAnimation = r.decode(&what, &a.data)?;
                    check_name(r, &what, &anim.clip_name, &a.name)?;
                    t.impostor.push(anim);
                }
            }
        }
    }

    // The book's rules, on what was read: kits link the nearest animations, every template has
    // them all in the same order, and the stored kit ids of the rigid/impostor links agree.
    let table = MotionKitTable::from_kits(kit_list).map_err(|e| r.corrupt(e.to_string()))?;
    table.validate(&catalogue).map_err(|e| r.corrupt(e.to_string()))?;
    for k in &kits {
        let want = (
            source_kit_id(&table, &catalogue.rigid, k.kit.rigid),
            source_kit_id(&table, &catalogue.impostor, k.kit.impostor),
        );
        if want != (Some(k.rigid_kit), Some(k.impostor_kit)) {
            return Err(r.corrupt(format!("kit `{}`: rigid/impostor kit ids disagree with its links", k.kit.name)));
        }
    }
    let names: Vec<TemplateAnimations> = templates.iter().map(template_names).collect();
    table.validate_templates(&catalogue, &names).map_err(|e| r.corrupt(e.to_string()))?;
    Ok(Assets { kits: table, catalogue, templates, accessories, impostor_layout })
}

fn check_name(r: &Reader<'_>, what: &str, blob_name: &str, row_name: &str) -> Result<(), AssetDbError> {
    if blob_name == row_name { Ok(()) } else { Err(r.corrupt(format!("{what}: the blob holds `{blob_name}`"))) }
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

/// The catalogue the rows describe: skeletal specs from the kits, rigid and impostor specs
/// from the first template's rows (their type and speed are those of their source kit).
fn catalogue_from_rows(
    r: &Reader<'_>,
    kits: &[MotionKit],
    rows: &[Vec<AnimRow>; 3],
) -> Result<Catalogue, AssetDbError> {
    let spec_of =
        |k: &MotionKit| AnimSpec { name: k.name.clone(), category: k.category(), speed: k.speed, duration: k.duration };
    let mut c = Catalogue { skeletal: kits.iter().map(spec_of).collect(), ..Catalogue::default() };
    for (kind, list) in [(1, &mut c.rigid), (2, &mut c.impostor)] {
        for a in rows[kind].iter().filter(|a| a.template == 0) {
            let k = kits
                .get(a.kit as usize)
                .ok_or_else(|| r.corrupt(format!("{} `{}`: unknown kit {}", ANIMATION_TABLES[kind], a.name, a.kit)))?;
            list.push(AnimSpec { name: a.name.clone(), ..spec_of(k) });
        }
    }
    Ok(c)
}

/// Restores a template's accessory mounts from the rows.
fn with_mounts(
    r: &Reader<'_>,
    mut template: HumanTemplate,
    mounts: &[MountRecord],
    accessories: &[Accessory],
) -> Result<HumanTemplate, AssetDbError> {
    for m in mounts {
        let a = accessories.get(m.accessory_id as usize).ok_or_else(|| {
            r.corrupt(format!("template `{}` mounts unknown accessory {}", template.name, m.accessory_id))
        })?;
        if usize::from(m.joint) >= template.skeleton.len() {
            return Err(r.corrupt(format!("template `{}`: accessory on joint {}", template.name, m.joint)));
        }
        template.accessories.push(AccessoryMount { accessory: a.name.clone(), joint: m.joint, offset: m.offset });
    }
    Ok(template)
}

/// The skeletal clip of `spec` for one template, named as the catalogue names it. Arm
/// actions are layered over the base clip: a pocket is [`locomotion::pocket`], a phone in the
/// right hand is held at the ear (a call), in the left hand in front of the chest (reading).
#[must_use]
pub fn skeletal_clip(template: &HumanTemplate, spec: &AnimSpec) -> Clip {
    let (s, p) = (&template.skeleton, &template.proportions);
    let c = spec.category;
    let mut clip = match (c.action, c.subaction) {
        (Action::Walk, _) => locomotion::walk(s, p, spec.speed),
        (Action::Run, _) => locomotion::run(s, p, spec.speed),
        (Action::Sit, _) => locomotion::sit(s, p),
        (Action::Stand, SubAction::Talk) => locomotion::talk(s, p),
        (Action::Stand, _) => locomotion::idle(s, p),
    };
    for (side, arm) in [(Side::Left, c.left), (Side::Right, c.right)] {
        let layer = match arm {
            ArmAction::None => continue,
            ArmAction::Pocket => locomotion::pocket(s, side),
            ArmAction::Phone if side == Side::Right => locomotion::phone(s, side, PhoneHold::Ear),
            ArmAction::Phone => locomotion::phone(s, side, PhoneHold::Chest),
        };
        clip = layer_clip(&clip, &layer, &locomotion::arm_mask(s, side), &spec.name);
    }
    clip.name.clone_from(&spec.name);
    clip
}

/// `clip` resampled at about `frequency` keyframes per second over the same span (the times
/// of the new keyframes are evenly spread; a looping clip keeps its closing keyframe).
#[must_use]
pub fn resample(clip: &Clip, frequency: f32) -> Clip {
    let span = clip.span();
    if !(span > 0.0 && frequency.is_finite() && frequency > 0.0) {
        return clip.clone();
    }
    let intervals = ((span * frequency).round() as usize).max(1);
    let mut keyframes = Vec::with_capacity(intervals + 1);
    for k in 0..=intervals {
        let mut kf = Keyframe::default();
        // The last keyframe at exactly the span (a looping clip's closing posture, not a wrap).
        let t = if k == intervals { span } else { k as f32 * span / intervals as f32 };
        if k == intervals && clip.looping {
            kf.clone_from(&keyframes[0]);
        } else {
            sample(clip, t, &mut kf);
        }
        keyframes.push(kf);
    }
    Clip { keyframes, frequency: intervals as f32 / span, duration: span, ..clip.clone() }
}

/// The rigid animation of a skeletal clip for one template: resampled at
/// [`RIGID_FREQUENCY`], each keyframe pre-deformed on the [`rigid_lod`] mesh.
#[must_use]
pub fn rigid_animation(template: &HumanTemplate, clip: &Clip) -> RigidAnimation {
    let lod = &template.lods[rigid_lod(template)];
    let mesh =
        SkinnedMesh { positions: &lod.positions, normals: &lod.normals, joints: &lod.joints, weights: &lod.weights };
    rigid_keyframes(&template.skeleton, &resample(clip, RIGID_FREQUENCY), mesh, Detail::Body)
}

/// The impostor animation of a skeletal clip: about [`IMPOSTOR_FREQUENCY`] of its distinct
/// keyframes (a looping clip's closing keyframe repeats its first).
#[must_use]
pub fn impostor_animation(clip: &Clip, layout: &ViewLayout) -> ImpostorAnimation {
    let distinct = if clip.looping { clip.keyframes.len().saturating_sub(1) } else { clip.keyframes.len() };
    ImpostorAnimation::from_clip(&clip.name, distinct as u32, clip.span(), IMPOSTOR_FREQUENCY, layout.clone())
}

/// Generates the default assets: the three templates, the default catalogue's clips, their
/// rigid and impostor bakes, the kits and the accessories. Deterministic.
///
/// # Panics
/// If the generated kits break the book's rules (a generator bug; tests catch it).
#[must_use]
pub fn build_default_assets() -> Assets {
    build_assets(&HumanKind::ALL, &Catalogue::default_set(|_, _| 1.0))
}

/// Generates the assets of `kinds` for `catalogue` (its durations are replaced by the first
/// template's clip spans: a kit's duration is that of the reference template; each template's
/// own clips may be shorter or longer, their gait scaled to its legs).
///
/// # Panics
/// As [`build_default_assets`].
#[must_use]
pub fn build_assets(kinds: &[HumanKind], catalogue: &Catalogue) -> Assets {
    build_assets_from(kinds.par_iter().map(|&k| build_template(k)).collect(), catalogue)
}

/// [`build_assets`] for already built templates.
///
/// # Panics
/// As [`build_default_assets`].
#[must_use]
pub fn build_assets_from(templates: Vec<HumanTemplate>, catalogue: &Catalogue) -> Assets {
    let layout = ViewLayout::default();
    let clips: Vec<Vec<Clip>> =
        templates.iter().map(|t| catalogue.skeletal.par_iter().map(|s| skeletal_clip(t, s)).collect()).collect();
    let mut catalogue = catalogue.clone();
    let span_of =
        |name: &str| clips.first().and_then(|c| c.iter().find(|c| c.name == name)).map_or(1.0, |c| c.span().max(1e-3));
    for list in [&mut catalogue.skeletal, &mut catalogue.rigid, &mut catalogue.impostor] {
        for spec in list.iter_mut() {
            spec.duration = span_of(&spec.name);
        }
    }
    let kits = MotionKitTable::build(&catalogue).expect("the default catalogue follows the motion-kit rules");
    let templates = templates
        .into_iter()
        .zip(clips)
        .map(|(template, skeletal)| {
            let source = |spec: &AnimSpec| {
                let kit = kits.source_kit(spec).expect("validated: every animation has its source kit");
                &skeletal[kit.skeletal as usize]
            };
            let rigid = catalogue.rigid.par_iter().map(|s| rigid_animation(&template, source(s))).collect();
            let impostor = catalogue.impostor.iter().map(|s| impostor_animation(source(s), &layout)).collect();
            TemplateAssets { template, skeletal, rigid, impostor }
        })
        .collect();
    Assets { kits, catalogue, templates, accessories: accessory::library(), impostor_layout: layout }
}

/// Storage of one second of animation of one representation (the book's Table 7.1).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RepresentationStorage {
    /// `deformable (skeletal)`, `rigid` or `impostor`.
    pub representation: String,
    /// Animations over all templates.
    pub animations: usize,
    /// Seconds of animation they hold.
    pub seconds: f64,
    /// Keyframes per second.
    pub frequency_hz: f64,
    /// MB (10⁶ bytes) per second of animation in the database (postcard blobs, measured).
    pub db_mb_per_s: f64,
    /// MB per second of animation where it is used at run time (see `location`).
    pub memory_mb_per_s: f64,
    pub location: String,
}

/// Triangles and vertices of one LOD of one template.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LodSize {
    pub template: String,
    pub lod: usize,
    pub triangles: usize,
    pub vertices: usize,
}

/// What the asset database holds and costs.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct AssetsReport {
    pub representations: Vec<RepresentationStorage>,
    pub lods: Vec<LodSize>,
    pub templates: usize,
    pub motion_kits: usize,
    /// Per template: skeletal, rigid and impostor animations.
    pub animations_per_template: [usize; 3],
    pub accessories: usize,
    pub rigid_lod: usize,
    pub impostor_views: u32,
    pub impostor_atlas: (u32, u32),
    pub db_bytes: u64,
    /// Seconds to read and decode the whole file (None when it was just built).
    pub load_seconds: Option<f64>,
    pub build_seconds: Option<f64>,
    pub origin: Origin,
}

fn per_second(bytes: u64, seconds: f64) -> f64 {
    if seconds > 0.0 { bytes as f64 / seconds / 1e6 } else { 0.0 }
}

fn ratio(a: f64, b: f64) -> f64 {
    if b > 0.0 { a / b } else { 0.0 }
}

/// The report of `db`: Table 7.1 measured on our data, LOD sizes, file size, load time.
#[must_use]
pub fn assets_report(db: &AssetDb) -> AssetsReport {
    let a = &db.assets;
    let (mut sk, mut ri, mut im) = ([0_u64; 2], [0_u64; 2], [0_u64; 2]);
    let (mut sk_t, mut ri_t, mut im_t) = (0.0_f64, 0.0_f64, 0.0_f64);
    let (mut sk_k, mut ri_k, mut im_k) = (0_u64, 0_u64, 0_u64);
    let mut counts = (0, 0, 0);
    for t in &a.templates {
        for c in &t.skeletal {
            sk[0] += postcard::to_stdvec(c).map_or(0, |b| b.len() as u64);
            // At run time a keyframe is two vec4 per joint (quaternion, translation).
            sk[1] += (c.keyframes.len() * c.keyframes.first().map_or(0, |k| k.rotations.len()) * 32) as u64;
            sk_t += f64::from(c.span());
            sk_k += c.keyframes.len().saturating_sub(1) as u64;
        }
        for r in &t.rigid {
            ri[0] += postcard::to_stdvec(r).map_or(0, |b| b.len() as u64);
            // Pre-deformed vertex buffers: position and normal, 3 × f32 each.
            ri[1] += r.frames.iter().map(|(p, n)| ((p.len() + n.len()) * 12) as u64).sum::<u64>();
            let intervals = r.frames.len().saturating_sub(1);
            ri_t += ratio(intervals as f64, f64::from(r.frequency));
            ri_k += intervals as u64;
        }
        for i in &t.impostor {
            im[0] += postcard::to_stdvec(i).map_or(0, |b| b.len() as u64);
            im[1] += i.atlas_bytes();
            im_t += ratio(i.keyframes.len() as f64, f64::from(i.frequency));
            im_k += i.keyframes.len() as u64;
        }
        counts.0 += t.skeletal.len();
        counts.1 += t.rigid.len();
        counts.2 += t.impostor.len();
    }
    let row = |name: &str, n: usize, bytes: [u64; 2], secs: f64, keys: u64, location: &str| RepresentationStorage {
        representation: name.into(),
        animations: n,
        seconds: secs,
        frequency_hz: ratio(keys as f64, secs),
        db_mb_per_s: per_second(bytes[0], secs),
        memory_mb_per_s: per_second(bytes[1], secs),
        location: location.into(),
    };
    let joints = a.templates.first().map_or(0, |t| t.template.skeleton.len());
    let (aw, ah) = a.impostor_layout.atlas_size();
    let representations = vec![
        row(
            "deformable (skeletal)",
            counts.0,
            sk,
            sk_t,
            sk_k,
            &format!("CPU → GPU storage buffer: {joints} joints × 2 vec4 per keyframe"),
        ),
        row(
            "rigid",
            counts.1,
            ri,
            ri_t,
            ri_k,
            &format!(
                "GPU: pre-deformed vertex buffers (LOD {}, position + normal)",
                a.templates.first().map_or(0, |t| rigid_lod(&t.template))
            ),
        ),
        row(
            "impostor",
            counts.2,
            im,
            im_t,
            im_k,
            &format!(
                "GPU textures: normal RGB8 + UV RG8 atlases, {aw}×{ah} each per keyframe ({} views); the database holds only keyframe indices",
                a.impostor_layout.views()
            ),
        ),
    ];
    let lods = a
        .templates
        .iter()
        .flat_map(|t| {
            t.template.lods.iter().enumerate().map(|(lod, m)| LodSize {
                template: t.template.name.clone(),
                lod,
                triangles: m.triangle_count(),
                vertices: m.positions.len(),
            })
        })
        .collect();
    let first = a.templates.first();
    AssetsReport {
        representations,
        lods,
        templates: a.templates.len(),
        motion_kits: a.kits.kits().len(),
        animations_per_template: first.map_or([0; 3], |t| [t.skeletal.len(), t.rigid.len(), t.impostor.len()]),
        accessories: a.accessories.len(),
        rigid_lod: first.map_or(0, |t| rigid_lod(&t.template)),
        impostor_views: a.impostor_layout.views(),
        impostor_atlas: (aw, ah),
        db_bytes: std::fs::metadata(&db.path).map_or(0, |m| m.len()),
        load_seconds: (db.origin == Origin::Opened).then_some(db.load_seconds),
        build_seconds: (db.origin != Origin::Opened).then_some(db.build_seconds),
        origin: db.origin.clone(),
    }
}

/// The report as Markdown.
#[must_use]
pub fn assets_markdown(r: &AssetsReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "## Animation storage (book Table 7.1, measured)\n");
    let _ = writeln!(
        s,
        "| representation | animations | seconds | frequency [Hz] | database [MB/s] | memory [MB/s] | memory location |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---|");
    for x in &r.representations {
        let _ = writeln!(
            s,
            "| {} | {} | {:.1} | {:.1} | {:.4} | {:.4} | {} |",
            x.representation, x.animations, x.seconds, x.frequency_hz, x.db_mb_per_s, x.memory_mb_per_s, x.location
        );
    }
    let _ = writeln!(
        s,
        "\nBook: deformable ~0.03 MB/s at 25 Hz (CPU), rigid ~0.3 MB/s at 20 Hz (GPU), impostor ~15 MB/s at 10 Hz (GPU).\n"
    );
    let _ = writeln!(s, "## Meshes\n\n| template | LOD | triangles | vertices |\n|---|---:|---:|---:|");
    for l in &r.lods {
        let _ = writeln!(s, "| {} | {} | {} | {} |", l.template, l.lod, l.triangles, l.vertices);
    }
    let _ = writeln!(s, "\n## Database\n");
    let _ = writeln!(
        s,
        "{} templates, {} motion kits, per template {} skeletal / {} rigid / {} impostor animations, {} accessories; rigid LOD {}, impostor {} views in {}×{} atlases.\n",
        r.templates,
        r.motion_kits,
        r.animations_per_template[0],
        r.animations_per_template[1],
        r.animations_per_template[2],
        r.accessories,
        r.rigid_lod,
        r.impostor_views,
        r.impostor_atlas.0,
        r.impostor_atlas.1
    );
    let _ = writeln!(s, "File: {:.2} MB ({:?}).", r.db_bytes as f64 / 1e6, r.origin);
    if let Some(t) = r.load_seconds {
        let _ = writeln!(s, "Load (read + decode + validate): {:.3} s.", t);
    }
    if let Some(t) = r.build_seconds {
        let _ = writeln!(s, "Build (generate + write): {:.2} s.", t);
    }
    s
}

#[cfg(test)]
mod tests {
    use std::sync::OnceLock;

    use super::*;
    use crate::crowd::assets::body::test_templates;

    /// A small catalogue that keeps the rules: slow walks, three runs, two still clips.
    fn small_catalogue() -> Catalogue {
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

    fn small_assets() -> &'static Assets {
        static A: OnceLock<Assets> = OnceLock::new();
        A.get_or_init(|| build_assets_from(test_templates().to_vec(), &small_catalogue()))
    }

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

    #[test]
    fn generated_animations_follow_the_rules() {
        let a = small_assets();
        let names: Vec<TemplateAnimations> = a.templates.iter().map(template_names).collect();
        a.kits.validate(&a.catalogue).unwrap();
        a.kits.validate_templates(&a.catalogue, &names).unwrap();
        for t in &a.templates {
            let lod = &t.template.lods[rigid_lod(&t.template)];
            for (r, spec) in t.rigid.iter().zip(&a.catalogue.rigid) {
                assert_eq!(r.clip_name, spec.name);
                assert!((r.frequency - RIGID_FREQUENCY).abs() < 2.0, "{}", r.frequency);
                assert!(r.frames.iter().all(|(p, n)| p.len() == lod.positions.len() && n.len() == p.len()));
            }
            for (i, spec) in t.impostor.iter().zip(&a.catalogue.impostor) {
                assert_eq!(i.clip_name, spec.name);
                let clip = t.skeletal.iter().find(|c| c.name == i.clip_name).unwrap();
                assert!(i.keyframes.iter().all(|&k| (k as usize) < clip.keyframes.len()));
                assert!(i.keyframes.len() < clip.keyframes.len());
            }
        }
        // The phone walk has the phone at the right ear: the right hand is higher than the left.
        let t = &a.templates[0];
        let clip = t.skeletal.iter().find(|c| c.name == "walk_1.3ms_none_phone").unwrap();
        let s = &t.template.skeleton;
        let mut cache = crate::crowd::assets::animation::AnimationCache::new(s);
        let mut out = crate::crowd::assets::animation::PoseOutput::default();
        crate::crowd::assets::animation::evaluate(s, clip, 0.3, Detail::Body, &mut cache, &mut out);
        let hand = |n: &str| out.world[usize::from(s.find(n).unwrap())].translation.y;
        assert!(hand("hand_r") > hand("hand_l") + 0.3, "{} {}", hand("hand_r"), hand("hand_l"));
    }

    #[test]
    fn default_catalogue_exists_for_every_template() {
        // Rule 1 on the full default catalogue: every template generates every kit's skeletal
        // clip (rigid and impostor bakes come from these), in the same order.
        let c = Catalogue::default_set(|_, _| 1.0);
        let kits = MotionKitTable::build(&c).unwrap();
        for t in test_templates() {
            let clips: Vec<Clip> = c.skeletal.par_iter().map(|s| skeletal_clip(t, s)).collect();
            for (clip, spec) in clips.iter().zip(&c.skeletal) {
                assert_eq!(clip.name, spec.name);
                assert!(clip.keyframes.len() >= 2 && clip.span() > 0.0, "{}: {}", t.name, spec.name);
                assert!(clip.keyframes.iter().all(|k| k.rotations.len() == t.skeleton.len()));
                assert!((clip.speed - spec.speed).abs() < 1e-6, "{}: {} vs {}", spec.name, clip.speed, spec.speed);
            }
            for list in [&c.rigid, &c.impostor] {
                for a in list.iter() {
                    let kit = kits.source_kit(a).unwrap();
                    assert_eq!(clips[kit.skeletal as usize].name, a.name);
                }
            }
        }
    }

    /// The whole default database: built, reopened, measured. Run in release:
    /// `cargo test --release --no-default-features --lib crowd::assets::db -- --ignored --nocapture`.
    #[test]
    #[ignore = "builds the full default database; run in release to measure"]
    fn default_database_report() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("assets.db");
        let built = AssetDb::open_or_build(&path).unwrap();
        println!("{}", assets_markdown(&assets_report(&built)));
        let db = AssetDb::open(&path).unwrap();
        let report = assets_report(&db);
        println!("{}", assets_markdown(&report));
        println!("{}", serde_json::to_string_pretty(&report).unwrap());
        assert_eq!(db.assets, built.assets);
        assert!(report.load_seconds.unwrap() < 1.0, "{:?}", report.load_seconds);
    }

    #[test]
    fn report_measures_the_small_database() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("assets.db");
        write(&path);
        let db = AssetDb::open(&path).unwrap();
        let r = assets_report(&db);
        let [sk, ri, im] = [&r.representations[0], &r.representations[1], &r.representations[2]];
        // Each step down the hierarchy costs more memory per second (book 7.2).
        assert!(sk.memory_mb_per_s < ri.memory_mb_per_s && ri.memory_mb_per_s < im.memory_mb_per_s, "{r:?}");
        assert!(sk.frequency_hz > ri.frequency_hz && ri.frequency_hz > im.frequency_hz, "{r:?}");
        assert!((im.frequency_hz - 10.0).abs() < 1.5, "{}", im.frequency_hz);
        assert!(r.representations.iter().all(|x| x.db_mb_per_s.is_finite() && x.db_mb_per_s > 0.0));
        assert_eq!(r.lods.len(), 3 * test_templates()[0].lods.len());
        assert!(r.db_bytes > 0 && r.load_seconds.is_some());
        let md = assets_markdown(&r);
        assert!(md.contains("| rigid |") && md.contains("Table 7.1"), "{md}");
    }
}
