//! The top-down city's geometry: reading footprints and partitioning the free space into
//! convex cells. Every messy case of footprint data has a named test; each one checks the
//! same invariants on the result (see `check`).

use crowdpatch::geom::{ConvexPolygon, localize};
use crowdpatch::world::city::{
    CellEdge, CityError, CityMap, MapOptions, Partition, THIN_WIDTH, parse_map, partition, read_map,
};
use geo::{Area, BooleanOps};
use glam::DVec2;
use proptest::prelude::*;

const EXAMPLE: &str = include_str!("../maps/blocks.geojson");

fn metres() -> MapOptions {
    MapOptions { metres: true, ..MapOptions::default() }
}

/// A FeatureCollection of Polygon features, one per ring list (outer ring first).
fn collection(polygons: &[Vec<Vec<[f64; 2]>>]) -> String {
    let features: Vec<String> = polygons
        .iter()
        .map(|rings| {
            let rings: Vec<Vec<[f64; 2]>> = rings
                .iter()
                .map(|r| {
                    let mut r = r.clone();
                    r.push(r[0]);
                    r
                })
                .collect();
            format!(
                r#"{{"type":"Feature","properties":{{}},"geometry":{{"type":"Polygon","coordinates":{}}}}}"#,
                serde_json::to_string(&rings).unwrap()
            )
        })
        .collect();
    format!(r#"{{"type":"FeatureCollection","features":[{}]}}"#, features.join(","))
}

fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<[f64; 2]> {
    vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]
}

fn ring_area(r: &[DVec2]) -> f64 {
    0.5 * (0..r.len()).map(|i| r[i].perp_dot(r[(i + 1) % r.len()])).sum::<f64>()
}

fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared().max(1e-300)).clamp(0.0, 1.0);
    p.distance(a + ab * t)
}

fn ring_distance(ring: &[DVec2], p: DVec2) -> f64 {
    (0..ring.len()).map(|i| segment_distance(p, ring[i], ring[(i + 1) % ring.len()])).fold(f64::INFINITY, f64::min)
}

fn geo_polygon(r: &[DVec2]) -> geo::Polygon {
    let mut c: Vec<(f64, f64)> = r.iter().map(|p| (p.x, p.y)).collect();
    c.push(c[0]);
    geo::Polygon::new(geo::LineString::from(c), vec![])
}

/// Even-odd test, f64.
fn point_in_ring(p: DVec2, ring: &[DVec2]) -> bool {
    let n = ring.len();
    let mut inside = false;
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y) {
            inside = !inside;
        }
    }
    inside
}

/// Every invariant of a map and its partition.
fn check(map: &CityMap, part: &Partition) {
    // The map: CCW rings, buildings disjoint and inside the boundary.
    assert!(ring_area(&map.boundary) > 0.0, "boundary must be CCW");
    let boundary = geo_polygon(&map.boundary);
    for (i, b) in map.buildings.iter().enumerate() {
        assert!(b.len() >= 3 && ring_area(b) > 0.0, "building {i} must be CCW");
        let gb = geo_polygon(b);
        let outside = gb.difference(&boundary).unsigned_area();
        assert!(outside < 1e-6, "building {i} pokes {outside} m² out of the boundary");
        for (j, c) in map.buildings.iter().enumerate().skip(i + 1) {
            let overlap = gb.intersection(&geo_polygon(c)).unsigned_area();
            assert!(overlap < 1e-6, "buildings {i} and {j} overlap by {overlap} m²");
        }
    }

    // Cells: convex after localisation, CCW, edges well labelled.
    let mut sum = 0.0;
    for (c, cell) in part.cells.iter().enumerate() {
        let (_, loc) = localize(&cell.vertices);
        if let Err(e) = ConvexPolygon::new(loc) {
            panic!("cell {c} is not a valid ConvexPolygon: {e}: {:?}", cell.vertices);
        }
        assert_eq!(cell.edges.len(), cell.vertices.len());
        let area = ring_area(&cell.vertices);
        assert!(area > 0.0, "cell {c} is not CCW");
        sum += area;
        assert_eq!(cell.thin, cell.width < THIN_WIDTH);
        let n = cell.vertices.len();
        for (i, e) in cell.edges.iter().enumerate() {
            let (a, b) = (cell.vertices[i], cell.vertices[(i + 1) % n]);
            match *e {
                CellEdge::Shared { cell: d, edge: j } => {
                    let other = &part.cells[d];
                    assert_ne!(d, c);
                    assert_eq!(other.edges[j], CellEdge::Shared { cell: c, edge: i }, "cell {c} edge {i} not mutual");
                    let m = other.vertices.len();
                    assert_eq!((other.vertices[j], other.vertices[(j + 1) % m]), (b, a), "shared endpoints differ");
                }
                CellEdge::Facade { building } => {
                    let ring = &map.buildings[building];
                    let d = ring_distance(ring, a).max(ring_distance(ring, b)).max(ring_distance(ring, (a + b) * 0.5));
                    assert!(d < 1e-3, "cell {c} edge {i}: facade of {building} but {d} m off it");
                }
                CellEdge::Boundary => {
                    let d = ring_distance(&map.boundary, a).max(ring_distance(&map.boundary, b));
                    assert!(d < 1e-3, "cell {c} edge {i}: boundary edge {d} m off the boundary");
                }
            }
        }
        // The cell lies in free space: its centroid is inside the boundary, outside buildings.
        let centroid = cell.vertices.iter().copied().sum::<DVec2>() / n as f64;
        let inside = |ring: &[DVec2]| point_in_ring(centroid, ring);
        assert!(inside(&map.boundary), "cell {c} lies outside the boundary");
        for (k, b) in map.buildings.iter().enumerate() {
            assert!(!inside(b), "cell {c} lies inside building {k}");
        }
    }
    let rel = (sum - part.free_area).abs() / part.free_area.max(1e-12);
    assert!(rel < 1e-6, "Σ cell areas {sum} vs free area {} (relative {rel:e})", part.free_area);
    assert_eq!(part.stats.cells, part.cells.len());
}

fn run(text: &str, opts: &MapOptions) -> (CityMap, Partition) {
    let map = parse_map(text, "test", None, opts).expect("map");
    let part = partition(&map).expect("partition");
    check(&map, &part);
    (map, part)
}

fn run_with_boundary(text: &str, boundary: &str) -> (CityMap, Partition) {
    let map = parse_map(text, "test", Some((boundary, "boundary")), &metres()).expect("map");
    let part = partition(&map).expect("partition");
    check(&map, &part);
    (map, part)
}

#[test]
fn example_map_partitions_into_valid_cells() {
    let (map, part) = run(EXAMPLE, &MapOptions::default());
    let s = &map.stats;
    eprintln!("map stats: {s:?}");
    eprintln!("partition stats: {:?}", part.stats);
    eprintln!("free area {:.1} m², {} cells, {} thin", part.free_area, part.cells.len(), part.stats.thin_cells);
    assert_eq!(s.features, 15);
    assert_eq!(s.polygons, 15);
    // The two touching buildings are one; the courtyard is filled.
    assert_eq!(s.merged, 1);
    assert_eq!(s.holes_filled, 1);
    assert_eq!(map.buildings.len(), 14);
    assert!(map.origin_lonlat.is_some());
    // Every building has facades, and the plaza has no building: some cell covers its middle.
    for b in 0..map.buildings.len() {
        assert!(part.cells.iter().flat_map(|c| &c.edges).any(|e| *e == CellEdge::Facade { building: b }));
    }
    assert!(part.cells.iter().any(|c| c.edges.contains(&CellEdge::Boundary)));
}

#[test]
fn example_map_reads_from_a_file() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/blocks.geojson");
    let map = read_map(&path, None, &MapOptions::default()).unwrap();
    assert_eq!(map, parse_map(EXAMPLE, "x", None, &MapOptions::default()).unwrap());
    let missing = read_map(std::path::Path::new("no/such/map.geojson"), None, &MapOptions::default());
    let err = missing.unwrap_err();
    assert!(matches!(err, CityError::Io { .. }));
    assert!(err.to_string().contains("no/such/map.geojson"), "{err}");
}

#[test]
fn partition_is_deterministic() {
    let (_, a) = run(EXAMPLE, &MapOptions::default());
    let (_, b) = run(EXAMPLE, &MapOptions::default());
    assert_eq!(a.cells, b.cells);
    assert_eq!(a.free_area, b.free_area);
}

#[test]
fn merging_is_maximal() {
    // No two neighbouring cells have a clearly convex union within the size limit:
    // Hertel–Mehlhorn left nothing.
    let (_, part) = run(EXAMPLE, &MapOptions::default());
    let turn = |a: DVec2, b: DVec2, c: DVec2| (b - a).perp_dot(c - b) / ((b - a).length() * (c - b).length());
    for (c, cell) in part.cells.iter().enumerate() {
        let n = cell.vertices.len();
        for (i, e) in cell.edges.iter().enumerate() {
            let CellEdge::Shared { cell: d, edge: j } = *e else { continue };
            let other = &part.cells[d];
            let m = other.vertices.len();
            let (u, v) = (cell.vertices[i], cell.vertices[(i + 1) % n]);
            let at_u = turn(cell.vertices[(i + n - 1) % n], u, other.vertices[(j + 2) % m]);
            let at_v = turn(other.vertices[(j + m - 1) % m], v, cell.vertices[(i + 2) % n]);
            let all: Vec<DVec2> = cell.vertices.iter().chain(&other.vertices).copied().collect();
            let diameter = all.iter().flat_map(|a| all.iter().map(move |b| a.distance(*b))).fold(0.0, f64::max);
            let too_big = diameter > crowdpatch::world::city::MAX_CELL_DIAMETER;
            // The turn a merge needs (sin 15°; 10⁻³ where either cell is a sliver).
            let need = if cell.thin || other.thin {
                crowdpatch::world::city::MIN_SLIVER_TURN_SINE
            } else {
                crowdpatch::world::city::MIN_TURN_SINE
            };
            assert!(at_u <= need || at_v <= need || too_big, "cells {c} and {d} could merge");
        }
    }
}

#[test]
fn duplicate_vertices_are_dropped() {
    let text = collection(&[vec![vec![[0.0, 0.0], [0.0, 0.0], [10.0, 0.0], [10.0, 0.0], [10.0, 8.0], [0.0, 8.0]]]]);
    let (map, _) = run(&text, &metres());
    assert_eq!(map.buildings.len(), 1);
    assert_eq!(map.buildings[0].len(), 4);
    assert!(map.stats.vertices_snapped >= 2);
}

#[test]
fn near_duplicate_vertices_are_merged() {
    let text =
        collection(&[vec![vec![[0.0, 0.0], [10.0, 0.0], [10.01, 0.004], [10.0, 8.0], [0.003, 8.0], [0.0, 7.99]]]]);
    let (map, _) = run(&text, &metres());
    assert_eq!(map.buildings[0].len(), 4, "{:?}", map.buildings[0]);
    assert!((ring_area(&map.buildings[0]) - 80.0).abs() < 0.5);
}

#[test]
fn overlapping_buildings_are_united() {
    let text = collection(&[vec![rect(0.0, 0.0, 10.0, 10.0)], vec![rect(5.0, 5.0, 15.0, 15.0)]]);
    let (map, _) = run(&text, &metres());
    assert_eq!(map.buildings.len(), 1);
    assert_eq!(map.stats.merged, 1);
    assert!((ring_area(&map.buildings[0]) - 175.0).abs() < 1e-6);
}

#[test]
fn touching_buildings_share_a_wall_and_become_one() {
    let text = collection(&[vec![rect(0.0, 0.0, 10.0, 10.0)], vec![rect(10.0, 0.0, 18.0, 6.0)]]);
    let (map, part) = run(&text, &metres());
    assert_eq!(map.buildings.len(), 1);
    assert!((ring_area(&map.buildings[0]) - 148.0).abs() < 1e-6);
    // The shared wall is no facade: no cell edge runs along x = 10 below y = 6.
    for c in &part.cells {
        for (i, a) in c.vertices.iter().enumerate() {
            let b = c.vertices[(i + 1) % c.vertices.len()];
            assert!(!((a.x - 10.0).abs() < 1e-9 && (b.x - 10.0).abs() < 1e-9 && a.y.max(b.y) < 6.0 - 1e-9));
        }
    }
}

#[test]
fn courtyard_hole_is_filled() {
    let text = collection(&[vec![rect(0.0, 0.0, 30.0, 30.0), rect(10.0, 10.0, 20.0, 20.0)]]);
    let (map, part) = run(&text, &metres());
    assert_eq!(map.stats.holes_filled, 1);
    assert!((ring_area(&map.buildings[0]) - 900.0).abs() < 1e-6);
    // No cell in the courtyard.
    for c in &part.cells {
        let centroid = c.vertices.iter().copied().sum::<DVec2>() / c.vertices.len() as f64;
        assert!(!(centroid.x > 10.0 && centroid.x < 20.0 && centroid.y > 10.0 && centroid.y < 20.0));
    }
}

#[test]
fn building_standing_in_a_courtyard_joins_it() {
    let text = collection(&[
        vec![rect(0.0, 0.0, 30.0, 30.0), rect(10.0, 10.0, 20.0, 20.0)],
        vec![rect(12.0, 12.0, 18.0, 18.0)],
    ]);
    let (map, _) = run(&text, &metres());
    assert_eq!(map.buildings.len(), 1);
    assert!((ring_area(&map.buildings[0]) - 900.0).abs() < 1e-6);
}

#[test]
fn buildings_enclosing_a_yard_fill_it() {
    // Four touching buildings around a yard: the yard is unreachable, hence filled.
    let text = collection(&[
        vec![rect(0.0, 0.0, 30.0, 5.0)],
        vec![rect(0.0, 25.0, 30.0, 30.0)],
        vec![rect(0.0, 5.0, 5.0, 25.0)],
        vec![rect(25.0, 5.0, 30.0, 25.0)],
    ]);
    let (map, _) = run(&text, &metres());
    assert_eq!(map.buildings.len(), 1);
    assert_eq!(map.stats.holes_filled, 1);
    assert!((ring_area(&map.buildings[0]) - 900.0).abs() < 1e-6);
}

#[test]
fn building_crossing_the_boundary_is_clipped() {
    let text = collection(&[vec![rect(-5.0, 10.0, 10.0, 20.0)], vec![rect(20.0, 20.0, 30.0, 30.0)]]);
    let boundary = collection(&[vec![rect(0.0, 0.0, 50.0, 50.0)]]);
    let (map, part) = run_with_boundary(&text, &boundary);
    assert_eq!(map.stats.clipped, 1);
    assert_eq!(map.buildings.len(), 2);
    let clipped = map.buildings.iter().find(|b| b.iter().any(|p| p.x < 15.0)).unwrap();
    assert!((ring_area(clipped) - 100.0).abs() < 1e-6, "{clipped:?}");
    assert!((part.free_area - (2500.0 - 200.0)).abs() < 1e-6);
}

#[test]
fn building_outside_the_boundary_is_dropped() {
    let text = collection(&[vec![rect(60.0, 10.0, 70.0, 20.0)], vec![rect(20.0, 20.0, 30.0, 30.0)]]);
    let boundary = collection(&[vec![rect(0.0, 0.0, 50.0, 50.0)]]);
    let (map, part) = run_with_boundary(&text, &boundary);
    assert_eq!(map.stats.outside_dropped, 1);
    assert_eq!(map.buildings.len(), 1);
    assert!((part.free_area - 2400.0).abs() < 1e-6);
}

#[test]
fn building_closer_than_a_walker_to_the_boundary_touches_it() {
    let text = collection(&[vec![rect(0.3, 10.0, 10.0, 20.0)]]);
    let boundary = collection(&[vec![rect(0.0, 0.0, 50.0, 50.0)]]);
    let (map, part) = run_with_boundary(&text, &boundary);
    assert_eq!(map.buildings.len(), 1);
    assert!((ring_area(&map.buildings[0]) - 100.0).abs() < 1e-6, "{:?}", map.buildings[0]);
    assert!(part.cells.iter().all(|c| c.vertices.iter().all(|p| !(p.x > 0.0 && p.x < 0.3))));
}

#[test]
fn narrow_notch_is_filled() {
    // A notch 0.2 m wide and 3 m deep: no walker fits, so it is part of the building.
    let outline =
        vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [5.1, 10.0], [5.1, 7.0], [4.9, 7.0], [4.9, 10.0], [0.0, 10.0]];
    let (map, _) = run(&collection(&[vec![outline]]), &metres());
    assert_eq!(map.buildings[0].len(), 4, "{:?}", map.buildings[0]);
    assert!((ring_area(&map.buildings[0]) - 100.0).abs() < 1e-6);
}

#[test]
fn shallow_notch_keeps_edges_shorter_than_a_walker() {
    // A notch 2 m wide and 0.2 m deep is walkable: its 0.2 m edges stay, cells stay convex.
    let outline =
        vec![[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [6.0, 10.0], [6.0, 9.8], [4.0, 9.8], [4.0, 10.0], [0.0, 10.0]];
    let (map, part) = run(&collection(&[vec![outline]]), &metres());
    assert_eq!(map.buildings[0].len(), 8);
    assert!(part.stats.min_edge > 0.19 && part.stats.min_edge < 0.21, "{}", part.stats.min_edge);
    // The notch is 2 m wide: with the refinement's Steiner points it joins a convex cell
    // below it rather than standing alone as a 0.2 m sliver.
    assert!(part.cells.iter().all(|c| !c.thin), "{:?}", part.cells.iter().filter(|c| c.thin).collect::<Vec<_>>());
}

#[test]
fn thin_gap_between_buildings_is_closed() {
    let text = collection(&[vec![rect(0.0, 0.0, 10.0, 10.0)], vec![rect(10.3, 0.0, 20.0, 10.0)]]);
    let (map, _) = run(&text, &metres());
    assert_eq!(map.buildings.len(), 1);
    assert_eq!(map.stats.gap_merged, 1);
    assert!((ring_area(&map.buildings[0]) - 200.0).abs() < 1e-6, "{:?}", map.buildings[0]);
}

#[test]
fn walkable_gap_between_buildings_stays() {
    let text = collection(&[vec![rect(0.0, 0.0, 10.0, 10.0)], vec![rect(11.0, 0.0, 20.0, 10.0)]]);
    let (map, part) = run(&text, &metres());
    assert_eq!(map.buildings.len(), 2);
    // Some cell lies in the passage.
    assert!(part.cells.iter().any(|c| c.vertices.iter().all(|p| p.x >= 10.0 - 1e-9 && p.x <= 11.0 + 1e-9)));
}

#[test]
fn multipolygon_parts_are_buildings() {
    let text = r#"{"type":"Feature","properties":{},"geometry":{"type":"MultiPolygon","coordinates":[
        [[[0,0],[10,0],[10,10],[0,10],[0,0]]],
        [[[20,0],[30,0],[30,10],[20,10],[20,0]]]]}}"#;
    let (map, _) = run(text, &metres());
    assert_eq!(map.stats.features, 1);
    assert_eq!(map.stats.polygons, 2);
    assert_eq!(map.buildings.len(), 2);
}

#[test]
fn bare_geometry_and_other_types() {
    let bare = r#"{"type":"Polygon","coordinates":[[[0,0],[10,0],[10,10],[0,10],[0,0]]]}"#;
    let (map, _) = run(bare, &metres());
    assert_eq!(map.buildings.len(), 1);
    let mixed = r#"{"type":"FeatureCollection","features":[
        {"type":"Feature","properties":{},"geometry":{"type":"Point","coordinates":[1,2]}},
        {"type":"Feature","properties":{},"geometry":{"type":"LineString","coordinates":[[1,2],[3,4]]}},
        {"type":"Feature","properties":{},"geometry":null},
        {"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[[0,0],[10,0],[10,10],[0,10],[0,0]]]}}]}"#;
    let (map, _) = run(mixed, &metres());
    assert_eq!(map.stats.skipped_geometries, 3);
    assert_eq!(map.buildings.len(), 1);
}

#[test]
fn self_intersecting_ring_is_repaired() {
    // A bow tie: both lobes are kept (non-zero rule), as two buildings touching at a point.
    let text = collection(&[vec![vec![[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]]]]);
    let (map, _) = run(&text, &metres());
    let area: f64 = map.buildings.iter().map(|b| ring_area(b)).sum();
    assert!((area - 50.0).abs() < 1e-6, "{area}");
}

#[test]
fn lonlat_and_metres_agree() {
    let (lon0, lat0): (f64, f64) = (6.633, 46.52);
    let k = 6_371_008.8 * std::f64::consts::PI / 180.0;
    let to_ll = |x: f64, y: f64| [lon0 + x / (k * lat0.to_radians().cos()), lat0 + y / k];
    let m = [rect(-20.0, -10.0, -5.0, 10.0), rect(5.0, -10.0, 20.0, 10.0)];
    let ll: Vec<Vec<Vec<[f64; 2]>>> = m.iter().map(|r| vec![r.iter().map(|p| to_ll(p[0], p[1])).collect()]).collect();
    let mm: Vec<Vec<Vec<[f64; 2]>>> = m.iter().map(|r| vec![r.clone()]).collect();
    let (a, pa) = run(&collection(&ll), &MapOptions::default());
    let (b, pb) = run(&collection(&mm), &metres());
    let (olon, olat) = a.origin_lonlat.unwrap();
    assert!((olon - lon0).abs() < 1e-9 && (olat - lat0).abs() < 1e-9);
    assert_eq!(b.origin_lonlat, None);
    assert_eq!(a.buildings.len(), b.buildings.len());
    for (x, y) in a.buildings.iter().zip(&b.buildings) {
        assert_eq!(x.len(), y.len());
        for (p, q) in x.iter().zip(y) {
            assert!(p.distance(*q) < 1e-6, "{p} vs {q}");
        }
    }
    assert!((pa.free_area - pb.free_area).abs() < 1e-6);
}

#[test]
fn invalid_json_reports_line_and_column() {
    let text = "{\"type\": \"FeatureCollection\",\n \"features\": [\n   {\"type\": \"Feature\",, }\n]}";
    let err = parse_map(text, "maps/broken.geojson", None, &metres()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, CityError::Json { line: 3, .. }), "{err:?}");
    assert!(msg.starts_with("maps/broken.geojson:3:"), "{msg}");
}

#[test]
fn bad_geometry_names_the_feature() {
    let text = r#"{"type":"FeatureCollection","features":[
        {"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[[0,0],[10,0],[10,10],[0,0]]]}},
        {"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":"oops"}}]}"#;
    let err = parse_map(text, "m.geojson", None, &metres()).unwrap_err();
    assert!(err.to_string().contains("feature 1"), "{err}");
    assert!(err.to_string().contains("m.geojson"), "{err}");
}

#[test]
fn out_of_range_lonlat_says_use_metres() {
    let text = collection(&[vec![rect(500_000.0, 5_000_000.0, 500_010.0, 5_000_010.0)]]);
    let err = parse_map(&text, "utm.geojson", None, &MapOptions::default()).unwrap_err();
    assert!(matches!(err, CityError::NotLonLat { feature: 0, .. }), "{err:?}");
    assert!(err.to_string().contains("--metres"), "{err}");
    // The same file as projected metres is fine, far from the origin included.
    let (map, _) = run(&text, &metres());
    assert_eq!(map.buildings.len(), 1);
}

#[test]
fn empty_map_is_a_clear_error_and_a_boundary_alone_is_free_space() {
    let empty = r#"{"type":"FeatureCollection","features":[]}"#;
    let err = parse_map(empty, "empty.geojson", None, &metres()).unwrap_err();
    assert!(matches!(err, CityError::Empty { .. }), "{err:?}");
    assert!(err.to_string().contains("empty.geojson"));
    let boundary = collection(&[vec![rect(0.0, 0.0, 40.0, 30.0)]]);
    let (map, part) = run_with_boundary(empty, &boundary);
    assert!(map.buildings.is_empty());
    // 40 m × 30 m is larger than a cell may be: refined into a few, covering it exactly.
    assert!(part.cells.len() > 1);
    assert!(part.cells.iter().all(|c| c.edges.iter().all(|e| !matches!(e, CellEdge::Facade { .. }))));
    assert!((part.free_area - 1200.0).abs() < 1e-9);
}

#[test]
fn degenerate_rings_are_dropped() {
    let text = collection(&[vec![vec![[0.0, 0.0], [10.0, 0.0], [20.0, 0.01]]], vec![rect(0.0, 5.0, 10.0, 15.0)]]);
    let (map, _) = run(&text, &metres());
    assert_eq!(map.stats.degenerate_dropped, 1);
    assert_eq!(map.buildings.len(), 1);
}

#[test]
fn non_convex_boundary_is_honoured() {
    let text = collection(&[vec![rect(5.0, 5.0, 10.0, 10.0)]]);
    let boundary = collection(&[vec![vec![[0.0, 0.0], [40.0, 0.0], [40.0, 40.0], [20.0, 20.0], [0.0, 40.0]]]]);
    let (_, part) = run_with_boundary(&text, &boundary);
    let expected = 40.0 * 40.0 - 0.5 * 40.0 * 20.0 - 25.0;
    assert!((part.free_area - expected).abs() < 1e-6, "{}", part.free_area);
}

/// A rectangle of size `w` × `h` centred at `c`, turned by `angle`.
fn turned(c: (f64, f64), w: f64, h: f64, angle: f64) -> Vec<[f64; 2]> {
    let (s, k) = angle.sin_cos();
    [(-w, -h), (w, -h), (w, h), (-w, h)]
        .iter()
        .map(|(dx, dy)| [c.0 + 0.5 * (k * dx - s * dy), c.1 + 0.5 * (s * dx + k * dy)])
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(
        std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(48)))]

    #[test]
    fn random_rectangles_partition_validly(
        rects in prop::collection::vec(
            ((0.0f64..100.0, 0.0f64..80.0), 1.0f64..25.0, 1.0f64..25.0, prop_oneof![Just(0.0f64), -1.6f64..1.6]),
            0..14),
        boundary in prop::bool::ANY,
    ) {
        let mut polys: Vec<Vec<Vec<[f64; 2]>>> = rects.iter().map(|(c, w, h, a)| vec![turned(*c, *w, *h, *a)]).collect();
        if polys.is_empty() && !boundary {
            polys.push(vec![rect(0.0, 0.0, 5.0, 5.0)]);
        }
        let text = collection(&polys);
        let b = collection(&[vec![rect(0.0, 0.0, 100.0, 80.0)]]);
        let map = if boundary {
            parse_map(&text, "random", Some((&b, "boundary")), &metres())
        } else {
            parse_map(&text, "random", None, &metres())
        }.expect("map");
        let part = partition(&map).expect("partition");
        check(&map, &part);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(
        std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(48)))]

    /// Adversarial: corners on a coarse grid (shared walls, exact touching, buildings flush
    /// with or crossing the boundary), jittered by up to a few centimetres (near-touching,
    /// near-duplicate vertices, gaps around a walker's width), some turned.
    #[test]
    fn near_coincident_rectangles_partition_validly(
        rects in prop::collection::vec(
            ((-2i32..42, -2i32..32), 1i32..16, 1i32..16, (-0.08f64..0.08, -0.08f64..0.08),
             prop_oneof![3 => Just(0.0f64), 1 => -0.8f64..0.8]),
            1..16),
        step in prop_oneof![Just(0.5f64), Just(1.0), Just(2.5)],
        boundary in prop::bool::ANY,
    ) {
        let polys: Vec<Vec<Vec<[f64; 2]>>> = rects
            .iter()
            .map(|((x, y), w, h, (jx, jy), a)| {
                let (w, h) = (f64::from(*w) * step, f64::from(*h) * step);
                let c = (f64::from(*x) * step + 0.5 * w + jx, f64::from(*y) * step + 0.5 * h + jy);
                vec![turned(c, w, h, *a)]
            })
            .collect();
        let text = collection(&polys);
        let b = collection(&[vec![rect(0.0, 0.0, 40.0 * step, 30.0 * step)]]);
        let map = if boundary {
            parse_map(&text, "random", Some((&b, "boundary")), &metres())
        } else {
            parse_map(&text, "random", None, &metres())
        }.expect("map");
        let part = partition(&map).expect("partition");
        check(&map, &part);
    }
}

#[test]
fn garbage_is_a_typed_error_or_an_empty_map_never_a_panic() {
    let cases = [
        "42",
        "[]",
        r#"{"type":"FeatureCollection"}"#,
        r#"{"type":"FeatureCollection","features":[{"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[]}}]}"#,
        r#"{"type":"FeatureCollection","features":[{"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[]]}}]}"#,
        r#"{"type":"FeatureCollection","features":[{"type":"Feature","properties":{},"geometry":{"type":"Polygon","coordinates":[[[1],[2],[3]]]}}]}"#,
        r#"{"type":"Polygon","coordinates":[[[0,0],[1e308,0],[1e308,1e308],[0,0]]]}"#,
        r#"{"type":"Polygon","coordinates":[[[0,0],[0,0],[0,0],[0,0]]]}"#,
        r#"{"type":"GeometryCollection","geometries":[{"type":"Point","coordinates":[0,0]}]}"#,
    ];
    for text in cases {
        for opts in [metres(), MapOptions::default()] {
            if let Ok(map) = parse_map(text, "garbage", None, &opts) {
                // Whatever was read must partition.
                let part = partition(&map).expect("partition");
                check(&map, &part);
            }
        }
    }
}
