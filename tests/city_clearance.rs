//! Cross-border clearance over random convex partitions, with an oracle of its own.
//!
//! Each case draws a few random convex footprints (rotated polygons of 3–6 sides, overlapping
//! or not) in a 40 m square, cuts the free space into convex cells and builds the city. Then
//! every walker of every cell is placed in world coordinates every 5 ms over one period, each
//! lap of a long trajectory included, and every pair of walkers of *different* cells must keep
//! `2r − 1 cm`. Nothing of `verify` or of the library's closest-approach code is used: positions
//! are interpolated here from the knots and the grid step, and pairs are found with a plain
//! spatial hash. A walker is present on `[t_start, t_end)`, so the person handed from one cell
//! to the next is never counted twice. Flat vertices, where three cells meet and a held walker
//! sat within a body radius of the next face's line, are common in such partitions.

use std::collections::HashMap;

use crowdpatch::template::DataSet;
use crowdpatch::world::city::{MapOptions, parse_map, partition};
use crowdpatch::world::{CityOptions, build_city};
use glam::DVec2;
use proptest::prelude::*;

/// A convex footprint: `sides` vertices on a circle of `radius` round `centre`, turned by `turn`.
fn footprint(centre: (f64, f64), radius: f64, sides: usize, turn: f64) -> Vec<[f64; 2]> {
    (0..sides)
        .map(|k| {
            let a = turn + std::f64::consts::TAU * k as f64 / sides as f64;
            [centre.0 + radius * a.cos(), centre.1 + radius * a.sin()]
        })
        .collect()
}

fn geojson(footprints: &[Vec<[f64; 2]>]) -> String {
    let features: Vec<String> = footprints
        .iter()
        .map(|ring| {
            let mut ring = ring.clone();
            ring.push(ring[0]);
            format!(
                r#"{{"type":"Feature","properties":{{}},"geometry":{{"type":"Polygon","coordinates":[{}]}}}}"#,
                serde_json::to_string(&ring).expect("json")
            )
        })
        .collect();
    format!(r#"{{"type":"FeatureCollection","features":[{}]}}"#, features.join(","))
}

/// World position of every walker present at patch time `t` (every lap), with its cell.
fn walkers_at(city: &crowdpatch::world::City, t: f64, out: &mut Vec<(usize, DVec2)>) {
    out.clear();
    for (c, placed) in city.patches.iter().enumerate() {
        let patch = &placed.patch;
        let period = patch.grid.period;
        let h = period / f64::from(patch.grid.steps);
        for tr in &patch.trajectories {
            let n = tr.points.len();
            let time = |i: usize| match i {
                0 => tr.t_start,
                i if i == n - 1 => tr.t_end,
                i => (tr.first_knot + i as i64 - 1) as f64 * h,
            };
            let mut s = t;
            while s < tr.t_start {
                s += period;
            }
            while s < tr.t_end {
                // Knot interval holding `s`, found by a linear scan (no shared search code).
                let k = (0..n - 1).find(|&k| time(k + 1) > s).unwrap_or(n - 2);
                let (t0, t1) = (time(k), time(k + 1));
                let u = if t1 > t0 { ((s - t0) / (t1 - t0)).clamp(0.0, 1.0) } else { 0.0 };
                let p = tr.points[k].as_dvec2().lerp(tr.points[k + 1].as_dvec2(), u);
                out.push((c, placed.origin + p));
                s += period;
            }
        }
    }
}

/// The closest pair of walkers of different cells over one period, sampled every 5 ms:
/// (distance, cell, cell, time), and how many walker samples were looked at.
fn closest_cross_cell_pair(city: &crowdpatch::world::City) -> (Option<(f64, usize, usize, f64)>, usize) {
    let period = city.patches.first().map_or(10.0, |p| p.patch.grid.period);
    let mut best: Option<(f64, usize, usize, f64)> = None;
    let mut samples = 0;
    let mut here = Vec::new();
    let mut grid: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    let steps = (period / 0.005).round() as usize;
    for j in 0..steps {
        let t = j as f64 * period / steps as f64;
        walkers_at(city, t, &mut here);
        samples += here.len();
        grid.clear();
        for (i, (_, p)) in here.iter().enumerate() {
            grid.entry(((p.x).floor() as i64, (p.y).floor() as i64)).or_default().push(i);
        }
        for (i, (ci, p)) in here.iter().enumerate() {
            let (gx, gy) = ((p.x).floor() as i64, (p.y).floor() as i64);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for &k in grid.get(&(gx + dx, gy + dy)).into_iter().flatten() {
                        let (ck, q) = here[k];
                        if k <= i || ck == *ci {
                            continue;
                        }
                        let d = p.distance(q);
                        if best.is_none_or(|b| d < b.0) {
                            best = Some((d, *ci, ck, t));
                        }
                    }
                }
            }
        }
    }
    (best, samples)
}

/// Every crossing of every cell, held on its edge's normal, lies a body radius (− 5 mm) from
/// every *other* face line of both cells of its edge: then a held walker's disk leaves its cell
/// only into the cell across, whose walkers keep clear of it as a ghost. Computed from the
/// partition's world vertices (not the patches' polygons). Returns the worst (distance, cell,
/// face) and how many crossings were checked.
fn worst_crossing_to_other_faces(
    city: &crowdpatch::world::City,
    cells: &crowdpatch::world::city::Partition,
) -> (Option<(f64, usize, usize)>, usize) {
    use crowdpatch::world::city::CellEdge;
    // Signed distance from `p` to the line of edge `e` of cell `c` (counter-clockwise: inside left).
    let line = |c: usize, e: usize, p: DVec2| {
        let v = &cells.cells[c].vertices;
        let (a, b) = (v[e], v[(e + 1) % v.len()]);
        (b - a).perp_dot(p - a) / a.distance(b).max(1e-12)
    };
    let (mut worst, mut checked) = (None::<(f64, usize, usize)>, 0);
    for (c, placed) in city.patches.iter().enumerate() {
        let v = &cells.cells[c].vertices;
        for (f, face) in placed.patch.faces.iter().enumerate().take(v.len()) {
            let (a, b) = (v[f], v[(f + 1) % v.len()]);
            let len = a.distance(b);
            let across = match cells.cells[c].edges[f] {
                CellEdge::Shared { cell, edge } => Some((cell, edge)),
                _ => None,
            };
            for p in &face.pattern.points {
                let u = f64::from(if face.reversed { face.pattern.length - p.u } else { p.u });
                let at = a + (b - a) * (u / len.max(1e-12));
                checked += 1;
                let mut note = |d: f64| {
                    if worst.is_none_or(|w| d < w.0) {
                        worst = Some((d, c, f));
                    }
                };
                for e in (0..v.len()).filter(|&e| e != f) {
                    note(line(c, e, at));
                }
                if let Some((o, oe)) = across {
                    for e in (0..cells.cells[o].vertices.len()).filter(|&e| e != oe) {
                        note(line(o, e, at));
                    }
                }
            }
        }
    }
    (worst, checked)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn walkers_of_different_cells_keep_apart_on_random_partitions(
        shapes in prop::collection::vec(((4.0..36.0f64, 4.0..36.0f64), 2.0..6.0f64, 3usize..7, 0.0..6.3f64), 2..6),
        seed in 0u64..1000,
    ) {
        let footprints: Vec<Vec<[f64; 2]>> =
            shapes.iter().map(|&(c, r, n, turn)| footprint(c, r, n, turn)).collect();
        let opts = MapOptions { metres: true, ..MapOptions::default() };
        let map = parse_map(&geojson(&footprints), "random", None, &opts).expect("map");
        let cells = partition(&map).expect("partition");
        let data = DataSet::embedded().expect("embedded data");
        let city = build_city(&cells, &data, &CityOptions { seed, ..CityOptions::default() }).expect("city");
        let r = f64::from(crowdpatch::limits::WalkerLimits::default().radius);
        let (best, samples) = closest_cross_cell_pair(&city);
        // Not vacuous: these maps are crowded.
        prop_assert!(samples > 10_000, "only {samples} walker samples");
        let (d, a, b, t) = best.expect("walkers of neighbouring cells meet in time");
        prop_assert!(d >= 2.0 * r - 0.01, "walkers of cells {a} and {b} come {d:.3} m close at t = {t:.3} s");
        let (worst, checked) = worst_crossing_to_other_faces(&city, &cells);
        if let Some((d, c, f)) = worst {
            prop_assert!(d >= r - 0.005, "a crossing of cell {c} face {f} is {d:.3} m from another face line ({checked} checked)");
        }
    }
}

/// The example map: no crossing next to a flat vertex (before the line rule, 53 of its
/// crossings lay within a body radius of another face's line).
#[test]
fn no_crossing_of_the_example_city_is_within_a_body_radius_of_another_face_line() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/blocks.geojson");
    let map = crowdpatch::world::city::read_map(&path, None, &MapOptions::default()).expect("map");
    let cells = partition(&map).expect("partition");
    let data = DataSet::embedded().expect("embedded data");
    let city = build_city(&cells, &data, &CityOptions::default()).expect("city");
    let r = f64::from(crowdpatch::limits::WalkerLimits::default().radius);
    let (worst, checked) = worst_crossing_to_other_faces(&city, &cells);
    assert!(checked > 1000, "{checked} crossings");
    let (d, c, f) = worst.expect("crossings");
    assert!(d >= r - 0.005, "a crossing of cell {c} face {f} is {d:.3} m from another face line");
}

/// The oracle notices an overlap: two cells' walkers put on top of each other are reported.
#[test]
fn the_oracle_reports_walkers_of_two_cells_on_top_of_each_other() {
    let opts = MapOptions { metres: true, ..MapOptions::default() };
    let map = parse_map(&geojson(&[footprint((20.0, 20.0), 4.0, 4, 0.3)]), "one", None, &opts).expect("map");
    let cells = partition(&map).expect("partition");
    let data = DataSet::embedded().expect("embedded data");
    let mut city = build_city(&cells, &data, &CityOptions::default()).expect("city");
    let (before, _) = closest_cross_cell_pair(&city);
    assert!(before.expect("walkers").0 >= 0.57);
    // Move the cell of some walker onto the cell of another: their walkers now overlap.
    let busy: Vec<usize> =
        (0..city.patches.len()).filter(|&c| !city.patches[c].patch.trajectories.is_empty()).collect();
    let (a, b) = (busy[0], busy[1]);
    city.patches[b].origin = city.patches[a].origin;
    let pa = city.patches[a].patch.clone();
    city.patches[b].patch = pa;
    let (after, _) = closest_cross_cell_pair(&city);
    assert!(after.expect("walkers").0 < 0.01, "{after:?}");
}
