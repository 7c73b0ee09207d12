//! Trajectory files (`export --format csv|jsonl`, `export-world --format csv|jsonl`), read
//! back by a parser of their own and checked against what walkers must do, not against the
//! code that wrote them: continuous paths with the written velocities, speeds within the
//! limits, ids kept across patch borders, the ETH/UCY column layout.

mod common;

use std::collections::{BTreeMap, HashSet};
use std::path::Path;

use common::cli::{crowdpatch, s, text};

/// One CSV row: frame, id, x, y, vx, vy.
#[derive(Clone, Copy, Debug)]
struct Row {
    frame: u64,
    id: u64,
    p: [f64; 2],
    v: [f64; 2],
}

/// Reads a CSV trajectory file with its header, every field parsed (a malformed line fails).
fn read_csv(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("frame,id,x,y,vx,vy"), "the ETH/UCY layout's header");
    lines
        .enumerate()
        .map(|(i, line)| {
            let f: Vec<&str> = line.split(',').collect();
            assert_eq!(f.len(), 6, "line {}: {line}", i + 2);
            let num = |k: usize| f[k].parse::<f64>().unwrap_or_else(|_| panic!("line {}: {line}", i + 2));
            Row { frame: f[0].parse().unwrap(), id: f[1].parse().unwrap(), p: [num(2), num(3)], v: [num(4), num(5)] }
        })
        .collect()
}

/// Each walker's rows in frame order.
fn tracks(rows: &[Row]) -> BTreeMap<u64, Vec<Row>> {
    let mut by: BTreeMap<u64, Vec<Row>> = BTreeMap::new();
    for r in rows {
        by.entry(r.id).or_default().push(*r);
    }
    for t in by.values_mut() {
        t.sort_by_key(|r| r.frame);
    }
    by
}

const V_MAX: f64 = 2.0;
const A_MAX: f64 = 4.0;

/// What every walker of a recording at frame step `dt` must do: appear in consecutive frames
/// (an id never comes back after leaving), move by no more than the speed limit allows, and
/// move as its written velocities say (the displacement over a frame is the mean velocity
/// of a piecewise-linear path whose velocity changes by at most `A_MAX · dt` in a frame).
/// Returns the walker-frames checked.
fn check_walkers(rows: &[Row], dt: f64) -> usize {
    let mut checked = 0;
    for (id, t) in tracks(rows) {
        for w in t.windows(2) {
            let (a, b) = (w[0], w[1]);
            assert_eq!(b.frame, a.frame + 1, "walker {id} leaves at frame {} and comes back at {}", a.frame, b.frame);
            let d = [(b.p[0] - a.p[0]) / dt, (b.p[1] - a.p[1]) / dt];
            let speed = d[0].hypot(d[1]);
            assert!(speed <= V_MAX * 1.01 + 1e-6, "walker {id}, frame {}: moved at {speed} m/s", a.frame);
            for v in [a.v, b.v] {
                let off = (d[0] - v[0]).hypot(d[1] - v[1]);
                assert!(off <= A_MAX * dt * 1.01 + 1e-4, "walker {id}, frame {}: moved {d:?}, velocity {v:?}", a.frame);
            }
            checked += 1;
        }
    }
    checked
}

#[test]
fn a_street_recording_reads_back_as_walkers_that_keep_their_ids_across_borders() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, jsonl) = (dir.path().join("street.csv"), dir.path().join("street.jsonl"));
    let args = ["export-world", "--street", "--from", "0", "--to", "64", "--sample-dt", "0.1", "--seconds", "30"];
    for (path, format) in [(&csv, "csv"), (&jsonl, "jsonl")] {
        let o = crowdpatch(&[&args[..], &["--format", format, "--out", s(path)]].concat());
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains("recorded"), "{}", text(&o));
    }
    let rows = read_csv(&csv);
    assert_eq!(rows.iter().map(|r| r.frame).max(), Some(300), "frames 0..=30 s / 0.1 s");
    let checked = check_walkers(&rows, 0.1);
    assert!(checked > 10_000, "{checked} walker-frames checked");

    // The JSON Lines file: the same rows, each frame one object that names the patch.
    let text = std::fs::read_to_string(&jsonl).unwrap();
    let mut patches_of: BTreeMap<u64, HashSet<u64>> = BTreeMap::new();
    let mut n = 0;
    for (k, line) in text.lines().enumerate() {
        let frame: serde_json::Value = serde_json::from_str(line).unwrap();
        assert_eq!(frame["frame"].as_u64(), Some(k as u64));
        assert!((frame["t"].as_f64().unwrap() - k as f64 * 0.1).abs() < 1e-9);
        for w in frame["walkers"].as_array().unwrap() {
            let (id, x) = (w["id"].as_u64().unwrap(), w["x"].as_f64().unwrap());
            let row = rows[n];
            assert_eq!((row.frame, row.id), (k as u64, id), "the CSV and JSONL rows agree");
            // serde_json's default float parser may round the last bit; the text is exact.
            assert!((row.p[0] - x).abs() <= 1e-12 * x.abs().max(1.0), "walker {id}: {} and {x}", row.p[0]);
            patches_of.entry(id).or_default().insert(w["patch"].as_u64().unwrap());
            n += 1;
        }
    }
    assert_eq!(n, rows.len());
    // Walkers cross cell borders keeping their id, and (checked above) without a jump.
    let crossed = patches_of.values().filter(|p| p.len() > 1).count();
    assert!(crossed > 50, "{crossed} walkers crossed a border keeping their id");
}

#[test]
fn a_recording_is_the_same_whatever_the_thread_count() {
    let dir = tempfile::tempdir().unwrap();
    let run = |threads: &str| {
        let out = dir.path().join(format!("t{threads}.csv"));
        let o = crowdpatch(&[
            "export-world",
            "--street",
            "--from",
            "-40",
            "--to",
            "40",
            "--threads",
            threads,
            "--format",
            "csv",
            "--seconds",
            "8",
            "--out",
            s(&out),
        ]);
        assert!(o.status.success(), "{}", text(&o));
        std::fs::read(out).unwrap()
    };
    assert_eq!(run("1"), run("2"));
}

#[test]
fn library_patches_are_recorded_side_by_side_each_its_own_scene() {
    let dir = tempfile::tempdir().unwrap();
    let (lib, csv) = (dir.path().join("lib.db"), dir.path().join("lib.csv"));
    let o = crowdpatch(&["bake", "--template", "street", "--count", "3", "--seed", "4", "--out", s(&lib)]);
    assert!(o.status.success(), "{}", text(&o));
    let o = crowdpatch(&["export", s(&lib), "--format", "csv", "--sample-dt", "0.4", "--out", s(&csv)]);
    assert!(o.status.success(), "{}", text(&o));
    let rows = read_csv(&csv);
    assert!(check_walkers(&rows, 0.4) > 100);
    // One period by default (the street's is 10 s): frames 0..=25 at 0.4 s.
    assert_eq!(rows.iter().map(|r| r.frame).max(), Some(25));
    // Three patches 5 m apart: walkers in three x bands, none between them.
    let mut xs: Vec<f64> = rows.iter().map(|r| r.p[0]).collect();
    xs.sort_by(f64::total_cmp);
    let gaps = xs.windows(2).filter(|w| w[1] - w[0] > 4.0).count();
    assert_eq!(gaps, 2, "three scenes side by side: {:?} .. {:?}", xs.first(), xs.last());
}

#[test]
fn trajectory_file_flags_out_of_range_are_refused_and_write_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.csv");
    let street = ["export-world", "--street", "--from", "0", "--to", "32", "--out", s(&out)];
    for (extra, says) in [
        (&["--seconds", "2"][..], "add --format csv"),
        (&["--format", "csv", "--seconds", "4000"][..], "[0, 3600] s"),
        (&["--format", "csv", "--seconds", "-1"][..], "[0, 3600] s"),
        (&["--format", "csv", "--sample-dt", "0.001", "--seconds", "3600"][..], "more than 1000000"),
        (&["--format", "xml"][..], "xml"),
    ] {
        let o = crowdpatch(&[&street[..], extra].concat());
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {t}");
        assert!(t.contains(says), "{extra:?}: {t}");
        assert!(!out.exists(), "{extra:?} wrote a file");
        assert!(std::fs::read_dir(dir.path()).unwrap().next().is_none(), "{extra:?} left a temporary file");
    }
}
