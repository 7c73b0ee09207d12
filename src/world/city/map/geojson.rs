//! Reading GeoJSON text into raw polygons (exterior rings in input units), every skipped or
//! malformed geometry counted or reported.

use glam::DVec2;
use serde_json::Value;

use super::model::MapStats;
use crate::world::city::error::CityError;

/// Metres per storey when a building gives `building:levels` and no `height`.
pub const STOREY_HEIGHT: f64 = 3.0;

/// Tallest height (metres) read from a map; taller values are unreadable.
const MAX_HEIGHT: f64 = 1000.0;

/// One polygon as read: its exterior ring and its holes (input units), and its feature's
/// height.
pub(super) struct RawPolygon {
    pub(super) feature: usize,
    pub(super) exterior: Vec<DVec2>,
    pub(super) holes: Vec<Vec<DVec2>>,
    /// Metres, from the feature's properties (see [`height_of`]).
    pub(super) height: Option<f64>,
}

/// A building's height from its feature's properties: `height` in metres (a number, or a
/// string such as "12", "12 m" or "12.5m"), else `building:levels` × [`STOREY_HEIGHT`].
/// `Err(())` when a present value is not a positive number up to 1 km: the map is still
/// read and the value is counted (the building then gets its levels where they are readable,
/// else the default height).
pub(super) fn height_of(properties: Option<&serde_json::Map<String, Value>>) -> Result<Option<f64>, ()> {
    let Some(props) = properties else { return Ok(None) };
    let number = |v: &Value| -> Result<f64, ()> {
        let x = match v {
            Value::Number(n) => n.as_f64().ok_or(())?,
            Value::String(s) => {
                let t = s.trim();
                t.strip_suffix('m').unwrap_or(t).trim().parse::<f64>().map_err(|_| ())?
            }
            _ => return Err(()),
        };
        if x.is_finite() && x > 0.0 && x <= MAX_HEIGHT { Ok(x) } else { Err(()) }
    };
    if let Some(h) = props.get("height").filter(|v| !v.is_null()) {
        return number(h).map(Some);
    }
    if let Some(l) = props.get("building:levels").filter(|v| !v.is_null()) {
        let h = number(l)? * STOREY_HEIGHT;
        return if h <= MAX_HEIGHT { Ok(Some(h)) } else { Err(()) };
    }
    Ok(None)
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
    let mut take = |feature: usize, f: geojson::Feature, stats: &mut MapStats| {
        let height = height_of(f.properties.as_ref()).unwrap_or_else(|()| {
            stats.heights_unreadable += 1;
            // A bad `height` does not hide good `building:levels`.
            let levels = f.properties.as_ref().and_then(|p| p.get("building:levels")).cloned();
            let only_levels = levels.map(|l| serde_json::Map::from_iter([("building:levels".to_string(), l)]));
            height_of(only_levels.as_ref()).ok().flatten()
        });
        match f.geometry {
            Some(g) => collect_geometry(&g.value, feature, height, source, &mut out, stats),
            None => {
                stats.skipped_geometries += 1;
                Ok(())
            }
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
                take(i, feature, stats)?;
            }
        }
        "Feature" => {
            stats.features = 1;
            let feature: geojson::Feature =
                serde_json::from_value(value).map_err(|e| geojson_error("the feature".into(), e))?;
            take(0, feature, stats)?;
        }
        _ => {
            stats.features = 1;
            let geometry: geojson::Geometry =
                serde_json::from_value(value).map_err(|e| geojson_error("the top-level object".into(), e))?;
            let bare = geojson::Feature { geometry: Some(geometry), ..geojson::Feature::default() };
            take(0, bare, stats)?;
        }
    }
    Ok(out)
}

fn collect_geometry(
    g: &geojson::GeometryValue,
    feature: usize,
    height: Option<f64>,
    source: &str,
    out: &mut Vec<RawPolygon>,
    stats: &mut MapStats,
) -> Result<(), CityError> {
    use geojson::GeometryValue as G;
    let mut polygon = |rings: &geojson::PolygonType, stats: &mut MapStats| -> Result<(), CityError> {
        stats.polygons += 1;
        if rings.is_empty() {
            stats.degenerate_dropped += 1;
            return Ok(());
        }
        let mut read = Vec::with_capacity(rings.len());
        for ring in rings {
            let mut pts = Vec::with_capacity(ring.len());
            for p in ring {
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
            read.push(pts);
        }
        let exterior = read.remove(0);
        out.push(RawPolygon { feature, exterior, holes: read, height });
        Ok(())
    };
    match g {
        G::Polygon { coordinates } => polygon(coordinates, stats),
        G::MultiPolygon { coordinates } => coordinates.iter().try_for_each(|c| polygon(c, stats)),
        G::GeometryCollection { geometries } => {
            geometries.iter().try_for_each(|g| collect_geometry(&g.value, feature, height, source, out, stats))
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
