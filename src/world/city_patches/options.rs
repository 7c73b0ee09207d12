//! What a city build is asked for ([`CityOptions`]), what it gives ([`City`]) and what it did
//! ([`CityStats`], [`CityTimings`]).

use std::time::Duration;

use crate::patch::GenerationConfig;
use crate::world::population::Placed;

/// How cells become patches.
#[derive(Clone, Debug)]
pub struct CityOptions {
    /// The city seed: every pattern variant, door and cell seed is drawn from it and the
    /// cell/edge indices.
    pub seed: u64,
    /// Period π of every pattern and patch, seconds (default 10).
    pub period: f64,
    /// Walker limits, phase step and solver settings of every cell's generation.
    pub config: GenerationConfig,
    /// Template of every cell (its `other_faces` rule applies).
    pub template: String,
    /// Pattern of an edge across a corridor ([`EdgeFlow::Lane`](crate::world::city::EdgeFlow::Lane), the street's through-route):
    /// lanes both ways.
    pub lane_pattern: String,
    /// Pattern of an edge where flows cross ([`EdgeFlow::Crossing`](crate::world::city::EdgeFlow::Crossing), between junction and
    /// open cells), and of every shared edge when `flows` is off.
    pub shared_pattern: String,
    /// Pattern of an edge along a corridor ([`EdgeFlow::Side`](crate::world::city::EdgeFlow::Side), between strips of one street),
    /// and the last a heavier pattern falls back to before its edge is emptied.
    pub side_pattern: String,
    /// Patterns follow the street network ([`StreetNetwork`](crate::world::city::StreetNetwork)): lanes across corridors, a trickle
    /// along them, crossings where they meet (default on). Off, every shared edge starts with
    /// `shared_pattern`.
    pub flows: bool,
    /// Pattern of the map's boundary (walkers enter and leave the city there).
    pub boundary_pattern: String,
    /// Pattern of a façade with an entrance, and the share of façades (long enough) that
    /// have one.
    pub door_pattern: String,
    /// Share of façades given `door_pattern`, in [0, 1] (default 0.3).
    pub door_share: f64,
    /// Pattern variants drawn from per spec.
    pub variants: u32,
    /// Cells of the same shape and patterns (the same patch input, up to where the cell
    /// lies) take one patch, generated once (default on). A cell's seed is drawn from its
    /// input, not its index, so the patch is the same either way; off, every cell is generated.
    pub reuse: bool,
}

impl Default for CityOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            period: 10.0,
            config: GenerationConfig::default(),
            template: "city_cell".into(),
            lane_pattern: "lanes_two_way".into(),
            shared_pattern: "street_sparse".into(),
            side_pattern: "street_trickle".into(),
            flows: true,
            boundary_pattern: "street_sparse".into(),
            door_pattern: "door".into(),
            door_share: 0.3,
            variants: 4,
            reuse: true,
        }
    }
}

/// What building a city did.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct CityStats {
    /// Cells of the partition.
    pub cells: usize,
    /// Cells too narrow for a walker ([`crate::world::city::THIN_WIDTH`]): empty edges, no objects.
    pub thin_cells: usize,
    /// Patches placed: one per cell.
    pub patches: usize,
    /// Exogenous trajectories over all patches.
    pub trajectories: usize,
    /// Mean walkers present at once, over the whole city.
    pub walkers: f64,
    /// Edges between two cells, each counted once.
    pub shared_edges: usize,
    /// Shared edges whose pattern has crossings (not emptied).
    pub shared_edges_with_walkers: usize,
    /// Façades whose door pattern has crossings.
    pub doors: usize,
    /// Edges emptied because a cell could not satisfy even their lightest pattern.
    pub edges_emptied: usize,
    /// Times a failing cell's edge stepped down to a lighter pattern (its ladder: lanes →
    /// sparse → trickle) instead of being emptied.
    pub edges_lowered: usize,
    /// Shared edges across a corridor ([`EdgeFlow::Lane`](crate::world::city::EdgeFlow::Lane): its through-route), each counted once.
    pub lane_edges: usize,
    /// Of those, the ones that carry no walker.
    pub lane_edges_empty: usize,
    /// Shared edges of each flow (lane, crossing, side), each counted once (all `Crossing`
    /// with flows off).
    pub flow_edges: [usize; 3],
    /// Generation rounds (1 when no cell needed an edge stepped down).
    pub rounds: usize,
    /// Cells generated without objects (too small for them).
    pub bare_cells: usize,
    /// Why cell generations failed (and edges were stepped down), by error kind.
    pub failures: std::collections::BTreeMap<String, u64>,
    /// Patches served from the library instead of made ([`CityOptions::reuse`]), in this run:
    /// a cell made again in a later round counts again, and a resumed build counts only what
    /// it served after resuming.
    pub reused: usize,
    /// Wall time of the whole build, milliseconds.
    pub generation_ms: f64,
}

/// A city's patches, placed, with links through `Placed::neighbours`.
#[derive(Clone, Debug)]
pub struct City {
    /// One patch per cell, in cell order; a patch's id is its cell's index.
    pub patches: Vec<Placed>,
    /// What building it did.
    pub stats: CityStats,
}

/// Time per stage of a city build (for `crowdpatch city`).
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct CityTimings {
    /// Reading and cleaning the map, milliseconds.
    pub read_ms: f64,
    /// Partitioning the free space into cells, milliseconds.
    pub partition_ms: f64,
    /// Generating every cell's patch, milliseconds.
    pub patches_ms: f64,
    /// Writing the city file and its SVG drawing, milliseconds.
    pub write_ms: f64,
}

impl CityTimings {
    /// Milliseconds of a duration.
    #[must_use]
    pub fn ms(d: Duration) -> f64 {
        d.as_secs_f64() * 1e3
    }
}
