//! Nothing lost, damage noticed (issue 14): flipped bits that still decode, out-of-range meta
//! values and patches that do not fit their library are refused by every command that reads
//! them — verify, export and inspect — and by the asset database and the city file.

use std::path::Path;
use std::sync::Arc;

use crowdpatch::library::{LibraryError, LibraryStore};
use crowdpatch::patch::Patch;
use rusqlite::{Connection, params};

mod common;
use common::cli::{crowdpatch, s, text};

/// Bakes `count` street patches (seed 9) into `out` with the binary.
fn bake(out: &Path, count: &str) {
    let o = crowdpatch(&[
        "bake",
        "--template",
        "street",
        "--count",
        count,
        "--seed",
        "9",
        "--threads",
        "1",
        "--out",
        s(out),
    ]);
    assert!(o.status.success(), "{}", text(&o));
}

/// Flips the lowest bit of patch `id`'s seed inside its stored blob (the byte after the
/// length-prefixed template name), leaving every other column alone: the blob still decodes
/// and the patch still verifies — damage only a checksum can see.
fn flip_seed_bit(db: &Path, id: i64) {
    let conn = Connection::open(db).unwrap();
    let mut data: Vec<u8> = conn.query_row("SELECT data FROM patches WHERE id = ?1", [id], |r| r.get(0)).unwrap();
    let before: Patch = postcard::from_bytes(&data).unwrap();
    data[1 + before.template.len()] ^= 1;
    let after: Patch = postcard::from_bytes(&data).expect("the flipped blob still decodes");
    assert_ne!(after.seed, before.seed);
    assert!(crowdpatch::patch::verify(&after).is_ok(), "the flip must be invisible to verify()");
    conn.execute("UPDATE patches SET data = ?1 WHERE id = ?2", params![data, id]).unwrap();
}

/// Rewrites the library with patch `id` replaced (as tests/cli.rs does: the store never
/// overwrites a patch, so the file is rebuilt with the same meta and valid checksums).
fn replace_patch(db: &Path, id: u64, patch: &Patch) {
    let store = LibraryStore::open(db).unwrap();
    let meta = store.meta().clone();
    let patches: Vec<(u64, Patch)> = store
        .ids()
        .unwrap()
        .into_iter()
        .map(|i| (i, if i == id { patch.clone() } else { store.get(i).unwrap() }))
        .collect();
    drop(store);
    std::fs::remove_file(db).unwrap();
    let mut fresh = LibraryStore::create(db, &meta).unwrap();
    let refs: Vec<(u64, &Patch)> = patches.iter().map(|(i, p)| (*i, p)).collect();
    fresh.insert_batch(&refs).unwrap();
}

#[test]
fn a_flipped_bit_that_still_decodes_is_caught_by_verify_export_and_inspect() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.db");
    bake(&db, "2");
    flip_seed_bit(&db, 1);

    let v = crowdpatch(&["verify", s(&db)]);
    assert!(!v.status.success(), "{}", text(&v));
    assert!(text(&v).contains("patch 1") && text(&v).contains("checksum"), "{}", text(&v));

    let json = dir.path().join("out.json");
    let e = crowdpatch(&["export", s(&db), "--out", s(&json)]);
    assert!(!e.status.success(), "{}", text(&e));
    assert!(text(&e).contains("patch 1") && text(&e).contains("lib.db"), "{}", text(&e));
    assert!(!json.exists(), "export must write nothing");

    let i = crowdpatch(&["inspect", s(&db), "--patch", "1"]);
    assert!(!i.status.success(), "{}", text(&i));
    assert!(text(&i).contains("patch 1") && text(&i).contains("checksum"), "{}", text(&i));
    // The undamaged patch is still fine.
    assert!(crowdpatch(&["inspect", s(&db), "--patch", "0"]).status.success());
}

#[test]
fn a_library_with_period_minus_one_is_refused_on_open() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.db");
    bake(&db, "1");
    Connection::open(&db).unwrap().execute("UPDATE meta SET value = '-1' WHERE key = 'period'", []).unwrap();

    let err = LibraryStore::open_read_only(&db).unwrap_err();
    assert!(matches!(err, LibraryError::Corrupt { .. }), "{err}");
    assert!(err.to_string().contains("meta `period` = `-1`"), "{err}");

    let json = dir.path().join("out.json");
    let e = crowdpatch(&["export", s(&db), "--out", s(&json)]);
    assert!(!e.status.success(), "{}", text(&e));
    assert!(text(&e).contains("period") && text(&e).contains("-1"), "{}", text(&e));
    assert!(!json.exists(), "export must write nothing");
}

#[test]
fn export_refuses_a_patch_whose_limits_differ_from_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.db");
    bake(&db, "2");
    // Looser limits than the library's: the patch still verifies under its own limits.
    let mut p = LibraryStore::open_read_only(&db).unwrap().get(1).unwrap();
    p.limits.v_max += 0.5;
    assert!(crowdpatch::patch::verify(&p).is_ok());
    replace_patch(&db, 1, &p);

    let json = dir.path().join("out.json");
    let e = crowdpatch(&["export", s(&db), "--out", s(&json)]);
    assert!(!e.status.success(), "{}", text(&e));
    assert!(text(&e).contains("patch 1") && text(&e).contains("limits"), "{}", text(&e));
    assert!(!json.exists(), "export must write nothing");
    // verify and inspect say the same.
    let v = crowdpatch(&["verify", s(&db)]);
    assert!(!v.status.success() && text(&v).contains("patch 1: walker limits"), "{}", text(&v));
    let i = crowdpatch(&["inspect", s(&db), "--patch", "1"]);
    assert!(!i.status.success() && text(&i).contains("limits"), "{}", text(&i));
    // Exporting only the good patch works.
    let e = crowdpatch(&["export", s(&db), "--out", s(&json), "--patch", "0"]);
    assert!(e.status.success(), "{}", text(&e));
}

#[test]
fn inspect_list_lists_the_ids_and_missing_names_it() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.db");
    bake(&db, "3");
    let ids = LibraryStore::open_read_only(&db).unwrap().ids().unwrap();
    let o = crowdpatch(&["inspect", s(&db), "--list"]);
    assert!(o.status.success(), "{}", text(&o));
    let out = text(&o);
    for id in &ids {
        assert!(out.contains(&format!("patch {id}: template `street`")), "{out}");
    }
    assert!(out.contains(&format!("{} patches", ids.len())), "{out}");
    // One of --patch and --list is required.
    assert!(!crowdpatch(&["inspect", s(&db)]).status.success());
    // A missing id names the command that lists them.
    let o = crowdpatch(&["inspect", s(&db), "--patch", "99"]);
    assert!(!o.status.success());
    assert!(text(&o).contains("there is no patch 99") && text(&o).contains("inspect") && text(&o).contains("--list"));
}

#[test]
fn a_directory_as_library_path_says_directory() {
    let dir = tempfile::tempdir().unwrap();
    let lib = dir.path().join("lib.d");
    std::fs::create_dir(&lib).unwrap();
    let json = dir.path().join("out.json");
    for args in
        [vec!["verify", s(&lib)], vec!["inspect", s(&lib), "--patch", "0"], vec!["export", s(&lib), "--out", s(&json)]]
    {
        let o = crowdpatch(&args);
        let t = text(&o);
        assert!(!o.status.success(), "{args:?}: {t}");
        assert!(t.contains("is a directory") && !t.contains("disk I/O"), "{args:?}: {t}");
    }
    // The library API says so too, naming the path (by message: the test also runs on a
    // build without the typed variant, to show that it fails there).
    for err in [LibraryStore::open_read_only(&lib).unwrap_err(), LibraryStore::create(&lib, &meta()).unwrap_err()] {
        assert!(err.to_string().contains("lib.d: is a directory"), "{err}");
    }
}

fn meta() -> crowdpatch::library::LibraryMeta {
    crowdpatch::library::LibraryMeta {
        template: "street".into(),
        seed: 1,
        period: 10.0,
        config: crowdpatch::patch::GenerationConfig::default(),
        shard: None,
    }
}

#[test]
fn the_asset_database_detects_a_flipped_bit() {
    use crowdpatch::crowd::assets::HumanKind;
    use crowdpatch::crowd::assets::{Action, ArmAction, Catalogue};
    use crowdpatch::crowd::assets::{AssetDb, AssetDbError, Origin, build_assets, write_atomic};

    // A small catalogue that keeps the motion-kit rules (as the asset database's unit tests).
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
    let phone = c.skeletal.iter().find(|a| a.name == "walk_1.3ms_none_phone").unwrap().clone();
    c.rigid.push(phone.clone());
    c.impostor.push(phone);
    let assets = build_assets(&HumanKind::ALL, &c);

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("assets.db");
    write_atomic(&path, &assets).unwrap();
    // The lowest mantissa bit of one joint's bind translation: it still reads and keeps
    // every rule.
    let conn = Connection::open(&path).unwrap();
    let tx: f64 = conn.query_row("SELECT tx FROM template_joints WHERE rowid = 2", [], |r| r.get(0)).unwrap();
    conn.execute("UPDATE template_joints SET tx = ?1 WHERE rowid = 2", [f64::from_bits(tx.to_bits() ^ 1)]).unwrap();
    drop(conn);
    let err = AssetDb::open(&path).unwrap_err();
    assert!(matches!(err, AssetDbError::Corrupt { .. }), "{err}");
    assert!(err.to_string().contains("assets.db") && err.to_string().contains("checksum"), "{err}");
    // Damage is repaired by rebuilding, as for any damaged asset database.
    let db = AssetDb::open_or_build_with(&path, || assets.clone()).unwrap();
    assert!(matches!(db.origin, Origin::RebuiltCorrupt(_)), "{:?}", db.origin);
}

#[test]
fn the_city_file_detects_a_flipped_bit() {
    use crowdpatch::world::{CityStoreError, Placed, open_city, save_city};

    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.db");
    bake(&db, "1");
    let patch = Arc::new(LibraryStore::open_read_only(&db).unwrap().get(0).unwrap());
    let cells: Vec<Placed> = (0..2)
        .map(|i| Placed {
            id: i,
            patch: Arc::clone(&patch),
            origin: glam::DVec2::new(20.0 * i as f64, 0.0),
            neighbours: vec![None; patch.polygon.len()],
        })
        .collect();
    let city = dir.path().join("city.db");
    save_city(&city, &cells, &[("seed", "1".into())]).unwrap();
    assert_eq!(open_city(&city).unwrap().len(), 2);

    let conn = Connection::open(&city).unwrap();
    let mut data: Vec<u8> = conn.query_row("SELECT data FROM cells WHERE id = 1", [], |r| r.get(0)).unwrap();
    data[1 + patch.template.len()] ^= 1;
    let flipped: Patch = postcard::from_bytes(&data).expect("still decodes");
    assert!(crowdpatch::patch::verify(&flipped).is_ok());
    conn.execute("UPDATE cells SET data = ?1 WHERE id = 1", [data]).unwrap();
    drop(conn);
    let err = open_city(&city).unwrap_err();
    assert!(matches!(err, CityStoreError::Corrupt { .. }), "{err}");
    assert!(err.to_string().contains("city.db") && err.to_string().contains("cell 1"), "{err}");
}
