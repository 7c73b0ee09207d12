//! Writing the asset database: one transaction into a staged file, renamed into place.

use std::path::Path;

use rusqlite::{Connection, params};
use serde::Serialize;

use super::contents::{Assets, TemplateAssets};
use super::error::{AssetDbError, sql_error};
use super::schema::{
    ANIMATION_TABLES, APPLICATION_ID, CONTENT_VERSION, MountRecord, SCHEMA, SCHEMA_VERSION, write_checksums,
};
use crate::crowd::assets::accessory::Accessory;
use crate::crowd::assets::body::HumanTemplate;
use crate::crowd::assets::motion_kit::{AnimSpec, MotionKitTable};
use crate::output::Staged;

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
    write_kits(&tx, path, assets)?;
    write_accessories(&tx, path, assets)?;
    let mut anim_ids = [0_i64; 3];
    for (tid, t) in assets.templates.iter().enumerate() {
        write_template(&tx, path, tid, &t.template, &assets.accessories)?;
        write_animations(&tx, path, tid, t, assets, &mut anim_ids)?;
    }
    write_checksums(&tx).map_err(err)?;
    tx.commit().map_err(err)?;
    conn.close().map_err(|(_, e)| err(e))?;
    Ok(())
}

/// The `motion_kits` rows, with the ids of the kits their rigid and impostor clips come from.
fn write_kits(tx: &rusqlite::Transaction<'_>, path: &Path, assets: &Assets) -> Result<(), AssetDbError> {
    let err = |e| sql_error(path, e);
    let invalid = |why: String| AssetDbError::Invalid { path: path.to_owned(), why };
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
    Ok(())
}

/// The `accessories` rows: an accessory's id is its index.
fn write_accessories(tx: &rusqlite::Transaction<'_>, path: &Path, assets: &Assets) -> Result<(), AssetDbError> {
    let err = |e| sql_error(path, e);
    for (id, a) in assets.accessories.iter().enumerate() {
        tx.execute(
            "INSERT INTO accessories (id, name, kind, data) VALUES (?1, ?2, ?3, ?4)",
            params![id as i64, a.name, a.name, blob(path, "accessory", a)?],
        )
        .map_err(err)?;
    }
    Ok(())
}

/// One template's rows: proportions and blobs, joints, LODs and accessory mounts.
fn write_template(
    tx: &rusqlite::Transaction<'_>,
    path: &Path,
    tid: usize,
    tpl: &HumanTemplate,
    accessories: &[Accessory],
) -> Result<(), AssetDbError> {
    let err = |e| sql_error(path, e);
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
        write_mounts(tx, path, tid, tpl, accessories)?;
    }
    Ok(())
}

/// One template's rows of the three animation tables; `anim_ids` are the next ids per table
/// (ids run on over the templates).
fn write_animations(
    tx: &rusqlite::Transaction<'_>,
    path: &Path,
    tid: usize,
    t: &TemplateAssets,
    assets: &Assets,
    anim_ids: &mut [i64; 3],
) -> Result<(), AssetDbError> {
    let err = |e| sql_error(path, e);
    let invalid = |why: String| AssetDbError::Invalid { path: path.to_owned(), why };
    let tpl = &t.template;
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
            let kit =
                assets.kits.source_kit(spec).ok_or_else(|| invalid(format!("`{}` has no source kit", spec.name)))?;
            ins.execute(params![anim_ids[kind], kit.id, tid as i64, i as i64, name, data]).map_err(err)?;
            anim_ids[kind] += 1;
        }
    }
    Ok(())
}

pub(super) fn source_kit_id(kits: &MotionKitTable, list: &[AnimSpec], index: u32) -> Option<u32> {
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
