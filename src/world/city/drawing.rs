//! What a city looks like beyond its patches: each building's footprint, height and
//! courtyards, the ground each cell of free space is drawn as (pavement along façades, road,
//! or square where the free space opens out), and the map's boundary. Pure data for a
//! renderer; derived from the cleaned map and its partition, never from the patches.

use glam::DVec2;

use super::cells::Partition;
use super::map::model::{BuildingDetail, CityMap};
use super::nearest::BuildingIndex;

/// A cell whose centre lies within this distance (m) of a façade is pavement.
pub const PAVEMENT_WIDTH: f64 = 3.0;
/// A cell whose centre lies at least this far (m) from every façade is part of a square.
pub const SQUARE_OPENNESS: f64 = 12.0;

/// The ground a cell is drawn as.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum GroundKind {
    /// Along a façade (the cell's centre within [`PAVEMENT_WIDTH`] of a building).
    Pavement,
    /// Between façades.
    Road,
    /// Where the free space opens out (at least [`SQUARE_OPENNESS`] from every building).
    Square,
}

/// One building as drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct DrawnBuilding {
    /// Counter-clockwise footprint, world metres.
    pub footprint: Vec<DVec2>,
    /// Height and courtyards from the map (none for a map made in code).
    pub detail: BuildingDetail,
}

/// A city's look: buildings, the ground of every cell (thin and bare ones too, so the
/// ground has no gap), and the boundary.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CityDrawing {
    /// The map's buildings, in its order.
    pub buildings: Vec<DrawnBuilding>,
    /// Every cell of the partition: its counter-clockwise ring and its ground.
    pub grounds: Vec<(Vec<DVec2>, GroundKind)>,
    /// The map's boundary, counter-clockwise.
    pub boundary: Vec<DVec2>,
}

impl CityDrawing {
    /// The drawing of `map` cut into `partition`.
    #[must_use]
    pub fn new(map: &CityMap, partition: &Partition) -> Self {
        let buildings = map
            .buildings
            .iter()
            .enumerate()
            .map(|(i, b)| DrawnBuilding {
                footprint: b.clone(),
                detail: map.details.get(i).cloned().unwrap_or_default(),
            })
            .collect();
        let index = BuildingIndex::new(map);
        let grounds = partition
            .cells
            .iter()
            .map(|c| {
                let centre = c.vertices.iter().copied().sum::<DVec2>() / c.vertices.len().max(1) as f64;
                (c.vertices.clone(), ground_kind(index.facade_distance(centre, SQUARE_OPENNESS)))
            })
            .collect();
        Self { buildings, grounds, boundary: map.boundary.clone() }
    }
}

/// The ground of a cell whose centre lies `d` metres from the nearest façade.
#[must_use]
pub fn ground_kind(d: f64) -> GroundKind {
    if d < PAVEMENT_WIDTH {
        GroundKind::Pavement
    } else if d < SQUARE_OPENNESS {
        GroundKind::Road
    } else {
        GroundKind::Square
    }
}

#[cfg(test)]
mod tests {
    use super::super::partition::partition;
    use super::*;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<DVec2> {
        vec![DVec2::new(x0, y0), DVec2::new(x1, y0), DVec2::new(x1, y1), DVec2::new(x0, y1)]
    }

    /// Two buildings 10 m apart in a 100 m square: the street between them has pavement at
    /// its façades and road in its middle, the open ground far from both is square, and
    /// every cell has a ground (their areas sum to the free area).
    #[test]
    fn cells_next_to_facades_are_pavement_and_open_ground_is_square() {
        let map = CityMap {
            buildings: vec![rect(20.0, 20.0, 45.0, 80.0), rect(55.0, 20.0, 80.0, 80.0)],
            boundary: rect(0.0, 0.0, 100.0, 100.0),
            details: vec![],
            origin_lonlat: None,
            stats: Default::default(),
        };
        let cells = partition(&map).unwrap();
        let d = CityDrawing::new(&map, &cells);
        assert_eq!(d.grounds.len(), cells.cells.len());
        assert_eq!(d.buildings.len(), 2);
        let area: f64 = d
            .grounds
            .iter()
            .map(|(r, _)| 0.5 * (0..r.len()).map(|i| r[i].perp_dot(r[(i + 1) % r.len()])).sum::<f64>())
            .sum();
        assert!((area - cells.free_area).abs() < 1e-6 * cells.free_area, "{area} vs {}", cells.free_area);
        // A second, simpler computation of each kind: the centre's distance to the four
        // facade lines of the two rectangles, by hand.
        for (ring, kind) in &d.grounds {
            let c = ring.iter().copied().sum::<DVec2>() / ring.len() as f64;
            let to_rect = |x0: f64, y0: f64, x1: f64, y1: f64| {
                let dx = (x0 - c.x).max(c.x - x1).max(0.0);
                let dy = (y0 - c.y).max(c.y - y1).max(0.0);
                (dx * dx + dy * dy).sqrt()
            };
            let near = to_rect(20.0, 20.0, 45.0, 80.0).min(to_rect(55.0, 20.0, 80.0, 80.0));
            let expected = if near < 3.0 {
                GroundKind::Pavement
            } else if near < 12.0 {
                GroundKind::Road
            } else {
                GroundKind::Square
            };
            assert_eq!(*kind, expected, "cell at {c}: {near} m from a façade");
        }
        for k in [GroundKind::Pavement, GroundKind::Road, GroundKind::Square] {
            assert!(d.grounds.iter().any(|(_, g)| *g == k), "no {k:?} cell");
        }
    }
}
