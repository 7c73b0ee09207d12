//! The cleaning of a map (see the treatment of each messy case in the folder's doc): read,
//! project, snap, bound, unite, close narrow gaps, fill holes, weld, in that order.

use std::path::Path;

use geo::algorithm::buffer::{BufferStyle, LineJoin};
use geo::{Area, BooleanOps, Buffer, Contains, Intersects, MultiPolygon, Polygon, unary_union};
use glam::DVec2;

use super::details::{Storeys, attach, holes_of, point_inside};
use super::geojson::{RawPolygon, check_lonlat, read_polygons};
use super::model::{CityMap, MapOptions, MapStats, check_options};
use super::project::project_lonlat;
use super::ring::{clean_ring, from_line_string, line_string, onto_ring, ring_distance, snap_ring, to_polygon};
use super::weld::weld;
use crate::world::city::error::CityError;
use crate::world::city::limits::{check_region, check_ring_vertices, check_vertices};

/// Mitred corners down to this interior angle (radians) when closing narrow gaps: sharper
/// corners are bevelled and lose a little of their tip.
const MITRE_MIN_ANGLE: f64 = 0.2;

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
    let (raw, raw_boundary) = read_sources(text, source, boundary, &mut stats)?;

    // Projection: about the centre of everything that was read.
    let origin_lonlat = if opts.metres { None } else { lonlat_origin(&raw, &raw_boundary, source)? };
    let project = |p: DVec2| match origin_lonlat {
        Some(o) => project_lonlat(p, o),
        None => p,
    };

    let polygons = snap_buildings(&raw, &project, opts, &mut stats);
    // For drawing: each input footprint's height and every input courtyard, projected.
    let heights: Vec<Storeys> = raw
        .iter()
        .filter_map(|r| {
            let ring: Vec<DVec2> = r.exterior.iter().map(|p| project(*p)).collect();
            Some(Storeys { inside: point_inside(&ring)?, height: r.height? })
        })
        .collect();
    let mut courtyards: Vec<Vec<DVec2>> = raw
        .iter()
        .flat_map(|r| r.holes.iter())
        .filter_map(|h| snap_ring(&h.iter().map(|p| project(*p)).collect::<Vec<_>>(), opts.snap, &mut 0))
        .collect();

    let boundary_ring = match &raw_boundary {
        Some((b, bsource)) => boundary_from(b, bsource, &project, opts)?,
        None => bounding_box_boundary(&polygons, source, opts)?,
    };
    // The region bounds everything after this: the closing, the welding grid, the
    // triangulation and the number of cells. Check it before any of them runs.
    check_region(&boundary_ring, &opts.limits)?;
    let boundary_poly = to_polygon(&boundary_ring);

    let inside = unite_inside(&polygons, &boundary_poly, &mut stats);
    let kept = inside.len();
    let filled = close_and_fill(inside, &boundary_ring, &boundary_poly, opts, &mut courtyards, &mut stats);
    let out = weld_and_order(&filled, &boundary_ring, opts, &mut stats);
    stats.gap_merged = kept.saturating_sub(out.len());
    stats.buildings = out.len();
    let (details, kept_courtyards) = attach(&out, &heights, courtyards);
    stats.courtyards = kept_courtyards;
    Ok(CityMap { buildings: out, boundary: boundary_ring, details, origin_lonlat, stats })
}

/// The boundary file's polygons as read, and its name.
type RawBoundary<'a> = Option<(Vec<RawPolygon>, &'a str)>;

/// The polygons of the map and of the boundary file (with its name), as read; the input's
/// vertex counts checked before any polygon operation, since they bound their cost.
fn read_sources<'a>(
    text: &str,
    source: &str,
    boundary: Option<(&str, &'a str)>,
    stats: &mut MapStats,
) -> Result<(Vec<RawPolygon>, RawBoundary<'a>), CityError> {
    let raw = read_polygons(text, source, stats)?;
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
    Ok((raw, raw_boundary))
}

/// The lon/lat projection's origin: the centre of the bounding box of everything read (map
/// and boundary), after checking that all of it is lon/lat; `None` when nothing was read.
fn lonlat_origin(
    raw: &[RawPolygon],
    raw_boundary: &RawBoundary<'_>,
    source: &str,
) -> Result<Option<(f64, f64)>, CityError> {
    check_lonlat(raw, source)?;
    if let Some((b, bsource)) = raw_boundary {
        check_lonlat(b, bsource)?;
    }
    let all = raw.iter().chain(raw_boundary.iter().flat_map(|(b, _)| b.iter()));
    let (mut lo, mut hi) = (DVec2::INFINITY, DVec2::NEG_INFINITY);
    for p in all.flat_map(|r| r.exterior.iter()) {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    Ok(lo.is_finite().then(|| {
        let c = (lo + hi) * 0.5;
        (c.x, c.y)
    }))
}

/// Every building's exterior ring projected, snapped and made valid; holes are filled
/// (counted), degenerate rings dropped (counted).
fn snap_buildings(
    raw: &[RawPolygon],
    project: &dyn Fn(DVec2) -> DVec2,
    opts: &MapOptions,
    stats: &mut MapStats,
) -> Vec<Polygon> {
    // Snap every exterior ring; holes are filled.
    // A self-intersecting ring (a bow tie) is made valid by the non-zero rule.
    let mut polygons = Vec::new();
    for r in raw {
        stats.holes_filled += r.holes.len();
        let ring: Vec<DVec2> = r.exterior.iter().map(|p| project(*p)).collect();
        let repaired =
            snap_ring(&ring, opts.snap, &mut stats.vertices_snapped).map(|r| repair(&to_polygon(&r), opts.snap));
        match repaired {
            Some(parts) if !parts.is_empty() => polygons.extend(parts),
            _ => stats.degenerate_dropped += 1,
        }
    }
    polygons
}

/// The boundary when no boundary file is given: the buildings' bounding box grown by
/// `margin`, on the snap grid.
fn bounding_box_boundary(polygons: &[Polygon], source: &str, opts: &MapOptions) -> Result<Vec<DVec2>, CityError> {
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
    Ok(vec![lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)])
}

/// The buildings united (overlapping and touching ones become one), those outside the
/// boundary dropped and those crossing it counted as clipped.
fn unite_inside(polygons: &[Polygon], boundary_poly: &Polygon, stats: &mut MapStats) -> Vec<Polygon> {
    // Union: overlapping and touching buildings become one.
    let united = unary_union(polygons);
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
    inside
}

/// The buildings with gaps narrower than a walker closed (to each other and to the
/// boundary), clipped to the boundary, their holes filled (and added to `yards`) and united
/// once more.
fn close_and_fill(
    inside: Vec<Polygon>,
    boundary_ring: &[DVec2],
    boundary_poly: &Polygon,
    opts: &MapOptions,
    yards: &mut Vec<Vec<DVec2>>,
    stats: &mut MapStats,
) -> MultiPolygon {
    // Closing: gaps narrower than a walker, between buildings or to the boundary, are filled.
    let buildings = MultiPolygon(inside);
    let closed = if opts.min_gap > 0.0 && !buildings.0.is_empty() {
        let frame = frame_around(boundary_ring, opts.min_gap + opts.margin.max(1.0));
        let obstacles = buildings.union(&frame);
        let style = |d: f64| BufferStyle::new(d).line_join(LineJoin::Miter(MITRE_MIN_ANGLE));
        let r = opts.min_gap * 0.5;
        obstacles.buffer_with_style(style(r)).buffer_with_style(style(-r))
    } else {
        buildings
    };
    let clipped = closed.intersection(boundary_poly);

    // Holes of the result are enclosed free space: filled. Filling can make one building
    // contain another (a building standing in a courtyard), so unite once more.
    let filled: Vec<Polygon> = clipped
        .0
        .into_iter()
        .map(|p| {
            stats.holes_filled += p.interiors().len();
            yards.extend(holes_of(&p));
            Polygon::new(p.exterior().clone(), vec![])
        })
        .collect();
    unary_union(&filled)
}

/// The final building rings: cleaned and put on the boundary ([`finish`]), welded where
/// they nearly touch, in a stable order.
fn weld_and_order(
    filled: &MultiPolygon,
    boundary_ring: &[DVec2],
    opts: &MapOptions,
    stats: &mut MapStats,
) -> Vec<Vec<DVec2>> {
    let mut out = finish(filled, boundary_ring, opts.snap, 0.5 * opts.snap, stats);
    // Near-touching buildings — a corner within one snap step of another building, as where
    // two buildings meet in a wedge, which the closing keeps — are welded so that they touch
    // exactly, then united again (keeping the vertices the weld put into edges).
    if weld(&mut out, opts.snap) > 0 {
        let polys: Vec<Polygon> = out.iter().map(|r| to_polygon(r)).collect();
        out = finish(&unary_union(&polys), boundary_ring, opts.snap, 1e-9, stats);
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
    out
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_options_are_typed_errors() {
        let opts = MapOptions { snap: 0.0, ..MapOptions::default() };
        assert!(matches!(parse_map("{}", "x", None, &opts), Err(CityError::Options(_))));
    }
}
