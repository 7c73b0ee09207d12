//! The endless street grown bottom-up around a moving camera (book 7.7.4).
//!
//! Three bands of columns around the camera's x ([`StreetWorld::update`]):
//! * **view** — `[x − view_behind, x + view_ahead]` (mirrored when the camera moves toward −x):
//!   every patch there is in the population (its walkers are shown). A patch enters the view
//!   only once its crowd is ready; if it is not (generation lagging), the step waits for it
//!   and counts a *not-ready step* (with `wait_for_view = false`, as in the window, the cell is
//!   left out for a few frames instead and the step counts as *late*).
//! * **prefetch** — the view plus `lead_time` × max(|v|, 1.5 m/s) (and one cell) in the
//!   direction of travel: requested from the library, misses generated on a rayon pool, one
//!   job per key (later cells of the same key wait on it).
//! * **keep** — the prefetch band grown by `keep_margin` on both sides: a patch leaves the
//!   population when it leaves the view, and memory when it leaves this band (hysteresis).
//!
//! When the bands have not changed and no patch arrived, `update` skips requesting, loading and
//! evicting and only advances the walkers.
//!
//! The population changes only with the view band, a function of the camera's path, so the
//! walkers (ids included) do not depend on threads or timing; the patches depend on the
//! seed only.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::sync::Arc;
use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::{Duration, Instant};

use super::error::WorldError;
use super::layout::{CellId, CellPlan, StreetLayout};
use super::library::{PatchLibrary, generate_key};
use super::population::{Placed, Played, Population, WalkerView};
use crate::patch::Patch;

/// How the street streams.
#[derive(Clone, Debug)]
pub struct StreetConfig {
    /// Metres of street shown ahead of the camera (the book's view distance).
    pub view_ahead: f64,
    /// Metres shown behind it.
    pub view_behind: f64,
    /// Seconds of camera travel the prefetch band reaches beyond the view.
    pub lead_time: f64,
    /// Metres beyond the prefetch band a patch is kept before it is dropped from memory
    /// (hysteresis).
    pub keep_margin: f64,
    /// Worker threads generating misses (0: one per core).
    pub threads: usize,
    /// A patch entering the view that is not generated yet: `true` waits for it (the
    /// population is then a function of the camera's path alone: headless runs and tests);
    /// `false` never blocks — the cell joins the view in the first step its patch is ready,
    /// so a window's frame never stalls on generation (counted in `late_steps`).
    pub wait_for_view: bool,
}

impl Default for StreetConfig {
    fn default() -> Self {
        Self {
            view_ahead: 320.0,
            view_behind: 40.0,
            lead_time: 4.0,
            keep_margin: 16.0,
            threads: 0,
            wait_for_view: true,
        }
    }
}

/// Largest absolute time a world accepts: beyond 2⁵⁰ s a step of 1/60 s is lost in f64.
pub const MAX_TIME: f64 = 1_125_899_906_842_624.0;

/// Camera position, speed and time must be finite (and the time within [`MAX_TIME`]).
fn check_clock(x: f64, speed: f64, time: f64) -> Result<(), WorldError> {
    if x.is_finite() && speed.is_finite() && time.is_finite() && time.abs() <= MAX_TIME && x.abs() <= 1e15 {
        Ok(())
    } else {
        Err(WorldError::Recipe(format!(
            "camera at x = {x} m, {speed} m/s, t = {time} s: must be finite and |t| ≤ 2⁵⁰ s"
        )))
    }
}

/// Counters of a street's streaming.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct StreetStats {
    /// Patches that entered the view (the population).
    pub loaded: u64,
    /// Patches generated (library misses, each key once).
    pub generated: u64,
    /// Patches that left the view (and the population).
    pub evicted: u64,
    /// Requests answered by the library (or by a generation already under way for that key).
    pub hits: u64,
    /// Requests that started a generation job (no patch and no job for the key yet).
    pub misses: u64,
    /// Steps in which a patch entering the view was not ready and the step waited.
    pub not_ready_steps: u64,
    /// Steps (with `wait_for_view: false`) in which a cell of the view was left out because
    /// its patch was still being generated.
    pub late_steps: u64,
    /// Generation times of the misses, ms.
    #[serde(skip)]
    pub generation_ms: Vec<f64>,
    /// Time spent before the first step bringing the first view in, ms.
    pub warm_up_ms: f64,
}

struct Loaded {
    plan: CellPlan,
    patch: Arc<Patch>,
}

type JobResult = (String, Result<(Patch, Duration), WorldError>);

/// The streamed endless street.
pub struct StreetWorld {
    layout: Arc<StreetLayout>,
    library: Arc<PatchLibrary>,
    config: StreetConfig,
    pool: rayon::ThreadPool,
    sender: Sender<JobResult>,
    receiver: Receiver<JobResult>,
    /// Keys being generated, and the cells waiting for each.
    pending: HashMap<String, Vec<CellPlan>>,
    pending_cells: HashSet<CellId>,
    /// Cells whose patch is at hand (in the prefetch band or the view).
    ready: BTreeMap<CellId, Loaded>,
    population: Population,
    stats: StreetStats,
    started: bool,
    /// The bands (request, view, keep columns) of the last update, when it left every view
    /// cell loaded: an update with the same bands and no new patch has nothing to request,
    /// load or evict, and only advances the walkers (a frame's cost then follows the walkers
    /// that change patch, not the cells in view).
    steady: Option<Bands>,
}

type Bands = [std::ops::RangeInclusive<i64>; 3];

impl StreetWorld {
    /// A street of `layout` starting at absolute time `time`, sharing `library`.
    pub fn new(
        layout: Arc<StreetLayout>,
        library: Arc<PatchLibrary>,
        config: StreetConfig,
        time: f64,
    ) -> Result<Self, WorldError> {
        check_clock(0.0, 0.0, time)?;
        let bands = [config.view_ahead, config.view_behind, config.lead_time, config.keep_margin];
        if bands.iter().any(|b| !(b.is_finite() && *b >= 0.0 && *b <= 1e6)) {
            return Err(WorldError::Recipe(format!("street bands must lie in [0, 10⁶]: {config:?}")));
        }
        library.claim(layout.fingerprint())?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(config.threads)
            .thread_name(|i| format!("patch-gen-{i}"))
            .build()
            .map_err(|e| WorldError::Threads(e.to_string()))?;
        let (sender, receiver) = channel();
        let population = Population::new(layout.recipe.period, time);
        Ok(Self {
            layout,
            library,
            config,
            pool,
            sender,
            receiver,
            pending: HashMap::new(),
            pending_cells: HashSet::new(),
            ready: BTreeMap::new(),
            population,
            stats: StreetStats::default(),
            started: false,
            steady: None,
        })
    }

    /// The layout the street streams.
    #[must_use]
    pub fn layout(&self) -> &StreetLayout {
        &self.layout
    }

    /// The walkers of the view band's patches.
    #[must_use]
    pub fn population(&self) -> &Population {
        &self.population
    }

    /// Every walker's motion now ([`Population::play`]).
    pub fn play(&mut self) -> Played<'_> {
        self.population.play()
    }

    /// Every walker's motion now, on all cores ([`Population::play_parallel`]).
    pub fn play_parallel(&mut self) -> Played<'_> {
        self.population.play_parallel()
    }

    /// Every walker's state now ([`Population::evaluate`]).
    pub fn evaluate(&mut self, out: &mut Vec<WalkerView>) {
        self.population.evaluate(out);
    }

    /// The walkers a view needs ([`Population::evaluate_needed`]); returns how many exist.
    pub fn evaluate_needed(
        &mut self,
        needed: impl FnMut(&Placed) -> bool,
        shown: impl Fn(u64) -> bool,
        out: &mut Vec<WalkerView>,
    ) -> usize {
        self.population.evaluate_needed(needed, shown, out)
    }

    /// Every walker's state now, on all cores ([`Population::evaluate_parallel`]).
    pub fn evaluate_parallel(&mut self, out: &mut Vec<WalkerView>) {
        self.population.evaluate_parallel(out);
    }

    /// The streaming counters so far.
    #[must_use]
    pub fn stats(&self) -> &StreetStats {
        &self.stats
    }

    /// The patch library the street reads and fills (shared, maybe backed by a cache).
    #[must_use]
    pub fn library(&self) -> &PatchLibrary {
        &self.library
    }

    /// Cells with a patch at hand, in order.
    pub fn ready_cells(&self) -> impl Iterator<Item = (CellId, &CellPlan, &Arc<Patch>)> {
        self.ready.iter().map(|(c, l)| (*c, &l.plan, &l.patch))
    }

    /// Changes the view distance ahead (the next update loads or evicts accordingly).
    pub fn set_view_ahead(&mut self, metres: f64) -> Result<(), WorldError> {
        if !(metres.is_finite() && (0.0..=1e6).contains(&metres)) {
            return Err(WorldError::Recipe(format!("view distance {metres} m must lie in [0, 10⁶]")));
        }
        self.config.view_ahead = metres;
        self.steady = None;
        Ok(())
    }

    /// Generation jobs under way.
    #[must_use]
    pub fn pending(&self) -> usize {
        self.pending.len()
    }

    fn columns(&self, lo: f64, hi: f64) -> std::ops::RangeInclusive<i64> {
        self.layout.column_at(lo)..=self.layout.column_at(hi)
    }

    /// The view band's columns for a camera at `x` looking along the sign of `speed` (+x
    /// when standing).
    #[must_use]
    pub fn view_columns(&self, x: f64, speed: f64) -> std::ops::RangeInclusive<i64> {
        if speed < 0.0 {
            self.columns(x - self.config.view_ahead, x + self.config.view_behind)
        } else {
            self.columns(x - self.config.view_behind, x + self.config.view_ahead)
        }
    }

    /// Moves the camera to `x` (moving at `speed` m/s, signed) and the world to absolute
    /// time `time`: requests, loads, evicts, then advances the walkers.
    pub fn update(&mut self, x: f64, speed: f64, time: f64) -> Result<(), WorldError> {
        check_clock(x, speed, time)?;
        let first = !self.started;
        let warm = Instant::now();
        let collected = self.collect(false)?;
        let lead = speed.abs().max(1.5) * self.config.lead_time + self.layout.cell_size();
        let (behind, ahead) = if speed < 0.0 {
            (self.config.view_ahead + lead, self.config.view_behind)
        } else {
            (self.config.view_behind, self.config.view_ahead + lead)
        };
        let (keep_lo, keep_hi) = (x - behind - self.config.keep_margin, x + ahead + self.config.keep_margin);
        let bands: Bands =
            [self.columns(x - behind, x + ahead), self.view_columns(x, speed), self.columns(keep_lo, keep_hi)];
        if collected == 0 && self.steady.as_ref() == Some(&bands) {
            self.population.advance(time);
            return Ok(());
        }
        let rows = self.layout.rows();
        for col in bands[0].clone() {
            for row in 0..rows {
                self.request(CellId { col, row })?;
            }
        }
        // The view: load what is ready; wait for what is not.
        let view = bands[1].clone();
        let mut waited = false;
        let mut late = false;
        for col in view.clone() {
            for row in 0..rows {
                let cell = CellId { col, row };
                if self.population.contains(cell.key()) {
                    continue;
                }
                if !self.config.wait_for_view && !first && !self.ready.contains_key(&cell) {
                    late = true;
                    continue;
                }
                while !self.ready.contains_key(&cell) {
                    waited = true;
                    self.collect(true)?;
                }
                let l = &self.ready[&cell];
                let placed = Placed {
                    id: cell.key(),
                    patch: Arc::clone(&l.patch),
                    origin: l.plan.origin,
                    neighbours: l.plan.neighbours.iter().map(|n| n.map(|(c, f)| (c.key(), f))).collect(),
                };
                self.population.load(placed);
                self.stats.loaded += 1;
            }
        }
        if waited && !first {
            self.stats.not_ready_steps += 1;
        }
        if late {
            self.stats.late_steps += 1;
        }
        // Evict what fell out of the view (from the population) and far behind (from memory).
        let keep = bands[2].clone();
        let gone: Vec<CellId> = self.ready.keys().copied().filter(|c| !view.contains(&c.col)).collect();
        for cell in gone {
            if self.population.contains(cell.key()) {
                self.population.evict(cell.key());
                self.stats.evicted += 1;
            }
            if !keep.contains(&cell.col) {
                self.ready.remove(&cell);
            }
        }
        if first {
            self.stats.warm_up_ms = warm.elapsed().as_secs_f64() * 1e3;
            self.started = true;
        }
        self.steady = (!late).then_some(bands);
        self.population.advance(time);
        Ok(())
    }

    fn request(&mut self, cell: CellId) -> Result<(), WorldError> {
        if self.ready.contains_key(&cell) || self.pending_cells.contains(&cell) {
            return Ok(());
        }
        let plan = self.layout.plan(cell)?;
        if let Some(patch) = self.library.get(&plan.key)? {
            self.stats.hits += 1;
            self.ready.insert(cell, Loaded { plan, patch });
            return Ok(());
        }
        if let Some(waiting) = self.pending.get_mut(&plan.key) {
            self.stats.hits += 1;
            self.pending_cells.insert(cell);
            waiting.push(plan);
            return Ok(());
        }
        self.stats.misses += 1;
        let key = plan.key.clone();
        let (input, template) = (plan.input.clone(), Arc::clone(&plan.template));
        let layout = Arc::clone(&self.layout);
        let sender = self.sender.clone();
        let job_key = key.clone();
        self.pool.spawn(move || {
            // A panic in generation is a bug, but it must reach the world as an error, not
            // abort the process from a pool thread.
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                generate_key(&job_key, &input, &template, &layout.data, &layout.config)
            }))
            .unwrap_or_else(|_| Err(WorldError::Threads(format!("generating `{job_key}` panicked"))));
            // The receiver lives as long as the world; a world dropped mid-job drops the result.
            let _ = sender.send((job_key, result));
        });
        self.pending.insert(key, vec![plan]);
        self.pending_cells.insert(cell);
        Ok(())
    }

    /// Takes finished generations (blocking for one when `wait`); returns how many it took.
    fn collect(&mut self, wait: bool) -> Result<usize, WorldError> {
        let mut results = Vec::new();
        if wait {
            results
                .push(self.receiver.recv().map_err(|_| WorldError::Threads("the generation workers stopped".into()))?);
        }
        results.extend(self.receiver.try_iter());
        let taken = results.len();
        // Every result is taken in, failed ones too (their cells are no longer pending), and
        // the first failure is returned afterwards: nothing drained is dropped.
        let mut first_error = None;
        for (key, result) in results {
            let (patch, took) = match result {
                Ok(done) => done,
                Err(e) => {
                    for plan in self.pending.remove(&key).unwrap_or_default() {
                        self.pending_cells.remove(&plan.cell);
                    }
                    first_error.get_or_insert(e);
                    continue;
                }
            };
            self.stats.generated += 1;
            self.stats.generation_ms.push(took.as_secs_f64() * 1e3);
            let patch = self.library.insert(key.clone(), Arc::new(patch))?;
            for plan in self.pending.remove(&key).unwrap_or_default() {
                self.pending_cells.remove(&plan.cell);
                self.ready.insert(plan.cell, Loaded { plan, patch: Arc::clone(&patch) });
            }
        }
        first_error.map_or(Ok(taken), Err)
    }

    /// Waits until every requested patch is at hand (for exports and tests).
    pub fn settle(&mut self) -> Result<(), WorldError> {
        while !self.pending.is_empty() {
            self.collect(true)?;
        }
        Ok(())
    }
}
