//! The characters imported into an asset database, kept beside it (`out/assets.humans/`:
//! `NAME.glb` and `NAME.ron`) so that every rebuild of the database imports them again.

use std::path::Path;

use super::body::HumanTemplate;
use super::db::error::AssetDbError;
use super::gltf_import::{ImportError, RigMapping, import_human_glb};
use super::skeleton::HumanKind;

/// How a character was imported into an asset database: kept beside its GLB in
/// [`imports_folder`] (`NAME.ron` and `NAME.glb`), so that every rebuild of the database
/// imports it again.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ImportRecord {
    /// The template's name (what scene files name).
    pub name: String,
    /// The kind whose reference rig places the joints the file lacks.
    pub kind: HumanKind,
    /// The joint mapping used.
    pub rig: RigMapping,
}

impl ImportRecord {
    /// Whether `name` can name an imported template: letters, digits, `_` or `-` (it names
    /// the files kept beside the database), and no built-in template's name.
    ///
    /// # Errors
    /// [`ImportError::BadName`], saying what to give instead.
    pub fn check_name(name: &str) -> Result<(), ImportError> {
        let bad = |why| Err(ImportError::BadName { name: name.to_owned(), why });
        if name.is_empty() || !name.chars().all(|c| c.is_alphanumeric() || c == '_' || c == '-') {
            return bad("must be letters, digits, '_' or '-'; give one with --name");
        }
        if HumanKind::ALL.iter().any(|k| k.name() == name) {
            return bad("is taken by a built-in template; give the character another --name");
        }
        Ok(())
    }
}

/// The folder of the characters imported into the asset database `db` (`out/assets.db` →
/// `out/assets.humans/`).
#[must_use]
pub fn imports_folder(db: &Path) -> std::path::PathBuf {
    db.with_extension("humans")
}

/// The templates of every character imported into `db`, by name (none when the folder does
/// not exist).
///
/// # Errors
/// [`AssetDbError::Import`] naming the file that no longer reads or imports.
pub fn imported_templates(db: &Path) -> Result<Vec<HumanTemplate>, AssetDbError> {
    let dir = imports_folder(db);
    let Ok(entries) = std::fs::read_dir(&dir) else { return Ok(Vec::new()) };
    let mut records: Vec<std::path::PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    records.sort();
    records
        .iter()
        .map(|path| {
            let fail = |why: String| AssetDbError::Import { path: path.clone(), why };
            let record: ImportRecord =
                crate::ron_file::load(path, "written by `crowdpatch import-human`").map_err(|e| fail(e.to_string()))?;
            let glb = path.with_extension("glb");
            let bytes = std::fs::read(&glb).map_err(|e| fail(format!("{} cannot be read ({e})", glb.display())))?;
            import_human_glb(&bytes, &record.name, record.kind, &record.rig).map_err(|e| fail(e.to_string()))
        })
        .collect()
}

/// Keeps the character `bytes` (a GLB that imports with `record`) beside `db`, so that the
/// database's builds include it; both files are written atomically (the GLB first).
///
/// # Errors
/// [`ImportError::BadName`] for a name [`ImportRecord::check_name`] refuses (nothing is
/// written), else what the file system reports.
pub fn keep_import(db: &Path, bytes: &[u8], record: &ImportRecord) -> Result<(), ImportError> {
    // The name becomes two file names: nothing that climbs out of the folder or collides
    // with a built-in template.
    ImportRecord::check_name(&record.name)?;
    let dir = imports_folder(db);
    std::fs::create_dir_all(&dir).map_err(|source| crate::output::OutputError::Io { path: dir.clone(), source })?;
    let file = |ext: &str| dir.join(format!("{}.{ext}", record.name));
    crate::output::write_atomic(&file("glb"), bytes)?;
    let text = ron::ser::to_string_pretty(record, ron::ser::PrettyConfig::default())
        .map_err(|e| crate::output::OutputError::Io { path: file("ron"), source: std::io::Error::other(e) })?;
    Ok(crate::output::write_atomic(&file("ron"), text.as_bytes())?)
}
