//! Reading GeoJSON text into raw polygons (exterior rings in input units), every skipped or
//! malformed geometry counted or reported.

use glam::DVec2;
use serde_json::Value;

use super::model::MapStats;
use crate::world::city::error::CityError;

/// One polygon as read: its exterior ring (input units) and how many holes it had.
pub(super) struct RawPolygon {
    pub(super) feature: usize,
    pub(super) exterior: Vec<DVec2>,
    pub(super) holes: usize,
}

pub(super) fn read_polygons(text: &str, source: &str, stats: &mut MapStats) -> Result<Vec<RawPolygon>, CityError> {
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

pub(super) fn check_lonlat(polys: &[RawPolygon], source: &str) -> Result<(), CityError> {
    for r in polys {
        if let Some(p) = r.exterior.iter().find(|p| !((-180.0..=180.0).contains(&p.x) && (-90.0..=90.0).contains(&p.y)))
        {
            return Err(CityError::NotLonLat { path: source.to_string(), feature: r.feature, x: p.x, y: p.y });
        }
    }
    Ok(())
}
