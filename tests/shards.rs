//! Bakes spread over machines: `bake --shard I/N` and `merge` give the library one bake
//! gives, patch for patch (compared row by row in SQLite, not through the code that wrote
//! them); shards resume; and every way of mixing up shards is refused with nothing written.

mod common;

use std::path::{Path, PathBuf};

use common::cli::{crowdpatch, s, text};

const COUNT: &str = "12";

fn bake(dir: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let out = dir.join(name);
    let args = ["bake", "--template", "street", "--count", COUNT, "--seed", "9", "--threads", "1", "--out", s(&out)];
    let o = crowdpatch(&[&args[..], extra].concat());
    assert!(o.status.success(), "{}", text(&o));
    out
}

/// Every row of a table, as text (blobs in hex), ordered.
fn rows(path: &Path, sql: &str) -> Vec<String> {
    let conn = rusqlite::Connection::open(path).unwrap();
    let mut stmt = conn.prepare(sql).unwrap();
    let n = stmt.column_count();
    stmt.query_map([], |r| {
        Ok((0..n)
            .map(|i| match r.get_ref(i).unwrap() {
                rusqlite::types::ValueRef::Blob(b) => b.iter().map(|x| format!("{x:02x}")).collect(),
                v => format!("{v:?}"),
            })
            .collect::<Vec<String>>()
            .join("|"))
    })
    .unwrap()
    .collect::<Result<_, _>>()
    .unwrap()
}

fn patches(path: &Path) -> Vec<String> {
    rows(path, "SELECT id, template, key, walkers, data, crc FROM patches ORDER BY id")
}

#[test]
fn merged_shards_are_the_single_bake_patch_for_patch() {
    let dir = tempfile::tempdir().unwrap();
    let full = bake(dir.path(), "full.db", &[]);
    let shards: Vec<PathBuf> =
        (0..4).map(|i| bake(dir.path(), &format!("s{i}.db"), &["--shard", &format!("{i}/4")])).collect();
    // Each shard holds its slice of the ids only: 12 / 4 = 3 each.
    for (i, shard) in shards.iter().enumerate() {
        let ids = rows(shard, "SELECT id FROM patches ORDER BY id");
        assert_eq!(ids, (3 * i..3 * i + 3).map(|k| format!("Integer({k})")).collect::<Vec<_>>(), "shard {i}");
    }
    let merged = dir.path().join("merged.db");
    // Any order.
    let order = [&shards[2], &shards[0], &shards[3], &shards[1]].map(|p| s(p));
    let o = crowdpatch(&[&["merge"][..], &order, &["--out", s(&merged)]].concat());
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(patches(&merged), patches(&full), "every row, blob and checksum");
    assert_eq!(patches(&full).len(), 12);
    let meta = "SELECT key, value FROM meta ORDER BY key";
    assert_eq!(rows(&merged, meta), rows(&full, meta), "the merged file says it is a whole bake");
    let o = crowdpatch(&["verify", s(&merged)]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn a_shard_resumes_where_it_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let shard = bake(dir.path(), "s1.db", &["--shard", "1/2"]);
    let before = patches(&shard);
    // A bake killed after its first batch: the last ids are not there yet.
    rusqlite::Connection::open(&shard).unwrap().execute("DELETE FROM patches WHERE id >= 9", []).unwrap();
    assert_eq!(patches(&shard).len(), before.len() - 3);
    bake(dir.path(), "s1.db", &["--shard", "1/2"]);
    assert_eq!(patches(&shard), before);
}

#[test]
fn mixed_up_shards_are_refused_and_nothing_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let s0 = bake(d, "s0.db", &["--shard", "0/3"]);
    let s1 = bake(d, "s1.db", &["--shard", "1/3"]);
    let s2 = bake(d, "s2.db", &["--shard", "2/3"]);
    let other_seed = d.join("other.db");
    let o = crowdpatch(&[
        "bake",
        "--template",
        "street",
        "--count",
        COUNT,
        "--seed",
        "10",
        "--shard",
        "2/3",
        "--out",
        s(&other_seed),
    ]);
    assert!(o.status.success(), "{}", text(&o));
    let full = bake(d, "full.db", &[]);
    let halves = bake(d, "h1.db", &["--shard", "1/2"]);
    // A row of shard 0 slipped into shard 2's file (a valid row: its checksum covers its id).
    let stray = d.join("stray.db");
    std::fs::copy(&s2, &stray).unwrap();
    let conn = rusqlite::Connection::open(&stray).unwrap();
    conn.execute(&format!("ATTACH '{}' AS s0", s(&s0)), []).unwrap();
    conn.execute("INSERT INTO patches SELECT * FROM s0.patches WHERE id = 0", []).unwrap();
    drop(conn);

    // A shard's meta changed by hand: the meta checksum covers the shard row too.
    let forged = d.join("forged.db");
    std::fs::copy(&s1, &forged).unwrap();
    rusqlite::Connection::open(&forged)
        .unwrap()
        .execute("UPDATE meta SET value = '2/3 of 12' WHERE key = 'shard'", [])
        .unwrap();

    let out = d.join("merged.db");
    let before: Vec<_> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name()).collect();
    for (inputs, says) in [
        (vec![&s0, &s1], "shard 2/3 is missing"),
        (vec![&s0, &s1, &s1, &s2], "both are shard 1"),
        (vec![&s0, &s1, &other_seed], "seed 10, not 9"),
        (vec![&s0, &s1, &halves], "shard 1/2 of 12"),
        (vec![&s0, &full], "not a shard"),
        (vec![&s0, &s1, &stray], "patch 0 lies outside shard 2/3"),
        (vec![&s0, &s1, &forged], "a meta value was changed"),
    ] {
        let mut args = vec!["merge".to_string()];
        args.extend(inputs.iter().map(|p| s(p).to_string()));
        args.extend(["--out".to_string(), s(&out).to_string()]);
        let o = crowdpatch(&args.iter().map(String::as_str).collect::<Vec<_>>());
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{says}: {t}");
        assert!(t.contains(says), "{says}: {t}");
        assert_eq!(t.trim().lines().count(), 1, "one line: {t}");
        let after: Vec<_> = std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(after, before, "{says}: nothing written, no temporary file left");
    }
    // A shard is not resumed as a whole bake, nor as another shard.
    for extra in [&[][..], &["--shard", "0/4"][..]] {
        let args = ["bake", "--template", "street", "--count", COUNT, "--seed", "9", "--out", s(&s0)];
        let o = crowdpatch(&[&args[..], extra].concat());
        assert_eq!(o.status.code(), Some(2), "{}", text(&o));
        assert!(text(&o).contains("baked with shard 0/3 of 12"), "{}", text(&o));
    }
    // Merging into an existing file is refused.
    let o = crowdpatch(&["merge", s(&s0), s(&s1), s(&s2), "--out", s(&full)]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
}
