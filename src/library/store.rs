//! The library file: one SQLite database per baked library.
//!
//! Layout (schema version [`SCHEMA_VERSION`]):
//! * `PRAGMA application_id` = [`APPLICATION_ID`], `PRAGMA user_version` = schema version;
//! * `meta(key, value)`: `template`, `seed`, `period`, `config` (JSON of the
//!   [`GenerationConfig`]) and `checksum` (CRC-32 of the other four rows, see [`meta_checksum`]),
//!   all as text;
//! * `patches(id, template, key, walkers, data, crc)`: `data` is the postcard encoding of the
//!   whole [`Patch`], `key` its [`patch_key`], `walkers` its mean number of walkers present and
//!   `crc` the CRC-32 of the row's other columns ([`row_checksum`]).
//!
//! Nothing run-dependent (time, host, thread count) is written, so the same inserts in the same
//! transactions give byte-identical files. Opening validates the file before anything is read
//! from it: a damaged, foreign or newer file is reported as such, never half-read, and every
//! meta value is range-checked. Every read of a patch ([`LibraryStore::get`],
//! [`LibraryStore::for_each`]) checks its checksum first, so flipped bits that still decode are
//! reported as [`LibraryError::Checksum`], never handed on.
//!
//! Schema 1 (before checksums) is still read, unchecked: its patches are as trustworthy as
//! they ever were, and refusing them would lose nothing but the user's time.
//! [`LibraryStore::has_checksums`] says which kind is open (`crowdpatch verify` prints it), and
//! adding patches to a schema-1 file is refused ([`LibraryError::Unchecked`]) so that no file
//! mixes checked and unchecked rows.

use std::collections::BTreeMap;
use std::fs::OpenOptions;
use std::path::{Path, PathBuf};

use rusqlite::{Connection, ErrorCode, OpenFlags, params};

use super::shard::Shard;
use crate::limits::{PERIOD_MAX, PERIOD_MIN};
use crate::patch::{GenerationConfig, Patch, PatchInput};
use crate::pattern::Pattern;

/// Version of the file layout this build writes; it reads this and every older one.
/// 2: per-patch and meta checksums. 1: no checksums (read unchecked).
pub const SCHEMA_VERSION: i32 = 2;

/// The first schema whose rows carry checksums.
const CHECKED_SCHEMA: i32 = 2;

/// SQLite `application_id` of crowdpatch libraries ("CPLB").
pub const APPLICATION_ID: i32 = 0x4350_4C42;

/// The meta keys every library holds (schema 2 adds [`META_CHECKSUM`]).
const META_KEYS: [&str; 4] = ["template", "seed", "period", "config"];

/// The meta key holding the checksum of the other meta rows (schema 2 on).
const META_CHECKSUM: &str = "checksum";

/// The meta key of a shard file (`I/N of COUNT`), absent in a whole library; covered by the
/// checksum when present.
const META_SHARD: &str = "shard";

const SCHEMA: &str = "
    CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
    CREATE TABLE patches (
        id INTEGER PRIMARY KEY,
        template TEXT NOT NULL,
        key TEXT NOT NULL,
        walkers REAL NOT NULL,
        data BLOB NOT NULL,
        crc INTEGER NOT NULL
    );
    CREATE INDEX patches_key ON patches (key);
";

/// CRC-32 (IEEE) of one patch row: its id, template, key, walkers (bit pattern) and blob, the
/// texts length-prefixed so that no two rows hash the same bytes. CRC-32 rather than a 64-bit
/// hash: it is made for damage, not adversaries — it catches every single and double bit
/// error and every burst of up to 32 flipped bits, which no general-purpose hash guarantees,
/// and misses other damage with odds of 2⁻³² — and `crc32fast` is already built (for PNG).
#[must_use]
pub fn row_checksum(id: i64, template: &str, key: &str, walkers: f64, data: &[u8]) -> u32 {
    let mut h = crc32fast::Hasher::new();
    h.update(&id.to_le_bytes());
    for text in [template, key] {
        h.update(&(text.len() as u64).to_le_bytes());
        h.update(text.as_bytes());
    }
    h.update(&walkers.to_bits().to_le_bytes());
    h.update(data);
    h.finalize()
}

/// CRC-32 of the meta rows (key and value, length-prefixed, in the order given), stored as
/// the decimal text of meta `checksum`.
#[must_use]
pub fn meta_checksum<'a>(rows: impl IntoIterator<Item = (&'a str, &'a str)>) -> u32 {
    let mut h = crc32fast::Hasher::new();
    for (key, value) in rows {
        for text in [key, value] {
            h.update(&(text.len() as u64).to_le_bytes());
            h.update(text.as_bytes());
        }
    }
    h.finalize()
}

/// What a library was baked from; the same for every patch in it.
#[derive(Clone, Debug, PartialEq)]
pub struct LibraryMeta {
    pub template: String,
    pub seed: u64,
    pub period: f64,
    pub config: GenerationConfig,
    /// `Some` for one shard of a bake spread over machines (`bake --shard I/N`): the file
    /// holds only that shard's ids, and only [`super::merge`] turns shards into a library.
    pub shard: Option<Shard>,
}

impl LibraryMeta {
    /// The meta rows as stored. Comparing these texts (not the parsed values) is exact: a
    /// float that survives a JSON round trip one ULP off still compares by what is written.
    fn rows(&self) -> Vec<(&'static str, String)> {
        let config =
            serde_json::to_string(&self.config).expect("GenerationConfig is plain numbers and always serializes");
        let mut rows = vec![
            ("template", self.template.clone()),
            ("seed", self.seed.to_string()),
            // `Display` of f64 is the shortest text that parses back to the same value.
            ("period", self.period.to_string()),
            ("config", config),
        ];
        rows.extend(self.shard.map(|s| (META_SHARD, s.to_meta())));
        rows
    }

    /// The first setting in which `self` differs from `other`, said as "the library was baked
    /// with KEY A, not B" (a whole bake's shard reads "none"); `None` if they agree.
    #[must_use]
    pub fn differs_from(&self, other: &LibraryMeta) -> Option<String> {
        let (have, want) = (self.rows(), other.rows());
        let value = |rows: &[(&str, String)], key: &str| {
            rows.iter().find(|(k, _)| *k == key).map_or_else(|| "none".to_string(), |(_, v)| v.clone())
        };
        META_KEYS.iter().chain([&META_SHARD]).find_map(|key| {
            let (a, b) = (value(&have, key), value(&want, key));
            (a != b).then(|| format!("the library was baked with {key} {a}, not {b}"))
        })
    }
}

/// Why a library file could not be created, opened, read or written. Every message names the
/// file and says what to do.
#[derive(Debug, thiserror::Error)]
pub enum LibraryError {
    #[error("{}: cannot open the library file: {source}; check the path and its permissions", .path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: is a directory, not a library file; give the path of a file written by `crowdpatch bake` (or, to bake, a new file name inside the directory)", .path.display())]
    Directory { path: PathBuf },
    #[error("{}: not a crowdpatch library ({why}); give the path of a file written by `crowdpatch bake`", .path.display())]
    NotALibrary { path: PathBuf, why: String },
    #[error("{}: written by a newer crowdpatch (schema version {found}, this build reads up to {supported}); upgrade crowdpatch to read it", .path.display())]
    NewerSchema { path: PathBuf, found: i32, supported: i32 },
    #[error("{}: the library is damaged ({why}); bake it again or restore a copy", .path.display())]
    Corrupt { path: PathBuf, why: String },
    #[error("{}: patch {id} does not decode ({why}); the file is damaged or from an incompatible build: bake it again", .path.display())]
    Decode { path: PathBuf, id: u64, why: String },
    #[error("{}: patch {id} cannot be encoded ({why}); this is a bug, please report it", .path.display())]
    Encode { path: PathBuf, id: u64, why: String },
    #[error("{}: patch {id} is damaged: its stored checksum {stored} does not match its contents ({computed}); restore the file from a copy or bake it again", .path.display())]
    Checksum { path: PathBuf, id: u64, stored: i64, computed: u32 },
    #[error("{}: patch {id} is not fit to use: {first}{}; run `crowdpatch verify {} --all` to see every problem, and bake the library again", .path.display(), more_text(.more), .path.display())]
    Unfit { path: PathBuf, id: u64, first: String, more: usize },
    #[error("{}: there is no patch {id}; list the ids the library holds with `crowdpatch inspect {} --list`", .path.display(), .path.display())]
    Missing { path: PathBuf, id: u64 },
    #[error("{}: the file already exists; choose another path or delete the file first", .path.display())]
    Exists { path: PathBuf },
    #[error("{}: {what}; use the settings the library was baked with, or bake into a new file", .path.display())]
    Mismatch { path: PathBuf, what: String },
    #[error("{}: schema version {found} has no patch checksums, so this build only reads it; bake into a new file to add patches (the old file stays readable)", .path.display())]
    Unchecked { path: PathBuf, found: i32 },
    #[error("{}: SQLite error: {source}; check that the disk is not full and no other program is writing the file", .path.display())]
    Sql { path: PathBuf, source: rusqlite::Error },
}

/// ", and N more problems" after the first of an unfit patch.
fn more_text(more: &usize) -> String {
    match *more {
        0 => String::new(),
        1 => " (and 1 more problem)".into(),
        n => format!(" (and {n} more problems)"),
    }
}

/// Maps an SQLite error to the typed error it means: a file that is not a database, a damaged
/// one, or some other failure.
fn sql_error(path: &Path, source: rusqlite::Error) -> LibraryError {
    let path = path.to_owned();
    match source.sqlite_error_code() {
        Some(ErrorCode::NotADatabase) => LibraryError::NotALibrary { path, why: "not an SQLite database".into() },
        Some(ErrorCode::DatabaseCorrupt) => LibraryError::Corrupt { path, why: source.to_string() },
        _ => LibraryError::Sql { path, source },
    }
}

/// The library key of a patch: its template and, face by face (portals last), the pattern
/// id with `+` for the canonical direction or `-` for reversed, e.g.
/// `street|street_random#3+|lanes_two_way#1-|…`. Patches with the same key are
/// interchangeable in a world.
#[must_use]
pub fn patch_key(patch: &Patch) -> String {
    key_of(&patch.template, patch.faces.iter().map(|f| (&f.pattern, f.reversed)))
}

/// The key [`patch_key`] gives the patch that `template` generates from `input`, known
/// before generating it (a world asks its library by this key).
#[must_use]
pub fn input_key(template: &str, input: &PatchInput) -> String {
    key_of(template, input.faces.iter().map(|(p, r)| (p, *r)).chain(input.portals.iter().map(|p| (p, false))))
}

fn key_of<'a>(template: &str, faces: impl Iterator<Item = (&'a Pattern, bool)>) -> String {
    let mut key = template.to_owned();
    for (pattern, reversed) in faces {
        key.push('|');
        key.push_str(&pattern.id());
        key.push(if reversed { '-' } else { '+' });
    }
    key
}

/// An open library file.
#[derive(Debug)]
pub struct LibraryStore {
    conn: Connection,
    path: PathBuf,
    meta: LibraryMeta,
    /// The file's schema version (`PRAGMA user_version`).
    schema: i32,
}

/// One stored patch as [`LibraryStore::list`] gives it: the row's columns, not the decoded
/// blob.
#[derive(Clone, Debug, PartialEq)]
pub struct PatchEntry {
    pub id: u64,
    pub template: String,
    pub key: String,
    /// Mean number of walkers present.
    pub walkers: f64,
}

/// A directory at `path` is reported as one: SQLite would say "disk I/O error", which sends
/// the user to check the disk.
fn refuse_directory(path: &Path) -> Result<(), LibraryError> {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Err(LibraryError::Directory { path: path.to_owned() }),
        _ => Ok(()),
    }
}

impl LibraryStore {
    /// Creates a new, empty library at `path`. Fails with [`LibraryError::Exists`] if the file
    /// exists: a library is never overwritten.
    pub fn create(path: &Path, meta: &LibraryMeta) -> Result<Self, LibraryError> {
        refuse_directory(path)?;
        // `create_new` is atomic: of two bakes racing for one path, one gets `Exists`.
        match OpenOptions::new().write(true).create_new(true).open(path) {
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                return Err(LibraryError::Exists { path: path.to_owned() });
            }
            Err(source) => {
                return Err(LibraryError::Io { path: path.to_owned(), source });
            }
        }
        let made = Self::write_schema(path, meta);
        if made.is_err() {
            // The empty file is ours; leave nothing half-made that a retry would refuse.
            let _ = std::fs::remove_file(path);
        }
        made
    }

    /// Fills the (empty) file at `path` with the schema and meta rows, in one transaction.
    fn write_schema(path: &Path, meta: &LibraryMeta) -> Result<Self, LibraryError> {
        let err = |e| sql_error(path, e);
        let mut conn = Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_WRITE).map_err(err)?;
        set_journal_mode(&conn).map_err(err)?;
        let tx = conn.transaction().map_err(err)?;
        tx.pragma_update(None, "application_id", APPLICATION_ID).map_err(err)?;
        tx.pragma_update(None, "user_version", SCHEMA_VERSION).map_err(err)?;
        tx.execute_batch(SCHEMA).map_err(err)?;
        let rows = meta.rows();
        let checksum = meta_checksum(rows.iter().map(|(k, v)| (*k, v.as_str()))).to_string();
        for (key, value) in rows.iter().map(|(k, v)| (*k, v.as_str())).chain([(META_CHECKSUM, checksum.as_str())]) {
            tx.execute("INSERT INTO meta (key, value) VALUES (?1, ?2)", params![key, value]).map_err(err)?;
        }
        tx.commit().map_err(err)?;
        Ok(Self { conn, path: path.to_owned(), meta: meta.clone(), schema: SCHEMA_VERSION })
    }

    /// Opens an existing library for reading and writing (never creates one).
    pub fn open(path: &Path) -> Result<Self, LibraryError> {
        Self::open_with(path, OpenFlags::SQLITE_OPEN_READ_WRITE)
    }

    /// Opens an existing library for reading only.
    pub fn open_read_only(path: &Path) -> Result<Self, LibraryError> {
        Self::open_with(path, OpenFlags::SQLITE_OPEN_READ_ONLY)
    }

    fn open_with(path: &Path, flags: OpenFlags) -> Result<Self, LibraryError> {
        // SQLite's own "unable to open" says less than the OS does about a missing file.
        match std::fs::metadata(path) {
            Err(source) => return Err(LibraryError::Io { path: path.to_owned(), source }),
            Ok(m) if m.is_dir() => return Err(LibraryError::Directory { path: path.to_owned() }),
            Ok(_) => {}
        }
        let err = |e| sql_error(path, e);
        // No SQLITE_OPEN_CREATE: opening never makes a file.
        let conn = Connection::open_with_flags(path, flags | OpenFlags::SQLITE_OPEN_NO_MUTEX).map_err(err)?;
        let schema = validate(&conn, path)?;
        if !flags.contains(OpenFlags::SQLITE_OPEN_READ_ONLY) {
            set_journal_mode(&conn).map_err(err)?;
        }
        let meta = read_meta(&conn, path, schema >= CHECKED_SCHEMA)?;
        Ok(Self { conn, path: path.to_owned(), meta, schema })
    }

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

    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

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

/// Rollback journal deleted after each transaction (SQLite's default, set explicitly so that a
/// library never leaves a `-wal` file beside it).
fn set_journal_mode(conn: &Connection) -> rusqlite::Result<()> {
    let _mode: String = conn.pragma_update_and_check(None, "journal_mode", "DELETE", |r| r.get(0))?;
    Ok(())
}

/// Checks, before anything else is read, that the file is a crowdpatch library this build can
/// read and that SQLite finds it intact; returns its schema version.
fn validate(conn: &Connection, path: &Path) -> Result<i32, LibraryError> {
    let err = |e| sql_error(path, e);
    // The first read of the header: a file of random bytes fails here as NotADatabase.
    let app: i32 = conn.pragma_query_one(None, "application_id").map_err(err)?;
    if app != APPLICATION_ID {
        return Err(LibraryError::NotALibrary {
            path: path.to_owned(),
            why: format!("SQLite application id {app:#010x}, not crowdpatch's {APPLICATION_ID:#010x}"),
        });
    }
    let version: i32 = conn.pragma_query_one(None, "user_version").map_err(err)?;
    if version > SCHEMA_VERSION {
        return Err(LibraryError::NewerSchema { path: path.to_owned(), found: version, supported: SCHEMA_VERSION });
    }
    if version < 1 {
        return Err(LibraryError::Corrupt {
            path: path.to_owned(),
            why: format!("schema version {version}: the library was never finished"),
        });
    }
    quick_check(conn, path)?;
    // Preparing a statement fails if a table or column is missing.
    let patches = if version >= CHECKED_SCHEMA {
        "SELECT id, template, key, walkers, data, crc FROM patches LIMIT 0"
    } else {
        "SELECT id, template, key, walkers, data FROM patches LIMIT 0"
    };
    for sql in ["SELECT key, value FROM meta LIMIT 0", patches] {
        conn.prepare(sql).map_err(|e| LibraryError::Corrupt {
            path: path.to_owned(),
            why: format!("missing table or column: {e}"),
        })?;
    }
    Ok(version)
}

/// `PRAGMA quick_check`: one row "ok", or rows describing the damage.
fn quick_check(conn: &Connection, path: &Path) -> Result<(), LibraryError> {
    let mut problems = Vec::new();
    conn.pragma_query(None, "quick_check", |r| {
        problems.push(r.get::<_, String>(0)?);
        Ok(())
    })
    .map_err(|e| sql_error(path, e))?;
    if problems == ["ok"] {
        return Ok(());
    }
    problems.truncate(3);
    // SQLite writes its findings over several lines; an error message is one.
    let problems: Vec<String> = problems.iter().map(|p| p.split_whitespace().collect::<Vec<_>>().join(" ")).collect();
    Err(LibraryError::Corrupt { path: path.to_owned(), why: format!("SQLite quick_check: {}", problems.join("; ")) })
}

/// Reads, parses and range-checks the meta rows, then (`checked`: schema 2 on) their
/// checksum; any missing, unparsable or out-of-range one means a damaged file.
fn read_meta(conn: &Connection, path: &Path, checked: bool) -> Result<LibraryMeta, LibraryError> {
    let err = |e| sql_error(path, e);
    let mut stmt = conn.prepare("SELECT key, value FROM meta").map_err(err)?;
    let rows: BTreeMap<String, String> =
        stmt.query_map([], |r| Ok((r.get(0)?, r.get(1)?))).map_err(err)?.collect::<Result<_, _>>().map_err(err)?;
    let corrupt = |why: String| LibraryError::Corrupt { path: path.to_owned(), why };
    if let Some(missing) = META_KEYS.iter().find(|k| !rows.contains_key(**k)) {
        return Err(corrupt(format!("meta key `{missing}` is missing")));
    }
    let bad = |key: &str, e: &dyn std::fmt::Display| {
        corrupt(format!("meta `{key}` = `{}` does not parse: {e}", crate::text::one_line(&rows[key])))
    };
    let meta = LibraryMeta {
        template: rows["template"].clone(),
        seed: rows["seed"].parse().map_err(|e| bad("seed", &e))?,
        period: rows["period"].parse().map_err(|e| bad("period", &e))?,
        config: serde_json::from_str(&rows["config"]).map_err(|e| bad("config", &e))?,
        shard: match rows.get(META_SHARD) {
            None => None,
            Some(text) => Some(Shard::from_meta(text).ok_or_else(|| bad(META_SHARD, &"not `I/N of COUNT`"))?),
        },
    };
    // Values that parse but could never have been baked: a library is refused here rather
    // than exported or played with them.
    let out_of_range = |key: &str, why: &str| {
        corrupt(format!("meta `{key}` = `{}` is out of range: {why}", crate::text::one_line(&rows[key])))
    };
    if meta.template.is_empty() || meta.template.contains('|') || meta.template.chars().any(char::is_control) {
        return Err(out_of_range("template", "a template name is not empty and holds no `|` and no control character"));
    }
    check_period(meta.period).map_err(|why| out_of_range("period", &why))?;
    check_config(&meta.config, meta.period).map_err(|why| out_of_range("config", &why))?;
    if checked {
        let Some(stored) = rows.get(META_CHECKSUM) else {
            return Err(corrupt(format!("meta key `{META_CHECKSUM}` is missing")));
        };
        let shard = rows.get(META_SHARD).map(|v| (META_SHARD, v.as_str()));
        let computed = meta_checksum(META_KEYS.iter().map(|k| (*k, rows[*k].as_str())).chain(shard));
        if stored.parse::<u32>() != Ok(computed) {
            return Err(corrupt(format!(
                "meta `{META_CHECKSUM}` = `{stored}` does not match the meta rows ({computed}): a meta value was changed"
            )));
        }
    }
    Ok(meta)
}

/// The period range every library is baked in: the command line's [`PERIOD_MIN`] to
/// [`PERIOD_MAX`] seconds.
pub(super) fn check_period(period: f64) -> Result<(), String> {
    if period.is_finite() && (PERIOD_MIN..=PERIOD_MAX).contains(&period) {
        Ok(())
    } else {
        Err(format!("the period must be in [{PERIOD_MIN}, {PERIOD_MAX}] s"))
    }
}

/// Everything generation needs of `config` at `period`: [`GenerationConfig::validate_for`]
/// (limits, step, hold, grid) plus what it leaves out — a preferred speed between the slowest
/// and fastest, and at least one attempt and one iteration.
pub(super) fn check_config(config: &GenerationConfig, period: f64) -> Result<(), String> {
    config.validate_for(period)?;
    let l = &config.limits;
    if !(l.v_pref.is_finite() && l.v_min <= l.v_pref && l.v_pref <= l.v_max) {
        return Err(format!("preferred speed {} m/s must be within [v_min {}, v_max {}]", l.v_pref, l.v_min, l.v_max));
    }
    if config.attempts == 0 || config.max_iterations == 0 {
        return Err(format!(
            "attempts {} and max_iterations {} must be at least 1",
            config.attempts, config.max_iterations
        ));
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use std::sync::OnceLock;

    use super::*;
    use crate::library::bake::{BakeOptions, bake_id};
    use crate::template::DataSet;

    const PERIOD: f64 = 10.0;

    fn meta() -> LibraryMeta {
        LibraryMeta {
            template: "street".into(),
            seed: 7,
            period: PERIOD,
            config: GenerationConfig::default(),
            shard: None,
        }
    }

    /// Three real street patches, generated once for all tests of this module.
    fn patches() -> &'static [Patch] {
        static PATCHES: OnceLock<Vec<Patch>> = OnceLock::new();
        PATCHES.get_or_init(|| {
            let data = DataSet::embedded().unwrap();
            let opts = BakeOptions::new("street", 3, 7, PERIOD);
            let template = &data.templates["street"];
            (0..3).map(|id| bake_id(template, &data, &opts, id).patch.unwrap()).collect()
        })
    }

    /// A library holding `patches()` as ids 0, 1, 2.
    fn library(path: &Path) -> LibraryStore {
        let mut store = LibraryStore::create(path, &meta()).unwrap();
        let rows: Vec<(u64, &Patch)> = patches().iter().enumerate().map(|(i, p)| (i as u64, p)).collect();
        store.insert_batch(&rows).unwrap();
        store
    }

    #[test]
    fn round_trip() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lib.sqlite");
        let store = library(&path);
        assert_eq!(store.count().unwrap(), 3);
        assert_eq!(store.ids().unwrap(), vec![0, 1, 2]);
        assert_eq!(store.next_id().unwrap(), 3);
        for (i, p) in patches().iter().enumerate() {
            assert_eq!(&store.get(i as u64).unwrap(), p);
        }
        assert!(matches!(store.get(3), Err(LibraryError::Missing { id: 3, .. })));
        drop(store);

        // Reopened read-only: same meta, and for_each streams the same patches in id order.
        let store = LibraryStore::open_read_only(&path).unwrap();
        assert_eq!(store.meta(), &meta());
        let mut seen = Vec::new();
        store.for_each(|id, p| seen.push((id, p.unwrap()))).unwrap();
        let want: Vec<(u64, Patch)> = patches().iter().cloned().enumerate().map(|(i, p)| (i as u64, p)).collect();
        assert_eq!(seen, want);
        // No journal or WAL file is left beside the library.
        let files: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(files.len(), 1);
    }

    #[test]
    fn key_names_template_and_faces() {
        let p = &patches()[0];
        let key = patch_key(p);
        let parts: Vec<&str> = key.split('|').collect();
        assert_eq!(parts[0], "street");
        assert_eq!(parts.len(), 1 + p.faces.len());
        for (part, face) in parts[1..].iter().zip(&p.faces) {
            let sign = if face.reversed { '-' } else { '+' };
            assert_eq!(*part, format!("{}{sign}", face.pattern.id()));
        }
    }

    #[test]
    fn same_inserts_give_same_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a"), dir.path().join("b"));
        drop(library(&a));
        drop(library(&b));
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    }

    #[test]
    fn batch_is_all_or_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lib");
        let mut store = LibraryStore::create(&path, &meta()).unwrap();
        let mut other = patches()[1].clone();
        other.template = "plaza".into();
        let err = store.insert_batch(&[(0, &patches()[0]), (1, &other)]).unwrap_err();
        assert!(matches!(err, LibraryError::Mismatch { .. }), "{err}");
        assert_eq!(store.count().unwrap(), 0);
        // A duplicate id fails the whole batch too.
        store.insert_batch(&[(0, &patches()[0])]).unwrap();
        let err = store.insert_batch(&[(1, &patches()[1]), (0, &patches()[2])]).unwrap_err();
        assert!(matches!(err, LibraryError::Sql { .. }), "{err}");
        assert_eq!(store.ids().unwrap(), vec![0]);
    }

    #[test]
    fn never_overwrites_and_never_creates_on_open() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lib");
        drop(library(&path));
        let err = LibraryStore::create(&path, &meta()).unwrap_err();
        assert!(matches!(err, LibraryError::Exists { .. }), "{err}");
        assert_eq!(LibraryStore::open(&path).unwrap().count().unwrap(), 3);

        let missing = dir.path().join("missing");
        let err = LibraryStore::open(&missing).unwrap_err();
        assert!(matches!(err, LibraryError::Io { .. }), "{err}");
        assert!(err.to_string().contains("missing"), "{err}");
        assert!(!missing.exists());
    }

    #[test]
    fn random_bytes_are_not_a_library() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("noise");
        let mut x = 0x1234_5678_u64;
        let bytes: Vec<u8> = (0..8192)
            .map(|_| {
                x = crate::library::mix(x, 0);
                x as u8
            })
            .collect();
        std::fs::write(&path, bytes).unwrap();
        for err in [LibraryStore::open(&path).unwrap_err(), LibraryStore::open_read_only(&path).unwrap_err()] {
            assert!(matches!(err, LibraryError::NotALibrary { .. }), "{err}");
            assert!(err.to_string().contains("noise"), "{err}");
        }
    }

    #[test]
    fn empty_file_is_not_a_library() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("empty");
        std::fs::write(&path, b"").unwrap();
        let err = LibraryStore::open(&path).unwrap_err();
        assert!(matches!(err, LibraryError::NotALibrary { .. }), "{err}");
    }

    #[test]
    fn foreign_sqlite_is_not_a_library() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("foreign.db");
        let conn = Connection::open(&path).unwrap();
        conn.execute_batch("CREATE TABLE users (name TEXT); INSERT INTO users VALUES ('ann');").unwrap();
        drop(conn);
        let err = LibraryStore::open(&path).unwrap_err();
        assert!(matches!(err, LibraryError::NotALibrary { .. }), "{err}");
    }

    #[test]
    fn newer_schema_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lib");
        drop(library(&path));
        let conn = Connection::open(&path).unwrap();
        conn.pragma_update(None, "user_version", 99).unwrap();
        drop(conn);
        for err in [LibraryStore::open(&path).unwrap_err(), LibraryStore::open_read_only(&path).unwrap_err()] {
            assert!(matches!(err, LibraryError::NewerSchema { found: 99, supported: SCHEMA_VERSION, .. }), "{err}");
            assert!(err.to_string().contains("upgrade"), "{err}");
        }
    }

    #[test]
    fn truncated_file_is_reported() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lib");
        drop(library(&path));
        let bytes = std::fs::read(&path).unwrap();
        let cut = dir.path().join("cut");
        std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
        let err = LibraryStore::open(&cut).unwrap_err();
        assert!(matches!(err, LibraryError::Corrupt { .. }), "{err}");
        assert!(err.to_string().contains("cut"), "{err}");
    }

    #[test]
    fn missing_meta_is_corrupt() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lib");
        drop(library(&path));
        let conn = Connection::open(&path).unwrap();
        conn.execute("DELETE FROM meta WHERE key = 'config'", []).unwrap();
        drop(conn);
        let err = LibraryStore::open(&path).unwrap_err();
        assert!(matches!(err, LibraryError::Corrupt { .. }), "{err}");
        assert!(err.to_string().contains("config"), "{err}");
    }

    #[test]
    fn garbage_blob_is_a_decode_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lib");
        drop(library(&path));
        // A blob with a checksum that matches it: what an incompatible build would leave.
        let conn = Connection::open(&path).unwrap();
        let (garbage, key) = (vec![0xffu8; 64], patch_key(&patches()[1]));
        let crc = row_checksum(1, "street", &key, patches()[1].mean_walkers_present(), &garbage);
        conn.execute("UPDATE patches SET data = ?1, crc = ?2 WHERE id = 1", params![garbage, i64::from(crc)]).unwrap();
        drop(conn);
        let store = LibraryStore::open(&path).unwrap();
        let err = store.get(1).unwrap_err();
        assert!(matches!(err, LibraryError::Decode { id: 1, .. }), "{err}");
        assert_eq!(&store.get(2).unwrap(), &patches()[2]);
        // Streaming reports the bad patch and goes on.
        let mut results = Vec::new();
        store.for_each(|id, p| results.push((id, p.is_ok()))).unwrap();
        assert_eq!(results, vec![(0, true), (1, false), (2, true)]);
    }

    /// Flips bit `bit` of byte `at` of patch `id`'s stored blob, leaving its checksum alone.
    fn flip_blob_bit(path: &Path, id: i64, at: usize, bit: u8) {
        let conn = Connection::open(path).unwrap();
        let mut data: Vec<u8> = conn.query_one("SELECT data FROM patches WHERE id = ?1", [id], |r| r.get(0)).unwrap();
        data[at] ^= 1 << bit;
        conn.execute("UPDATE patches SET data = ?1 WHERE id = ?2", params![data, id]).unwrap();
    }

    #[test]
    fn a_flipped_bit_that_still_decodes_is_a_checksum_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lib");
        drop(library(&path));
        // Byte 7 is the patch seed's first varint byte (after the length-prefixed
        // "street"): its lowest bit changes the seed by one and the blob still decodes.
        flip_blob_bit(&path, 1, 7, 0);
        let conn = Connection::open(&path).unwrap();
        let data: Vec<u8> = conn.query_one("SELECT data FROM patches WHERE id = 1", [], |r| r.get(0)).unwrap();
        let flipped: Patch = postcard::from_bytes(&data).unwrap();
        assert_ne!(flipped.seed, patches()[1].seed, "the flip lands in the seed");
        drop(conn);

        let store = LibraryStore::open_read_only(&path).unwrap();
        assert!(store.has_checksums());
        let err = store.get(1).unwrap_err();
        assert!(matches!(err, LibraryError::Checksum { id: 1, .. }), "{err}");
        let text = err.to_string();
        assert!(text.contains("lib") && text.contains("patch 1") && text.contains("bake it again"), "{text}");
        let mut results = Vec::new();
        store.for_each(|id, p| results.push((id, p.map_err(|e| matches!(e, LibraryError::Checksum { .. }))))).unwrap();
        assert_eq!(results[1], (1, Err(true)));
        assert!(results[0].1.is_ok() && results[2].1.is_ok());
    }

    #[test]
    fn every_column_is_covered_by_the_checksum() {
        let p = &patches()[0];
        let (key, walkers, data) = (patch_key(p), p.mean_walkers_present(), postcard::to_stdvec(p).unwrap());
        let base = row_checksum(0, "street", &key, walkers, &data);
        let mut flipped = data.clone();
        flipped[data.len() / 2] ^= 0x10;
        for other in [
            row_checksum(1, "street", &key, walkers, &data),
            row_checksum(0, "streeu", &key, walkers, &data),
            row_checksum(0, "street", &key[1..], walkers, &data),
            row_checksum(0, "street", &key, f64::from_bits(walkers.to_bits() ^ 1), &data),
            row_checksum(0, "street", &key, walkers, &flipped),
            // Length prefixes: moving a byte from one text to the next changes the sum.
            row_checksum(0, "streetx", &key[1..], walkers, &data),
        ] {
            assert_ne!(base, other);
        }
    }

    #[test]
    fn a_changed_row_column_or_meta_value_is_noticed() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lib");
        drop(library(&path));
        let conn = Connection::open(&path).unwrap();
        conn.execute("UPDATE patches SET walkers = walkers + 1 WHERE id = 2", []).unwrap();
        conn.execute("UPDATE meta SET value = '8' WHERE key = 'seed'", []).unwrap();
        drop(conn);
        let err = LibraryStore::open(&path).unwrap_err();
        assert!(matches!(err, LibraryError::Corrupt { .. }) && err.to_string().contains("checksum"), "{err}");
        let conn = Connection::open(&path).unwrap();
        conn.execute("UPDATE meta SET value = '7' WHERE key = 'seed'", []).unwrap();
        drop(conn);
        let store = LibraryStore::open(&path).unwrap();
        assert!(matches!(store.get(2), Err(LibraryError::Checksum { id: 2, .. })));
    }

    #[test]
    fn schema_1_is_read_unchecked_and_never_written() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("old");
        drop(library(&path));
        // What a schema-1 build wrote: no crc column, no meta checksum.
        let conn = Connection::open(&path).unwrap();
        conn.execute_batch(
            "ALTER TABLE patches DROP COLUMN crc; DELETE FROM meta WHERE key = 'checksum'; PRAGMA user_version = 1;",
        )
        .unwrap();
        drop(conn);
        let mut store = LibraryStore::open(&path).unwrap();
        assert!(!store.has_checksums());
        assert_eq!(store.schema_version(), 1);
        assert_eq!(store.meta(), &meta());
        assert_eq!(&store.get(1).unwrap(), &patches()[1]);
        let mut n = 0;
        store.for_each(|_, p| n += usize::from(p.is_ok())).unwrap();
        assert_eq!(n, 3);
        let err = store.insert_batch(&[(3, &patches()[0])]).unwrap_err();
        assert!(matches!(err, LibraryError::Unchecked { found: 1, .. }), "{err}");
        assert!(err.to_string().contains("new file"), "{err}");
    }

    #[test]
    fn out_of_range_meta_is_corrupt_naming_key_and_value() {
        let bad_config = |f: fn(&mut GenerationConfig)| {
            let mut c = GenerationConfig::default();
            f(&mut c);
            serde_json::to_string(&c).unwrap()
        };
        let cases = [
            ("period", "-1".to_owned()),
            ("period", "1000".to_owned()),
            ("period", "inf".to_owned()),
            ("template", String::new()),
            ("config", bad_config(|c| c.step = 0.0)),
            ("config", bad_config(|c| c.limits.v_max = 0.1)),
            ("config", bad_config(|c| c.limits.v_pref = 9.0)),
            ("config", bad_config(|c| c.attempts = 0)),
        ];
        let dir = tempfile::tempdir().unwrap();
        for (i, (key, value)) in cases.iter().enumerate() {
            let path = dir.path().join(format!("lib{i}"));
            drop(LibraryStore::create(&path, &meta()).unwrap());
            let conn = Connection::open(&path).unwrap();
            conn.execute("UPDATE meta SET value = ?1 WHERE key = ?2", params![value, key]).unwrap();
            drop(conn);
            let err = LibraryStore::open_read_only(&path).unwrap_err();
            let text = err.to_string();
            assert!(matches!(err, LibraryError::Corrupt { .. }), "{key} = {value}: {text}");
            assert!(text.contains(&format!("meta `{key}` = `{value}`")), "{text}");
        }
    }

    #[test]
    fn a_directory_is_reported_as_one() {
        let dir = tempfile::tempdir().unwrap();
        for err in [
            LibraryStore::open(dir.path()).unwrap_err(),
            LibraryStore::open_read_only(dir.path()).unwrap_err(),
            LibraryStore::create(dir.path(), &meta()).unwrap_err(),
        ] {
            assert!(matches!(err, LibraryError::Directory { .. }), "{err}");
            assert!(err.to_string().contains("is a directory"), "{err}");
        }
    }

    #[test]
    fn missing_names_the_list_command() {
        let dir = tempfile::tempdir().unwrap();
        let store = library(&dir.path().join("lib"));
        let err = store.get(9).unwrap_err();
        assert!(err.to_string().contains("crowdpatch inspect") && err.to_string().contains("--list"), "{err}");
        let list = store.list().unwrap();
        assert_eq!(list.iter().map(|e| e.id).collect::<Vec<_>>(), vec![0, 1, 2]);
        assert_eq!(list[1].key, patch_key(&patches()[1]));
    }

    #[test]
    fn fitness_checks_the_library_settings_and_verify() {
        let dir = tempfile::tempdir().unwrap();
        let store = library(&dir.path().join("lib"));
        assert!(store.check(&patches()[0]).is_fit());
        assert!(store.get_fit(0).is_ok());
        let mut other = patches()[0].clone();
        other.limits.v_max += 0.5;
        let check = store.check(&other);
        assert!(matches!(check.problems.first(), Some(crate::library::Unfit::Limits { .. })), "{check:?}");
    }
}
