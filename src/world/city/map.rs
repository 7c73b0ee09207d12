//! Reading building footprints from GeoJSON and cleaning them into a [`CityMap`]: disjoint,
//! hole-free, counter-clockwise building rings in local metres inside one boundary ring.
//!
//! Every messy case of real footprint data has one defined treatment here (the tests name
//! each one):
//!
//! * **Projection.** WGS84 lon/lat is projected with an equirectangular projection about the
//!   centre of the map's bounding box: `x = R·Δλ·cos φ₀`, `y = R·Δφ`, R = 6 371 008.8 m. Lengths
//!   are right to a relative ~|tan φ₀·Δφ| (≈ 2·10⁻⁴ at 1 km from the centre at 50° N: a 20 m
//!   facade is right to 4 mm), which is plenty for a crowd on a city district; project larger
//!   areas yourself and pass `metres`. Projected input (`metres`) is used as it is.
//! * **Snapping.** Coordinates are rounded to the `snap` grid; consecutive vertices at most one
//!   snap step apart are merged and vertices within half a step of the line through their
//!   neighbours are dropped. Rings left with fewer than 3 vertices or less than one snap cell
//!   of area are dropped (counted in [`MapStats::degenerate_dropped`]).
//! * **Holes** (courtyards) are filled: a courtyard is not reachable from the street, so it
//!   is not walkable space. The same holds for free space that buildings enclose completely.
//! * **Overlapping or touching buildings** are united (geo's `BooleanOps`), so buildings are
//!   disjoint.
//! * **Gaps narrower than a walker** (`min_gap`, 0.6 m by default) between two buildings, or
//!   between a building and the boundary, and notches in a facade narrower than that, are not
//!   walkable: the union of buildings and the outside of the boundary is *closed*
//!   morphologically (offset out by `min_gap / 2`, then back in, with mitred corners so that
//!   rectangular footprints come back exact). Buildings that end up closer than `min_gap` are
//!   one building. The closing offsets edges along their lines, so it fills gaps between
//!   roughly parallel walls but keeps a wedge (two walls meeting at an angle) up to its apex:
//!   the narrow tip of a wedge becomes thin cells downstream.
//! * **Near-touching buildings** (a corner within one snap step of another building or of
//!   the boundary) are welded so that they touch exactly: no free sliver a hair wide.
//! * **Boundary.** An optional polygon file (read the same way); else the bounding box of all
//!   buildings grown by `margin`. Buildings crossing it are clipped; buildings outside it
//!   dropped.

use std::collections::HashMap;
use std::path::Path;

use geo::algorithm::buffer::{BufferStyle, LineJoin};
use geo::{Area, BooleanOps, Buffer, Contains, Coord, Intersects, LineString, MultiPolygon, Polygon, unary_union};
use glam::DVec2;
use serde_json::Value;

use super::error::CityError;
use super::limits::{check_region, check_ring_vertices, check_vertices};

/// Mean Earth radius (IUGG), metres.
pub const EARTH_RADIUS: f64 = 6_371_008.8;

/// Mitred corners down to this interior angle (radians) when closing narrow gaps: sharper
/// corners are bevelled and lose a little of their tip.
const MITRE_MIN_ANGLE: f64 = 0.2;

/// How a map file is read.
#[derive(Clone, Debug, PartialEq)]
pub struct MapOptions {
    /// Input coordinates are already projected in metres; otherwise WGS84 lon/lat.
    pub metres: bool,
    /// Margin (metres) around the buildings' bounding box when no boundary is given.
    pub margin: f64,
    /// Snap grid (metres).
    pub snap: f64,
    /// Gaps and notches narrower than this (metres) are not walkable: a walker's width.
    pub min_gap: f64,
}

impl Default for MapOptions {
    fn default() -> Self {
        Self { metres: false, margin: 20.0, snap: 0.05, min_gap: 0.6 }
    }
}

/// What cleaning did to the input: every polygon is accounted for.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MapStats {
    /// Features in the file (a bare geometry counts as one).
    pub features: usize,
    /// Polygons read (each part of a MultiPolygon counts).
    pub polygons: usize,
    /// Geometries that are not polygons, and features without a geometry: skipped.
    pub skipped_geometries: usize,
    /// Interior rings filled: input courtyards and free space enclosed by buildings.
    pub holes_filled: usize,
    /// Vertices removed by snapping: duplicates, near-duplicates and nearly collinear ones.
    pub vertices_snapped: usize,
    /// Rings dropped because snapping left them degenerate.
    pub degenerate_dropped: usize,
    /// Polygons that disappeared into another one by union (overlapping or touching).
    pub merged: usize,
    /// Buildings that disappeared into another one because the gap was narrower than `min_gap`.
    pub gap_merged: usize,
    /// Buildings cut by the boundary.
    pub clipped: usize,
    /// Buildings entirely outside the boundary, dropped.
    pub outside_dropped: usize,
    /// Buildings in the cleaned map.
    pub buildings: usize,
}

/// A cleaned city map in local metres.
#[derive(Clone, Debug, PartialEq)]
pub struct CityMap {
    /// Counter-clockwise outer rings (not closed: the last vertex is not the first again),
    /// disjoint, no holes, inside the boundary.
    pub buildings: Vec<Vec<DVec2>>,
    /// The walkable area's outer limit, counter-clockwise.
    pub boundary: Vec<DVec2>,
    /// The lon/lat (degrees) of the local origin, when the input was lon/lat.
    pub origin_lonlat: Option<(f64, f64)>,
    pub stats: MapStats,
}

/// Reads a map file and an optional boundary file; see the module doc for the treatment of
/// messy input.
pub fn read_map(path: &Path, boundary: Option<&Path>, opts: &MapOptions) -> Result<CityMap, CityError> {
    let read = |p: &Path| std::fs::read_to_string(p).map_err(|source| CityError::Io { path: p.to_path_buf(), source });
    let text = read(path)?;
    let boundary_text = match boundary {
        Some(b) => Some((read(b)?, b.display().to_string())),
        None => None,
    };
    parse_map(&text, &path.display().to_string(), boundary_text.as_ref().map(|(t, s)| (t.as_str(), s.as_str())), opts)
}

/// [`read_map`] on text already in memory. `source` names the text in messages; `boundary`
/// is the boundary file's text and name.
pub fn parse_map(
    text: &str,
    source: &str,
    boundary: Option<(&str, &str)>,
    opts: &MapOptions,
) -> Result<CityMap, CityError> {
    check_options(opts)?;
    let mut stats = MapStats::default();
    let raw = read_polygons(text, source, &mut stats)?;
    let raw_boundary = match boundary {
        Some((btext, bsource)) => {
            let mut bstats = MapStats::default();
            let polys = read_polygons(btext, bsource, &mut bstats)?;
            if polys.is_empty() {
                return Err(CityError::BadBoundary {
                    path: bsource.to_string(),
                    message: "the boundary file holds no polygon".into(),
                });
            }
            Some((polys, bsource))
        }
        None => None,
    };

    // Before any polygon operation: the input's size bounds their cost.
    let rings = || raw.iter().chain(raw_boundary.iter().flat_map(|(b, _)| b.iter())).map(|r| r.exterior.len());
    check_vertices(rings().sum(), "the map (buildings and boundary)")?;
    check_ring_vertices(rings().max().unwrap_or(0))?;

    // Projection: about the centre of everything that was read.
    let origin_lonlat = if opts.metres {
        None
    } else {
        check_lonlat(&raw, source)?;
        if let Some((b, bsource)) = &raw_boundary {
            check_lonlat(b, bsource)?;
        }
        let all = raw.iter().chain(raw_boundary.iter().flat_map(|(b, _)| b.iter()));
        let (mut lo, mut hi) = (DVec2::INFINITY, DVec2::NEG_INFINITY);
        for p in all.flat_map(|r| r.exterior.iter()) {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        lo.is_finite().then(|| {
            let c = (lo + hi) * 0.5;
            (c.x, c.y)
        })
    };
    let project = |p: DVec2| match origin_lonlat {
        Some(o) => project_lonlat(p, o),
        None => p,
    };

    // Snap every exterior ring; holes are filled.
    // A self-intersecting ring (a bow tie) is made valid by the non-zero rule.
    let mut polygons = Vec::new();
    for r in &raw {
        stats.holes_filled += r.holes;
        let ring: Vec<DVec2> = r.exterior.iter().map(|p| project(*p)).collect();
        let repaired =
            snap_ring(&ring, opts.snap, &mut stats.vertices_snapped).map(|r| repair(&to_polygon(&r), opts.snap));
        match repaired {
            Some(parts) if !parts.is_empty() => polygons.extend(parts),
            _ => stats.degenerate_dropped += 1,
        }
    }

    let boundary_ring = match &raw_boundary {
        Some((b, bsource)) => boundary_from(b, bsource, &project, opts)?,
        None => {
            let (mut lo, mut hi) = (DVec2::INFINITY, DVec2::NEG_INFINITY);
            for p in polygons.iter().flat_map(|p| p.exterior().coords()) {
                lo = lo.min(DVec2::new(p.x, p.y));
                hi = hi.max(DVec2::new(p.x, p.y));
            }
            if !lo.is_finite() {
                return Err(CityError::Empty { path: source.to_string() });
            }
            let lo = ((lo - opts.margin) / opts.snap).floor() * opts.snap;
            let hi = ((hi + opts.margin) / opts.snap).ceil() * opts.snap;
            vec![lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)]
        }
    };
    // The region bounds everything after this: the closing, the welding grid, the
    // triangulation and the number of cells. Check it before any of them runs.
    check_region(&boundary_ring)?;
    let boundary_poly = to_polygon(&boundary_ring);

    // Union: overlapping and touching buildings become one.
    let united = unary_union(&polygons);
    stats.merged = polygons.len().saturating_sub(united.0.len());
    let mut inside = Vec::new();
    for p in united.0 {
        if !boundary_poly.intersects(&p) {
            stats.outside_dropped += 1;
        } else {
            if !boundary_poly.contains(&p) {
                stats.clipped += 1;
            }
            inside.push(p);
        }
    }
    let kept = inside.len();

    // Closing: gaps narrower than a walker, between buildings or to the boundary, are filled.
    let buildings = MultiPolygon(inside);
    let closed = if opts.min_gap > 0.0 && !buildings.0.is_empty() {
        let frame = frame_around(&boundary_ring, opts.min_gap + opts.margin.max(1.0));
        let obstacles = buildings.union(&frame);
        let style = |d: f64| BufferStyle::new(d).line_join(LineJoin::Miter(MITRE_MIN_ANGLE));
        let r = opts.min_gap * 0.5;
        obstacles.buffer_with_style(style(r)).buffer_with_style(style(-r))
    } else {
        buildings
    };
    let clipped = closed.intersection(&boundary_poly);

    // Holes of the result are enclosed free space: filled. Filling can make one building
    // contain another (a building standing in a courtyard), so unite once more.
    let filled: Vec<Polygon> = clipped
        .0
        .into_iter()
        .map(|p| {
            stats.holes_filled += p.interiors().len();
            Polygon::new(p.exterior().clone(), vec![])
        })
        .collect();
    let filled = unary_union(&filled);

    let mut out = finish(&filled, &boundary_ring, opts.snap, 0.5 * opts.snap, &mut stats);
    // Near-touching buildings — a corner within one snap step of another building, as where
    // two buildings meet in a wedge, which the closing keeps — are welded so that they touch
    // exactly, then united again (keeping the vertices the weld put into edges).
    if weld(&mut out, opts.snap) > 0 {
        let polys: Vec<Polygon> = out.iter().map(|r| to_polygon(r)).collect();
        out = finish(&unary_union(&polys), &boundary_ring, opts.snap, 1e-9, &mut stats);
    }
    // A stable, readable order: by lowest-left vertex.
    out.sort_by(|a, b| {
        let key = |r: &[DVec2]| {
            r.iter().fold((f64::INFINITY, f64::INFINITY), |k, p| {
                if p.y.total_cmp(&k.0).then(p.x.total_cmp(&k.1)).is_lt() { (p.y, p.x) } else { k }
            })
        };
        let (ka, kb) = (key(a), key(b));
        ka.0.total_cmp(&kb.0).then(ka.1.total_cmp(&kb.1))
    });
    stats.gap_merged = kept.saturating_sub(out.len());
    stats.buildings = out.len();
    Ok(CityMap { buildings: out, boundary: boundary_ring, origin_lonlat, stats })
}

/// Exterior rings of `mp`, holes filled, cleaned (see [`clean_ring`]); vertices within one
/// snap step of the boundary are put on it (exactly for axis-aligned boundary edges and its
/// corners), so a building touching the boundary leaves no sliver of free space.
fn finish(mp: &MultiPolygon, boundary: &[DVec2], snap: f64, max_dev: f64, stats: &mut MapStats) -> Vec<Vec<DVec2>> {
    let on_boundary = |p: DVec2| ring_distance(boundary, p) < 1e-6;
    let mut out = Vec::new();
    for p in &mp.0 {
        stats.holes_filled += p.interiors().len();
        let ring = from_line_string(p.exterior());
        match clean_ring(&ring, snap, max_dev, &on_boundary, &mut stats.vertices_snapped) {
            Some(r) => out.push(
                r.into_iter()
                    .map(|p| if ring_distance(boundary, p) < snap { onto_ring(boundary, p) } else { p })
                    .collect(),
            ),
            None => stats.degenerate_dropped += 1,
        }
    }
    out
}

fn check_options(opts: &MapOptions) -> Result<(), CityError> {
    if !(opts.snap.is_finite() && opts.snap > 0.0 && opts.snap <= 1.0) {
        return Err(CityError::Options(format!("snap must lie in (0, 1] m, got {}", opts.snap)));
    }
    if !(opts.margin.is_finite() && opts.margin >= 0.0) {
        return Err(CityError::Options(format!("margin must be finite and ≥ 0 m, got {}", opts.margin)));
    }
    if !(opts.min_gap.is_finite() && (0.0..=10.0).contains(&opts.min_gap)) {
        return Err(CityError::Options(format!("min_gap must lie in [0, 10] m, got {}", opts.min_gap)));
    }
    Ok(())
}

/// Equirectangular projection of `(lon, lat)` degrees about `origin` (degrees), in metres.
#[must_use]
pub fn project_lonlat(p: DVec2, origin: (f64, f64)) -> DVec2 {
    let (lon0, lat0) = origin;
    let k = EARTH_RADIUS * std::f64::consts::PI / 180.0;
    DVec2::new(k * (p.x - lon0) * lat0.to_radians().cos(), k * (p.y - lat0))
}

/// One polygon as read: its exterior ring (input units) and how many holes it had.
struct RawPolygon {
    feature: usize,
    exterior: Vec<DVec2>,
    holes: usize,
}

fn read_polygons(text: &str, source: &str, stats: &mut MapStats) -> Result<Vec<RawPolygon>, CityError> {
    let value: Value = serde_json::from_str(text).map_err(|e| CityError::Json {
        path: source.to_string(),
        line: e.line(),
        column: e.column(),
        message: e.to_string(),
    })?;
    let geojson_error = |what: String, e: serde_json::Error| CityError::GeoJson {
        path: source.to_string(),
        what,
        message: e.to_string(),
    };
    let kind = value.get("type").and_then(Value::as_str).unwrap_or("").to_string();
    let mut out = Vec::new();
    let mut take = |feature: usize, geometry: Option<geojson::Geometry>, stats: &mut MapStats| match geometry {
        Some(g) => collect_geometry(&g.value, feature, source, &mut out, stats),
        None => {
            stats.skipped_geometries += 1;
            Ok(())
        }
    };
    match kind.as_str() {
        "FeatureCollection" => {
            let features = value.get("features").and_then(Value::as_array).ok_or_else(|| CityError::GeoJson {
                path: source.to_string(),
                what: "the FeatureCollection".into(),
                message: "it has no `features` array".into(),
            })?;
            stats.features = features.len();
            for (i, f) in features.iter().enumerate() {
                let feature: geojson::Feature =
                    serde_json::from_value(f.clone()).map_err(|e| geojson_error(format!("feature {i}"), e))?;
                take(i, feature.geometry, stats)?;
            }
        }
        "Feature" => {
            stats.features = 1;
            let feature: geojson::Feature =
                serde_json::from_value(value).map_err(|e| geojson_error("the feature".into(), e))?;
            take(0, feature.geometry, stats)?;
        }
        _ => {
            stats.features = 1;
            let geometry: geojson::Geometry =
                serde_json::from_value(value).map_err(|e| geojson_error("the top-level object".into(), e))?;
            take(0, Some(geometry), stats)?;
        }
    }
    Ok(out)
}

fn collect_geometry(
    g: &geojson::GeometryValue,
    feature: usize,
    source: &str,
    out: &mut Vec<RawPolygon>,
    stats: &mut MapStats,
) -> Result<(), CityError> {
    use geojson::GeometryValue as G;
    let mut polygon = |rings: &geojson::PolygonType, stats: &mut MapStats| -> Result<(), CityError> {
        stats.polygons += 1;
        let Some(exterior) = rings.first() else {
            stats.degenerate_dropped += 1;
            return Ok(());
        };
        let mut pts = Vec::with_capacity(exterior.len());
        for p in exterior {
            let &[x, y, ..] = p.as_slice() else {
                return Err(CityError::BadGeometry {
                    path: source.to_string(),
                    feature,
                    message: format!("a position has {} coordinates, it needs at least 2 (x, y)", p.len()),
                });
            };
            if !(x.is_finite() && y.is_finite() && x.abs() < 1e9 && y.abs() < 1e9) {
                return Err(CityError::BadGeometry {
                    path: source.to_string(),
                    feature,
                    message: format!(
                        "coordinate ({}, {}) is not a finite number below 10⁹ (metres or degrees)",
                        crate::text::readable(x),
                        crate::text::readable(y)
                    ),
                });
            }
            pts.push(DVec2::new(x, y));
        }
        out.push(RawPolygon { feature, exterior: pts, holes: rings.len().saturating_sub(1) });
        Ok(())
    };
    match g {
        G::Polygon { coordinates } => polygon(coordinates, stats),
        G::MultiPolygon { coordinates } => coordinates.iter().try_for_each(|c| polygon(c, stats)),
        G::GeometryCollection { geometries } => {
            geometries.iter().try_for_each(|g| collect_geometry(&g.value, feature, source, out, stats))
        }
        _ => {
            stats.skipped_geometries += 1;
            Ok(())
        }
    }
}

fn check_lonlat(polys: &[RawPolygon], source: &str) -> Result<(), CityError> {
    for r in polys {
        if let Some(p) = r.exterior.iter().find(|p| !((-180.0..=180.0).contains(&p.x) && (-90.0..=90.0).contains(&p.y)))
        {
            return Err(CityError::NotLonLat { path: source.to_string(), feature: r.feature, x: p.x, y: p.y });
        }
    }
    Ok(())
}

fn boundary_from(
    polys: &[RawPolygon],
    source: &str,
    project: &dyn Fn(DVec2) -> DVec2,
    opts: &MapOptions,
) -> Result<Vec<DVec2>, CityError> {
    let mut removed = 0;
    let rings: Vec<Polygon> = polys
        .iter()
        .filter_map(|r| snap_ring(&r.exterior.iter().map(|p| project(*p)).collect::<Vec<_>>(), opts.snap, &mut removed))
        .flat_map(|r| repair(&to_polygon(&r), opts.snap))
        .collect();
    let united = unary_union(&rings);
    match united.0.as_slice() {
        [one] => {
            let ring = from_line_string(one.exterior());
            clean_ring(&ring, opts.snap, 0.5 * opts.snap, &|_| false, &mut removed).ok_or_else(|| {
                CityError::BadBoundary {
                    path: source.to_string(),
                    message: "the boundary polygon is degenerate".into(),
                }
            })
        }
        [] => Err(CityError::BadBoundary {
            path: source.to_string(),
            message: "the boundary polygon is degenerate".into(),
        }),
        many => Err(CityError::BadBoundary {
            path: source.to_string(),
            message: format!("the boundary must be one connected polygon, it has {} parts", many.len()),
        }),
    }
}

/// The area between the boundary and a rectangle `pad` metres around it: the outside of the
/// boundary as an obstacle, so that gaps between a building and the boundary close too.
fn frame_around(boundary: &[DVec2], pad: f64) -> Polygon {
    let (lo, hi) = boundary.iter().fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let (lo, hi) = (lo - pad, hi + pad);
    let outer = vec![lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)];
    let mut hole: Vec<DVec2> = boundary.to_vec();
    hole.reverse();
    Polygon::new(line_string(&outer), vec![line_string(&hole)])
}

/// The valid polygons (holes dropped) of a possibly self-intersecting ring, by the non-zero
/// rule; parts smaller than one snap cell are dropped.
fn repair(p: &Polygon, snap: f64) -> Vec<Polygon> {
    let valid =
        p.boolean_op_with_fill_rule(&MultiPolygon::<f64>(vec![]), geo::OpType::Union, geo::bool_ops::FillRule::NonZero);
    valid
        .0
        .into_iter()
        .filter(|q| q.unsigned_area() >= snap * snap)
        .map(|q| Polygon::new(q.exterior().clone(), vec![]))
        .collect()
}

/// Welds rings where they (nearly) touch, so that the triangulation never
/// sees two vertices, or a vertex and an edge, closer than `tol` (they would make needle
/// triangles no f32 cell can hold): vertices closer than `tol` become one (the first one
/// met), and a vertex closer than `tol` to another ring's edge (or a non-adjacent edge of
/// its own) is inserted into that edge. Moves nothing farther than `tol`. Returns how many
/// vertices moved or were inserted.
pub(crate) fn weld(rings: &mut Vec<Vec<DVec2>>, tol: f64) -> usize {
    let mut count = 0;
    // Vertices: snap to the first representative within tol (a grid of tol-sized cells).
    let key = |p: DVec2, size: f64| ((p.x / size).floor() as i64, (p.y / size).floor() as i64);
    let mut reps: HashMap<(i64, i64), Vec<DVec2>> = HashMap::new();
    for ring in rings.iter_mut() {
        for p in ring.iter_mut() {
            let (kx, ky) = key(*p, tol);
            let near = (-1..=1)
                .flat_map(|dx| (-1..=1).map(move |dy| (kx + dx, ky + dy)))
                .filter_map(|k| reps.get(&k))
                .flatten()
                .copied()
                .filter(|q| q.distance(*p) < tol)
                .min_by(|a, b| a.distance(*p).total_cmp(&b.distance(*p)));
            match near {
                Some(q) => {
                    if q != *p {
                        *p = q;
                        count += 1;
                    }
                }
                None => reps.entry((kx, ky)).or_default().push(*p),
            }
        }
    }
    // Vertices near edges: insert them there. A few rounds: an insertion makes new edges.
    const CELL: f64 = 8.0;
    for _ in 0..3 {
        let mut grid: HashMap<(i64, i64), Vec<(usize, usize)>> = HashMap::new();
        for (r, ring) in rings.iter().enumerate() {
            let n = ring.len();
            for i in 0..n {
                let (a, b) = (ring[i], ring[(i + 1) % n]);
                for k in cells_along(a, b, tol, CELL) {
                    grid.entry(k).or_default().push((r, i));
                }
            }
        }
        let mut inserts: Vec<(usize, usize, f64, DVec2)> = Vec::new();
        for ring in rings.iter() {
            for &v in ring {
                let Some(edges) = grid.get(&key(v, CELL)) else { continue };
                for &(r, i) in edges {
                    let n = rings[r].len();
                    let (a, b) = (rings[r][i], rings[r][(i + 1) % n]);
                    if a.distance(v) < tol || b.distance(v) < tol || segment_distance(v, a, b) >= tol {
                        continue;
                    }
                    let ab = b - a;
                    let t = (v - a).dot(ab) / ab.length_squared().max(f64::MIN_POSITIVE);
                    inserts.push((r, i, t, v));
                }
            }
        }
        if inserts.is_empty() {
            break;
        }
        inserts.sort_by(|x, y| x.0.cmp(&y.0).then(y.1.cmp(&x.1)).then(x.2.total_cmp(&y.2)));
        inserts.dedup_by(|x, y| x.0 == y.0 && x.1 == y.1 && x.3 == y.3);
        count += inserts.len();
        // Edges in decreasing index order, so earlier indices stay valid; along an edge by t.
        let mut k = 0;
        while k < inserts.len() {
            let (r, i) = (inserts[k].0, inserts[k].1);
            let mut j = k;
            while j < inserts.len() && inserts[j].0 == r && inserts[j].1 == i {
                j += 1;
            }
            let points: Vec<DVec2> = inserts[k..j].iter().map(|x| x.3).collect();
            rings[r].splice(i + 1..i + 1, points);
            k = j;
        }
    }
    // Welding can leave repeats and zero-width spikes (a → b → a): drop them.
    for ring in rings.iter_mut() {
        let mut changed = true;
        while changed && ring.len() >= 3 {
            changed = false;
            let n = ring.len();
            if let Some(i) = (0..n).find(|&i| ring[i] == ring[(i + 1) % n]) {
                ring.remove(i);
                changed = true;
            } else if let Some(i) = (0..n).find(|&i| ring[(i + n - 1) % n] == ring[(i + 1) % n]) {
                // Remove the spike tip and one copy of its base.
                let j = (i + 1) % n;
                let (first, second) = if i > j { (i, j) } else { (j, i) };
                ring.remove(first);
                ring.remove(second);
                changed = true;
            }
        }
    }
    rings.retain(|r| r.len() >= 3 && signed_area(r).abs() > 0.0);
    count
}

/// The `size` grid cells within `tol` of the segment `a`–`b`: per column, only the rows the
/// segment crosses there. As many cells as the segment is long (not its bounding box: a
/// long diagonal edge would fill a square of cells).
fn cells_along(a: DVec2, b: DVec2, tol: f64, size: f64) -> Vec<(i64, i64)> {
    let key = |v: f64| (v / size).floor() as i64;
    let (x0, x1) = (key(a.x.min(b.x) - tol), key(a.x.max(b.x) + tol));
    let d = b - a;
    let mut out = Vec::new();
    for x in x0..=x1 {
        // The part of the segment over this column (widened by tol), as a range of t.
        let (lo, hi) = (x as f64 * size - tol, (x + 1) as f64 * size + tol);
        let (t0, t1) = if d.x == 0.0 {
            (0.0, 1.0)
        } else {
            let (u, v) = ((lo - a.x) / d.x, (hi - a.x) / d.x);
            (u.min(v).clamp(0.0, 1.0), u.max(v).clamp(0.0, 1.0))
        };
        let (y0, y1) = (a.y + d.y * t0, a.y + d.y * t1);
        for y in key(y0.min(y1) - tol)..=key(y0.max(y1) + tol) {
            out.push((x, y));
        }
    }
    out
}

/// Rounds to the snap grid and cleans (see [`clean_ring`]); the ring may still cross itself.
fn snap_ring(ring: &[DVec2], snap: f64, removed: &mut usize) -> Option<Vec<DVec2>> {
    let snapped: Vec<DVec2> = ring.iter().map(|p| (*p / snap).round() * snap).collect();
    clean_ring(&snapped, snap, 0.5 * snap, &|_| false, removed)
}

/// Cleans one ring: drops the closing vertex, merges vertices at most `min_len` apart,
/// drops vertices within `max_dev` of the segment joining their neighbours, and returns the
/// ring counter-clockwise — or `None` when fewer than 3 vertices or less than `min_len²` of
/// area remain. Vertices for which `protect` holds (those on the boundary) are never
/// dropped, so a building touching the boundary keeps touching it.
pub(crate) fn clean_ring(
    ring: &[DVec2],
    min_len: f64,
    max_dev: f64,
    protect: &dyn Fn(DVec2) -> bool,
    removed: &mut usize,
) -> Option<Vec<DVec2>> {
    let mut pts: Vec<DVec2> = ring.iter().copied().filter(|p| p.is_finite()).collect();
    *removed += ring.len() - pts.len();
    if pts.len() > 1 && pts.first() == pts.last() {
        pts.pop();
    }
    let mut keep: Vec<bool> = pts.iter().map(|p| protect(*p)).collect();
    let limit = min_len * (1.0 + 1e-9);
    let mut changed = true;
    while changed && pts.len() >= 3 {
        changed = false;
        let n = pts.len();
        // Near-duplicates: drop the unprotected one of the pair.
        if let Some(i) = (0..n).find(|&i| pts[i].distance(pts[(i + 1) % n]) <= limit && !(keep[i] && keep[(i + 1) % n]))
        {
            let j = if keep[(i + 1) % n] { i } else { (i + 1) % n };
            pts.remove(j);
            keep.remove(j);
            *removed += 1;
            changed = true;
            continue;
        }
        // Nearly collinear (or a zero-width spike folding back on its neighbours' segment).
        if let Some(i) = (0..n).find(|&i| {
            let (a, b, c) = (pts[(i + n - 1) % n], pts[i], pts[(i + 1) % n]);
            !keep[i] && segment_distance(b, a, c) <= max_dev
        }) {
            pts.remove(i);
            keep.remove(i);
            *removed += 1;
            changed = true;
        }
    }
    let area = signed_area(&pts);
    // A bow tie has a signed area near zero but is no sliver: judge by the absolute
    // (non-zero rule) area, which its lobes' areas bound from below.
    let lobes: f64 = (0..pts.len())
        .map(|i| {
            let n = pts.len();
            0.5 * (pts[(i + n - 1) % n] - pts[i]).perp_dot(pts[(i + 1) % n] - pts[i]).abs()
        })
        .sum();
    if pts.len() < 3 || (area.abs() < min_len * min_len && lobes < min_len * min_len) {
        return None;
    }
    if area < 0.0 {
        pts.reverse();
    }
    Some(pts)
}

/// Twice-free shoelace area, halved: positive for counter-clockwise rings.
#[must_use]
pub(crate) fn signed_area(ring: &[DVec2]) -> f64 {
    let n = ring.len();
    0.5 * (0..n).map(|i| ring[i].perp_dot(ring[(i + 1) % n])).sum::<f64>()
}

/// Distance from `p` to the segment `a`–`b`.
#[must_use]
pub(crate) fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 { ((p - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
    p.distance(a + ab * t)
}

/// The point of a closed ring nearest to `p`: a ring vertex when one lies within 1 µm.
#[must_use]
fn onto_ring(ring: &[DVec2], p: DVec2) -> DVec2 {
    if let Some(v) = ring.iter().find(|v| v.distance(p) < 1e-6) {
        return *v;
    }
    let n = ring.len();
    let mut best = (f64::INFINITY, p);
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        let ab = b - a;
        let len2 = ab.length_squared();
        let t = if len2 > 0.0 { ((p - a).dot(ab) / len2).clamp(0.0, 1.0) } else { 0.0 };
        // Axis-aligned edges keep their constant coordinate exactly.
        let mut q = a + ab * t;
        if ab.x == 0.0 {
            q.x = a.x;
        }
        if ab.y == 0.0 {
            q.y = a.y;
        }
        let d = q.distance(p);
        if d < best.0 {
            best = (d, q);
        }
    }
    best.1
}

/// Distance from `p` to a closed ring's edges.
#[must_use]
pub(crate) fn ring_distance(ring: &[DVec2], p: DVec2) -> f64 {
    let n = ring.len();
    (0..n).map(|i| segment_distance(p, ring[i], ring[(i + 1) % n])).fold(f64::INFINITY, f64::min)
}

pub(crate) fn line_string(ring: &[DVec2]) -> LineString {
    let mut coords: Vec<Coord> = ring.iter().map(|p| Coord { x: p.x, y: p.y }).collect();
    if let Some(first) = coords.first().copied() {
        coords.push(first);
    }
    LineString(coords)
}

pub(crate) fn to_polygon(ring: &[DVec2]) -> Polygon {
    Polygon::new(line_string(ring), vec![])
}

/// A geo ring as points, without the closing repeat.
pub(crate) fn from_line_string(ls: &LineString) -> Vec<DVec2> {
    let mut v: Vec<DVec2> = ls.coords().map(|c| DVec2::new(c.x, c.y)).collect();
    if v.len() > 1 && v.first() == v.last() {
        v.pop();
    }
    v
}

/// Area of the boundary minus the buildings, computed by geo's boolean operations.
#[must_use]
pub fn free_space(map: &CityMap) -> MultiPolygon {
    let buildings = MultiPolygon(map.buildings.iter().map(|b| to_polygon(b)).collect());
    to_polygon(&map.boundary).difference(&buildings)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_is_metres_about_the_origin() {
        let o = (2.35, 48.85);
        assert_eq!(project_lonlat(DVec2::new(2.35, 48.85), o), DVec2::ZERO);
        // One degree of latitude is R·π/180 ≈ 111 195 m.
        let north = project_lonlat(DVec2::new(2.35, 48.86), o);
        assert!((north.y - 1111.95).abs() < 0.01, "{north}");
        let east = project_lonlat(DVec2::new(2.36, 48.85), o);
        assert!((east.x - 1111.95 * 48.85f64.to_radians().cos()).abs() < 0.01, "{east}");
    }

    #[test]
    fn clean_ring_merges_duplicates_and_collinear_vertices() {
        let ring = [
            DVec2::new(0.0, 0.0),
            DVec2::new(0.0, 0.0),
            DVec2::new(5.0, 0.01),
            DVec2::new(10.0, 0.0),
            DVec2::new(10.0, 10.0),
            DVec2::new(10.0, 10.03),
            DVec2::new(0.0, 10.0),
            DVec2::new(0.0, 0.0),
        ];
        let mut removed = 0;
        let out = clean_ring(&ring, 0.05, 0.025, &|_| false, &mut removed).unwrap();
        assert_eq!(out.len(), 4, "{out:?}");
        assert!(signed_area(&out) > 0.0);
        assert_eq!(removed, 3); // the duplicate, the collinear vertex and the near-duplicate; the closing vertex is no vertex
    }

    #[test]
    fn clean_ring_orients_ccw_and_drops_slivers() {
        let cw = [DVec2::new(0.0, 0.0), DVec2::new(0.0, 1.0), DVec2::new(1.0, 1.0), DVec2::new(1.0, 0.0)];
        let mut removed = 0;
        let out = clean_ring(&cw, 0.05, 0.025, &|_| false, &mut removed).unwrap();
        assert!(signed_area(&out) > 0.0);
        let sliver = [DVec2::new(0.0, 0.0), DVec2::new(10.0, 0.0), DVec2::new(5.0, 0.02)];
        assert!(clean_ring(&sliver, 0.05, 0.025, &|_| false, &mut removed).is_none());
    }

    #[test]
    fn protected_vertices_stay() {
        let ring = [DVec2::new(0.0, 0.0), DVec2::new(5.0, 0.0), DVec2::new(10.0, 0.0), DVec2::new(5.0, 5.0)];
        let mut removed = 0;
        let out = clean_ring(&ring, 0.05, 0.025, &|p| p == DVec2::new(5.0, 0.0), &mut removed).unwrap();
        assert_eq!(out.len(), 4);
    }

    #[test]
    fn bad_options_are_typed_errors() {
        let opts = MapOptions { snap: 0.0, ..MapOptions::default() };
        assert!(matches!(parse_map("{}", "x", None, &opts), Err(CityError::Options(_))));
    }
}
