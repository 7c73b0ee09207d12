//! The top-down city's second half: every convex cell of the free space becomes a patch
//! (book 7.7.5). Patterns lie on shared edges (one per edge, seen by both cells), façades get
//! empty or door patterns, the map's boundary lets walkers enter and leave.
//!
//! Patterns follow the street network ([`StreetNetwork`]): an edge across a corridor (its
//! through-route) carries lanes both ways, an edge along one a trickle, an edge where
//! junctions and squares meet a sparse crossing flow ([`CityOptions`] names them). Every edge
//! has a ladder of patterns, heavy to light ([`pattern_ladder`]); before any patch the flows
//! are balanced so that no face of a cell brings more walkers than the others take away
//! ([`balance_flows`]: the heaviest face steps down, a dead end gets a door).
//!
//! Hard cases get a defined treatment, never a crash:
//! * an edge too short for a pattern (crossings keep `end_margin` from the ends, more next to
//!   a flat vertex: [`vertex_insets`]) takes the next that fits, or the empty one;
//! * a thin cell (no walker fits through) → all its edges empty, no objects;
//! * a cell whose patterns cannot be satisfied (a dead end: Hall's condition, crossings meeting
//!   at a sharp corner, an unresolved avoidance after every seed) → the faces its
//!   `GenerateError` names (all faces otherwise) step one rung down their ladders, past the
//!   last to empty, and the neighbours across them are regenerated, until every cell has a
//!   patch (each round steps at least one edge down, so this ends). A through-route on its
//!   last rung is emptied only after the cell's other edges, its objects and a door;
//! * a cell too small even for its objects → generated without objects.
//!
//! Deterministic: every choice is seeded from the city seed and cell/edge indices, and cells
//! are generated in parallel but collected in order. [`build_city_with_progress`] reports
//! (done, total) cells from the workers; `done` never decreases.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use glam::DVec2;
use rayon::prelude::*;

use super::city::{Cell, CellEdge, CityError, EdgeFlow, MAX_CELLS, Partition, StreetNetwork};
use super::city_journal::{CityJournal, RoundStart};
use super::error::WorldError;
use super::library::generate_key;
use super::population::Placed;
use crate::geom::{ConvexPolygon, localize};
use crate::library::{pattern, seed_of_world, variant_name};
use crate::patch::{GenerateError, GenerationConfig, Patch, PatchInput, corner_margin};
use crate::pattern::{Pattern, Side};
use crate::seed::mix;
use crate::template::{DataSet, PatchTemplate};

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
    /// Pattern of an edge across a corridor ([`EdgeFlow::Lane`], the street's through-route):
    /// lanes both ways.
    pub lane_pattern: String,
    /// Pattern of an edge where flows cross ([`EdgeFlow::Crossing`], between junction and
    /// open cells), and of every shared edge when `flows` is off.
    pub shared_pattern: String,
    /// Pattern of an edge along a corridor ([`EdgeFlow::Side`], between strips of one street),
    /// and the last a heavier pattern falls back to before its edge is emptied.
    pub side_pattern: String,
    /// Patterns follow the street network ([`StreetNetwork`]): lanes across corridors, a trickle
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
    /// Cells too narrow for a walker ([`super::city::THIN_WIDTH`]): empty edges, no objects.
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
    /// Shared edges across a corridor ([`EdgeFlow::Lane`]: its through-route), each counted once.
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

use super::city_journal::EdgeId;

fn edge_id(cell: usize, edge: usize, across: &CellEdge) -> EdgeId {
    match *across {
        CellEdge::Shared { cell: c, edge: e } if (c, e) < (cell, edge) => (c, e),
        _ => (cell, edge),
    }
}

const DOOR_TAG: u64 = 0xd002;
/// Variants of its last pattern a through-route tries before it is cut.
const THROUGH_ROUTE_RETRIES: usize = 3;
const VARIANT_TAG: u64 = 0x7a61;

/// Builds a patch for every cell of `partition`; [`build_city_with_progress`] without the
/// progress reports.
pub fn build_city(partition: &Partition, data: &DataSet, opts: &CityOptions) -> Result<City, WorldError> {
    build_city_with_progress(partition, data, opts, &|_, _| {})
}

/// Builds a patch for every cell of `partition`, calling `progress(done, total)` as cells
/// are generated (from the worker threads, so it must be `Sync`): `total` is the number of
/// cells, `done` how many hold a patch. `done` never decreases — while a failed cell's
/// neighbours are regenerated it pauses — and the last call is `(total, total)`, made once
/// every cell holds its patch. Generation is the long stage of a city (≈ 12 ms a cell on 2 cores).
///
/// Refused before any patch is generated, with the message of a [`CityError`]: more than
/// [`super::city::MAX_CELLS`] cells (a partition not made by [`super::city::partition`],
/// which refuses them), no cell a walker fits in ([`CityError::NoFreeSpace`]), or a map
/// whose buildings all lie outside its boundary ([`CityError::NoBuildingInside`]).
pub fn build_city_with_progress(
    partition: &Partition,
    data: &DataSet,
    opts: &CityOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<City, WorldError> {
    build_city_journaled(partition, data, opts, progress, None).map(|(city, _)| city)
}

/// [`build_city_with_progress`], keeping what it has done in the journal at `journal`
/// (inputs named by `identity`): a build killed before it ends resumes from there, and
/// makes the city the build that was not killed makes. Returns the city, and the journal with
/// how many cells it took from it; the journal's file stays until the city is written.
///
/// # Errors
/// As [`build_city_with_progress`], and the journal's file errors.
pub fn build_city_journaled(
    partition: &Partition,
    data: &DataSet,
    opts: &CityOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
    journal: Option<(&std::path::Path, &str)>,
) -> Result<(City, Option<(CityJournal, usize)>), WorldError> {
    let started = Instant::now();
    if partition.cells.len() > MAX_CELLS {
        return Err(CityError::TooManyCells {
            cells: partition.cells.len(),
            limit: MAX_CELLS,
            free_area: partition.free_area,
        }
        .into());
    }
    let mut generator = CityGenerator::new(Arc::new(partition.clone()), Arc::new(data.clone()), opts.clone())?;
    let mut resumed = 0;
    if let Some((path, identity)) = journal {
        resumed = generator.keep_journal(path, identity)?;
    }
    let total = partition.cells.len();
    generator.generate_with_progress(0..total, progress)?;
    // Every cell holds its patch now; the final report, whatever was reported before (an
    // empty partition included).
    let last = generator.reported;
    if last < total || total == 0 {
        progress(total, total);
    }
    let mut stats = generator.stats.clone();
    stats.bare_cells = generator.rounds.bare_cells.len() + stats.thin_cells;
    let cells = &generator.partition.cells;
    let placed = place_cells(cells, &mut generator.rounds.patches, &generator.locals, &mut stats)?;
    count_flows(&generator, &placed, &mut stats);
    stats.patches = placed.len();
    stats.generation_ms = started.elapsed().as_secs_f64() * 1e3;
    let journal = generator.journal.take().map(|j| (j, resumed));
    Ok((City { patches: placed, stats }, journal))
}

/// A cell's generation: its patch, or why it failed.
type Made = Result<Arc<Patch>, WorldError>;

/// Cells generated between two saves of a build's journal.
const JOURNAL_CHUNK: usize = 256;

/// A city's patches made on demand, cell by cell: the offline build asks for every cell at
/// once; the streamed city asks for the cells around the camera as it moves, so that cells
/// nobody comes near are never generated (book 7.7: levels of simulation).
///
/// Each call runs generation rounds over the cells asked for and those that already hold a
/// patch: a failure steps edges down (as the module doc says), the cells across them that hold
/// a patch are made again, those that hold none get the lighter edge when first asked for.
/// Given the same sequence of calls the result is the same whatever the thread count; which
/// edges a failure steps down can depend on the order cells were asked for (a cell fails or not
/// given the edges stepped down so far), so a streamed city may differ from the offline build
/// of the same map at a few edges (measured by `report city-scale`).
pub struct CityGenerator {
    partition: Arc<Partition>,
    data: Arc<DataSet>,
    opts: CityOptions,
    template: PatchTemplate,
    /// The template without objects, for thin cells and cells too small for objects.
    bare: PatchTemplate,
    locals: Vec<(DVec2, ConvexPolygon)>,
    /// The street network of the partition: the flow every shared edge carries.
    network: StreetNetwork,
    rounds: Rounds,
    stats: CityStats,
    /// The most cells ever reported done.
    reported: usize,
    /// Where an offline build keeps what it has done, and what its interrupted round had
    /// made when it was resumed.
    journal: Option<CityJournal>,
    resumed_round: Option<(usize, BTreeMap<usize, Arc<Patch>>)>,
    /// The patches made so far by input ([`input_key`]), for [`CityOptions::reuse`].
    library: HashMap<Vec<u8>, Arc<Patch>>,
}

impl CityGenerator {
    /// A generator for `partition`'s cells; no patch is generated yet.
    ///
    /// # Errors
    /// No cell a walker fits in, a map whose buildings all lie outside its boundary, a cell
    /// that is not a usable convex polygon, or a template `data` does not hold.
    pub fn new(partition: Arc<Partition>, data: Arc<DataSet>, opts: CityOptions) -> Result<Self, WorldError> {
        refuse(&partition)?;
        let template = data.template(&opts.template).map_err(WorldError::Recipe)?.clone();
        let bare = PatchTemplate { statics: Vec::new(), endogenous: Vec::new(), ..template.clone() };
        let cells = &partition.cells;
        let locals = localize_cells(cells)?;
        let network = StreetNetwork::new(&partition);
        let emptied = thin_edges(cells);
        let (lowered, doors) = balance_flows(&partition, &network, &emptied, &data, &opts);
        let stats =
            CityStats { cells: cells.len(), thin_cells: cells.iter().filter(|c| c.thin).count(), ..Default::default() };
        let rounds = Rounds {
            emptied,
            lowered,
            doors,
            patches: vec![None; cells.len()],
            todo: BTreeSet::new(),
            bare_cells: BTreeSet::new(),
        };
        Ok(Self {
            partition,
            data,
            opts,
            template,
            bare,
            locals,
            network,
            rounds,
            stats,
            reported: 0,
            journal: None,
            resumed_round: None,
            library: HashMap::new(),
        })
    }

    /// Keeps what generating does in the journal at `path` (for inputs named by `identity`);
    /// when the journal holds an interrupted build of the same inputs, takes up its state.
    /// Returns the cells taken from it.
    ///
    /// # Errors
    /// The journal could not be opened or read, or holds a cell this partition does not have.
    pub fn keep_journal(&mut self, path: &std::path::Path, identity: &str) -> Result<usize, WorldError> {
        let (journal, resume) = CityJournal::open(path, identity).map_err(|e| WorldError::Recipe(e.to_string()))?;
        self.journal = Some(journal);
        let Some(r) = resume else { return Ok(0) };
        let n = self.partition.cells.len();
        if r.held.iter().chain(&r.this_round).any(|(i, _)| *i >= n) || r.start.todo.iter().any(|&i| i >= n) {
            return Err(WorldError::Recipe(format!("{}: holds cells this map does not have", path.display())));
        }
        let taken = r.held.len() + r.this_round.len();
        for (i, p) in r.held {
            self.rounds.patches[i] = Some(p);
        }
        self.rounds.emptied = r.start.emptied;
        self.rounds.lowered = r.start.lowered;
        self.rounds.doors = r.start.doors;
        self.rounds.bare_cells = r.start.bare;
        self.rounds.todo = r.start.todo;
        self.stats = r.start.stats;
        self.reported = self.rounds.patches.iter().filter(|p| p.is_some()).count();
        self.resumed_round = Some((r.start.round, r.this_round.into_iter().collect()));
        Ok(taken)
    }

    /// The partition whose cells this generates.
    #[must_use]
    pub fn partition(&self) -> &Partition {
        &self.partition
    }

    /// The street network its edge patterns follow.
    #[must_use]
    pub fn network(&self) -> &StreetNetwork {
        &self.network
    }

    /// What generating did so far (rounds, failures, edges emptied; the per-patch counts are
    /// filled in by the offline build only).
    #[must_use]
    pub fn stats(&self) -> &CityStats {
        &self.stats
    }

    /// Cells that hold a patch.
    #[must_use]
    pub fn generated(&self) -> usize {
        self.rounds.patches.iter().filter(|p| p.is_some()).count()
    }

    /// Cell `i`'s patch placed at its origin with its neighbours, once generated.
    #[must_use]
    pub fn placed(&self, i: usize) -> Option<Placed> {
        let patch = self.rounds.patches.get(i)?.clone()?;
        Some(placed_cell(&self.partition.cells, i, patch, &self.locals))
    }

    /// Generates `wanted` cells that hold no patch yet, and every cell a failure invalidates
    /// among those that hold one; returns the cells whose patch is new or made again, in
    /// order.
    ///
    /// # Errors
    /// A cell that cannot hold even an empty patch without objects, or a pattern or template
    /// the data set does not hold.
    pub fn generate(&mut self, wanted: impl IntoIterator<Item = usize>) -> Result<Vec<usize>, WorldError> {
        self.generate_with_progress(wanted, &|_, _| {})
    }

    /// [`CityGenerator::generate`], calling `progress(done, cells)` from the workers as cells
    /// get their patch (`done` never decreases).
    ///
    /// # Errors
    /// As [`CityGenerator::generate`].
    pub fn generate_with_progress(
        &mut self,
        wanted: impl IntoIterator<Item = usize>,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<Vec<usize>, WorldError> {
        let n = self.partition.cells.len();
        let wanted: BTreeSet<usize> = wanted.into_iter().filter(|&i| i < n).collect();
        self.rounds.todo.extend(wanted.iter().copied().filter(|&i| self.rounds.patches[i].is_none()));
        let mut changed = BTreeSet::new();
        // Cells that held a patch before this call: a failure next to one makes it again.
        let live: Vec<bool> = (0..n).map(|i| self.rounds.patches[i].is_some() || wanted.contains(&i)).collect();
        let reported = Mutex::new(self.reported);
        let report = |done: usize| {
            // Reports are made under the lock, so that a thread never delivers an older count
            // after a newer one.
            let mut last = reported.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            if done > *last {
                *last = done;
                progress(done, n);
            }
        };
        let cells = &self.partition.cells;
        while !self.rounds.todo.is_empty() {
            // A cell nobody asked for and that held no patch waits until it is asked for.
            self.rounds.todo.retain(|&i| live[i]);
            if self.rounds.todo.is_empty() {
                break;
            }
            // What the interrupted round of a resumed build had made already.
            let made_before = match self.resumed_round.take() {
                Some((round, made)) if round == self.stats.rounds + 1 => made,
                _ => BTreeMap::new(),
            };
            if let Some(j) = &mut self.journal {
                let start = RoundStart {
                    round: self.stats.rounds + 1,
                    emptied: self.rounds.emptied.clone(),
                    lowered: self.rounds.lowered.clone(),
                    doors: self.rounds.doors.clone(),
                    bare: self.rounds.bare_cells.clone(),
                    todo: self.rounds.todo.clone(),
                    stats: self.stats.clone(),
                };
                // Not the cells the resumed round had made: their rows stay (a second kill
                // keeps them).
                let taken_back: Vec<usize> = self
                    .rounds
                    .todo
                    .iter()
                    .copied()
                    .filter(|&i| self.rounds.patches[i].is_none() && !made_before.contains_key(&i))
                    .collect();
                j.round_start(&start, &taken_back).map_err(|e| WorldError::Recipe(e.to_string()))?;
            }
            self.stats.rounds += 1;
            let list: Vec<usize> = self.rounds.todo.iter().copied().collect();
            // Done: the cells holding a patch that this round does not make again (a cell made
            // earlier in the last round and then queued again by a neighbour still holds its
            // old patch).
            let held = (0..n).filter(|&i| self.rounds.patches[i].is_some() && !self.rounds.todo.contains(&i)).count();
            let done_this_round = AtomicUsize::new(held);
            // Failures are judged against the edges as this round generated them: an edge another
            // cell stepped down meanwhile already changed this cell's input.
            let round_edges = (self.rounds.emptied.clone(), self.rounds.lowered.clone());
            let inputs: Vec<(usize, PatchInput)> = list
                .iter()
                .map(|&i| {
                    let edges = (&self.rounds.emptied, &self.rounds.lowered);
                    let (net, doors) = (&self.network, &self.rounds.doors);
                    Ok((i, cell_input(&self.partition, (net, doors), &self.locals, i, edges, &self.data, &self.opts)?))
                })
                .collect::<Result<_, WorldError>>()?;
            let rounds = &self.rounds;
            let use_bare = |i: usize| cells[i].thin || rounds.bare_cells.contains(&i);
            // Each input's key; of the cells with the same key this round, the first is made
            // and the others take its patch (as do cells whose key was made before).
            let keys: Vec<Vec<u8>> = if self.opts.reuse {
                inputs.iter().map(|(i, input)| input_key(input, use_bare(*i))).collect()
            } else {
                vec![Vec::new(); inputs.len()]
            };
            let mut first_of: HashMap<&[u8], usize> = HashMap::new();
            let mut makes = vec![true; inputs.len()];
            if self.opts.reuse {
                for (k, key) in keys.iter().enumerate() {
                    if key.is_empty() {
                        continue; // no key: made
                    }
                    let seen = self.library.contains_key(key) || first_of.contains_key(key.as_slice());
                    makes[k] = !seen && !made_before.contains_key(&inputs[k].0);
                    first_of.entry(key.as_slice()).or_insert(k);
                }
            }
            let (template, bare, data, config) = (&self.template, &self.bare, &*self.data, &self.opts.config);
            let mut results: Vec<(usize, Made)> = Vec::with_capacity(inputs.len());
            // In chunks, so that a journal saves each chunk's patches; the results are what one
            // parallel pass over the whole list gives (each is a pure function of its input).
            let chunk = if self.journal.is_some() { JOURNAL_CHUNK } else { inputs.len().max(1) };
            for (c, part) in inputs.chunks(chunk).enumerate() {
                let offset = c * chunk;
                let mut made: Vec<(usize, Option<Made>)> = part
                    .par_iter()
                    .enumerate()
                    .map(|(k, (i, input))| {
                        if let Some(p) = made_before.get(i) {
                            report(done_this_round.fetch_add(1, Ordering::Relaxed) + 1);
                            return (*i, Some(Ok(Arc::clone(p))));
                        }
                        if !makes[offset + k] {
                            return (*i, None);
                        }
                        let t = if use_bare(*i) { bare } else { template };
                        let made = generate_key(&format!("city cell {i}"), input, t, data, config).map(|(p, _)| p);
                        if made.is_ok() {
                            report(done_this_round.fetch_add(1, Ordering::Relaxed) + 1);
                        }
                        (*i, Some(made.map(Arc::new)))
                    })
                    .collect();
                // The cells that take another's patch: from the library, or from the first cell
                // of their key (made this round, in this chunk or an earlier one).
                for k in 0..made.len() {
                    if made[k].1.is_some() {
                        continue;
                    }
                    let key = keys[offset + k].as_slice();
                    // What the first of this input gave: its patch, or its generation error (a
                    // patch is a pure function of its input, so the error is the same here).
                    let shared = self.library.get(key).cloned().map(Ok).or_else(|| {
                        let f = first_of.get(key).copied()?;
                        let first = if f >= offset { made[f - offset].1.as_ref() } else { Some(&results[f].1) };
                        match first {
                            Some(Ok(p)) => Some(Ok(Arc::clone(p))),
                            Some(Err(WorldError::Generate { source, .. })) => Some(Err(source.clone())),
                            _ => None,
                        }
                    });
                    let (i, input) = &part[k];
                    let result = match shared {
                        Some(Ok(p)) => {
                            self.stats.reused += 1;
                            report(done_this_round.fetch_add(1, Ordering::Relaxed) + 1);
                            Ok(p)
                        }
                        Some(Err(source)) => Err(WorldError::Generate { key: format!("city cell {i}"), source }),
                        // The first of this input failed otherwise: made here for its own error.
                        None => {
                            let t = if use_bare(*i) { bare } else { template };
                            let made = generate_key(&format!("city cell {i}"), input, t, data, config);
                            made.map(|(p, _)| Arc::new(p))
                        }
                    };
                    made[k].1 = Some(result);
                }
                let made: Vec<(usize, Made)> = made
                    .into_iter()
                    .map(|(i, r)| {
                        (i, r.unwrap_or_else(|| Err(WorldError::Recipe(format!("city cell {i}: no result")))))
                    })
                    .collect();
                if self.opts.reuse {
                    for (k, (_, r)) in made.iter().enumerate() {
                        if let Ok(p) = r
                            && !keys[offset + k].is_empty()
                        {
                            self.library.entry(keys[offset + k].clone()).or_insert_with(|| Arc::clone(p));
                        }
                    }
                }
                if let Some(j) = &mut self.journal {
                    // Taken-up patches too: the round's start took their rows back.
                    let new: Vec<(usize, &Patch)> =
                        made.iter().filter_map(|(i, r)| r.as_ref().ok().map(|p| (*i, p.as_ref()))).collect();
                    j.made(&new).map_err(|e| WorldError::Recipe(e.to_string()))?;
                }
                results.extend(made);
            }
            self.rounds.todo.clear();
            for (i, result) in results {
                match result {
                    Ok(p) => {
                        self.rounds.patches[i] = Some(p);
                        changed.insert(i);
                    }
                    Err(WorldError::Generate { source, .. }) => {
                        *self.stats.failures.entry(variant_name(&source)).or_insert(0) += 1;
                        let (partition, network, opts) = (&self.partition, &self.network, &self.opts);
                        let rungs = |id: EdgeId, doors: &BTreeSet<EdgeId>| {
                            let lane = opts.flows && network.flow(id.0, id.1) == Some(EdgeFlow::Lane);
                            (pattern_ladder(partition, network, doors, id, opts).len(), lane)
                        };
                        self.rounds.retry(i, &cells[i], &source, &round_edges, &rungs, &mut self.stats)?;
                    }
                    Err(e) => return Err(e),
                }
            }
        }
        self.reported = *reported.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        // A cell made and then taken back (a neighbour stepped its edge down) and not made again
        // has no patch: it is not among the changed.
        Ok(changed.into_iter().filter(|&i| self.rounds.patches[i].is_some()).collect())
    }
}

/// Refuses, before any patch, a city without free space, or one whose buildings all fell
/// outside its boundary (the free space is a valid plaza, but the map was surely not meant
/// so).
fn refuse(partition: &Partition) -> Result<(), WorldError> {
    let refused = if partition.cells.iter().all(|c| c.thin) {
        Some(CityError::NoFreeSpace { free_area: partition.free_area })
    } else if partition.stats.buildings == 0 && partition.stats.buildings_outside > 0 {
        Some(CityError::NoBuildingInside { buildings: partition.stats.buildings_outside })
    } else {
        None
    };
    if let Some(e) = refused {
        return Err(e.into());
    }
    Ok(())
}

/// Every cell's local origin and polygon ([`localize`]).
fn localize_cells(cells: &[Cell]) -> Result<Vec<(DVec2, ConvexPolygon)>, WorldError> {
    let mut locals = Vec::with_capacity(cells.len());
    for (i, c) in cells.iter().enumerate() {
        let (origin, local) = localize(&c.vertices);
        let polygon =
            ConvexPolygon::new(local).map_err(|e| WorldError::Recipe(format!("city cell {i} is not usable: {e}")))?;
        locals.push((origin, polygon));
    }
    Ok(locals)
}

/// The edges emptied from the start: every edge of a thin cell (thin cells carry nobody).
fn thin_edges(cells: &[Cell]) -> BTreeSet<EdgeId> {
    let mut emptied: BTreeSet<EdgeId> = BTreeSet::new();
    // Thin cells carry nobody.
    for (i, c) in cells.iter().enumerate().filter(|(_, c)| c.thin) {
        for (e, across) in c.edges.iter().enumerate() {
            emptied.insert(edge_id(i, e, across));
        }
    }
    emptied
}

/// What the generation rounds carry from one to the next.
struct Rounds {
    /// Edges given the empty pattern.
    emptied: BTreeSet<EdgeId>,
    /// Edges stepped down their [`pattern_ladder`]: how many rungs (absent: none).
    lowered: BTreeMap<EdgeId, u8>,
    /// Façades given a door so that a dead end has a way out: by [`balance_flows`], and by a
    /// failing cell with nothing else left to give way ([`Rounds::add_door`]).
    doors: BTreeSet<EdgeId>,
    /// Per cell, its patch once generated (taken back when a neighbour's edge steps down).
    patches: Vec<Option<Arc<Patch>>>,
    /// Cells to generate in the next round.
    todo: BTreeSet<usize>,
    /// Cells to generate without objects.
    bare_cells: BTreeSet<usize>,
}

/// An edge's ladder given the doors: how many patterns long, and whether it is a corridor's
/// through-route.
type Ladder<'a> = dyn Fn(EdgeId, &BTreeSet<EdgeId>) -> (usize, bool) + 'a;

/// The edges' state a round generated with: the emptied edges and the lowered ones.
type RoundEdges = (BTreeSet<EdgeId>, BTreeMap<EdgeId, u8>);

impl Rounds {
    /// Gives cell `i` a door ([`door_for`]): a dead end's walkers then come out of a building.
    /// False when no façade can take one.
    fn add_door(&mut self, i: usize, c: &Cell, ladder: &Ladder<'_>) -> bool {
        let door = door_for(i, c, |id| ladder(id, &self.doors).0 == 0 && !self.emptied.contains(&id));
        door.is_some_and(|id| self.doors.insert(id))
    }

    /// Edge `id`'s state: emptied, and rungs lowered.
    fn state(&self, id: &EdgeId) -> (bool, u8) {
        (self.emptied.contains(id), self.lowered.get(id).copied().unwrap_or(0))
    }

    /// Steps edge `id` (of cell `i`, across `across`) one rung down its ladder of `rungs`
    /// patterns, or empties it past the last; takes back the patch across it. False when it
    /// was empty already (emptied, or a façade without a door: no rungs).
    fn step_down(&mut self, id: EdgeId, across: &CellEdge, rungs: usize, stats: &mut CityStats) -> bool {
        if rungs == 0 || self.emptied.contains(&id) {
            return false;
        }
        let level = self.lowered.entry(id).or_insert(0);
        if usize::from(*level) + 1 < rungs {
            *level += 1;
            stats.edges_lowered += 1;
        } else {
            self.lowered.remove(&id);
            self.emptied.insert(id);
            stats.edges_emptied += 1;
        }
        if let CellEdge::Shared { cell, .. } = *across {
            self.patches[cell] = None;
            self.todo.insert(cell);
        }
        true
    }

    /// After cell `i` failed with `source`: steps the edges the failure names down their
    /// ladders (`ladder(id)`: how many patterns long, and whether it is a corridor's
    /// through-route) — or, when they are empty already, the rest; or, with nothing left to
    /// empty, drops the cell's objects — queueing the cell and the neighbours whose edges
    /// changed. A through-route edge on its last rung is emptied only when the cell has no
    /// other edge left to step down (the doors given as a way out aside), its objects are gone
    /// and no façade can take a door. A cell that fails even empty and bare is an error.
    fn retry(
        &mut self,
        i: usize,
        c: &Cell,
        source: &GenerateError,
        round: &RoundEdges,
        ladder: &Ladder<'_>,
        stats: &mut CityStats,
    ) -> Result<(), WorldError> {
        // The faces the failure names, where it names some (a crossing too close
        // to an acute corner, two crossings meeting, a face with no way out, the face most
        // crossed by walkers still in conflict); every face otherwise.
        let named: Vec<usize> = match source {
            GenerateError::CrossingLeavesPatch { face, .. } | GenerateError::NoWayOut { face, .. } => {
                vec![*face]
            }
            GenerateError::CrossingsCollide { a, b, .. } => vec![a.0, b.0],
            GenerateError::InfeasibleTrajectory { face_in, face_out, .. } => vec![*face_in, *face_out],
            // The face most crossed by the walkers still in conflict, of those not empty yet
            // (emptying every face cut four or five routes for one conflict).
            GenerateError::Unresolved { faces, .. }
                if let Some(&f) = faces
                    .iter()
                    .find(|&&f| f < c.edges.len() && !self.emptied.contains(&edge_id(i, f, &c.edges[f]))) =>
            {
                vec![f]
            }
            _ => (0..c.edges.len()).collect(),
        };
        let named: Vec<(usize, EdgeId)> =
            named.into_iter().filter(|&e| e < c.edges.len()).map(|e| (e, edge_id(i, e, &c.edges[e]))).collect();
        let then = |id: &EdgeId| (round.0.contains(id), round.1.get(id).copied().unwrap_or(0));
        if named.iter().any(|(_, id)| self.state(id) != then(id)) {
            // A neighbour changed a named edge this round: try again with that.
            self.todo.insert(i);
            return Ok(());
        }
        let carried: Vec<(usize, EdgeId)> =
            named.into_iter().filter(|(_, id)| !self.emptied.contains(id) && ladder(*id, &self.doors).0 > 0).collect();
        // A through-route on its last rung keeps it while another edge can give way.
        let last_lane = |rounds: &Self, id: &EdgeId| {
            let (rungs, lane) = ladder(*id, &rounds.doors);
            lane && usize::from(rounds.state(id).1) + 1 >= rungs
        };
        let others: Vec<(usize, EdgeId)> = (0..c.edges.len())
            .map(|e| (e, edge_id(i, e, &c.edges[e])))
            .filter(|(_, id)| {
                // Not a door given as a dead end's way out: it would only be given again.
                !self.doors.contains(id)
                    && !self.emptied.contains(id)
                    && ladder(*id, &self.doors).0 > 0
                    && !last_lane(self, id)
            })
            .collect();
        if carried.is_empty() {
            let mut changed = false;
            // The named faces are empty already: step the rest down (through-routes on their
            // last rung only when nothing else is left).
            for &(e, id) in &others {
                changed |= self.step_down(id, &c.edges[e], ladder(id, &self.doors).0, stats);
            }
            // Then the objects; then a door (a dead end's way out); then the through-routes.
            if !changed && !self.bare_cells.insert(i) && !self.add_door(i, c, ladder) {
                for (e, a) in c.edges.iter().enumerate() {
                    let id = edge_id(i, e, a);
                    changed |= self.step_down(id, a, ladder(id, &self.doors).0, stats);
                }
                if !changed {
                    // Nothing left to empty, and the objects are gone already.
                    return Err(WorldError::Recipe(format!("city cell {i} cannot hold even an empty patch: {source}")));
                }
            }
            self.todo.insert(i);
            return Ok(());
        }
        let (lanes, rest): (Vec<_>, Vec<_>) = carried.into_iter().partition(|(_, id)| last_lane(self, id));
        for &(e, id) in &rest {
            self.step_down(id, &c.edges[e], ladder(id, &self.doors).0, stats);
        }
        // Through-routes on their last rung: the cell's other edges give way first, then its
        // objects; only then are they emptied.
        if !lanes.is_empty() && rest.is_empty() {
            if !others.is_empty() {
                for &(f, other) in &others {
                    self.step_down(other, &c.edges[f], ladder(other, &self.doors).0, stats);
                }
            } else if !self.bare_cells.insert(i) && !self.add_door(i, c, ladder) {
                for (e, id) in lanes {
                    self.step_down(id, &c.edges[e], ladder(id, &self.doors).0, stats);
                }
            }
        }
        self.todo.insert(i);
        Ok(())
    }
}

/// Every cell's patch placed at its origin with its neighbours, the city's counts added up.
fn place_cells(
    cells: &[Cell],
    patches: &mut [Option<Arc<Patch>>],
    locals: &[(DVec2, ConvexPolygon)],
    stats: &mut CityStats,
) -> Result<Vec<Placed>, WorldError> {
    let mut placed = Vec::with_capacity(cells.len());
    for (i, c) in cells.iter().enumerate() {
        // Every cell left the loop with a patch.
        let patch = patches[i].take().ok_or_else(|| WorldError::Recipe(format!("city cell {i} has no patch")))?;
        let p = placed_cell(cells, i, patch, locals);
        let patch = &p.patch;
        stats.trajectories += patch.trajectories.len();
        stats.walkers += patch.mean_walkers_present();
        for (e, a) in c.edges.iter().enumerate() {
            let has_walkers = !patch.faces[e].pattern.points.is_empty();
            match a {
                CellEdge::Shared { cell, .. } if *cell > i => {
                    stats.shared_edges += 1;
                    stats.shared_edges_with_walkers += usize::from(has_walkers);
                }
                CellEdge::Facade { .. } => stats.doors += usize::from(has_walkers),
                _ => {}
            }
        }
        placed.push(p);
    }
    Ok(placed)
}

/// Cell `i`'s `patch` at its origin, with the neighbours across its shared edges.
fn placed_cell(cells: &[Cell], i: usize, patch: Arc<Patch>, locals: &[(DVec2, ConvexPolygon)]) -> Placed {
    let neighbours = cells[i]
        .edges
        .iter()
        .map(|a| match *a {
            CellEdge::Shared { cell, edge } => Some((cell as u64, edge as u16)),
            _ => None,
        })
        .collect();
    Placed { id: i as u64, patch, origin: locals[i].0, neighbours }
}

/// The patch input of cell `i`: its polygon (local), one pattern per edge, a seed. An edge
/// takes the first pattern of its [`pattern_ladder`], from the rungs it was lowered by
/// (`edges.1`), that fits it; none, or an emptied edge (`edges.0`), is empty.
fn cell_input(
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
/// [`EdgeFlow`]) and falls back along that order, so a street's through-route loses its
/// lanes before its walkers; the boundary carries its pattern, then the side pattern; a
/// façade its door (a seeded share of them) or nothing.
fn pattern_ladder<'a>(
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
fn door_for(i: usize, c: &Cell, free: impl Fn(EdgeId) -> bool) -> Option<EdgeId> {
    let n = c.vertices.len();
    (0..n)
        .filter(|&e| matches!(c.edges[e], CellEdge::Facade { .. }) && free((i, e)))
        .map(|e| (c.vertices[e].distance(c.vertices[(e + 1) % n]), e))
        .filter(|&(length, _)| length >= 2.0)
        .max_by(|a, b| a.0.total_cmp(&b.0).then(b.1.cmp(&a.1)))
        .map(|(_, e)| (i, e))
}

/// Walkers each way per period a pattern spec asks for (the most of its two sides).
fn per_side(data: &DataSet, name: &str) -> u32 {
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
fn balance_flows(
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

/// The city's shared edges by flow ([`StreetNetwork::counts`]), and its through-route edges
/// that carry nobody, counted on the placed patches' faces.
fn count_flows(generator: &CityGenerator, placed: &[Placed], stats: &mut CityStats) {
    let (partition, network) = (&*generator.partition, &generator.network);
    if !generator.opts.flows {
        // Every shared edge starts on the crossing pattern: none is a through-route.
        let [lane, crossing, side] = network.counts(partition);
        stats.flow_edges = [0, lane + crossing + side, 0];
        return;
    }
    stats.flow_edges = network.counts(partition);
    stats.lane_edges = stats.flow_edges[EdgeFlow::Lane as usize];
    for (i, c) in partition.cells.iter().enumerate() {
        for (e, a) in c.edges.iter().enumerate() {
            if let CellEdge::Shared { cell, .. } = *a
                && cell > i
                && network.flow(i, e) == Some(EdgeFlow::Lane)
            {
                stats.lane_edges_empty += usize::from(placed[i].patch.faces[e].pattern.points.is_empty());
            }
        }
    }
}

/// What names a cell's patch: its input (shape, patterns, portals; not its seed, which is
/// drawn from this) and whether it is made without objects, as bytes.
fn input_key(input: &PatchInput, bare: bool) -> Vec<u8> {
    // Encoding plain data into a Vec cannot fail; an empty key would only turn reuse off.
    postcard::to_stdvec(&(&input.polygon, &input.faces, &input.portals, bare)).unwrap_or_default()
}

/// A 64-bit seed from key bytes (SplitMix64 over 8-byte words).
fn key_seed(key: &[u8]) -> u64 {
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
fn vertex_insets(partition: &Partition, id: EdgeId, name: &str, data: &DataSet, opts: &CityOptions) -> [f32; 2] {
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
fn edge_pattern(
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
