//! The street network a partition's cells make: where the free space is a corridor between
//! façades and which way it runs, where corridors meet, where it opens into a square — and
//! from that, the flow every shared edge carries.
//!
//! A corridor's direction is the direction of its walls, as the medial axis of the free space
//! between two façades runs along them. Each cell reads it from the façades around its centre:
//! every façade, cut into pieces of at most [`FACADE_PIECE`] metres, votes for its direction
//! with the weight `length · exp(−(d/σ)²)` (d: the piece's distance to the centre, σ =
//! [`FACADE_REACH`]). Directions are axial (a wall has no front end), so the votes are added
//! as doubled angles; the length of the mean, in [0, 1], says how much they agree.
//!
//! * **Corridor**: the votes agree (coherence ≥ [`CORRIDOR_COHERENCE`]); the axis is their
//!   mean direction.
//! * **Junction**: façades near, of several directions (a crossing, a corner, a courtyard).
//! * **Open**: hardly a façade near (less than [`OPEN_WEIGHT`] metres of weight): a square.
//!
//! A shared edge then carries one of three flows ([`EdgeFlow`]): `Lane` where it cuts across a
//! corridor cell's axis on either side (the corridor's through-route: the street's two lanes
//! pass there), `Side` where it runs along a corridor (between two strips of one street), and
//! `Crossing` between junction and open cells, where flows of several streets meet. The flow
//! is a function of the edge's two cells, so both sides agree on it.
//!
//! Deterministic: sequential f64 arithmetic over the cells in order.

use std::collections::HashMap;

use glam::DVec2;

use super::cells::{CellEdge, Partition};

/// Façades are cut into pieces of at most this (metres) before they vote.
pub const FACADE_PIECE: f64 = 2.0;
/// σ of a façade piece's weight, metres: a wall this far from a cell's centre counts e⁻¹ as
/// much as one at the centre (about half a street's width in the maps we read).
pub const FACADE_REACH: f64 = 7.0;
/// Votes that agree at least this much (the mean doubled-angle vector's length) make a
/// corridor: 0.6 is a street whose walls bend by ±25° around the cell.
pub const CORRIDOR_COHERENCE: f64 = 0.6;
/// A cell with less façade weight than this (metres at distance 0) is open ground.
pub const OPEN_WEIGHT: f64 = 1.0;
/// An edge whose normal is within 45° of a corridor's axis crosses it.
const ACROSS_COS: f64 = std::f64::consts::FRAC_1_SQRT_2;
/// Façade pieces farther than this many σ from a centre are not counted (their weight is
/// below e⁻⁹).
const REACH_CUT: f64 = 3.0;

/// What the free space is at a cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CellPlace {
    /// A street between façades running along `axis` (unit; its sign means nothing).
    Corridor {
        /// The street's direction.
        axis: DVec2,
    },
    /// Façades of several directions around: where streets meet, a corner, a courtyard.
    Junction,
    /// Hardly a façade near: a square.
    Open,
}

/// The flow a shared edge carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum EdgeFlow {
    /// Across a corridor: its through-route, the street's lanes both ways.
    Lane,
    /// Between junction and open cells: flows of several streets cross.
    Crossing,
    /// Along a corridor, between strips of one street: a few walkers change strip.
    Side,
}

/// The street network of a partition: every cell's place and every shared edge's flow.
#[derive(Clone, Debug, PartialEq)]
pub struct StreetNetwork {
    /// Per cell, what the free space is there.
    pub places: Vec<CellPlace>,
    /// Per cell and edge, the flow of a shared edge (`None` for façades and the boundary).
    pub flows: Vec<Vec<Option<EdgeFlow>>>,
}

impl StreetNetwork {
    /// The network of `partition`'s cells (façades are the cells' façade edges).
    #[must_use]
    pub fn new(partition: &Partition) -> Self {
        let cells = &partition.cells;
        let pieces = facade_pieces(partition);
        let reach = REACH_CUT * FACADE_REACH;
        let grid = PieceGrid::new(&pieces, reach);
        let places: Vec<CellPlace> = cells
            .iter()
            .map(|c| {
                let centre = c.vertices.iter().copied().sum::<DVec2>() / c.vertices.len().max(1) as f64;
                place_at(centre, &pieces, &grid, reach)
            })
            .collect();
        let across = |cell: usize, normal: DVec2| match places[cell] {
            CellPlace::Corridor { axis } => Some(normal.dot(axis).abs() >= ACROSS_COS),
            _ => None,
        };
        let flows = cells
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let n = c.vertices.len();
                c.edges
                    .iter()
                    .enumerate()
                    .map(|(e, a)| {
                        let CellEdge::Shared { cell: other, .. } = *a else { return None };
                        let normal = (c.vertices[(e + 1) % n] - c.vertices[e]).perp().normalize_or_zero();
                        let sides = [across(i, normal), across(other, normal)];
                        Some(if sides.contains(&Some(true)) {
                            EdgeFlow::Lane
                        } else if sides.contains(&Some(false)) {
                            EdgeFlow::Side
                        } else {
                            EdgeFlow::Crossing
                        })
                    })
                    .collect()
            })
            .collect();
        Self { places, flows }
    }

    /// The flow of `cell`'s edge `edge`, `None` unless it is shared.
    #[must_use]
    pub fn flow(&self, cell: usize, edge: usize) -> Option<EdgeFlow> {
        self.flows.get(cell).and_then(|f| f.get(edge)).copied().flatten()
    }

    /// Shared edges (each counted once) by flow.
    #[must_use]
    pub fn counts(&self, partition: &Partition) -> [usize; 3] {
        let mut counts = [0; 3];
        for (i, c) in partition.cells.iter().enumerate() {
            for (e, a) in c.edges.iter().enumerate() {
                if let (CellEdge::Shared { cell, .. }, Some(f)) = (*a, self.flow(i, e))
                    && cell > i
                {
                    counts[f as usize] += 1;
                }
            }
        }
        counts
    }
}

/// A piece of façade: its middle, its direction as a doubled angle (cos 2θ, sin 2θ), its length.
#[derive(Clone, Copy, Debug)]
struct Piece {
    middle: DVec2,
    doubled: DVec2,
    length: f64,
}

/// Every façade edge of every cell, cut into pieces of at most [`FACADE_PIECE`].
fn facade_pieces(partition: &Partition) -> Vec<Piece> {
    let mut pieces = Vec::new();
    for c in &partition.cells {
        let n = c.vertices.len();
        for (e, a) in c.edges.iter().enumerate() {
            if !matches!(a, CellEdge::Facade { .. }) {
                continue;
            }
            let (p, q) = (c.vertices[e], c.vertices[(e + 1) % n]);
            let length = p.distance(q);
            if length <= 1e-9 {
                continue;
            }
            let d = (q - p) / length;
            let doubled = DVec2::new(d.x * d.x - d.y * d.y, 2.0 * d.x * d.y);
            let k = (length / FACADE_PIECE).ceil().max(1.0) as usize;
            for j in 0..k {
                let middle = p + (q - p) * ((j as f64 + 0.5) / k as f64);
                pieces.push(Piece { middle, doubled, length: length / k as f64 });
            }
        }
    }
    pieces
}

/// The place at `centre` from the façade pieces within `reach`.
fn place_at(centre: DVec2, pieces: &[Piece], grid: &PieceGrid, reach: f64) -> CellPlace {
    let (mut sum, mut weight) = (DVec2::ZERO, 0.0);
    grid.visit(centre, |k| {
        let p = &pieces[k];
        let d2 = p.middle.distance_squared(centre);
        if d2 <= reach * reach {
            let w = p.length * (-d2 / (FACADE_REACH * FACADE_REACH)).exp();
            sum += p.doubled * w;
            weight += w;
        }
    });
    if weight < OPEN_WEIGHT {
        return CellPlace::Open;
    }
    let mean = sum / weight;
    if mean.length() < CORRIDOR_COHERENCE {
        return CellPlace::Junction;
    }
    // Half the doubled angle.
    let angle = 0.5 * mean.y.atan2(mean.x);
    CellPlace::Corridor { axis: DVec2::new(angle.cos(), angle.sin()) }
}

/// Façade pieces bucketed in squares of `side` metres.
struct PieceGrid {
    side: f64,
    buckets: HashMap<(i64, i64), Vec<usize>>,
}

impl PieceGrid {
    fn new(pieces: &[Piece], side: f64) -> Self {
        let mut buckets: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
        for (k, p) in pieces.iter().enumerate() {
            buckets.entry(Self::key(p.middle, side)).or_default().push(k);
        }
        Self { side, buckets }
    }

    fn key(p: DVec2, side: f64) -> (i64, i64) {
        ((p.x / side).floor() as i64, (p.y / side).floor() as i64)
    }

    /// Calls `f` with every piece in the 3 × 3 buckets around `p`, in a fixed order (bucket
    /// by bucket, pieces in index order), so sums are the same run to run.
    fn visit(&self, p: DVec2, mut f: impl FnMut(usize)) {
        let (x, y) = Self::key(p, self.side);
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(b) = self.buckets.get(&(x + dx, y + dy)) {
                    b.iter().copied().for_each(&mut f);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::map::model::CityMap;
    use super::super::partition::partition;
    use super::*;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<DVec2> {
        vec![DVec2::new(x0, y0), DVec2::new(x1, y0), DVec2::new(x1, y1), DVec2::new(x0, y1)]
    }

    fn map(buildings: Vec<Vec<DVec2>>, boundary: Vec<DVec2>) -> CityMap {
        CityMap { buildings, boundary, details: vec![], origin_lonlat: None, stats: Default::default() }
    }

    fn centre(c: &super::super::cells::Cell) -> DVec2 {
        c.vertices.iter().copied().sum::<DVec2>() / c.vertices.len() as f64
    }

    /// A straight street 8 m wide between two 120 m blocks, running along x: every cell well
    /// inside it is a corridor along x (within 10°), and the edges across it are lanes. The
    /// oracle is the geometry as built, not the votes.
    #[test]
    fn a_straight_street_is_a_corridor_along_its_walls_with_lanes_across() {
        let m = map(vec![rect(0.0, 0.0, 120.0, 20.0), rect(0.0, 28.0, 120.0, 48.0)], rect(0.0, 0.0, 120.0, 48.0));
        let cells = partition(&m).unwrap();
        let net = StreetNetwork::new(&cells);
        let mut inside = 0;
        for (i, c) in cells.cells.iter().enumerate() {
            let p = centre(c);
            if !(20.0..100.0).contains(&p.x) {
                continue;
            }
            inside += 1;
            let CellPlace::Corridor { axis } = net.places[i] else { panic!("cell at {p} is {:?}", net.places[i]) };
            assert!(axis.x.abs() >= 10f64.to_radians().cos(), "cell at {p}: axis {axis}");
            for (e, a) in c.edges.iter().enumerate() {
                if let CellEdge::Shared { .. } = a {
                    let (v, w) = (c.vertices[e], c.vertices[(e + 1) % c.vertices.len()]);
                    // By hand: an edge mostly across y (its x extent smaller than its y extent)
                    // cuts the street.
                    let crosses = (w.x - v.x).abs() < (w.y - v.y).abs();
                    let flow = net.flow(i, e).unwrap();
                    if crosses {
                        assert_eq!(flow, EdgeFlow::Lane, "edge {v} → {w} of cell at {p}");
                    }
                }
            }
        }
        assert!(inside >= 5, "{inside} cells inside the street");
        assert!(net.counts(&cells)[EdgeFlow::Lane as usize] >= 5);
    }

    /// Four blocks around a crossroads of two 10 m streets: the cell at the crossing's centre is
    /// a junction (walls of both directions), those far along either street corridors along it;
    /// a 100 m square with one small kiosk is open in the middle.
    #[test]
    fn a_crossroads_is_a_junction_and_a_square_is_open() {
        let blocks = vec![
            rect(0.0, 0.0, 45.0, 45.0),
            rect(55.0, 0.0, 100.0, 45.0),
            rect(0.0, 55.0, 45.0, 100.0),
            rect(55.0, 55.0, 100.0, 100.0),
        ];
        let cells = partition(&map(blocks, rect(0.0, 0.0, 100.0, 100.0))).unwrap();
        let net = StreetNetwork::new(&cells);
        let mut seen = (0, 0);
        for (i, c) in cells.cells.iter().enumerate() {
            let p = centre(c);
            let off = (p - DVec2::splat(50.0)).abs();
            let holds_centre = (0..c.vertices.len()).all(|k| {
                let (v, w) = (c.vertices[k], c.vertices[(k + 1) % c.vertices.len()]);
                (w - v).perp_dot(DVec2::splat(50.0) - v) >= 0.0
            });
            if holds_centre {
                assert_eq!(net.places[i], CellPlace::Junction, "cell at {p}");
                seen.0 += 1;
            } else if off.min_element() < 5.0 && off.max_element() > 25.0 {
                // Along the x street (|y − 50| < 5) or the y street.
                let CellPlace::Corridor { axis } = net.places[i] else { panic!("cell at {p}: {:?}", net.places[i]) };
                let along = if off.y < 5.0 { axis.x } else { axis.y };
                assert!(along.abs() >= 10f64.to_radians().cos(), "cell at {p}: axis {axis}");
                seen.1 += 1;
            }
        }
        assert!(seen.0 >= 1 && seen.1 >= 8, "{seen:?}");

        let square = partition(&map(vec![rect(0.0, 0.0, 4.0, 4.0)], rect(0.0, 0.0, 100.0, 100.0))).unwrap();
        let net = StreetNetwork::new(&square);
        let open = square
            .cells
            .iter()
            .zip(&net.places)
            .filter(|(c, _)| centre(c).distance(DVec2::splat(60.0)) < 25.0)
            .inspect(|(c, p)| assert_eq!(**p, CellPlace::Open, "cell at {}", centre(c)))
            .count();
        assert!(open >= 3, "{open}");
    }

    /// Both sides of every shared edge name the same flow.
    #[test]
    fn both_sides_of_an_edge_agree_on_its_flow() {
        let text = super::super::synthetic_district(12, 3);
        let m = super::super::parse_map(&text, "district", None, &Default::default()).unwrap();
        let cells = partition(&m).unwrap();
        let net = StreetNetwork::new(&cells);
        for (i, c) in cells.cells.iter().enumerate() {
            for (e, a) in c.edges.iter().enumerate() {
                if let CellEdge::Shared { cell, edge } = *a {
                    assert_eq!(net.flow(i, e), net.flow(cell, edge), "cells {i}, {cell}");
                } else {
                    assert_eq!(net.flow(i, e), None);
                }
            }
        }
        let [lane, crossing, side] = net.counts(&cells);
        assert!(lane > 0 && crossing + side > 0, "{lane} {crossing} {side}");
    }
}
