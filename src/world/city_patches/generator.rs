//! [`CityGenerator`]: a city's cells made into patches on demand, in rounds (a failure steps
//! edges down and queues the cells across them, [`Rounds`](super::rounds::Rounds)).

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use glam::DVec2;
use rayon::prelude::*;

use super::edges::{balance_flows, cell_input, edge_id, input_key, pattern_ladder};
use super::options::{CityOptions, CityStats};
use super::rounds::{RoundEdges, Rounds};
use crate::geom::{ConvexPolygon, localize};
use crate::library::variant_name;
use crate::patch::{Patch, PatchInput};
use crate::template::{DataSet, PatchTemplate};
use crate::world::city::{Cell, CellEdge, CityError, EdgeFlow, Partition, StreetNetwork};
use crate::world::city_journal::{CityJournal, EdgeId, RoundStart};
use crate::world::error::WorldError;
use crate::world::library::generate_key;
use crate::world::population::Placed;

/// A cell's generation: its patch, or why it failed.
pub(super) type Made = Result<Arc<Patch>, WorldError>;

/// Cells generated between two saves of a build's journal.
pub(super) const JOURNAL_CHUNK: usize = 256;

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
    pub(super) partition: Arc<Partition>,
    pub(super) data: Arc<DataSet>,
    pub(super) opts: CityOptions,
    pub(super) template: PatchTemplate,
    /// The template without objects, for thin cells and cells too small for objects.
    pub(super) bare: PatchTemplate,
    pub(super) locals: Vec<(DVec2, ConvexPolygon)>,
    /// The street network of the partition: the flow every shared edge carries.
    pub(super) network: StreetNetwork,
    pub(super) rounds: Rounds,
    pub(super) stats: CityStats,
    /// The most cells ever reported done.
    pub(super) reported: usize,
    /// Where an offline build keeps what it has done, and what its interrupted round had
    /// made when it was resumed.
    pub(super) journal: Option<CityJournal>,
    pub(super) resumed_round: Option<(usize, BTreeMap<usize, Arc<Patch>>)>,
    /// The patches made so far by input ([`input_key`]), for [`CityOptions::reuse`].
    pub(super) library: HashMap<Vec<u8>, Arc<Patch>>,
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
            self.start_round(&made_before)?;
            let list: Vec<usize> = self.rounds.todo.iter().copied().collect();
            // Done: the cells holding a patch that this round does not make again (a cell made
            // earlier in the last round and then queued again by a neighbour still holds its
            // old patch).
            let held = (0..n).filter(|&i| self.rounds.patches[i].is_some() && !self.rounds.todo.contains(&i)).count();
            let done_this_round = AtomicUsize::new(held);
            let tick = || report(done_this_round.fetch_add(1, Ordering::Relaxed) + 1);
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
            let results = self.make_round(&inputs, &made_before, &tick)?;
            self.rounds.todo.clear();
            self.settle_round(results, &round_edges, &mut changed)?;
        }
        self.reported = *reported.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        // A cell made and then taken back (a neighbour stepped its edge down) and not made again
        // has no patch: it is not among the changed.
        Ok(changed.into_iter().filter(|&i| self.rounds.patches[i].is_some()).collect())
    }

    /// Counts a new round and, for a journaled build, saves its start: the edges' state and
    /// the cells to make, taking back the rows of those it makes again (not those the resumed
    /// round `made_before` had made: a second kill keeps them).
    fn start_round(&mut self, made_before: &BTreeMap<usize, Arc<Patch>>) -> Result<(), WorldError> {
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
        Ok(())
    }

    /// Makes the patches of a round's `inputs` on the worker threads (`tick` once per cell
    /// that gets its patch), in chunks that a journal saves; the cells the resumed round
    /// `made_before` had made keep those. With [`CityOptions::reuse`], of the cells with the
    /// same input key the first is made and the others take its patch (as do cells whose key
    /// was made before). Returns each cell's patch or generation error, in input order.
    fn make_round(
        &mut self,
        inputs: &[(usize, PatchInput)],
        made_before: &BTreeMap<usize, Arc<Patch>>,
        tick: &(dyn Fn() + Sync),
    ) -> Result<Vec<(usize, Made)>, WorldError> {
        let (cells, bare_cells) = (&self.partition.cells, &self.rounds.bare_cells);
        let use_bare = |i: usize| cells[i].thin || bare_cells.contains(&i);
        let (template, bare, data, config) = (&self.template, &self.bare, &*self.data, &self.opts.config);
        // Cell `i`'s patch from `input` (without objects for a bare cell).
        let make_cell = |i: usize, input: &PatchInput| -> Made {
            let t = if use_bare(i) { bare } else { template };
            generate_key(&format!("city cell {i}"), input, t, data, config).map(|(p, _)| Arc::new(p))
        };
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
                        tick();
                        return (*i, Some(Ok(Arc::clone(p))));
                    }
                    if !makes[offset + k] {
                        return (*i, None);
                    }
                    let made = make_cell(*i, input);
                    if made.is_ok() {
                        tick();
                    }
                    (*i, Some(made))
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
                        tick();
                        Ok(p)
                    }
                    Some(Err(source)) => Err(WorldError::Generate { key: format!("city cell {i}"), source }),
                    // The first of this input failed otherwise: made here for its own error.
                    None => make_cell(*i, input),
                };
                made[k].1 = Some(result);
            }
            let made: Vec<(usize, Made)> = made
                .into_iter()
                .map(|(i, r)| (i, r.unwrap_or_else(|| Err(WorldError::Recipe(format!("city cell {i}: no result"))))))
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
        Ok(results)
    }

    /// Keeps a round's patches (`changed` gains their cells) and, for each cell that failed,
    /// steps down what its failure names ([`Rounds::retry`], judged against `round_edges`, the
    /// edges as the round generated them).
    fn settle_round(
        &mut self,
        results: Vec<(usize, Made)>,
        round_edges: &RoundEdges,
        changed: &mut BTreeSet<usize>,
    ) -> Result<(), WorldError> {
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
                    let cell = &partition.cells[i];
                    self.rounds.retry(i, cell, &source, round_edges, &rungs, &mut self.stats)?;
                }
                Err(e) => return Err(e),
            }
        }
        Ok(())
    }
}

/// Refuses, before any patch, a city without free space, or one whose buildings all fell
/// outside its boundary (the free space is a valid plaza, but the map was surely not meant
/// so).
pub(super) fn refuse(partition: &Partition) -> Result<(), WorldError> {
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
pub(super) fn localize_cells(cells: &[Cell]) -> Result<Vec<(DVec2, ConvexPolygon)>, WorldError> {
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
pub(super) fn thin_edges(cells: &[Cell]) -> BTreeSet<EdgeId> {
    let mut emptied: BTreeSet<EdgeId> = BTreeSet::new();
    // Thin cells carry nobody.
    for (i, c) in cells.iter().enumerate().filter(|(_, c)| c.thin) {
        for (e, across) in c.edges.iter().enumerate() {
            emptied.insert(edge_id(i, e, across));
        }
    }
    emptied
}

/// Every cell's patch placed at its origin with its neighbours, the city's counts added up.
pub(super) fn place_cells(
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
pub(super) fn placed_cell(cells: &[Cell], i: usize, patch: Arc<Patch>, locals: &[(DVec2, ConvexPolygon)]) -> Placed {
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

/// The city's shared edges by flow ([`StreetNetwork::counts`]), and its through-route edges
/// that carry nobody, counted on the placed patches' faces.
pub(super) fn count_flows(generator: &CityGenerator, placed: &[Placed], stats: &mut CityStats) {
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
