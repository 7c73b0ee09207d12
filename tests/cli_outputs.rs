//! Issue 14, "data lost" and "misleading or silent": every output path is checked before any
//! work, nothing saved is replaced by a file of another kind, a failed write leaves nothing
//! behind, and errors say what went wrong once.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

mod common;
use common::cli::{copy_data, crowdpatch, s, text};

/// A small street library, baked once for every test here (tests copy it).
fn library() -> &'static Path {
    static LIB: OnceLock<(tempfile::TempDir, PathBuf)> = OnceLock::new();
    let (_, path) = LIB.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("lib.db");
        let o = crowdpatch(&["bake", "--template", "street", "--count", "4", "--seed", "5", "--out", s(&path)]);
        assert!(o.status.success(), "{}", text(&o));
        (dir, path)
    });
    path
}

/// A private copy of the library in `dir`, and its bytes.
fn copy_library(dir: &Path) -> (PathBuf, Vec<u8>) {
    let path = dir.join("mine.db");
    std::fs::copy(library(), &path).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    (path, bytes)
}

/// Names in `dir` that look like temporary files.
fn temporaries(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect()
}

#[test]
fn export_and_inspect_refuse_to_overwrite_their_own_library() {
    let dir = tempfile::tempdir().unwrap();
    let (lib, bytes) = copy_library(dir.path());
    let o = crowdpatch(&["export", s(&lib), "--out", s(&lib)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("also an input"), "{}", text(&o));
    // Through another name for the same file, too.
    let again = dir.path().join(".").join("mine.db");
    let o = crowdpatch(&["export", s(&lib), "--out", s(&again)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o = crowdpatch(&["inspect", s(&lib), "--patch", "0", "--svg", s(&lib)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert_eq!(std::fs::read(&lib).unwrap(), bytes, "the library is untouched");
    // An export may not replace a library of its own either.
    let other = dir.path().join("other.db");
    std::fs::copy(library(), &other).unwrap();
    let o = crowdpatch(&["export", s(&lib), "--out", s(&other)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("patch library"), "{}", text(&o));
    assert_eq!(std::fs::read(&other).unwrap(), bytes);
}

#[test]
fn city_does_not_replace_a_patch_library_unless_forced() {
    let dir = tempfile::tempdir().unwrap();
    let (lib, bytes) = copy_library(dir.path());
    let map = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/blocks.geojson");
    let o = crowdpatch(&["city", "--map", s(&map), "--out", s(&lib)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("patch library") && text(&o).contains("--force"), "{}", text(&o));
    assert_eq!(std::fs::read(&lib).unwrap(), bytes);
    assert!(!dir.path().join("mine.svg").exists(), "refused before any work");
    let o = crowdpatch(&["city", "--map", s(&map), "--out", s(&lib), "--force"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_ne!(std::fs::read(&lib).unwrap(), bytes, "--force replaces it");
    // --svg naming the map is refused too.
    let out = dir.path().join("c.db");
    let o = crowdpatch(&["city", "--map", s(&map), "--out", s(&out), "--svg", s(&map)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}

#[cfg(unix)]
#[test]
fn links_devices_pipes_and_directories_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let lib = library();
    let target = dir.path().join("target.json");
    std::fs::write(&target, b"kept").unwrap();
    let link = dir.path().join("link.json");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let o = crowdpatch(&["export", s(lib), "--out", s(&link)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("symbolic link"), "{}", text(&o));
    assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink(), "the link is still a link");
    assert_eq!(std::fs::read(&target).unwrap(), b"kept");

    let fifo = dir.path().join("pipe");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    let o = crowdpatch(&["export", s(lib), "--out", s(&fifo)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("not a regular file"), "{}", text(&o));
    use std::os::unix::fs::FileTypeExt;
    assert!(std::fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo(), "the pipe is still a pipe");

    let sub = dir.path().join("sub");
    std::fs::create_dir(&sub).unwrap();
    let o = crowdpatch(&["export", s(lib), "--out", s(&sub)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("is a directory"), "{}", text(&o));
    assert!(temporaries(dir.path()).is_empty(), "{:?}", temporaries(dir.path()));
    let o = crowdpatch(&["export-world", "--street", "--from", "0", "--to", "8", "--out", s(&sub)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(temporaries(dir.path()).is_empty(), "{:?}", temporaries(dir.path()));
}

/// A write that fails half-way (here: the file-size limit, as a full disk would) leaves the
/// old file as it was and no temporary file behind.
#[cfg(unix)]
#[test]
fn a_write_that_fails_half_way_leaves_nothing_behind() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.json");
    std::fs::write(&out, b"saved").unwrap();
    // SIGXFSZ ignored, so the write past 64 KiB fails with EFBIG instead of killing us.
    let script = format!(
        "trap '' XFSZ; ulimit -f 64; exec '{}' export '{}' --out '{}'",
        env!("CARGO_BIN_EXE_crowdpatch"),
        s(library()),
        s(&out)
    );
    let o = Command::new("sh").arg("-c").arg(&script).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("out.json"), "{}", text(&o));
    assert_eq!(std::fs::read(&out).unwrap(), b"saved");
    assert!(temporaries(dir.path()).is_empty(), "{:?}", temporaries(dir.path()));
}

#[test]
fn an_export_of_the_same_patch_twice_writes_it_once() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.json");
    let o = crowdpatch(&["export", s(library()), "--out", s(&out), "--patch", "1", "--patch", "1", "--patch", "0"]);
    assert!(o.status.success(), "{}", text(&o));
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let ids: Vec<u64> = doc["patches"].as_array().unwrap().iter().map(|p| p["id"].as_u64().unwrap()).collect();
    assert_eq!(ids, [1, 0], "in the order asked, each once");
}

#[test]
fn an_error_says_its_cause_once() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nothere.db");
    let o = crowdpatch(&["verify", s(&missing)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(err.lines().count(), 1, "{err}");
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
    assert_eq!(err.matches("nothere.db").count(), 1, "{err}");
}

/// A name a data file gives with a line break in it (`"a\nb"`) still makes a one-line error.
#[test]
fn an_error_is_one_line_whatever_a_file_names() {
    let dir = tempfile::tempdir().unwrap();
    copy_data(dir.path());
    let template = dir.path().join("templates/crossing.ron");
    let shipped = std::fs::read_to_string(&template).unwrap();
    assert!(shipped.contains("\"street_sparse\""));
    std::fs::write(&template, shipped.replacen("\"street_sparse\"", "\"a\\nb\"", 1)).unwrap();
    let out = dir.path().join("lib.db");
    let o = crowdpatch(&["--data", s(dir.path()), "bake", "--template", "crossing", "--count", "1", "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("a\\nb"), "the name is shown escaped: {err}");
}

/// The largest resident size a child process reaches, polled from /proc until it exits.
#[cfg(target_os = "linux")]
fn peak_rss_kib(mut child: std::process::Child) -> (std::process::ExitStatus, u64) {
    let status_path = format!("/proc/{}/status", child.id());
    let mut peak = 0;
    loop {
        if let Ok(text) = std::fs::read_to_string(&status_path) {
            // VmHWM: the high-water mark of the resident set, kept by the kernel itself.
            for line in text.lines().filter(|l| l.starts_with("VmHWM:") || l.starts_with("VmRSS:")) {
                let kib: u64 = line.split_whitespace().nth(1).and_then(|v| v.parse().ok()).unwrap_or(0);
                peak = peak.max(kib);
            }
        }
        if let Some(status) = child.try_wait().unwrap() {
            return (status, peak);
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

/// `--sample-dt 0.001` makes a document many times the size of the library: it is streamed,
/// so the process never holds it (it used to build it whole: a 2.7 GB document took 4 GB).
#[cfg(target_os = "linux")]
#[test]
fn a_fine_export_is_streamed_not_held_in_memory() {
    let dir = tempfile::tempdir().unwrap();
    let lib = dir.path().join("lib.db");
    let o = crowdpatch(&["bake", "--template", "street", "--count", "24", "--seed", "3", "--out", s(&lib)]);
    assert!(o.status.success(), "{}", text(&o));
    let out = dir.path().join("fine.json");
    let child = Command::new(env!("CARGO_BIN_EXE_crowdpatch"))
        .args(["export", s(&lib), "--out", s(&out), "--sample-dt", "0.001"])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let (status, peak_kib) = peak_rss_kib(child);
    assert!(status.success());
    let size_kib = std::fs::metadata(&out).unwrap().len() / 1024;
    assert!(size_kib > 60_000, "the document is large: {size_kib} KiB");
    assert!(peak_kib > 0, "the peak was read");
    assert!(peak_kib < size_kib / 2, "peak resident {peak_kib} KiB for a {size_kib} KiB document");
}

/// A city build killed half way resumes from its journal and writes the city an unbroken
/// build writes (every cell's patch, compared cell by cell); the journal is gone after.
fn city_command() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_crowdpatch"));
    c.env("XDG_CACHE_HOME", std::env::temp_dir());
    c
}

#[test]
fn a_killed_city_build_resumes_from_its_journal_and_writes_the_same_city() {
    let dir = tempfile::tempdir().unwrap();
    let map = concat!(env!("CARGO_MANIFEST_DIR"), "/maps/district.geojson");
    let (whole, broken) = (dir.path().join("whole.db"), dir.path().join("broken.db"));
    let out = city_command().args(["city", "--map", map, "--out"]).arg(&whole).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!crowdpatch::world::CityJournal::path_for(&whole).exists(), "the journal goes once the city is written");

    // Killed once the journal holds some cells (polled read-only while the build writes).
    let journal = crowdpatch::world::CityJournal::path_for(&broken);
    let mut child = city_command()
        .args(["city", "--map", map, "--out"])
        .arg(&broken)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    let saved = loop {
        let n = rusqlite::Connection::open_with_flags(&journal, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
            .and_then(|c| c.query_row("SELECT count(*) FROM done", [], |r| r.get::<_, i64>(0)))
            .unwrap_or(0);
        if n >= 256 || std::time::Instant::now() > deadline {
            break n;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(saved >= 256, "the journal held {saved} cells before the kill");
    assert!(!broken.exists(), "a killed build writes no city");

    let out = city_command().args(["city", "--map", map, "--out"]).arg(&broken).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("resumed an interrupted build:"), "{stderr}");
    assert!(!journal.exists());
    let (a, b) = (crowdpatch::world::open_city(&whole).unwrap(), crowdpatch::world::open_city(&broken).unwrap());
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((x.id, x.origin, &x.neighbours), (y.id, y.origin, &y.neighbours));
        assert!(x.patch == y.patch, "cell {} differs after the resume", x.id);
    }
}
