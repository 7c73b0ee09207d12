//! The patterns a city's edges carry: each edge's ladder of patterns (heavy to light) by its
//! flow in the street network, the flows balanced before any patch, the insets next to flat
//! vertices, and the patch input of a cell.

use std::collections::{BTreeMap, BTreeSet, HashMap};

use glam::DVec2;

use super::options::CityOptions;
use crate::geom::ConvexPolygon;
use crate::library::{pattern, seed_of_world};
use crate::patch::{PatchInput, corner_margin};
use crate::pattern::{Pattern, Side};
use crate::seed::mix;
use crate::template::DataSet;
use crate::world::city::{Cell, CellEdge, EdgeFlow, Partition, StreetNetwork};
use crate::world::city_journal::EdgeId;
use crate::world::error::WorldError;

pub(super) fn edge_id(cell: usize, edge: usize, across: &CellEdge) -> EdgeId {
    match *across {
        CellEdge::Shared { cell: c, edge: e } if (c, e) < (cell, edge) => (c, e),
        _ => (cell, edge),
    }
}

pub(super) const DOOR_TAG: u64 = 0xd002;
/// Variants of its last pattern a through-route tries before it is cut.
pub(super) const THROUGH_ROUTE_RETRIES: usize = 3;
pub(super) const VARIANT_TAG: u64 = 0x7a61;

/// The patch input of cell `i`: its polygon (local), one pattern per edge, a seed. An edge
/// takes the first pattern of its [`pattern_ladder`], from the rungs it was lowered by
/// (`edges.1`), that fits it; none, or an emptied edge (`edges.0`), is empty.
pub(super) fn cell_input(
    partition: &Partition,
    (network, doors): (&StreetNetwork, &BTreeSet<EdgeId>),
    locals: &[(DVec2, ConvexPolygon)],
    i: usize,
    edges: (&BTreeSet<EdgeId>, &BTreeMap<EdgeId, u8>),
    data: &DataSet,
    opts: &CityOptions,
) -> Result<PatchInput, WorldError> {
    let cell = &partition.cells[i];
    let polygon = locals[i].1.clone();
    let mut faces = Vec::with_capacity(cell.edges.len());
    for (e, across) in cell.edges.iter().enumerate() {
        let id = edge_id(i, e, across);
        let length = cell.vertices[e].distance(cell.vertices[(e + 1) % cell.vertices.len()]) as f32;
        let variant =
            (mix(mix(opts.seed ^ VARIANT_TAG, id.0 as u64), id.1 as u64) % u64::from(opts.variants.max(1))) as u32;
        let mut p = Pattern::empty(length, opts.period);
        if !edges.0.contains(&id) {
            let from = usize::from(edges.1.get(&id).copied().unwrap_or(0));
            for (rung, name) in pattern_ladder(partition, network, doors, id, opts).into_iter().enumerate().skip(from) {
                let insets = vertex_insets(partition, id, name, data, opts);
                // Each rung its own variant: the repeated last rungs of a through-route draw
                // other crossing times.
                let variant = (variant + rung as u32) % opts.variants.max(1);
                let q = edge_pattern(data, name, variant, length, insets, opts)?;
                if !q.points.is_empty() {
                    p = q;
                    break;
                }
            }
        }
        // The lower cell walks the edge in the pattern's canonical direction.
        faces.push((p, id != (i, e)));
    }
    let mut input = PatchInput { polygon, faces, portals: Vec::new(), seed: 0 };
    // Drawn from the input, not the cell's index: cells of the same input get the same patch,
    // whether it is made for each or once ([`CityOptions::reuse`]).
    input.seed = mix(opts.seed, key_seed(&input_key(&input, cell.thin)));
    Ok(input)
}

/// The patterns edge `id` may carry, heaviest first. A cell that cannot satisfy its edges
/// steps the one its failure names a rung down ([`Rounds::step_down`]); past the last rung
/// the edge is emptied. A shared edge starts at its flow's pattern (lane, shared or side:
/// [`EdgeFlow`](crate::world::city::EdgeFlow)) and falls back along that order, so a street's through-route loses its
/// lanes before its walkers; the boundary carries its pattern, then the side pattern; a
/// façade its door (a seeded share of them) or nothing.
pub(super) fn pattern_ladder<'a>(
    partition: &Partition,
    network: &StreetNetwork,
    doors: &BTreeSet<EdgeId>,
    id: EdgeId,
    opts: &'a CityOptions,
) -> Vec<&'a str> {
    let (cell, edge) = id;
    match partition.cells[cell].edges[edge] {
        CellEdge::Shared { .. } => {
            let all = [opts.lane_pattern.as_str(), opts.shared_pattern.as_str(), opts.side_pattern.as_str()];
            let from = match network.flow(cell, edge) {
                Some(EdgeFlow::Lane) if opts.flows => 0,
                Some(EdgeFlow::Side) if opts.flows => 2,
                _ => 1,
            };
            let mut ladder = all[from..].to_vec();
            if from == 0 {
                // A through-route tries its last pattern in other variants before it is cut
                // (at most three more: the rungs count in a u8).
                let more = (opts.variants.max(1) as usize - 1).min(THROUGH_ROUTE_RETRIES);
                ladder.extend(std::iter::repeat_n(opts.side_pattern.as_str(), more));
            }
            ladder
        }
        CellEdge::Boundary => vec![opts.boundary_pattern.as_str(), opts.side_pattern.as_str()],
        CellEdge::Facade { .. } => {
            let u = (mix(mix(opts.seed ^ DOOR_TAG, id.0 as u64), id.1 as u64) >> 11) as f64 / (1u64 << 53) as f64;
            if u < opts.door_share || doors.contains(&id) { vec![opts.door_pattern.as_str()] } else { Vec::new() }
        }
    }
}

/// The façade of cell `i` a door goes on: its longest façade of 2 m or more that `free` (no
/// door yet, not emptied), the first of equal ones.
pub(super) fn door_for(i: usize, c: &Cell, free: impl Fn(EdgeId) -> bool) -> Option<EdgeId> {
    let n = c.vertices.len();
    (0..n)
        .filter(|&e| matches!(c.edges[e], CellEdge::Facade { .. }) && free((i, e)))
        .map(|e| (c.vertices[e].distance(c.vertices[(e + 1) % n]), e))
        .filter(|&(length, _)| length >= 2.0)
        .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)))
        .map(|(_, e)| (i, e))
}

/// Walkers each way per period a pattern spec asks for (the most of its two sides).
pub(super) fn per_side(data: &DataSet, name: &str) -> u32 {
    use crate::pattern::PatternKind;
    let Some(spec) = data.patterns.get(name) else { return 0 };
    match &spec.kind {
        PatternKind::Empty => 0,
        PatternKind::OneWay { count, .. } => *count,
        PatternKind::Random { per_side } | PatternKind::Time { per_side, .. } => *per_side,
        PatternKind::Space { lanes } => [Side::Left, Side::Right]
            .map(|side| lanes.iter().filter(|l| l.toward == side).map(|l| l.count).sum::<u32>())
            .into_iter()
            .max()
            .unwrap_or(0),
    }
}

/// Every cell's flows made to balance before any patch (Hall's condition for the pairing:
/// no face may bring more walkers than all the others take away): while a cell's heaviest
/// face asks for more walkers than its other faces together, that face steps a rung down its
/// [`pattern_ladder`]; a face already on its last rung (a dead end: one street in, walls
/// around) gets a door on the cell's longest façade without one, so that its walkers come out
/// of a building rather than the street being cut. Returns the rungs lowered and the doors
/// added. Counts are the specs' nominal ones (a pattern that does not fit its edge falls back
/// further when the cell is made). Deterministic: passes over the cells in order until
/// nothing changes.
pub(super) fn balance_flows(
    partition: &Partition,
    network: &StreetNetwork,
    emptied: &BTreeSet<EdgeId>,
    data: &DataSet,
    opts: &CityOptions,
) -> (BTreeMap<EdgeId, u8>, BTreeSet<EdgeId>) {
    let mut lowered: BTreeMap<EdgeId, u8> = BTreeMap::new();
    let mut doors: BTreeSet<EdgeId> = BTreeSet::new();
    // Walkers each way of every pattern a ladder may name, looked up once.
    let names =
        [&opts.lane_pattern, &opts.shared_pattern, &opts.side_pattern, &opts.boundary_pattern, &opts.door_pattern];
    let counts_of: HashMap<&str, u32> = names.iter().map(|n| (n.as_str(), per_side(data, n))).collect();
    let per_side = |name: &str| counts_of.get(name).copied().unwrap_or(0);
    // Passes over the cells in order, until one changes nothing; a cell whose edges did not
    // change since its last look would do nothing, so each pass looks only at the cells an
    // edge change touched (the pass order kept: those after the cursor in this pass, the rest
    // in the next). Each change lowers a rung or adds a door, both finitely many: this ends.
    let mut dirty: BTreeSet<usize> = (0..partition.cells.len()).collect();
    let mut cursor = 0;
    while let Some(i) = dirty.range(cursor..).next().copied().or_else(|| dirty.first().copied()) {
        dirty.remove(&i);
        cursor = i + 1;
        let c = &partition.cells[i];
        if c.thin {
            continue;
        }
        let ids: Vec<EdgeId> = c.edges.iter().enumerate().map(|(e, a)| edge_id(i, e, a)).collect();
        let count = |id: &EdgeId, lowered: &BTreeMap<EdgeId, u8>, doors: &BTreeSet<EdgeId>| {
            if emptied.contains(id) {
                return 0;
            }
            let rung = usize::from(lowered.get(id).copied().unwrap_or(0));
            pattern_ladder(partition, network, doors, *id, opts).get(rung).map_or(0, |name| per_side(name))
        };
        let counts: Vec<u32> = ids.iter().map(|id| count(id, &lowered, &doors)).collect();
        let total: u32 = counts.iter().sum();
        let Some((heavy, &most)) = counts.iter().enumerate().max_by_key(|&(e, &n)| (n, std::cmp::Reverse(e))) else {
            continue;
        };
        if most == 0 || most <= total - most {
            continue;
        }
        let id = ids[heavy];
        let ladder = pattern_ladder(partition, network, &doors, id, opts);
        let level = lowered.get(&id).copied().unwrap_or(0);
        // Down a rung while the next is lighter (the repeated last rungs are not: they are
        // kept for generation's retries).
        let next = ladder.get(usize::from(level) + 1).map(|name| per_side(name));
        if next.is_some_and(|n| n < most) {
            lowered.insert(id, level + 1);
            dirty.insert(i);
            if let CellEdge::Shared { cell, .. } = c.edges[heavy] {
                dirty.insert(cell);
            }
            continue;
        }
        // A dead end: a door on a façade that has none.
        let free =
            |id: EdgeId| !emptied.contains(&id) && pattern_ladder(partition, network, &doors, id, opts).is_empty();
        if let Some(door) = door_for(i, c, free)
            && doors.insert(door)
        {
            dirty.insert(i);
        }
    }
    (lowered, doors)
}

/// What names a cell's patch: its input (shape, patterns, portals; not its seed, which is
/// drawn from this) and whether it is made without objects, as bytes.
pub(super) fn input_key(input: &PatchInput, bare: bool) -> Vec<u8> {
    // Encoding plain data into a Vec cannot fail; an empty key would only turn reuse off.
    postcard::to_stdvec(&(&input.polygon, &input.faces, &input.portals, bare)).unwrap_or_default()
}

/// A 64-bit seed from key bytes (SplitMix64 over 8-byte words).
pub(super) fn key_seed(key: &[u8]) -> u64 {
    key.chunks(8).fold(key.len() as u64, |h, w| {
        let mut b = [0u8; 8];
        b[..w.len()].copy_from_slice(w);
        mix(h, u64::from_le_bytes(b))
    })
}

/// How far (metres, beyond the spec's own end margin) the crossings of edge `id` keep from
/// its canonical start and end: [`corner_margin`] at each end, for both cells of the edge
/// (`GenerateError::CrossingLeavesPatch` otherwise). Next to a flat vertex, where a third cell
/// meets the two, that is several metres.
pub(super) fn vertex_insets(
    partition: &Partition,
    id: EdgeId,
    name: &str,
    data: &DataSet,
    opts: &CityOptions,
) -> [f32; 2] {
    let r = f64::from(opts.config.limits.radius);
    let own = data.patterns.get(name).map_or(r, |spec| f64::from(spec.end_margin).max(r));
    // The margin at vertex `k` of `cell`.
    let need = |cell: usize, k: usize| {
        let v = &partition.cells[cell].vertices;
        let n = v.len();
        corner_margin(v[(k + n - 1) % n] - v[k], v[(k + 1) % n] - v[k], r)
    };
    let (cell, edge) = id;
    let n = partition.cells[cell].vertices.len();
    let mut at = [need(cell, edge), need(cell, (edge + 1) % n)];
    if let CellEdge::Shared { cell: other, edge: e } = partition.cells[cell].edges[edge] {
        // The same edge reversed: its start is this edge's end.
        let m = partition.cells[other].vertices.len();
        at[0] = at[0].max(need(other, (e + 1) % m));
        at[1] = at[1].max(need(other, e));
    }
    at.map(|x| (x - own).clamp(0.0, 1e4) as f32)
}

/// `name` on an edge of `length` with `insets` kept free at its ends (see [`vertex_insets`]),
/// or the empty pattern where it does not fit or would not be two-way balanced (a short edge
/// may hold fewer crossings one way).
pub(super) fn edge_pattern(
    data: &DataSet,
    name: &str,
    variant: u32,
    length: f32,
    insets: [f32; 2],
    opts: &CityOptions,
) -> Result<Pattern, WorldError> {
    let inner = length - insets[0] - insets[1];
    if inner <= 0.0 {
        return Ok(Pattern::empty(length, opts.period));
    }
    let made = pattern(data, name, variant, inner, opts.period, seed_of_world(opts.seed), opts.config.limits.radius)
        .map(|p| p.inset(insets[0], insets[1]));
    Ok(match made {
        Ok(p) if p.count_toward(Side::Left) == p.count_toward(Side::Right) => p,
        // Too short for the pattern, or for all its crossings (found by the random-partition
        // property test: a 2.6 m edge failed the whole city).
        Ok(_)
        | Err(crate::pattern::PatternError::EdgeTooShort { .. } | crate::pattern::PatternError::TooDense { .. }) => {
            Pattern::empty(length, opts.period)
        }
        Err(source) => return Err(WorldError::Pattern { name: name.to_owned(), source }),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::city::PartitionStats;

    /// One cell whose bottom side bends by 5° at (8, 0): a flat vertex where two neighbours
    /// below would meet; every other corner is square.
    fn bent_cell() -> Partition {
        let bend = 5f64.to_radians();
        let corner = DVec2::new(8.0 + 8.0 * bend.cos(), 8.0 * bend.sin());
        let vertices = vec![DVec2::ZERO, DVec2::new(8.0, 0.0), corner, DVec2::new(corner.x, 8.0), DVec2::new(0.0, 8.0)];
        let cell = Cell { edges: vec![CellEdge::Boundary; vertices.len()], vertices, width: 8.0, thin: false };
        Partition { cells: vec![cell], free_area: 0.0, stats: PartitionStats::default() }
    }

    #[test]
    fn crossings_keep_r_over_sin_theta_from_a_flat_vertex() {
        let data = DataSet::embedded().expect("embedded data");
        let opts = CityOptions::default();
        let r = f64::from(opts.config.limits.radius);
        let own = f64::from(data.patterns["street_sparse"].end_margin).max(r);
        let part = bent_cell();
        // Edge 0 ends at the 175° vertex: (r + 1 cm) / sin 5°, less the spec's own margin.
        let [start, end] = vertex_insets(&part, (0, 0), "street_sparse", &data, &opts);
        assert_eq!(start, 0.0);
        let want = (r + 0.01) / 5f64.to_radians().sin() - own;
        assert!((f64::from(end) - want).abs() < 1e-4, "{end} vs {want}");
        // Edge 1 starts there; edge 4 has square corners at both ends.
        assert!((f64::from(vertex_insets(&part, (0, 1), "street_sparse", &data, &opts)[0]) - want).abs() < 1e-4);
        assert_eq!(vertex_insets(&part, (0, 4), "street_sparse", &data, &opts), [0.0, 0.0]);
    }
}
