//! Tests of the library file: round trips, refusals of foreign, damaged and newer files,
//! checksums, schema 1.

use std::path::Path;
use std::sync::OnceLock;

use rusqlite::{Connection, params};

use super::checksum::row_checksum;
use super::error::LibraryError;
use super::key::patch_key;
use super::meta::LibraryMeta;
use super::open::LibraryStore;
use super::schema::SCHEMA_VERSION;
use crate::library::bake::{BakeOptions, bake_id};
use crate::patch::{GenerationConfig, Patch};
use crate::template::DataSet;

const PERIOD: f64 = 10.0;

fn meta() -> LibraryMeta {
    LibraryMeta { template: "street".into(), seed: 7, period: PERIOD, config: GenerationConfig::default(), shard: None }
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
            x = crate::seed::mix(x, 0);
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
    assert!(matches!(check.problems.first(), Some(crate::library::check::Unfit::Limits { .. })), "{check:?}");
}
