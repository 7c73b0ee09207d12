//! The street's patch cache (`street --library FILE`, by default a file per world in the
//! user's cache folder): a warm start reads its patches instead of generating them and plays
//! exactly the same world; a damaged patch is generated again;
//! a cache of another world or a damaged file is rebuilt; a file that is not a cache is never
//! touched.

mod common;

use std::path::Path;

use common::cli::{crowdpatch, crowdpatch_with_cache, s, text};

/// A headless run's JSON report.
fn run(cache: &Path, extra: &[&str]) -> serde_json::Value {
    let args = ["street", "--headless", "--duration", "8", "--fast", "--json", "--library", s(cache)];
    let o = crowdpatch(&[&args[..], extra].concat());
    assert!(o.status.success(), "{}", text(&o));
    serde_json::from_str(String::from_utf8_lossy(&o.stdout).lines().next().unwrap()).unwrap()
}

/// What the world did (not how its patches were found).
fn world(r: &serde_json::Value) -> Vec<u64> {
    [
        "walkers_alive",
        "walkers_alive_max",
        "handoffs",
        "walkers_entered",
        "walkers_left",
        "patches_loaded",
        "broken_links",
    ]
    .iter()
    .map(|k| r[k].as_u64().unwrap_or_else(|| panic!("{k} in {r}")))
    .collect()
}

fn count(r: &serde_json::Value, k: &str) -> u64 {
    r[k].as_u64().unwrap()
}

#[test]
fn a_warm_start_reads_the_patches_and_plays_the_same_world() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("street.cache");
    let cold = run(&cache, &[]);
    assert!(count(&cold, "patches_generated") > 20, "{cold}");
    assert_eq!(count(&cold, "patches_from_cache"), 0);
    let warm = run(&cache, &[]);
    // A patch still generating when the cold run ended was never stored: a few may remain.
    assert!(count(&warm, "patches_generated") <= count(&cold, "patches_generated") / 10, "{warm}");
    assert!(count(&warm, "patches_from_cache") >= count(&cold, "patches_generated") * 9 / 10, "{warm}");
    assert_eq!(world(&warm), world(&cold), "the cache changes how soon, never what");

    // One patch's bytes damaged in the file: its checksum fails, it is generated again.
    let conn = rusqlite::Connection::open(&cache).unwrap();
    let n = conn
        .execute(
            "UPDATE patches SET data = CAST(substr(data, 1, 40) || x'ff' || substr(data, 42) AS BLOB) WHERE rowid = 1",
            [],
        )
        .unwrap();
    assert_eq!(n, 1);
    drop(conn);
    let mended = run(&cache, &[]);
    assert!(count(&mended, "patches_generated") >= 1, "{mended}");
    assert_eq!(world(&mended), world(&cold));
}

#[test]
fn a_cache_of_another_world_or_a_damaged_one_is_rebuilt_never_trusted() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("street.cache");
    let seed1 = run(&cache, &[]);
    // Another seed: another world; nothing of seed 1 is played.
    let o = crowdpatch(&["street", "--headless", "--duration", "8", "--fast", "--library", s(&cache), "--seed", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("rebuilt (written for another world"), "{}", text(&o));
    let seed2 = run(&cache, &["--seed", "2"]);
    assert!(count(&seed2, "patches_from_cache") > 0);
    assert_ne!(world(&seed2), world(&seed1));
    // Truncated: the header still says cache, the rest is gone.
    let bytes = std::fs::read(&cache).unwrap();
    std::fs::write(&cache, &bytes[..1024.min(bytes.len())]).unwrap();
    let o = crowdpatch(&["street", "--headless", "--duration", "2", "--fast", "--library", s(&cache)]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("rebuilt"), "{}", text(&o));
}

#[test]
fn a_file_that_is_not_a_cache_is_refused_and_left_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let notes = dir.path().join("notes.txt");
    std::fs::write(&notes, "my notes\n").unwrap();
    let lib = dir.path().join("lib.db");
    let o = crowdpatch(&["bake", "--template", "street", "--count", "1", "--out", s(&lib)]);
    assert!(o.status.success(), "{}", text(&o));
    let before = std::fs::read(&lib).unwrap();
    for (path, says) in [(&notes, "not a crowdpatch patch cache"), (&lib, "patch library")] {
        let o = crowdpatch(&["street", "--headless", "--duration", "1", "--fast", "--library", s(path)]);
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains(says), "{}", text(&o));
    }
    assert_eq!(std::fs::read_to_string(&notes).unwrap(), "my notes\n");
    assert_eq!(std::fs::read(&lib).unwrap(), before);
}

/// The cache files under `dir` (recursively), sorted.
fn files_under(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut found = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else { return found };
    for e in entries {
        let p = e.unwrap().path();
        if p.is_dir() {
            found.extend(files_under(&p));
        } else if p.extension().is_some_and(|x| x == "db") {
            found.push(p);
        }
    }
    found.sort();
    found
}

/// A headless run's JSON report with `cache` as the user's cache folder.
fn run_in(cache: &Path, extra: &[&str]) -> serde_json::Value {
    let args = ["street", "--headless", "--duration", "8", "--fast", "--json"];
    let o = crowdpatch_with_cache(&[&args[..], extra].concat(), cache);
    assert!(o.status.success(), "{}", text(&o));
    serde_json::from_str(String::from_utf8_lossy(&o.stdout).lines().next().unwrap()).unwrap()
}

#[test]
fn without_a_file_named_the_patches_persist_in_the_users_cache_folder_one_file_per_world() {
    let dir = tempfile::tempdir().unwrap();
    let xdg = dir.path().join("xdg");
    let cold = run_in(&xdg, &[]);
    let files = files_under(&xdg);
    assert_eq!(files.len(), 1, "{files:?}");
    assert!(files[0].starts_with(xdg.join("crowdpatch")), "{files:?}");
    let warm = run_in(&xdg, &[]);
    assert!(count(&warm, "patches_from_cache") >= count(&cold, "patches_generated") * 9 / 10, "{warm}");
    assert_eq!(world(&warm), world(&cold), "the cache changes how soon, never what");
    // Another world gets a file of its own: the first world's stays warm.
    run_in(&xdg, &["--seed", "2"]);
    assert_eq!(files_under(&xdg).len(), 2);
    let again = run_in(&xdg, &[]);
    assert!(count(&again, "patches_from_cache") >= count(&cold, "patches_generated") * 9 / 10, "{again}");
    // `--no-library`: everything generated, nothing read or written.
    let before: Vec<_> = files_under(&xdg).iter().map(|f| std::fs::read(f).unwrap().len()).collect();
    let memory = run_in(&xdg, &["--no-library"]);
    assert_eq!(count(&memory, "patches_from_cache"), 0, "{memory}");
    assert!(count(&memory, "patches_generated") > 20, "{memory}");
    assert_eq!(files_under(&xdg).len(), 2);
    assert_eq!(files_under(&xdg).iter().map(|f| std::fs::read(f).unwrap().len()).collect::<Vec<_>>(), before);
    // A relative XDG_CACHE_HOME is ignored (the XDG rule): HOME's .cache is used instead.
    let home = dir.path().join("home");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_crowdpatch"))
        .args(["street", "--headless", "--duration", "1", "--fast"])
        .env("XDG_CACHE_HOME", "relative/cache")
        .env("HOME", &home)
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(files_under(&home.join(".cache").join("crowdpatch")).len(), 1, "{}", text(&o));
    assert!(!dir.path().join("relative").exists());
}
