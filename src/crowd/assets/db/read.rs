//! Reading the asset database: validated first, decoded whole in one read transaction, the
//! row checksums and the book's kit rules checked after.

use std::path::Path;

use glam::{Mat4, Quat, Vec3};
use rusqlite::Connection;

use super::contents::{Assets, TemplateAssets, template_names};
use super::error::{AssetDbError, sql_error};
use super::schema::{ANIMATION_TABLES, APPLICATION_ID, CONTENT_VERSION, MountRecord, SCHEMA_VERSION, check_checksums};
use super::write::source_kit_id;
use crate::crowd::assets::accessory::{Accessory, AccessoryMount};
use crate::crowd::assets::animation::Clip;
use crate::crowd::assets::body::{BodyMesh, HumanTemplate, SegmentationMap};
use crate::crowd::assets::impostor::{ImpostorAnimation, ViewLayout};
use crate::crowd::assets::motion_kit::{
    Action, AnimSpec, ArmAction, Catalogue, MotionKit, MotionKitTable, SubAction, TemplateAnimations,
};
use crate::crowd::assets::skeleton::{HumanKind, Joint, Proportions, Skeleton, Transform};
use crate::crowd::assets::skinning::RigidAnimation;
use crate::sqlite_file::{self, Header};

/// Checks the header and integrity before anything else is read.
fn validate(conn: &Connection, path: &Path) -> Result<(), AssetDbError> {
    let err = |e| sql_error(path, e);
    let Header { application_id: app, user_version: version } = sqlite_file::header(conn).map_err(err)?;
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
    if version != SCHEMA_VERSION {
        return Err(AssetDbError::Outdated {
            path: path.to_owned(),
            what: format!("schema version {version}, this build uses {SCHEMA_VERSION}"),
        });
    }
    if let Some(findings) = sqlite_file::quick_check(conn).map_err(err)? {
        return Err(AssetDbError::Corrupt { path: path.to_owned(), why: format!("SQLite quick_check: {findings}") });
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
pub(super) fn read(path: &Path) -> Result<Assets, AssetDbError> {
    if let Err(source) = std::fs::metadata(path) {
        return Err(AssetDbError::Io { path: path.to_owned(), source });
    }
    let err = |e| sql_error(path, e);
    let conn = sqlite_file::open_read_only(path).map_err(err)?;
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

/// The rows of the templates' child tables, for every template (each takes its own).
struct TemplateTables {
    joints: Vec<JointRow>,
    lods: Vec<LodRow>,
    mounts: Vec<MountRow>,
}

/// `templates`: id, kind, name, the six proportions, segmentation and appearance blobs.
type TemplateRow = (i64, String, String, [f64; 6], Vec<u8>, Vec<u8>);
/// `template_joints`: template, joint, name, parent, bind translation and rotation.
type JointRow = (i64, i64, String, Option<i64>, [f64; 7]);
/// `template_lods`: template, LOD, mesh blob.
type LodRow = (i64, i64, Vec<u8>);
/// `template_accessories`: template, accessory, joint, offset (column-major).
type MountRow = (i64, i64, i64, [f32; 16]);

/// Everything, in the order the tables are read and checked (the first damage found is the
/// one reported).
fn read_all(r: &Reader<'_>) -> Result<Assets, AssetDbError> {
    let impostor_layout = read_layout(r)?;
    let kits = read_kits(r)?;
    let (template_rows, tables) = read_template_rows(r)?;
    let accessories = read_accessories(r)?;
    let mut templates = Vec::with_capacity(template_rows.len());
    for (i, row) in template_rows.into_iter().enumerate() {
        let template = template_of(r, i, row, &tables, &accessories)?;
        templates.push(TemplateAssets { template, skeletal: Vec::new(), rigid: Vec::new(), impostor: Vec::new() });
    }
    let rows = read_animation_rows(r)?;
    let kit_list: Vec<MotionKit> = kits.iter().map(|k| k.kit.clone()).collect();
    let catalogue = catalogue_from_rows(r, &kit_list, &rows)?;
    attach_animations(r, &mut templates, &rows)?;
    let table = check_rules(r, kit_list, &kits, &catalogue, &templates)?;
    Ok(Assets { kits: table, catalogue, templates, accessories, impostor_layout })
}

/// The impostor layout from `meta`.
fn read_layout(r: &Reader<'_>) -> Result<ViewLayout, AssetDbError> {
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
    Ok(impostor_layout)
}

/// Motion kits, by id, with the stored kit ids of their rigid and impostor links.
fn read_kits(r: &Reader<'_>) -> Result<Vec<KitRow>, AssetDbError> {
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
    Ok(kits)
}

/// The `templates` rows and their child tables' rows.
fn read_template_rows(r: &Reader<'_>) -> Result<(Vec<TemplateRow>, TemplateTables), AssetDbError> {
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
    Ok((template_rows, TemplateTables { joints: joint_rows, lods: lod_rows, mounts: mount_rows }))
}

/// The accessory meshes, each checked against its row.
fn read_accessories(r: &Reader<'_>) -> Result<Vec<Accessory>, AssetDbError> {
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
    Ok(accessories)
}

/// The `i`-th template from its row and its child rows.
fn template_of(
    r: &Reader<'_>,
    i: usize,
    row: TemplateRow,
    tables: &TemplateTables,
    accessories: &[Accessory],
) -> Result<HumanTemplate, AssetDbError> {
    let (id, kind, name, p, segmentation, appearances) = row;
    if id != i as i64 {
        return Err(r.corrupt(format!("template ids are not 0, 1, 2, … (found {id} at {i})")));
    }
    let kind = HumanKind::ALL
        .into_iter()
        .find(|k| k.name() == kind)
        .ok_or_else(|| r.corrupt(format!("template {id}: unknown kind `{kind}`")))?;
    let joints = tables
        .joints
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
    let lods = tables
        .lods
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
    let mounts = tables
        .mounts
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
    with_mounts(r, template, &mounts, accessories)
}

/// The rows of the three animation tables, by table.
fn read_animation_rows(r: &Reader<'_>) -> Result<[Vec<AnimRow>; 3], AssetDbError> {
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
    Ok(rows)
}

/// Decodes the animations into their templates' lists, checking order and names.
fn attach_animations(
    r: &Reader<'_>,
    templates: &mut [TemplateAssets],
    rows: &[Vec<AnimRow>; 3],
) -> Result<(), AssetDbError> {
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
    Ok(())
}

/// The book's rules, on what was read: kits link the nearest animations, every template has
/// them all in the same order, and the stored kit ids of the rigid/impostor links agree.
fn check_rules(
    r: &Reader<'_>,
    kit_list: Vec<MotionKit>,
    kits: &[KitRow],
    catalogue: &Catalogue,
    templates: &[TemplateAssets],
) -> Result<MotionKitTable, AssetDbError> {
    let table = MotionKitTable::from_kits(kit_list).map_err(|e| r.corrupt(e.to_string()))?;
    table.validate(catalogue).map_err(|e| r.corrupt(e.to_string()))?;
    for k in kits {
        let want = (
            source_kit_id(&table, &catalogue.rigid, k.kit.rigid),
            source_kit_id(&table, &catalogue.impostor, k.kit.impostor),
        );
        if want != (Some(k.rigid_kit), Some(k.impostor_kit)) {
            return Err(r.corrupt(format!("kit `{}`: rigid/impostor kit ids disagree with its links", k.kit.name)));
        }
    }
    let names: Vec<TemplateAnimations> = templates.iter().map(template_names).collect();
    table.validate_templates(catalogue, &names).map_err(|e| r.corrupt(e.to_string()))?;
    Ok(table)
}

fn check_name(r: &Reader<'_>, what: &str, blob_name: &str, row_name: &str) -> Result<(), AssetDbError> {
    if blob_name == row_name { Ok(()) } else { Err(r.corrupt(format!("{what}: the blob holds `{blob_name}`"))) }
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
