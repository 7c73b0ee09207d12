//! Each cleaned building's details for drawing: its height (the tallest input footprint
//! inside it) and its courtyards (input holes and enclosed yards that lie inside it).

use geo::{Area, BoundingRect, Contains, InteriorPoint, Point, Polygon};
use glam::DVec2;

use super::model::BuildingDetail;
use super::ring::{from_line_string, to_polygon};
use crate::geom::signed_area;

/// Courtyards smaller than this (m²) are not worth a wall: left filled.
const MIN_COURTYARD_AREA: f64 = 4.0;

/// One input footprint's height and a point inside it (projected metres).
pub(super) struct Storeys {
    pub(super) inside: DVec2,
    pub(super) height: f64,
}

/// A point strictly inside `ring`, when it has one.
pub(super) fn point_inside(ring: &[DVec2]) -> Option<DVec2> {
    let p = to_polygon(ring).interior_point()?;
    Some(DVec2::new(p.x(), p.y()))
}

/// The details of `buildings` (cleaned rings, in order): the tallest of `heights` inside each,
/// and the `courtyards` each contains (a candidate lying in no single building, or too small,
/// is left out). Returns them with the number of courtyards kept.
pub(super) fn attach(
    buildings: &[Vec<DVec2>],
    heights: &[Storeys],
    courtyards: Vec<Vec<DVec2>>,
) -> (Vec<BuildingDetail>, usize) {
    let polys: Vec<Polygon> = buildings.iter().map(|b| to_polygon(b)).collect();
    let boxes: Vec<_> = polys.iter().map(|p| p.bounding_rect()).collect();
    let containing = |p: DVec2| {
        let pt = Point::new(p.x, p.y);
        (0..polys.len()).find(|&k| {
            boxes[k].is_some_and(|b| b.min().x <= p.x && p.x <= b.max().x && b.min().y <= p.y && p.y <= b.max().y)
                && polys[k].contains(&pt)
        })
    };
    let mut details = vec![BuildingDetail::default(); buildings.len()];
    for s in heights {
        if let Some(k) = containing(s.inside) {
            let h = details[k].height.get_or_insert(s.height);
            *h = h.max(s.height);
        }
    }
    let mut kept = 0;
    for mut yard in courtyards {
        let poly = to_polygon(&yard);
        if poly.unsigned_area() < MIN_COURTYARD_AREA {
            continue;
        }
        let Some(k) = point_inside(&yard).and_then(containing) else { continue };
        if !polys[k].contains(&poly) {
            continue;
        }
        if signed_area(&yard) < 0.0 {
            yard.reverse();
        }
        details[k].courtyards.push(yard);
        kept += 1;
    }
    (details, kept)
}

/// The holes of `p` as rings.
pub(super) fn holes_of(p: &Polygon) -> impl Iterator<Item = Vec<DVec2>> + '_ {
    p.interiors().iter().map(from_line_string)
}

#[cfg(test)]
mod tests {
    use super::super::clean::parse_map;
    use super::super::model::MapOptions;
    use super::*;

    fn feature(props: &str, rings: &[&[(f64, f64)]]) -> String {
        let ring = |r: &&[(f64, f64)]| {
            let mut pts: Vec<String> = r.iter().map(|(x, y)| format!("[{x}, {y}]")).collect();
            pts.push(pts[0].clone());
            format!("[{}]", pts.join(", "))
        };
        let rings: Vec<String> = rings.iter().map(ring).collect();
        format!(
            r#"{{"type": "Feature", "properties": {{{props}}}, "geometry": {{"type": "Polygon", "coordinates": [{}]}}}}"#,
            rings.join(", ")
        )
    }

    fn map(features: &[String]) -> super::super::model::CityMap {
        let text = format!(r#"{{"type": "FeatureCollection", "features": [{}]}}"#, features.join(", "));
        parse_map(&text, "test.geojson", None, &MapOptions { metres: true, ..MapOptions::default() }).unwrap()
    }

    fn shoelace(r: &[DVec2]) -> f64 {
        0.5 * (0..r.len()).map(|i| r[i].perp_dot(r[(i + 1) % r.len()])).sum::<f64>()
    }

    #[test]
    fn heights_come_from_height_or_levels_and_bad_values_are_counted() {
        let m = map(&[
            feature(r#""height": "12.5 m""#, &[&[(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]]),
            feature(r#""building:levels": 4"#, &[&[(30.0, 0.0), (40.0, 0.0), (40.0, 10.0), (30.0, 10.0)]]),
            feature(r#""height": "tall""#, &[&[(60.0, 0.0), (70.0, 0.0), (70.0, 10.0), (60.0, 10.0)]]),
            feature(
                r#""height": "tall", "building:levels": 2"#,
                &[&[(75.0, 0.0), (85.0, 0.0), (85.0, 10.0), (75.0, 10.0)]],
            ),
            feature("", &[&[(90.0, 0.0), (100.0, 0.0), (100.0, 10.0), (90.0, 10.0)]]),
        ]);
        let heights: Vec<Option<f64>> = m.details.iter().map(|d| d.height).collect();
        // Ordered by lowest-left vertex: left to right.
        let storey = super::super::STOREY_HEIGHT;
        assert_eq!(heights, vec![Some(12.5), Some(4.0 * storey), None, Some(2.0 * storey), None]);
        assert_eq!(m.stats.heights_unreadable, 2);
    }

    #[test]
    fn an_input_courtyard_is_kept_for_drawing_and_filled_for_walking() {
        let m = map(&[feature(
            r#""height": 9"#,
            &[
                &[(0.0, 0.0), (30.0, 0.0), (30.0, 20.0), (0.0, 20.0)],
                &[(10.0, 5.0), (10.0, 15.0), (20.0, 15.0), (20.0, 5.0)],
            ],
        )]);
        assert_eq!(m.buildings.len(), 1);
        assert!((shoelace(&m.buildings[0]) - 600.0).abs() < 1e-6, "the walking ring is filled");
        let yards = &m.details[0].courtyards;
        assert_eq!(yards.len(), 1);
        assert!((shoelace(&yards[0]) - 100.0).abs() < 1e-6, "counter-clockwise, 100 m²: {:?}", yards[0]);
        assert_eq!(m.stats.courtyards, 1);
    }

    #[test]
    fn a_yard_that_four_buildings_enclose_is_a_courtyard() {
        let m = map(&[
            feature("", &[&[(0.0, 0.0), (30.0, 0.0), (30.0, 5.0), (0.0, 5.0)]]),
            feature("", &[&[(0.0, 25.0), (30.0, 25.0), (30.0, 30.0), (0.0, 30.0)]]),
            feature("", &[&[(0.0, 5.0), (5.0, 5.0), (5.0, 25.0), (0.0, 25.0)]]),
            feature("", &[&[(25.0, 5.0), (30.0, 5.0), (30.0, 25.0), (25.0, 25.0)]]),
        ]);
        assert_eq!(m.buildings.len(), 1, "touching buildings are one");
        let yards = &m.details[0].courtyards;
        assert_eq!(yards.len(), 1, "{yards:?}");
        assert!((shoelace(&yards[0]) - 400.0).abs() < 1e-6);
    }
}
