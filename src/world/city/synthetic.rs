//! A made-up district as GeoJSON, for tests and benchmarks at any size: a street grid turned
//! 17° off north (so no footprint is axis-aligned) of blocks that are, as in a European
//! centre, perimeter blocks (one building around a courtyard, or a row of houses that
//! encloses a yard), detached slabs and L-shaped buildings, or open squares. Heights come as
//! `building:levels` mostly, `height` strings sometimes, nothing now and then — the shapes
//! real OpenStreetMap extracts come in. WGS84 lon/lat about 60.17° N, 24.94° E. A pure
//! function of (buildings, seed).

use std::fmt::Write as _;

use glam::DVec2;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use super::map::EARTH_RADIUS;

/// Latitude and longitude (degrees) of the made-up district's centre.
const ORIGIN: (f64, f64) = (24.94, 60.17);
/// The grid's turn from the map's axes, radians (17°).
const GRID_TURN: f64 = 0.2967;

/// A district of at least `buildings` buildings (a block is never cut short, so a few more),
/// as a GeoJSON FeatureCollection in lon/lat. Each building is one feature with
/// `"building": "yes"`; a courtyard is a hole of its polygon.
#[must_use]
pub fn synthetic_district(buildings: usize, seed: u64) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(crate::seed::mix(seed, 0xd157));
    let mut features: Vec<(Vec<Vec<DVec2>>, String)> = Vec::new();
    // Blocks on a near-square grid; each holds ~4 buildings on average.
    let blocks = buildings.div_ceil(4).max(1);
    let cols = (blocks as f64).sqrt().ceil() as usize;
    // Rows of one depth, columns of one width each, so streets run straight through.
    let widths: Vec<f64> = (0..cols).map(|_| rng.random_range(55.0..90.0)).collect();
    let streets: Vec<f64> = (0..cols).map(|_| rng.random_range(10.0..20.0)).collect();
    let mut y0 = 0.0;
    'rows: loop {
        let depth = rng.random_range(45.0..75.0);
        let mut x0 = 0.0;
        for (w, street) in widths.iter().zip(&streets) {
            block(&mut rng, DVec2::new(x0, y0), *w, depth, &mut features);
            if features.len() >= buildings {
                break 'rows;
            }
            x0 += w + street;
        }
        y0 += depth + rng.random_range(12.0..22.0);
    }
    // Centre the grid, turn it, and write lon/lat.
    let (lo, hi) = features
        .iter()
        .flat_map(|(rings, _)| rings.iter().flatten())
        .fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let centre = (lo + hi) * 0.5;
    let turn = DVec2::from_angle(GRID_TURN);
    let lonlat = |p: DVec2| {
        let q = turn.rotate(p - centre);
        let lat = ORIGIN.1 + (q.y / EARTH_RADIUS).to_degrees();
        let lon = ORIGIN.0 + (q.x / (EARTH_RADIUS * ORIGIN.1.to_radians().cos())).to_degrees();
        (lon, lat)
    };
    let mut out = String::from("{\"type\": \"FeatureCollection\", \"features\": [\n");
    for (i, (rings, props)) in features.iter().enumerate() {
        let rings: Vec<String> = rings
            .iter()
            .map(|r| {
                let mut pts: Vec<String> = r
                    .iter()
                    .chain(r.first())
                    .map(|p| {
                        let (lon, lat) = lonlat(*p);
                        format!("[{lon:.7}, {lat:.7}]")
                    })
                    .collect();
                pts.dedup();
                format!("[{}]", pts.join(", "))
            })
            .collect();
        let sep = if i + 1 < features.len() { "," } else { "" };
        let _ = writeln!(
            out,
            "{{\"type\": \"Feature\", \"properties\": {{\"building\": \"yes\"{props}}}, \"geometry\": {{\"type\": \"Polygon\", \"coordinates\": [{}]}}}}{sep}",
            rings.join(", ")
        );
    }
    out.push_str("]}\n");
    out
}

/// The height properties of one building: levels mostly, a height string sometimes, nothing
/// now and then.
fn height_props(rng: &mut ChaCha8Rng) -> String {
    match rng.random_range(0..10) {
        0 => String::new(),
        1 => format!(", \"height\": \"{:.1}\"", rng.random_range(9.0..24.0)),
        _ => format!(", \"building:levels\": \"{}\"", rng.random_range(3..8)),
    }
}

fn rect(lo: DVec2, hi: DVec2) -> Vec<DVec2> {
    vec![lo, DVec2::new(hi.x, lo.y), hi, DVec2::new(lo.x, hi.y)]
}

/// The buildings of one `w` × `d` block at `at` (its lower-left corner).
fn block(rng: &mut ChaCha8Rng, at: DVec2, w: f64, d: f64, out: &mut Vec<(Vec<Vec<DVec2>>, String)>) {
    let hi = at + DVec2::new(w, d);
    let depth = rng.random_range(10.0..14.0);
    match rng.random_range(0..20) {
        // An open square, with a kiosk.
        0..=1 => {
            let c = at + DVec2::new(w, d) * 0.5;
            out.push((vec![rect(c - 2.5, c + 2.5)], height_props(rng)));
        }
        // One building around a courtyard.
        2..=8 => {
            let mut yard = rect(at + depth, hi - depth);
            yard.reverse();
            out.push((vec![rect(at, hi), yard], height_props(rng)));
        }
        // A row of houses around the block, touching: together they enclose a yard.
        9..=13 => {
            let n_front = rng.random_range(2..4);
            let step = w / n_front as f64;
            for k in 0..n_front {
                let x = at.x + k as f64 * step;
                out.push((vec![rect(DVec2::new(x, at.y), DVec2::new(x + step, at.y + depth))], height_props(rng)));
                out.push((vec![rect(DVec2::new(x, hi.y - depth), DVec2::new(x + step, hi.y))], height_props(rng)));
            }
            for x in [at.x, hi.x - depth] {
                out.push((
                    vec![rect(DVec2::new(x, at.y + depth), DVec2::new(x + depth, hi.y - depth))],
                    height_props(rng),
                ));
            }
        }
        // Detached slabs and an L, with room to walk between them.
        _ => {
            let gap = rng.random_range(6.0..10.0);
            let half = (w - gap) * 0.5;
            let l = vec![
                at,
                DVec2::new(at.x + half, at.y),
                DVec2::new(at.x + half, at.y + depth),
                DVec2::new(at.x + depth, at.y + depth),
                DVec2::new(at.x + depth, hi.y),
                DVec2::new(at.x, hi.y),
            ];
            out.push((vec![l], height_props(rng)));
            let x = at.x + half + gap;
            out.push((vec![rect(DVec2::new(x, at.y), DVec2::new(hi.x, at.y + depth))], height_props(rng)));
            out.push((vec![rect(DVec2::new(x, hi.y - depth), DVec2::new(hi.x, hi.y))], height_props(rng)));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::map::{MapOptions, parse_map};
    use super::*;

    #[test]
    fn a_district_is_reproducible_and_reads_as_a_map_with_courtyards_and_heights() {
        let text = synthetic_district(40, 7);
        assert_eq!(text, synthetic_district(40, 7), "a pure function of its arguments");
        assert_ne!(text, synthetic_district(40, 8));
        let map = parse_map(&text, "district", None, &MapOptions::default()).unwrap();
        assert!(map.stats.features >= 40, "{:?}", map.stats);
        assert!(map.stats.courtyards > 0 && map.details.iter().any(|d| d.height.is_some()), "{:?}", map.stats);
        assert_eq!(map.stats.heights_unreadable, 0);
        // Turned off the axes: no building ring is axis-aligned.
        let aligned = |r: &Vec<DVec2>| {
            (0..r.len()).all(|i| {
                let e = r[(i + 1) % r.len()] - r[i];
                e.x.abs() < 1e-6 || e.y.abs() < 1e-6
            })
        };
        assert!(!map.buildings.iter().any(aligned));
    }
}
