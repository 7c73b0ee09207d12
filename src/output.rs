//! Output files: checked before any work, written atomically.
//!
//! Every file the project writes goes through here, so that two promises hold everywhere:
//!
//! * **Nothing already saved is lost.** [`check_output`] refuses, before any work starts, an
//!   output path that is a directory, a symbolic link, a device or other non-regular file, the
//!   same file as one of the command's inputs, or a crowdpatch database of another kind than
//!   the one about to be written (unless the caller passes `force`).
//! * **Nothing is half-written.** A [`Staged`] path is a unique temporary file beside the
//!   target; it is renamed over the target only on [`Staged::commit`] (after an fsync), and
//!   removed when dropped uncommitted — a failed write, a full disk or an early return leaves
//!   nothing behind. [`OutputFile`] is the same for a byte stream.

use std::fs::File;
use std::io::{BufWriter, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// SQLite `application_id` of patch libraries ("CPLB"). The four ids live here, beside the
/// reader of a file's kind, so that this plumbing module imports none of the modules that
/// write those files (they re-export their id).
pub const LIBRARY_APPLICATION_ID: i32 = 0x4350_4C42;
/// SQLite `application_id` of built cities ("CPCY").
pub const CITY_APPLICATION_ID: i32 = 0x4350_4359;
/// SQLite `application_id` of human asset databases ("CPAS").
pub const ASSETS_APPLICATION_ID: i32 = 0x4350_4153;
/// SQLite `application_id` of street patch caches ("CPPC").
pub const CACHE_APPLICATION_ID: i32 = 0x4350_5043;

/// What a file on disk is, as far as crowdpatch cares (read from its first 100 bytes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    /// A patch library (`crowdpatch bake`).
    Library,
    /// A built city (`crowdpatch city --out`).
    City,
    /// The human asset database.
    Assets,
    /// A street's patch cache (`street --library`).
    Cache,
    /// Any other file: JSON, SVG, PNG, a foreign SQLite database, …
    Other,
}

impl FileKind {
    /// The SQLite `application_id` each crowdpatch database carries.
    const IDS: [(i32, FileKind); 4] = [
        (LIBRARY_APPLICATION_ID, FileKind::Library),
        (CITY_APPLICATION_ID, FileKind::City),
        (ASSETS_APPLICATION_ID, FileKind::Assets),
        (CACHE_APPLICATION_ID, FileKind::Cache),
    ];

    /// What `path` holds; `None` if it cannot be read (missing, a directory, …).
    #[must_use]
    pub fn of(path: &Path) -> Option<FileKind> {
        let mut header = [0u8; 100];
        let mut file = File::open(path).ok()?;
        let mut n = 0;
        while n < header.len() {
            match file.read(&mut header[n..]) {
                Ok(0) => break,
                Ok(k) => n += k,
                Err(_) => return None,
            }
        }
        // SQLite header: 16 magic bytes, application_id big-endian at offset 68.
        if n < 72 || &header[..16] != b"SQLite format 3\0" {
            return Some(FileKind::Other);
        }
        let id = i32::from_be_bytes([header[68], header[69], header[70], header[71]]);
        Some(Self::IDS.iter().find(|(app, _)| *app == id).map_or(FileKind::Other, |&(_, kind)| kind))
    }

    fn describe(self) -> &'static str {
        match self {
            FileKind::Library => "a crowdpatch patch library",
            FileKind::City => "a crowdpatch city",
            FileKind::Assets => "a crowdpatch asset database",
            FileKind::Cache => "a crowdpatch patch cache",
            FileKind::Other => "a file",
        }
    }
}

/// Why an output path was refused or a write failed. Every message names the path and says
/// what to do.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The output path is an existing directory; give a file name inside it.
    #[error("{}: is a directory; give a file name inside it", .path.display())]
    IsDirectory {
        /// The refused output path.
        path: PathBuf,
    },
    /// The output path is a symbolic link, which the atomic rename would replace by a file.
    #[error("{}: is a symbolic link; give the path of a regular file (the link would be replaced by a file)", .path.display())]
    Symlink {
        /// The refused output path.
        path: PathBuf,
    },
    /// The output path is a device, pipe, socket or other non-regular file.
    #[error("{}: is not a regular file (a device, pipe or socket); give the path of a regular file", .path.display())]
    NotAFile {
        /// The refused output path.
        path: PathBuf,
    },
    /// The output is the same file as one of the command's inputs (also through a link or `..`).
    #[error("{}: is also an input of this command ({}); write the output to another file", .path.display(), .input.display())]
    SameAsInput {
        /// The refused output path.
        path: PathBuf,
        /// The input it names, as the command was given it.
        input: PathBuf,
    },
    /// The output path holds a crowdpatch database of another kind; refused unless `force`.
    #[error("{}: already holds {}, which this would replace with {}; choose another path, or pass --force to replace it", .path.display(), .found.describe(), .writing.describe())]
    WouldReplace {
        /// The refused output path.
        path: PathBuf,
        /// What the path holds now.
        found: FileKind,
        /// What the command was about to write there.
        writing: FileKind,
    },
    /// The nearest existing ancestor of a new output path is a file, not a directory.
    #[error("{}: {} is not a directory; give a path inside a directory", .path.display(), .parent.display())]
    ParentNotADirectory {
        /// The refused output path.
        path: PathBuf,
        /// Its existing ancestor that is not a directory.
        parent: PathBuf,
    },
    /// Inspecting, creating, writing, syncing or renaming the file failed (permissions, a full
    /// disk, …); the target is left as it was.
    #[error("{}: cannot write: {source}; check the path, its permissions and the free disk space", .path.display())]
    Io {
        /// The target path (not the temporary file).
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
}

/// Checks, before any work, that `path` may receive a file of `writing`'s kind: see the
/// module documentation for what is refused. `inputs` are the command's input files (a path
/// equal to one of them, also through another name, is refused). `force` allows replacing a
/// crowdpatch database of another kind, nothing else.
pub fn check_output(path: &Path, writing: FileKind, inputs: &[&Path], force: bool) -> Result<(), OutputError> {
    let owned = || path.to_owned();
    let meta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        // Missing, or a path through a file ("file.txt/out.json"): the parent says which.
        Err(e) if matches!(e.kind(), std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory) => {
            return check_parent(path);
        }
        Err(source) => return Err(OutputError::Io { path: owned(), source }),
    };
    if meta.file_type().is_symlink() {
        return Err(OutputError::Symlink { path: owned() });
    }
    if meta.is_dir() {
        return Err(OutputError::IsDirectory { path: owned() });
    }
    if !meta.is_file() {
        return Err(OutputError::NotAFile { path: owned() });
    }
    if let Some(input) = inputs.iter().find(|input| same_file(path, input)) {
        return Err(OutputError::SameAsInput { path: owned(), input: input.to_path_buf() });
    }
    let found = FileKind::of(path).unwrap_or(FileKind::Other);
    if found != FileKind::Other && found != writing && !force {
        return Err(OutputError::WouldReplace { path: owned(), found, writing });
    }
    Ok(())
}

/// A path that does not exist yet: its nearest existing ancestor must be a directory (the
/// write creates the missing ones).
fn check_parent(path: &Path) -> Result<(), OutputError> {
    let mut parent = path.parent();
    while let Some(dir) = parent.filter(|d| !d.as_os_str().is_empty()) {
        match std::fs::metadata(dir) {
            Ok(m) if m.is_dir() => return Ok(()),
            Ok(_) => return Err(OutputError::ParentNotADirectory { path: path.to_owned(), parent: dir.to_owned() }),
            Err(_) => parent = dir.parent(),
        }
    }
    Ok(())
}

/// Whether `a` and `b` name the same file (also through links or `..`).
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    a == b || a.canonicalize().ok().is_some_and(|x| b.canonicalize().ok() == Some(x))
}

/// A temporary file beside a target path, renamed over the target by [`Staged::commit`] and
/// removed if dropped before.
#[derive(Debug)]
pub struct Staged {
    target: PathBuf,
    temp: PathBuf,
    committed: bool,
}

impl Staged {
    /// Reserves a unique temporary name in `target`'s directory (created if missing). The
    /// temporary file itself is made by whoever writes it.
    pub fn beside(target: &Path) -> Result<Self, OutputError> {
        let io = |source| OutputError::Io { path: target.to_owned(), source };
        let dir = target.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).map_err(io)?;
        let name = target.file_name().map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
        // Unique per process and per call: concurrent writers never share a temporary file.
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let temp = dir.join(format!(".{name}.{}-{n}.tmp~", std::process::id()));
        let _ = std::fs::remove_file(&temp);
        Ok(Self { target: target.to_owned(), temp, committed: false })
    }

    /// Where to write the file before it is committed.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.temp
    }

    /// The path the file will have once committed.
    #[must_use]
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Flushes the temporary file to disk and renames it over the target (then syncs the
    /// directory, so the rename itself survives a crash).
    pub fn commit(mut self) -> Result<(), OutputError> {
        let io = |source| OutputError::Io { path: self.target.clone(), source };
        File::open(&self.temp).and_then(|f| f.sync_all()).map_err(io)?;
        std::fs::rename(&self.temp, &self.target).map_err(io)?;
        self.committed = true;
        if let Some(dir) = self.target.parent().filter(|d| !d.as_os_str().is_empty()) {
            // Not every file system can sync a directory; the rename has happened either way.
            let _ = File::open(dir).and_then(|d| d.sync_all());
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// A byte stream written to a [`Staged`] file: nothing reaches the target until
/// [`OutputFile::commit`]; dropped uncommitted, the temporary file is removed.
#[derive(Debug)]
pub struct OutputFile {
    writer: BufWriter<File>,
    staged: Staged,
}

impl OutputFile {
    /// Starts writing `target` (checked by [`check_output`] first, by the caller).
    pub fn create(target: &Path) -> Result<Self, OutputError> {
        let staged = Staged::beside(target)?;
        let file = File::create(staged.path()).map_err(|source| OutputError::Io { path: target.to_owned(), source })?;
        Ok(Self { writer: BufWriter::with_capacity(1 << 16, file), staged })
    }

    /// Flushes everything and moves the file into place.
    pub fn commit(self) -> Result<(), OutputError> {
        let Self { writer, staged } = self;
        let target = staged.target().to_owned();
        writer.into_inner().map_err(|e| OutputError::Io { path: target, source: e.into_error() })?;
        staged.commit()
    }
}

impl Write for OutputFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.writer.flush()
    }
}

/// Writes `bytes` to `path` atomically (see [`OutputFile`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), OutputError> {
    let mut out = OutputFile::create(path)?;
    out.write_all(bytes).map_err(|source| OutputError::Io { path: path.to_owned(), source })?;
    out.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leftovers(dir: &Path) -> Vec<String> {
        std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.ends_with(".tmp~"))
            .collect()
    }

    #[test]
    fn a_committed_file_replaces_the_target_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub/out.json");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        assert!(leftovers(&dir.path().join("sub")).is_empty());
    }

    #[test]
    fn an_uncommitted_file_leaves_the_target_untouched_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.json");
        std::fs::write(&path, b"saved").unwrap();
        {
            let mut out = OutputFile::create(&path).unwrap();
            out.write_all(&[7u8; 200_000]).unwrap();
            assert_eq!(leftovers(dir.path()).len(), 1, "the stream goes to a temporary file");
            // Dropped here, as on any error before commit.
        }
        assert_eq!(std::fs::read(&path).unwrap(), b"saved");
        assert!(leftovers(dir.path()).is_empty());
    }

    #[test]
    fn outputs_that_would_lose_data_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join("in.txt");
        std::fs::write(&input, b"x").unwrap();
        let check = |p: &Path| check_output(p, FileKind::Other, &[&input], false);
        assert!(matches!(check(dir.path()), Err(OutputError::IsDirectory { .. })));
        assert!(matches!(check(&input), Err(OutputError::SameAsInput { .. })));
        // The same file through another name.
        let again = dir.path().join(".").join("in.txt");
        assert!(matches!(check(&again), Err(OutputError::SameAsInput { .. })));
        #[cfg(unix)]
        {
            let link = dir.path().join("link");
            std::os::unix::fs::symlink(&input, &link).unwrap();
            assert!(matches!(check(&link), Err(OutputError::Symlink { .. })));
            assert!(matches!(check(Path::new("/dev/null")), Err(OutputError::NotAFile { .. })));
        }
        let under_file = input.join("out.json");
        assert!(matches!(check(&under_file), Err(OutputError::ParentNotADirectory { .. })));
        assert!(check(&dir.path().join("new/deeper/out.json")).is_ok());
        assert!(check(&dir.path().join("other.txt")).is_ok());
    }

    #[test]
    fn a_crowdpatch_database_is_replaced_only_by_its_own_kind_or_with_force() {
        let dir = tempfile::tempdir().unwrap();
        let db = dir.path().join("lib.db");
        {
            let conn = rusqlite::Connection::open(&db).unwrap();
            conn.pragma_update(None, "application_id", LIBRARY_APPLICATION_ID).unwrap();
            conn.execute_batch("CREATE TABLE t (x)").unwrap();
        }
        assert_eq!(FileKind::of(&db), Some(FileKind::Library));
        assert!(matches!(
            check_output(&db, FileKind::City, &[], false),
            Err(OutputError::WouldReplace { found: FileKind::Library, writing: FileKind::City, .. })
        ));
        assert!(matches!(check_output(&db, FileKind::Other, &[], false), Err(OutputError::WouldReplace { .. })));
        assert!(check_output(&db, FileKind::City, &[], true).is_ok());
        assert!(check_output(&db, FileKind::Library, &[], false).is_ok());
        let text = dir.path().join("a.json");
        std::fs::write(&text, b"{}").unwrap();
        assert_eq!(FileKind::of(&text), Some(FileKind::Other));
        assert!(check_output(&text, FileKind::City, &[], false).is_ok());
    }
}
