//! End-to-end tests of the `crowdpatch` binary: bake, verify, inspect, export, and clear
//! errors (non-zero exit, no panic) on bad files.

use std::path::Path;
use std::process::{Command, Output};

mod common;
use common::cli::{copy_data, crowdpatch, text};

fn bake(out: &Path, count: &str, threads: &str) -> Output {
    crowdpatch(&[
        "bake",
        "--template",
        "street",
        "--count",
        count,
        "--seed",
        "9",
        "--threads",
        threads,
        "--out",
        out.to_str().unwrap(),
        "--json",
    ])
}

#[test]
fn bake_is_deterministic_across_thread_counts_and_verifies() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.db"), dir.path().join("b.db"));
    let oa = bake(&a, "12", "1");
    assert!(oa.status.success(), "{}", text(&oa));
    let ob = bake(&b, "12", "2");
    assert!(ob.status.success(), "{}", text(&ob));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "same seed, different thread count: same bytes");
    // --json prints one JSON object with the timing summary.
    let summary: serde_json::Value = serde_json::from_slice(&oa.stdout).expect("one JSON object");
    for key in ["ms_median", "ms_p99", "count", "walkers_present_mean"] {
        assert!(summary.get(key).is_some(), "summary lacks {key}: {summary}");
    }
    assert_eq!(summary["count"], 12);
    let v = crowdpatch(&["verify", a.to_str().unwrap()]);
    assert!(v.status.success(), "{}", text(&v));
    assert!(text(&v).contains("12 patches verified, 0 with violations"), "{}", text(&v));
}

#[test]
fn inspect_draws_and_export_writes_the_schema() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.db");
    assert!(bake(&db, "3", "0").status.success());
    let svg = dir.path().join("p.svg");
    let o = crowdpatch(&["inspect", db.to_str().unwrap(), "--patch", "0", "--svg", svg.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let drawing = std::fs::read_to_string(&svg).unwrap();
    assert!(drawing.starts_with("<svg") && drawing.contains("<line"));
    let json = dir.path().join("patches.json");
    let o = crowdpatch(&["export", db.to_str().unwrap(), "--out", json.to_str().unwrap(), "--sample-dt", "0.05"]);
    assert!(o.status.success(), "{}", text(&o));
    let doc: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(doc["format"], "crowdpatch-export");
    assert_eq!(doc["version"], 1);
    assert_eq!(doc["period"], 10.0);
    assert_eq!(doc["patches"].as_array().unwrap().len(), 3);
    let p = &doc["patches"][0];
    for key in ["id", "template", "origin", "polygon", "faces", "static", "endogenous", "exogenous"] {
        assert!(p.get(key).is_some(), "patch lacks {key}");
    }
    let ex = &p["exogenous"][0];
    let samples = ex["samples"].as_array().unwrap();
    assert!(samples.len() > 10 && samples[0].as_array().unwrap().len() == 3);
    assert!(["in", "out"].contains(&p["faces"][0]["points"][0]["dir"].as_str().unwrap_or("in")));
}

#[test]
fn bad_files_get_clear_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.db");
    std::fs::write(&junk, b"this is not a database, just some bytes to confuse SQLite").unwrap();
    for cmd in [vec!["verify", junk.to_str().unwrap()], vec!["inspect", junk.to_str().unwrap(), "--patch", "0"]] {
        let o = crowdpatch(&cmd);
        assert!(!o.status.success());
        let t = text(&o);
        assert!(t.contains("junk.db") && !t.contains("panicked"), "{t}");
    }
    let missing = dir.path().join("missing.db");
    let o = crowdpatch(&["verify", missing.to_str().unwrap()]);
    assert!(!o.status.success() && text(&o).contains("missing.db"));
    assert!(!missing.exists(), "verify must not create files");
    // A bake into an existing library of other settings refuses and keeps the file.
    let db = dir.path().join("lib.db");
    assert!(bake(&db, "2", "1").status.success());
    let before = std::fs::read(&db).unwrap();
    let o =
        crowdpatch(&["bake", "--template", "street", "--count", "2", "--seed", "10", "--out", db.to_str().unwrap()]);
    assert!(!o.status.success(), "{}", text(&o));
    assert_eq!(before, std::fs::read(&db).unwrap());
    let o =
        crowdpatch(&["bake", "--template", "nope", "--count", "2", "--out", dir.path().join("x.db").to_str().unwrap()]);
    assert!(!o.status.success() && text(&o).contains("street"), "{}", text(&o));
}

#[test]
fn verify_fails_on_a_damaged_patch() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.db");
    assert!(bake(&db, "2", "1").status.success());
    // Damage patch 1 through the library API: move one knot by 30 cm.
    let mut store = crowdpatch::library::LibraryStore::open(&db).unwrap();
    let mut p = store.get(1).unwrap();
    p.trajectories[0].points[5].x += 0.3;
    drop(store);
    replace_patch(&db, 1, &p);
    let o = crowdpatch(&["verify", db.to_str().unwrap()]);
    assert!(!o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("patch 1:"), "{}", text(&o));
    store = crowdpatch::library::LibraryStore::open(&db).unwrap();
    assert_eq!(store.count().unwrap(), 2);
}

/// Rewrites the library with patch `id` replaced (the store never overwrites a patch, so the
/// file is rebuilt with the same meta).
fn replace_patch(db: &Path, id: u64, patch: &crowdpatch::patch::Patch) {
    let store = crowdpatch::library::LibraryStore::open(db).unwrap();
    let meta = store.meta().clone();
    let patches: Vec<(u64, crowdpatch::patch::Patch)> = store
        .ids()
        .unwrap()
        .into_iter()
        .map(|i| (i, if i == id { patch.clone() } else { store.get(i).unwrap() }))
        .collect();
    drop(store);
    std::fs::remove_file(db).unwrap();
    let mut fresh = crowdpatch::library::LibraryStore::create(db, &meta).unwrap();
    let refs: Vec<(u64, &crowdpatch::patch::Patch)> = patches.iter().map(|(i, p)| (*i, p)).collect();
    fresh.insert_batch(&refs).unwrap();
}

#[test]
fn a_killed_bake_keeps_what_it_committed_and_resumes() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.db");
    let args = [
        "bake",
        "--template",
        "crossing",
        "--count",
        "4000",
        "--seed",
        "3",
        "--threads",
        "1",
        "--out",
        db.to_str().unwrap(),
    ];
    let mut child = Command::new(env!("CARGO_BIN_EXE_crowdpatch"))
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until at least one chunk is committed, then kill the bake mid-run (SIGKILL: no
    // chance to clean up).
    let started = std::time::Instant::now();
    loop {
        let committed =
            crowdpatch::library::LibraryStore::open_read_only(&db).ok().and_then(|s| s.count().ok()).unwrap_or(0);
        if committed >= 64 || started.elapsed().as_secs() > 120 {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    let _ = child.wait();
    let store =
        crowdpatch::library::LibraryStore::open_read_only(&db).expect("the killed bake left a readable library");
    let kept = store.count().unwrap();
    assert!((64..4000).contains(&kept), "kept {kept}");
    assert_eq!(kept % 64, 0, "only whole committed chunks are kept");
    drop(store);
    let v = crowdpatch(&["verify", db.to_str().unwrap()]);
    assert!(v.status.success(), "{}", text(&v));
    // The same command resumes and ends with the patches of an uninterrupted bake.
    let small =
        ["bake", "--template", "crossing", "--count", &(kept + 10).to_string(), "--seed", "3", "--threads", "1"];
    let o = crowdpatch(&[&small[..], &["--out", db.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let fresh = dir.path().join("fresh.db");
    let o = crowdpatch(&[&small[..], &["--out", fresh.to_str().unwrap()]].concat());
    assert!(o.status.success(), "{}", text(&o));
    let (a, b) = (
        crowdpatch::library::LibraryStore::open_read_only(&db).unwrap(),
        crowdpatch::library::LibraryStore::open_read_only(&fresh).unwrap(),
    );
    assert_eq!(a.ids().unwrap(), b.ids().unwrap());
    for id in a.ids().unwrap() {
        assert_eq!(a.get(id).unwrap(), b.get(id).unwrap(), "patch {id}");
    }
}

#[test]
fn headless_street_reports_every_counter_and_loses_no_walker() {
    // Paced to real time at walking speed: a patch is requested seconds before it is in view.
    let o = crowdpatch(&["street", "--headless", "--duration", "3", "--camera-speed", "1.5", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    for key in [
        "patches_loaded",
        "patches_generated",
        "patches_evicted",
        "library_hits",
        "library_misses",
        "generation_ms_p50",
        "generation_ms_p99",
        "walkers_alive",
        "handoffs",
    ] {
        assert!(r[key].is_number(), "{key} missing: {r}");
    }
    assert!(r["patches_loaded"].as_u64().unwrap() > 100, "{r}");
    assert!(r["walkers_alive"].as_u64().unwrap() > 100, "{r}");
    assert!(r["handoffs"].as_u64().unwrap() > 0, "{r}");
    for zero in ["walkers_lost", "walkers_duplicated", "broken_links", "not_ready_steps"] {
        assert_eq!(r[zero].as_u64(), Some(0), "{zero}: {r}");
    }
    let o = crowdpatch(&["street", "--duration", "3"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("--headless"), "{}", text(&o));
}

#[test]
fn city_builds_exports_and_rejects_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let map = Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/blocks.geojson");
    let db = dir.path().join("city.db");
    let o = crowdpatch(&["city", "--map", map.to_str().unwrap(), "--out", db.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    for word in ["buildings", "cells", "patches", "walkers", "time"] {
        assert!(text(&o).contains(word), "{word}: {}", text(&o));
    }
    assert!(std::fs::read_to_string(db.with_extension("svg")).unwrap().contains("<polyline"));
    let json = dir.path().join("city.json");
    let o = crowdpatch(&["export-world", "--city", db.to_str().unwrap(), "--out", json.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let links = doc["links"].as_array().unwrap();
    assert!(links.len() > 100);
    assert!(links[0]["from"].as_array().unwrap().len() == 2 && links[0]["to"].as_array().unwrap().len() == 2);
    // A street stretch too.
    let o = crowdpatch(&["export-world", "--street", "--from", "-16", "--to", "16", "--out", json.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(doc["patches"].as_array().unwrap().len(), 16);
    assert!(doc["patches"][0]["origin"][0].as_f64().unwrap() < 0.0);
    // Bad input: a clear one-line error and exit 2, never a panic.
    let bad = dir.path().join("bad.geojson");
    std::fs::write(&bad, "{\"type\": \"FeatureCollection\",\n \"features\": [oops]}").unwrap();
    let o = crowdpatch(&["city", "--map", bad.to_str().unwrap(), "--out", dir.path().join("x.db").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("bad.geojson:2:"), "{}", text(&o));
    assert!(!dir.path().join("x.db").exists());
    let o = crowdpatch(&["export-world", "--city", bad.to_str().unwrap(), "--out", json.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(!text(&o).contains("panicked"), "{}", text(&o));
}

#[test]
fn world_report_writes_its_tables_and_plot() {
    let dir = tempfile::tempdir().unwrap();
    let o = crowdpatch(&["report", "world", "--distance", "200", "--out", dir.path().to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let md = std::fs::read_to_string(dir.path().join("world.md")).unwrap();
    assert!(md.contains("| variants per edge |") && md.contains("| view ahead (m) |"), "{md}");
    assert!(std::fs::metadata(dir.path().join("world.png")).unwrap().len() > 1000);
}

#[test]
fn assets_report_builds_the_database_once_and_reports_table_7_1() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("assets.db");
    let o = crowdpatch(&["report", "assets", "--db", db.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
    assert_eq!(r["representations"].as_array().unwrap().len(), 3, "{r}");
    assert!(r["load_seconds"].as_f64().is_some(), "{r}");
    let before = std::fs::metadata(&db).unwrap().modified().unwrap();
    // The second run opens the cached file instead of building it again.
    let o = crowdpatch(&["report", "assets", "--db", db.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(std::fs::metadata(&db).unwrap().modified().unwrap(), before);
    // A foreign file is reported, not overwritten.
    let foreign = dir.path().join("foreign.db");
    std::fs::write(&foreign, b"definitely not an asset database, not even SQLite").unwrap();
    let o = crowdpatch(&["report", "assets", "--db", foreign.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("foreign.db"), "{}", text(&o));
    assert_eq!(std::fs::read(&foreign).unwrap(), b"definitely not an asset database, not even SQLite");
}

/// Exit 2 at once, nothing written, and an error naming `flag` and `range`.
fn refused(args: &[&str], flag: &str, range: &str) -> String {
    let started = std::time::Instant::now();
    let o = crowdpatch(args);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {t}");
    assert!(started.elapsed().as_secs() < 30, "{args:?} took {:?}", started.elapsed());
    assert_eq!(t.lines().count(), 1, "one line: {t}");
    assert!(t.starts_with("error:") && t.contains(flag) && t.contains(range), "{args:?}: {t}");
    assert!(!t.contains("panicked"), "{t}");
    t
}

#[test]
fn out_of_range_flags_exit_2_at_once_naming_the_flag_and_writing_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let db = dir.path().join("lib.db");
    let out = db.to_str().unwrap();
    // A period of a nanosecond was accepted and ran for ever.
    let bake = |extra: &[&'static str]| {
        let mut args = vec!["bake", "--template", "street", "--count", "2", "--out", out];
        args.extend_from_slice(extra);
        args
    };
    refused(&bake(&["--period", "1e-9"]), "--period", "[2, 60] s");
    refused(&bake(&["--period", "NaN"]), "--period", "[2, 60] s");
    refused(&bake(&["--period", "inf"]), "--period", "[2, 60] s");
    refused(&bake(&["--period", "ten"]), "--period", "[2, 60] s");
    refused(&bake(&["--step", "0"]), "--step", "[0.01, 0.5] s");
    refused(&bake(&["--step", "-0.1"]), "--step", "[0.01, 0.5] s");
    refused(&bake(&["--threads", "100000"]), "--threads", "0..=256");
    refused(&["bake", "--template", "street", "--count", "0", "--out", out], "--count", "1..=1000000");
    assert!(!db.exists(), "nothing may be written");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "not even a temporary file");

    let json = dir.path().join("w.json");
    let json = json.to_str().unwrap();
    refused(&["street", "--headless", "--duration", "NaN"], "--duration", "[0, 86400] s");
    refused(&["street", "--headless", "--camera-speed", "-1e9"], "--camera-speed", "[-1000, 1000] m/s");
    refused(&["street", "--headless", "--view-distance", "-5"], "--view-distance", "[8, 10000] m");
    refused(&["street", "--headless", "--threads", "100000"], "--threads", "0..=256");
    refused(
        &["export-world", "--street", "--from", "0", "--to", "inf", "--out", json],
        "--to",
        "[-1000000, 1000000] m",
    );
    refused(&["export-world", "--street", "--from", "5", "--to", "-5", "--out", json], "--from 5 --to -5", "20000 m");
    refused(&["export", out, "--out", json, "--sample-dt", "0"], "--sample-dt", "[0.001, 60] s");
    refused(&["city", "--map", "maps/blocks.geojson", "--margin", "-1"], "--margin", "[0, 10000] m");
    refused(&["report", "world", "--distance", "1e300", "--out", out], "--distance", "[100, 1000000] m");
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "nothing may be written");
    // A negative camera speed is a speed westward, not a flag.
    let o = crowdpatch(&["street", "--headless", "--duration", "0.5", "--camera-speed", "-1.5", "--fast", "--json"]);
    assert!(o.status.success(), "{}", text(&o));
}

#[test]
fn a_data_file_field_out_of_range_names_the_file_and_the_field() {
    let dir = tempfile::tempdir().unwrap();
    copy_data(dir.path());
    let data = dir.path().to_str().unwrap();
    let db = dir.path().join("lib.db");
    let bake = ["--data", data, "bake", "--template", "street", "--count", "1", "--out", db.to_str().unwrap()];
    // The copy as shipped bakes.
    let o = crowdpatch(&bake);
    assert!(o.status.success(), "{}", text(&o));
    std::fs::remove_file(&db).unwrap();
    // A crossing speed of 90 m/s.
    let pattern = dir.path().join("patterns/street_random.ron");
    let shipped = std::fs::read_to_string(&pattern).unwrap();
    std::fs::write(&pattern, shipped.replace("speed: (1.1, 1.5)", "speed: (1.1, 90.0)")).unwrap();
    let o = crowdpatch(&bake);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("street_random.ron") && t.contains("`speed`") && t.contains("≤ 2"), "{t}");
    assert_eq!(t.lines().count(), 1, "one line: {t}");
    assert!(!db.exists());
    std::fs::write(&pattern, &shipped).unwrap();
    // A talking group on a circle of a kilometre.
    let catalogue = dir.path().join("templates/catalogue.ron");
    let text_of = std::fs::read_to_string(&catalogue).unwrap();
    std::fs::write(&catalogue, text_of.replace("circle: 0.45", "circle: 1000.0")).unwrap();
    let o = crowdpatch(&bake);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("catalogue.ron") && t.contains("`circle`") && t.contains("(0, 20] m"), "{t}");
    assert!(!db.exists());
    std::fs::write(&catalogue, &text_of).unwrap();
    // A world recipe with a period out of range.
    let recipe = dir.path().join("world.ron");
    std::fs::write(&recipe, crowdpatch::world::ENDLESS_STREET.1.replace("period: 10.0,", "period: 1e-9,")).unwrap();
    let o = crowdpatch(&["street", "--headless", "--duration", "1", "--recipe", recipe.to_str().unwrap()]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains("world.ron") && t.contains("`period`") && t.contains("[2, 60] s"), "{t}");
}

/// `report accuracy --json` prints every row with the fields the issue names, every input
/// asked for counted in every row, and writes its table and plot.
/// `report realism`: the three sources measured (walkers seen, windows counted, speeds and
/// nearest neighbours in a plausible range), the real pedestrians' figures beside them, the
/// same rows as JSON, and its three files written.
#[test]
fn realism_report_measures_every_source_and_writes_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let args = ["report", "realism", "--seconds", "20", "--patches", "8", "--json", "--out", out.to_str().unwrap()];
    let o = crowdpatch(&args);
    assert!(o.status.success(), "{}", text(&o));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is one JSON object");
    let rows = json["rows"].as_array().expect("rows");
    let sources: Vec<&str> = rows.iter().map(|r| r["source"].as_str().unwrap().split(':').next().unwrap()).collect();
    assert_eq!(sources, ["library", "street", "city"]);
    for r in rows {
        assert!(r["walkers"].as_u64().unwrap() > 20, "{r}");
        assert!(r["straightness_8s"]["count"].as_u64().unwrap() > 0, "{r}");
        let s8 = r["straightness_8s"]["median"].as_f64().unwrap();
        assert!((1.0..3.0).contains(&s8), "{r}");
        let speed = r["speed"]["median"].as_f64().unwrap();
        assert!((0.5..2.0).contains(&speed), "{r}");
        // Two radii apart at the least (no overlaps), and nobody alone in a crowd.
        let nn = r["nearest"]["p01"].as_f64().unwrap();
        assert!((0.55..3.0).contains(&nn), "{r}");
        assert!(r["group_share"].as_f64().is_some_and(|g| (0.0..=1.0).contains(&g)), "{r}");
    }
    let md = std::fs::read_to_string(out.join("realism.md")).unwrap();
    assert!(md.contains("real pedestrians") && md.contains("1.01"), "{md}");
    assert!(out.join("realism.png").exists() && out.join("realism.json").exists());
}

#[test]
fn accuracy_report_prints_every_row_as_json() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let o = crowdpatch(&["report", "accuracy", "--patches", "3", "--json", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", text(&o));
    let json: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout is one JSON object");
    let rows = json["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 20, "5 steps × (3 caps + the first pass alone)");
    let first_pass: Vec<&serde_json::Value> = rows.iter().filter(|r| r["passes"] == 1).collect();
    assert_eq!(first_pass.len(), 5, "one first-pass row per step");
    assert!(first_pass.iter().all(|r| r["cap"] == 60));
    let mut steps: Vec<f64> = rows.iter().map(|r| r["h"].as_f64().unwrap()).collect();
    steps.dedup();
    assert_eq!(steps, [0.4, 0.2, 0.1, 0.05, 0.025]);
    for r in rows {
        for key in [
            "h",
            "cap",
            "passes",
            "ms_p50",
            "ms_p99",
            "inputs",
            "valid",
            "clearance_violations",
            "deepest_overlap_m",
            "max_accel",
            "error_vs_reference_m",
        ] {
            assert!(r.get(key).is_some(), "row lacks {key}: {r}");
        }
        assert_eq!(r["inputs"], 3, "every input is counted: {r}");
        let accounted = r["valid"].as_u64().unwrap() + r["errors"].as_u64().unwrap() + r["not_drawn"].as_u64().unwrap();
        assert!(accounted <= 3, "{r}");
        // A measured error is a distance; one not measured is null, never a made-up 0.
        assert!(r["error_vs_reference_m"].is_null() || r["error_vs_reference_m"].as_f64().unwrap() >= 0.0);
    }
    assert_eq!(json["templates"].as_array().unwrap().len(), 5);
    let md = std::fs::read_to_string(out.join("accuracy.md")).unwrap();
    assert!(md.contains("error vs ref mean") && !md.contains("NaN"), "{md}");
    assert!(out.join("accuracy.png").is_file());
}

/// The README's table of ranges says what the command line checks: every declared flag range
/// (`crowdpatch::limits::FLAG_RANGES`, the one table the parsers use) has its row, with its
/// bounds written as the README writes numbers.
#[test]
fn the_readme_states_every_declared_flag_range() {
    fn written(x: f64) -> String {
        let sign = if x < 0.0 { "−" } else { "" };
        let x = x.abs();
        if x.fract() != 0.0 {
            return format!("{sign}{x}");
        }
        let digits = format!("{x:.0}");
        if x < 10_000.0 {
            return format!("{sign}{digits}");
        }
        let mut grouped = String::new();
        for (i, c) in digits.chars().enumerate() {
            if i > 0 && (digits.len() - i) % 3 == 0 {
                grouped.push(',');
            }
            grouped.push(c);
        }
        format!("{sign}{grouped}")
    }
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/README.md")).unwrap();
    let rows: Vec<&str> = readme.lines().filter(|l| l.starts_with("| `")).collect();
    for (flag, range) in crowdpatch::limits::FLAG_RANGES {
        let row = rows
            .iter()
            .find(|r| r.split('|').nth(1).is_some_and(|cell| cell.contains(&format!("`{flag}`"))))
            .unwrap_or_else(|| panic!("the README's table of ranges has no row for `{flag}`"));
        let cell = row.split('|').nth(2).unwrap();
        let bounds = format!("{} – {}", written(range.lo), written(range.hi));
        assert!(cell.contains(&bounds), "README row `{row}` should say {bounds} ({range:?})");
    }
    assert_eq!(
        (crowdpatch::limits::flags::RECORDED.lo, crowdpatch::limits::flags::RECORDED.hi),
        crowdpatch::world::DURATION_RANGE,
        "--seconds is the recording's own range"
    );
}
