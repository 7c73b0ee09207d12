//! The top-down city: cells become patches whose links are continuous and whose walkers keep
//! apart across shared edges; the build is deterministic and messy maps never crash it.

use crowdpatch::template::DataSet;
use crowdpatch::world::city::{MapOptions, parse_map, partition, read_map};
use crowdpatch::world::{City, CityOptions, build_city, check_links, cross_border_clearance, export_placed};

fn city_of(map: &crowdpatch::world::city::CityMap, seed: u64) -> City {
    let data = DataSet::embedded().expect("embedded data");
    let cells = partition(map).expect("partition");
    build_city(&cells, &data, &CityOptions { seed, ..CityOptions::default() }).expect("city")
}

fn example() -> crowdpatch::world::city::CityMap {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/blocks.geojson");
    read_map(&path, None, &MapOptions::default()).expect("the example map reads")
}

#[test]
fn example_city_links_are_continuous_and_every_shared_crossing_is_linked() {
    let map = example();
    let city = city_of(&map, 1);
    let c = check_links(&city.patches);
    assert!(c.links > 500, "{c:?}");
    assert_eq!(c.unlinked, 0, "{c:?}");
    assert!(c.position <= 1e-4, "{c:?}");
    assert!(c.time <= 1e-9, "{c:?}");
    assert!(c.velocity <= 0.05, "{c:?}");
    // Most shared edges carry walkers: the treatment of hard cases is the exception.
    let s = &city.stats;
    assert!(s.shared_edges_with_walkers * 10 >= s.shared_edges * 7, "{s:?}");
    for p in &city.patches {
        let report = crowdpatch::patch::verify(&p.patch);
        assert!(report.is_ok(), "cell {}: {}", p.id, report.violations[0]);
    }
}

#[test]
fn example_city_cells_cover_the_free_space() {
    let map = example();
    let cells = partition(&map).unwrap();
    let city = city_of(&map, 1);
    let area: f64 = city.patches.iter().map(|p| f64::from(p.patch.polygon.area())).sum();
    assert!((area - cells.free_area).abs() <= 1e-5 * cells.free_area, "{area} vs {}", cells.free_area);
}

#[test]
fn walkers_of_neighbouring_cells_keep_apart() {
    let city = city_of(&example(), 2);
    let r = f64::from(crowdpatch::limits::WalkerLimits::default().radius);
    let (d, a, b, t) = cross_border_clearance(&city.patches, 2.0 * r).expect("neighbours share time");
    eprintln!("closest cross-border pair: {d:.3} m (cells {a}, {b}, t = {t:.2} s)");
    assert!(d >= 2.0 * r - 0.01, "walkers of cells {a} and {b} come {d:.3} m close at t = {t:.2} s");
}

#[test]
fn a_city_is_the_same_whatever_the_thread_count() {
    let map = example();
    let bytes = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| serde_json::to_string(&export_placed(&city_of(&map, 5).patches, 0.1)).unwrap())
    };
    assert!(bytes(1) == bytes(2), "the city differs between 1 and 2 threads");
}

/// Every messy case in one map (metres): a near-duplicate vertex, overlapping and touching
/// buildings, a courtyard, a building across the boundary, a 0.3 m gap, a 0.2 m notch.
const MESSY: &str = r#"{"type": "FeatureCollection", "features": [
  {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [[[0,0],[10,0],[10,0.001],[10,8],[0,8],[0,0]]]}},
  {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [[[8,2],[16,2],[16,6],[8,6],[8,2]]]}},
  {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [[[16,0],[22,0],[22,8],[16,8],[16,0]]]}},
  {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [[[30,0],[42,0],[42,12],[30,12],[30,0]],[[33,3],[39,3],[39,9],[33,9],[33,3]]]}},
  {"type": "Feature", "properties": {}, "geometry": {"type": "Polygon", "coordinates": [[[42.3,0],[50,0],[50,5],[45,5],[45,5.2],[50,5.2],[50,12],[42.3,12],[42.3,0]]]}},
  {"type": "Feature", "properties": {}, "geometry": {"type": "MultiPolygon", "coordinates": [[[[0,20],[6,20],[6,26],[0,26],[0,20]]], [[[10,20],[14,20],[14,40],[10,40],[10,20]]]]}}
]}"#;

#[test]
fn a_messy_map_builds_a_valid_city() {
    let boundary = r#"{"type": "Polygon", "coordinates": [[[-8,-8],[58,-8],[58,34],[-8,34],[-8,-8]]]}"#;
    let opts = MapOptions { metres: true, ..MapOptions::default() };
    let map = parse_map(MESSY, "messy.geojson", Some((boundary, "boundary.geojson")), &opts).expect("messy map reads");
    assert!(map.stats.clipped >= 1 && map.stats.merged >= 1 && map.stats.holes_filled >= 1, "{:?}", map.stats);
    let city = city_of(&map, 3);
    let c = check_links(&city.patches);
    assert_eq!(c.unlinked, 0, "{c:?}");
    assert!(c.position <= 1e-4 && c.velocity <= 0.05, "{c:?}");
    assert!(city.stats.trajectories > 50, "{:?}", city.stats);
    for p in &city.patches {
        assert!(crowdpatch::patch::verify(&p.patch).is_ok(), "cell {}", p.id);
    }
}

/// The district fixture is what the project's generator makes (so anyone can make it again,
/// or a larger one), and reads as a map whose buildings have heights and courtyards.
#[test]
fn the_district_fixture_is_the_generators_output_and_has_heights_and_courtyards() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("maps/district.geojson");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text == crowdpatch::world::city::synthetic_district(60, 1),
        "maps/district.geojson is not synthetic_district(60, 1): make it again"
    );
    let map = read_map(&path, None, &MapOptions::default()).unwrap();
    assert!(map.stats.courtyards >= 3, "{:?}", map.stats);
    let with_height = map.details.iter().filter(|d| d.height.is_some()).count();
    assert!(with_height * 2 > map.buildings.len(), "{with_height} of {} buildings have a height", map.buildings.len());
}

/// The city window's first view looks down at a street with walkers from above the roofs,
/// and does not stand over a building: checked against the map's rings by a plain
/// crossing count, and against the patches' own walker counts.
#[test]
fn the_first_view_looks_down_at_a_busy_street_from_over_free_space() {
    let map = example();
    let city = city_of(&map, 1);
    let (eye, yaw, pitch) = crowdpatch::world::first_view(&map, &crowdpatch::world::walker_spots(&city.patches));
    assert!(eye.is_finite() && yaw.is_finite() && pitch < -0.3 && pitch > -1.2, "{eye} {yaw} {pitch}");
    assert!((20.0..=60.0).contains(&eye.y), "eye {} m up", eye.y);
    let ground = glam::DVec2::new(eye.x, -eye.z);
    // Where the view's centre meets the ground.
    let spot = ground + glam::DVec2::from_angle(yaw) * (eye.y / (-pitch).tan());
    let inside = |ring: &[glam::DVec2], p: glam::DVec2| {
        let crossings = (0..ring.len())
            .filter(|&i| {
                let (a, b) = (ring[i], ring[(i + 1) % ring.len()]);
                (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x)
            })
            .count();
        crossings % 2 == 1
    };
    assert!(!map.buildings.iter().any(|b| inside(b, ground)), "the eye stands over a building at {ground}");
    let near_facade = map.buildings.iter().flatten().any(|v| v.distance(spot) < 40.0);
    assert!(near_facade, "the view's centre {spot} is far from every building");
    let walkers_near: usize = city
        .patches
        .iter()
        .filter(|p| (p.origin + p.patch.polygon.vertices()[0].as_dvec2()).distance(spot) < 30.0)
        .map(|p| p.patch.trajectories.len())
        .sum();
    assert!(walkers_near >= 20, "{walkers_near} walkers' trajectories within 30 m of the view's centre");
}

/// A grid of equal blocks on whole metres: many cells have the same shape.
fn grid_map(n: usize) -> crowdpatch::world::city::CityMap {
    let text = crowdpatch::report::grid_geojson(n);
    parse_map(&text, "grid", None, &MapOptions { metres: true, margin: 12.0, ..MapOptions::default() }).unwrap()
}

/// Cells of the same input take one patch: the city is the same cell for cell whether each
/// is made or the library serves the repeats, and a grid has repeats (38 of its 414 cells
/// when this was written: the four pattern variants and the doors make most edges differ).
#[test]
fn cells_of_the_same_shape_and_patterns_reuse_one_patch_and_change_nothing() {
    let map = grid_map(5);
    let data = DataSet::embedded().unwrap();
    let cells = partition(&map).unwrap();
    let with = build_city(&cells, &data, &CityOptions::default()).unwrap();
    let without = build_city(&cells, &data, &CityOptions { reuse: false, ..CityOptions::default() }).unwrap();
    assert_eq!(without.stats.reused, 0);
    assert!(with.stats.reused > 0, "{} of {} cells reused", with.stats.reused, cells.cells.len());
    assert_eq!(with.patches.len(), without.patches.len());
    for (a, b) in with.patches.iter().zip(&without.patches) {
        assert!(a.patch == b.patch, "cell {} differs with reuse", a.id);
    }
    assert_eq!(with.stats.edges_emptied, without.stats.edges_emptied);
}

/// How walkers in corridor cells move, over walkers present every 0.5 s of a period: the mean
/// |cos| between their velocity and the cell's axis (0.64 for directions at random); of those
/// walking along it (|cos| ≥ 0.7, more than 0.2 m off the cell's centre line), the share on the
/// left of their direction of motion (two-way lanes as `lanes_two_way` draws them; 0.5 without
/// lanes); and the number of samples.
fn along_corridors(
    city: &City,
    cells: &crowdpatch::world::city::Partition,
    net: &crowdpatch::world::city::StreetNetwork,
) -> (f64, f64, usize) {
    use crowdpatch::world::city::CellPlace;
    let (mut sum, mut n, mut left, mut lateral_n) = (0.0, 0usize, 0usize, 0usize);
    let mut out = Vec::new();
    for p in &city.patches {
        let CellPlace::Corridor { axis } = net.places[p.id as usize] else { continue };
        let c = &cells.cells[p.id as usize];
        let centre = c.vertices.iter().copied().sum::<glam::DVec2>() / c.vertices.len() as f64 - p.origin;
        for k in 0..20 {
            p.patch.walkers_at(f64::from(k) * 0.5, &mut out);
            for w in &out {
                let v = w.velocity.as_dvec2();
                if v.length() <= 0.3 {
                    continue;
                }
                let cos = v.normalize().dot(axis);
                sum += cos.abs();
                n += 1;
                let lateral = (w.position.as_dvec2() - centre).dot((axis * cos.signum()).perp());
                if cos.abs() >= 0.7 && lateral.abs() > 0.2 {
                    lateral_n += 1;
                    left += usize::from(lateral > 0.0);
                }
            }
        }
    }
    (sum / n.max(1) as f64, left as f64 / lateral_n.max(1) as f64, n)
}

/// Flows along streets: edge patterns follow the street network (lanes across corridors, a
/// trickle along them, crossings where they meet, balanced so that every face has a way
/// out), so walkers in corridors walk along them, each direction on its own side, and few
/// shared edges are cut. Counted on
/// the placed patches' faces, not on the build's own counts; the same map with flows off is
/// the baseline (every shared edge starts with one pattern, `street_sparse`; the ladder, the
/// balance and the partition are the same).
#[test]
fn walkers_flow_along_the_streets_and_few_edges_are_cut() {
    let data = DataSet::embedded().unwrap();
    let district = crowdpatch::world::city::synthetic_district(60, 1);
    for (name, map) in
        [("blocks", example()), ("district", parse_map(&district, "district", None, &MapOptions::default()).unwrap())]
    {
        let cells = partition(&map).unwrap();
        let net = crowdpatch::world::city::StreetNetwork::new(&cells);
        let city = build_city(&cells, &data, &CityOptions::default()).unwrap();
        let flat = build_city(&cells, &data, &CityOptions { flows: false, ..CityOptions::default() }).unwrap();
        // Shared edges and through-route edges without a walker, from the patches.
        let (mut shared, mut cut, mut lanes, mut lanes_cut) = (0, 0, 0, 0);
        for (i, c) in cells.cells.iter().enumerate() {
            for (e, a) in c.edges.iter().enumerate() {
                let crowdpatch::world::city::CellEdge::Shared { cell, edge } = *a else { continue };
                if cell < i {
                    continue;
                }
                let empty = city.patches[i].patch.faces[e].pattern.points.is_empty();
                // Both sides agree (the link check sees crossings on one side only otherwise).
                assert_eq!(empty, city.patches[cell].patch.faces[edge].pattern.points.is_empty());
                shared += 1;
                cut += usize::from(empty);
                if net.flow(i, e) == Some(crowdpatch::world::city::EdgeFlow::Lane) {
                    lanes += 1;
                    lanes_cut += usize::from(empty);
                }
            }
        }
        let (along, keep, samples) = along_corridors(&city, &cells, &net);
        let (along_flat, keep_flat, _) = along_corridors(&flat, &cells, &net);
        eprintln!(
            "{name}: {cut} of {shared} shared edges cut, {lanes_cut} of {lanes} through-route edges; \
             along corridors {along:.3}, on their lane's side {keep:.3} (flows off {along_flat:.3}, \
             {keep_flat:.3}; {samples} samples)"
        );
        assert!(cut * 100 <= shared * 3, "{name}: {cut} of {shared} shared edges cut (target ≤ 3 %)");
        assert_eq!(lanes_cut, 0, "{name}: {lanes_cut} of {lanes} through-route edges cut");
        assert!(samples > 1000, "{name}: {samples}");
        assert!(along >= along_flat + 0.03, "{name}: along corridors {along:.3} vs {along_flat:.3} with flows off");
        // Lanes both ways: walkers keep to their side (measured 0.68 and 0.72; 0.47 and 0.46 off).
        assert!(keep >= 0.6 && keep >= keep_flat + 0.15, "{name}: {keep:.3} on their side vs {keep_flat:.3} off");
        assert!(links_ok(&city), "{name}");
    }
}

fn links_ok(city: &City) -> bool {
    let c = check_links(&city.patches);
    c.unlinked == 0 && c.position <= 1e-4 && c.time <= 1e-9
}

/// A cul-de-sac: a U-shaped block around an 8 m street 52 m long, closed at its far end. Its
/// walkers can only come back the way they came or go into a building: the dead end gets a
/// door (its only way out), and no edge of the street is cut. By hand: the cells between the
/// two wings are the street's; the one holding (90, 30) is its dead end.
#[test]
fn a_dead_end_street_keeps_its_walkers_and_gets_a_door() {
    use crowdpatch::world::city::CellEdge;
    let ring =
        |x0: f64, y0: f64, x1: f64, y1: f64| format!("[[[{x0},{y0}],[{x1},{y0}],[{x1},{y1}],[{x0},{y1}],[{x0},{y0}]]]");
    let feature = |r: String| {
        format!(r#"{{"type":"Feature","properties":{{}},"geometry":{{"type":"Polygon","coordinates":{r}}}}}"#)
    };
    let text = format!(
        r#"{{"type":"FeatureCollection","features":[{},{},{}]}}"#,
        feature(ring(40.0, 34.0, 100.0, 60.0)),
        feature(ring(40.0, 0.0, 100.0, 26.0)),
        feature(ring(92.0, 26.0, 100.0, 34.0))
    );
    let map = parse_map(&text, "cul-de-sac", None, &MapOptions { metres: true, margin: 20.0, ..MapOptions::default() })
        .unwrap();
    let data = DataSet::embedded().unwrap();
    let cells = partition(&map).unwrap();
    let city = build_city(&cells, &data, &CityOptions::default()).unwrap();
    let inside = |c: &crowdpatch::world::city::Cell| {
        let m = c.vertices.iter().copied().sum::<glam::DVec2>() / c.vertices.len() as f64;
        (44.0..92.0).contains(&m.x) && (26.0..34.0).contains(&m.y)
    };
    let holds = |c: &crowdpatch::world::city::Cell, p: glam::DVec2| {
        (0..c.vertices.len())
            .all(|k| (c.vertices[(k + 1) % c.vertices.len()] - c.vertices[k]).perp_dot(p - c.vertices[k]) >= 0.0)
    };
    let mut street = 0;
    for (i, c) in cells.cells.iter().enumerate().filter(|(_, c)| inside(c) || holds(c, glam::DVec2::new(90.0, 30.0))) {
        street += 1;
        let faces = &city.patches[i].patch.faces;
        for (e, a) in c.edges.iter().enumerate() {
            if matches!(a, CellEdge::Shared { .. }) {
                assert!(!faces[e].pattern.points.is_empty(), "the street's cell {i} has edge {e} cut");
            }
        }
        if holds(c, glam::DVec2::new(90.0, 30.0)) {
            let doors = c
                .edges
                .iter()
                .enumerate()
                .filter(|(e, a)| matches!(a, CellEdge::Facade { .. }) && !faces[*e].pattern.points.is_empty())
                .count();
            assert!(doors >= 1, "the dead end (cell {i}) has no door");
        }
    }
    assert!(street >= 3, "{street} cells in the street");
    assert!(links_ok(&city));
}
