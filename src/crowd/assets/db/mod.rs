//! The asset database (book 7.5): everything about the people that never changes at run time,
//! generated once, stored in one SQLite file and loaded whole at start-up.
//!
//! Layout (schema version [`SCHEMA_VERSION`], `PRAGMA application_id` = [`APPLICATION_ID`]):
//! * `meta(key, value)`: `content_version` ([`CONTENT_VERSION`], bumped whenever a generator's
//!   output changes) and `impostor_layout` (JSON of the [`ViewLayout`](crate::crowd::assets::impostor::ViewLayout));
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
//! Files, each importing only those before it: `error`, `schema` (versions, tables, row
//! checksums), `contents` (what the database holds, decoded), `write` and `read` (storing),
//! `build` (generating the assets: clips, rigid and impostor bakes, kits), `open`
//! ([`AssetDb`]: open, or build and write). Everything public is re-exported here; the
//! database's report (the book's Table 7.1 measured on it) is [`crate::report::assets_report`].

mod build;
mod contents;
pub(super) mod error;
mod open;
mod read;
mod schema;
mod write;

#[cfg(test)]
pub(crate) use self::build::small::small_assets;
pub use self::build::{
    RIGID_FREQUENCY, build_assets, build_assets_from, build_default_assets, build_default_assets_with,
    impostor_animation, resample, rigid_animation, rigid_lod, skeletal_clip,
};
pub use self::contents::{Assets, TemplateAssets, template_names};
pub use self::error::AssetDbError;
pub use self::open::{AssetDb, Origin};
pub use self::schema::{APPLICATION_ID, CONTENT_VERSION, SCHEMA_VERSION, row_checksum};
pub use self::write::write_atomic;
