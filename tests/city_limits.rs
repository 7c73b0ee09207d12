//! Limits of the city pipeline (issue 14): a map too large fails fast with a typed error
//! that says the size, the limit and what to change — before the allocation or the long
//! computation the limit bounds — and a city with no building or no free space is an error,
//! not an empty city. Before these limits, the first four cases below aborted on multi-GB
//! allocations or ran for minutes; the last two wrote a city silently.

use std::sync::Mutex;
use std::time::{Duration, Instant};

use crowdpatch::template::DataSet;
use crowdpatch::world::city::{
    CityError, CityMap, MAX_CELLS, MAX_REGION_AREA, MAX_REGION_SIDE, MAX_RING_VERTICES, MAX_VERTICES, MapOptions,
    parse_map, partition,
};
use crowdpatch::world::{CityOptions, build_city, build_city_with_progress};
use glam::DVec2;

/// What "fast" means: the checks run before any heavy geometry (milliseconds); this leaves
/// room for a slow CI machine. Before the fix these cases took minutes or aborted.
const FAST: Duration = Duration::from_secs(10);

fn metres() -> MapOptions {
    MapOptions { metres: true, ..MapOptions::default() }
}

/// A FeatureCollection of axis-aligned rectangles `(x0, y0, x1, y1)`.
fn rects(list: &[(f64, f64, f64, f64)]) -> String {
    let features: Vec<String> = list
        .iter()
        .map(|&(x0, y0, x1, y1)| {
            format!(
                r#"{{"type":"Feature","properties":{{}},"geometry":{{"type":"Polygon","coordinates":[[[{x0},{y0}],[{x1},{y0}],[{x1},{y1}],[{x0},{y1}],[{x0},{y0}]]]}}}}"#
            )
        })
        .collect();
    format!(r#"{{"type":"FeatureCollection","features":[{}]}}"#, features.join(","))
}

/// Parses and partitions; returns the first error and how long it took to get it.
fn fails(text: &str, boundary: Option<&str>, opts: &MapOptions) -> (CityError, Duration) {
    let t = Instant::now();
    let result =
        parse_map(text, "map.geojson", boundary.map(|b| (b, "boundary.geojson")), opts).and_then(|m| partition(&m));
    match result {
        Ok(p) => panic!("expected an error, got a partition of {} cells", p.cells.len()),
        Err(e) => (e, t.elapsed()),
    }
}

/// The region error names the size and the limit, says what to change, and came fast.
fn assert_region_too_large(e: &CityError, took: Duration) {
    let CityError::RegionTooLarge { width, height, area, max_area, max_side, .. } = e else {
        panic!("expected RegionTooLarge, got {e:?}");
    };
    assert!(*area > *max_area || *width > *max_side || *height > *max_side, "{e:?}");
    assert_eq!((*max_area, *max_side), (MAX_REGION_AREA, MAX_REGION_SIDE));
    let message = e.to_string();
    for needle in ["km²", "limit", "--boundary", "--margin"] {
        assert!(message.contains(needle), "`{needle}` missing from: {message}");
    }
    assert!(took < FAST, "took {took:?}");
}

#[test]
fn two_buildings_far_apart_in_metres_fail_fast() {
    // Was: "memory allocation of 2751463440 bytes failed" (the welding grid along the
    // 1.4·10⁸ m boundary edges).
    let text = rects(&[(0.0, 0.0, 20.0, 20.0), (1.4e8, 0.0, 1.4e8 + 20.0, 20.0)]);
    let (e, took) = fails(&text, None, &metres());
    assert_region_too_large(&e, took);
    assert!(e.to_string().contains("140000060 m × 60 m"), "{e}");
}

#[test]
fn antipodal_lonlat_buildings_fail_fast() {
    // Was: grew past 1.8 GB with no output.
    let text = rects(&[(-179.9, -80.0, -179.8998, -79.9998), (179.8998, 79.9998, 179.9, 80.0)]);
    let (e, took) = fails(&text, None, &MapOptions::default());
    assert_region_too_large(&e, took);
}

#[test]
fn a_large_margin_fails_fast() {
    // --margin 10000 is in the CLI's accepted range: a 20 km square. Was: minutes of
    // triangulation, then hours of patches.
    let text = rects(&[(0.0, 0.0, 20.0, 20.0)]);
    let (e, took) = fails(&text, None, &MapOptions { margin: 10_000.0, ..metres() });
    assert_region_too_large(&e, took);
    // A margin that keeps the region inside the limit is fine (2 × 900 + 20 m a side).
    let map = parse_map(&text, "map.geojson", None, &MapOptions { margin: 900.0, ..metres() }).expect("map");
    assert!(map.stats.buildings == 1);
}

#[test]
fn a_huge_lonlat_boundary_fails_fast() {
    // 100° × 100° of lon/lat. Was: aborted at 5 GB.
    let text = rects(&[(10.0, 10.0, 10.0002, 10.0002)]);
    let boundary = rects(&[(-40.0, -40.0, 60.0, 60.0)]);
    let (e, took) = fails(&text, Some(&boundary), &MapOptions::default());
    assert_region_too_large(&e, took);
}

#[test]
fn a_long_thin_region_fails_on_its_side() {
    // 12 km × 50 m: 0.6 km², inside the area limit, but longer than a side may be.
    let text = rects(&[(0.0, 0.0, 20.0, 20.0)]);
    let boundary = rects(&[(-6000.0, -15.0, 6000.0, 35.0)]);
    let (e, took) = fails(&text, Some(&boundary), &metres());
    assert_region_too_large(&e, took);
}

#[test]
fn a_hand_made_map_is_checked_by_partition_too() {
    let square = |s: f64| vec![DVec2::ZERO, DVec2::new(s, 0.0), DVec2::new(s, s), DVec2::new(0.0, s)];
    let map = CityMap {
        buildings: vec![],
        boundary: square(1e6),
        origin_lonlat: None,
        details: vec![],
        stats: Default::default(),
    };
    let t = Instant::now();
    let e = partition(&map).unwrap_err();
    assert_region_too_large(&e, t.elapsed());
}

/// A round building of `n` vertices 0.1 m apart (every vertex nearly collinear).
fn round_building(n: usize) -> String {
    let r = 0.1 * n as f64 / std::f64::consts::TAU;
    let ring: Vec<String> = (0..=n)
        .map(|i| {
            let a = std::f64::consts::TAU * (i % n) as f64 / n as f64;
            format!("[{},{}]", r * a.cos(), r * a.sin())
        })
        .collect();
    format!(r#"{{"type":"Polygon","coordinates":[[{}]]}}"#, ring.join(","))
}

#[test]
fn a_map_with_too_many_vertices_fails_fast() {
    // Rings each within the ring limit, together beyond the map's. Was: every ring
    // cleaned vertex by vertex, then a union and a closing of them all.
    let k = MAX_VERTICES / MAX_RING_VERTICES + 1;
    let per_ring = MAX_VERTICES / k + 1;
    assert!(per_ring <= MAX_RING_VERTICES);
    let one = round_building(per_ring);
    // The same ring k times: the count comes before any union.
    let rings: Vec<String> =
        (0..k).map(|_| format!(r#"{{"type":"Feature","properties":{{}},"geometry":{one}}}"#)).collect();
    let text = format!(r#"{{"type":"FeatureCollection","features":[{}]}}"#, rings.join(","));
    let (e, took) = fails(&text, None, &metres());
    // Positions as in the file: the closing ones count.
    let n = k * (per_ring + 1);
    assert!(
        matches!(e, CityError::TooManyVertices { vertices, limit, .. } if vertices == n && limit == MAX_VERTICES),
        "{e:?}"
    );
    assert!(e.to_string().contains("simplify"), "{e}");
    assert!(took < FAST, "took {took:?}");
}

#[test]
fn a_ring_with_too_many_vertices_fails_fast() {
    // Was: 40 000 vertices read in 3.3 s, 300 000 in minutes (cleaning is quadratic per ring).
    let (e, took) = fails(&round_building(MAX_RING_VERTICES + 1), None, &metres());
    assert!(
        matches!(e, CityError::TooManyVertices { vertices, limit, .. } if vertices == MAX_RING_VERTICES + 2 && limit == MAX_RING_VERTICES),
        "{e:?}"
    );
    assert!(took < FAST, "took {took:?}");
}

#[test]
fn a_boundary_holding_no_building_is_an_error() {
    // Was: every building dropped as outside, a plaza of 12 cells written with exit 0. The
    // free space is valid geometry (reading and partitioning keep it: a boundary alone is a
    // plaza), so the city refuses it, before any patch.
    let text = rects(&[(0.0, 0.0, 20.0, 20.0), (30.0, 0.0, 50.0, 20.0)]);
    let boundary = rects(&[(100.0, 100.0, 120.0, 120.0)]);
    let map = parse_map(&text, "map.geojson", Some((&boundary, "boundary.geojson")), &metres()).expect("map");
    assert_eq!((map.buildings.len(), map.stats.outside_dropped), (0, 2));
    let cells = partition(&map).expect("partition");
    let data = DataSet::embedded().expect("embedded data");
    let t = Instant::now();
    let e = build_city(&cells, &data, &CityOptions::default()).unwrap_err();
    assert!(t.elapsed() < FAST);
    let message = e.to_string();
    let expected = CityError::NoBuildingInside { buildings: 2 }.to_string();
    assert!(message.contains(&expected), "{message}");
    assert!(
        message.contains("the map has 2 building(s) but none lies inside the boundary")
            && message.contains("--boundary"),
        "{message}"
    );
    // A map file with no building and a boundary is a plaza on purpose: built.
    let empty = r#"{"type":"FeatureCollection","features":[]}"#;
    let plaza = parse_map(empty, "empty.geojson", Some((&boundary, "boundary.geojson")), &metres()).expect("map");
    assert!(build_city(&partition(&plaza).expect("partition"), &data, &CityOptions::default()).is_ok());
}

#[test]
fn a_building_covering_the_boundary_is_an_error() {
    // Was: a city of 0 patches written with exit 0.
    let text = rects(&[(-10.0, -10.0, 30.0, 30.0)]);
    let boundary = rects(&[(5.0, 5.0, 10.0, 10.0)]);
    let (e, _) = fails(&text, Some(&boundary), &metres());
    assert!(matches!(e, CityError::NoFreeSpace { .. }), "{e:?}");
    assert!(e.to_string().contains("cover the whole boundary"), "{e}");
    // The same without a boundary and with no margin: the building is its own bounding box.
    let (e, _) = fails(&rects(&[(0.0, 0.0, 20.0, 20.0)]), None, &MapOptions { margin: 0.0, ..metres() });
    assert!(matches!(e, CityError::NoFreeSpace { .. }), "{e:?}");
}

#[test]
fn too_many_cells_fail_before_labelling() {
    // An open 2 km × 2 km region, exactly the area limit: ~56 000 cells (about 70 m² each),
    // beyond MAX_CELLS; refused after the merge, before any patch. Costs a triangulation
    // of the whole region (a second or two).
    let text = rects(&[(0.0, 0.0, 20.0, 20.0)]);
    let boundary = rects(&[(-990.0, -990.0, 1010.0, 1010.0)]);
    let (e, took) = fails(&text, Some(&boundary), &metres());
    let CityError::TooManyCells { cells, limit, .. } = e else { panic!("expected TooManyCells, got {e:?}") };
    assert!(cells > limit && limit == MAX_CELLS, "{cells} {limit}");
    eprintln!("2 km × 2 km: {cells} cells, refused in {took:?}");
    assert!(took < 4 * FAST, "took {took:?}");
}

#[test]
fn progress_reports_every_cell_up_to_the_total() {
    let text = rects(&[(0.0, 0.0, 10.0, 10.0), (14.0, 0.0, 24.0, 10.0)]);
    let map = parse_map(&text, "map.geojson", None, &metres()).expect("map");
    let cells = partition(&map).expect("partition");
    let data = DataSet::embedded().expect("embedded data");
    let calls = Mutex::new(Vec::new());
    let city = build_city_with_progress(&cells, &data, &CityOptions::default(), &|done, total| {
        calls.lock().unwrap().push((done, total))
    })
    .expect("city");
    let calls = calls.into_inner().unwrap();
    let total = cells.cells.len();
    assert!(total > 1 && city.patches.len() == total);
    assert!(!calls.is_empty());
    assert!(calls.iter().all(|&(_, t)| t == total), "{calls:?}");
    assert!(calls.windows(2).all(|w| w[0].0 < w[1].0), "done must grow: {calls:?}");
    assert_eq!(calls.last(), Some(&(total, total)), "{calls:?}");
}

/// Measurement behind the limits' documentation (not a check): read + partition of a region
/// at the area limit, open and built-up. `cargo test --release --test city_limits -- --ignored
/// --nocapture`.
#[test]
#[ignore = "measurement"]
fn measure_partition_at_the_area_limit() {
    // Built-up: 12 m blocks every 20 m over 1.8 km × 1.8 km (8 100 buildings).
    let mut blocks = Vec::new();
    for i in 0..90 {
        for j in 0..90 {
            let (x, y) = (f64::from(i) * 20.0, f64::from(j) * 20.0);
            blocks.push((x, y, x + 12.0, y + 12.0));
        }
    }
    // Dense: 5 m huts every 7 m (2 m lanes) over 1.9 km × 1.9 km (73 441 buildings, 293 764
    // vertices): far denser than any real district.
    let mut huts = Vec::new();
    for i in 0..271 {
        for j in 0..271 {
            let (x, y) = (f64::from(i) * 7.0, f64::from(j) * 7.0);
            huts.push((x, y, x + 5.0, y + 5.0));
        }
    }
    let only = std::env::var("MEASURE").unwrap_or_default();
    for (name, text) in [("open", rects(&[(0.0, 0.0, 20.0, 20.0)])), ("blocks", rects(&blocks)), ("huts", rects(&huts))]
    {
        if !only.is_empty() && only != name {
            continue;
        }
        let boundary = rects(&[(-100.0, -100.0, 1900.0, 1900.0)]);
        let t = Instant::now();
        let map = parse_map(&text, name, Some((&boundary, "b")), &metres()).expect("map");
        let read = t.elapsed();
        let t = Instant::now();
        let result = partition(&map);
        let part = t.elapsed();
        match result {
            Ok(p) => eprintln!("{name}: read {read:?}, partition {part:?}: {} cells, {:?}", p.cells.len(), p.stats),
            Err(e) => eprintln!("{name}: read {read:?}, partition {part:?}: {e}"),
        }
    }
}
