//! The runtime population: the walkers of the loaded region, each with a stable id, handed
//! from patch to patch along the links (the book's "parameter pointing to the neighbor
//! trajectory").
//!
//! A walker is one trajectory *instance*: trajectory `k` of a patch, lap `n`, present on
//! `[nπ + t_start, nπ + t_end)` of absolute time. When it ends at an output whose neighbour
//! is loaded, the same walker (same id) becomes the instance that starts at the matching
//! input there, at the same absolute time. Walkers appear and disappear only at the
//! boundary of the loaded region: at a face without a loaded neighbour, at a door, or with a
//! patch that is loaded or evicted (the region's boundary moving).
//!
//! Absolute time is f64; local time is `T − nπ`, exact in f64 (`nπ` and `T` are both
//! representable and close), so a walker at T = 10⁹ s plays bit for bit what it plays at
//! T = 0.

use std::collections::HashMap;
use std::sync::Arc;

use glam::{DVec2, Vec2};

use crate::patch::Patch;

/// A patch placed in the world, ready to join the population.
#[derive(Clone, Debug)]
pub struct Placed {
    /// World-unique id of the patch (a street cell's key, a city cell's index).
    pub id: u64,
    pub patch: Arc<Patch>,
    /// World position of the patch's local origin.
    pub origin: DVec2,
    /// Per polygon face: the neighbouring patch and its face on the same edge.
    pub neighbours: Vec<Option<(u64, u16)>>,
}

/// One walker: a stable id and the trajectory instance it is walking now.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Walker {
    pub id: u64,
    slot: u32,
    pub trajectory: u32,
    pub lap: i64,
}

/// A walker's state at a time, in world and patch coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkerView {
    pub id: u64,
    pub patch: u64,
    pub trajectory: u32,
    pub lap: i64,
    /// Patch-local position (f32) and the patch's origin (f64): world = origin + local.
    pub local: Vec2,
    pub origin: DVec2,
    pub velocity: Vec2,
}

impl WalkerView {
    /// World position (f64).
    #[must_use]
    pub fn world(&self) -> DVec2 {
        self.origin + self.local.as_dvec2()
    }
}

/// What happened to walkers so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PopulationStats {
    /// Walkers that entered through the region's boundary (an unloaded neighbour, the
    /// band's outer side, a door).
    pub entered: u64,
    /// Walkers that left through the region's boundary.
    pub left: u64,
    /// Walkers that came with a patch as it was loaded / went with one as it was evicted.
    pub loaded_with_patch: u64,
    pub evicted_with_patch: u64,
    /// Walkers handed to the neighbouring patch, keeping their id.
    pub handoffs: u64,
    /// Outputs that pointed at a loaded neighbour without a matching input (must stay 0).
    pub broken_links: u64,
}

/// The result of [`Population::audit`]: the walkers recounted from the patches alone.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Audit {
    /// Trajectory instances present in a loaded patch that no walker walks.
    pub lost: u64,
    /// Walkers on an instance that is not present, or sharing an instance or an id.
    pub duplicated: u64,
    /// Instances present.
    pub present: u64,
}

#[derive(Debug)]
struct Slot {
    placed: Placed,
    /// `input_of[face][point]`: the trajectory starting at that input (`u32::MAX`: none).
    input_of: Vec<Vec<u32>>,
    /// Trajectories whose input lies on the region's boundary (new walkers start there).
    sources: Vec<u32>,
    /// Per trajectory: the phase of its input crossing, and its output crossing as (whole
    /// periods after the start's lap, phase). Spans are `lap·π + phase` on both sides of a
    /// link, from the one shared pattern time, so a hand-over instant is the same f64 in
    /// both patches whatever the period.
    starts: Vec<f64>,
    ends: Vec<(i64, f64)>,
}

impl Slot {
    /// The absolute span of lap `lap` of trajectory `k`.
    fn span(&self, k: u32, lap: i64, period: f64) -> (f64, f64) {
        let (laps, phase) = self.ends[k as usize];
        (lap as f64 * period + self.starts[k as usize], (lap + laps) as f64 * period + phase)
    }

    /// The last lap of trajectory `k` starting at or before `t`.
    fn last_lap_started(&self, k: u32, t: f64, period: f64) -> i64 {
        let ts = self.starts[k as usize];
        let mut lap = ((t - ts) / period).floor() as i64;
        // `floor` of a rounded quotient can be one off; the span arithmetic decides.
        while lap as f64 * period + ts > t {
            lap -= 1;
        }
        while (lap + 1) as f64 * period + ts <= t {
            lap += 1;
        }
        lap
    }
}

/// The walkers of a loaded region.
#[derive(Debug)]
pub struct Population {
    period: f64,
    time: f64,
    slots: Vec<Option<Slot>>,
    free: Vec<u32>,
    by_id: HashMap<u64, u32>,
    walkers: Vec<Walker>,
    next_id: u64,
    stats: PopulationStats,
}

/// Largest step [`Population::advance`] takes at once (a quarter period): a walker then
/// starts at most once per source per step.
const MAX_STEP_FRACTION: f64 = 0.25;

/// Jumps in time longer than this many periods are taken at once (see `advance`); verified
/// trajectories span at most 5 periods.
const JUMP_PERIODS: f64 = 8.0;

impl Population {
    /// An empty population of a world of `period`, at absolute time `time`.
    ///
    /// # Panics
    /// If `period` is not positive and finite or `time` is not finite (worlds validate both
    /// before they get here).
    #[must_use]
    pub fn new(period: f64, time: f64) -> Self {
        assert!(period.is_finite() && period > 0.0, "period must be positive");
        assert!(time.is_finite(), "time must be finite");
        Self {
            period,
            time,
            slots: Vec::new(),
            free: Vec::new(),
            by_id: HashMap::new(),
            walkers: Vec::new(),
            next_id: 0,
            stats: PopulationStats::default(),
        }
    }

    #[must_use]
    pub fn time(&self) -> f64 {
        self.time
    }

    #[must_use]
    pub fn stats(&self) -> PopulationStats {
        self.stats
    }

    #[must_use]
    pub fn walkers(&self) -> &[Walker] {
        &self.walkers
    }

    /// Number of loaded patches.
    #[must_use]
    pub fn patches(&self) -> usize {
        self.by_id.len()
    }

    /// Whether patch `id` is loaded.
    #[must_use]
    pub fn contains(&self, id: u64) -> bool {
        self.by_id.contains_key(&id)
    }

    /// Ids of the loaded patches (unordered).
    pub fn patch_ids(&self) -> impl Iterator<Item = u64> + '_ {
        self.by_id.keys().copied()
    }

    fn slot(&self, s: u32) -> &Slot {
        // Walkers and `by_id` only ever name live slots.
        self.slots[s as usize].as_ref().expect("a live slot")
    }

    /// Every lap of every trajectory of slot `s` present at `t`: (trajectory, lap).
    fn present(&self, s: u32, t: f64, out: &mut Vec<(u32, i64)>) {
        out.clear();
        let slot = self.slot(s);
        for k in 0..slot.starts.len() as u32 {
            let mut lap = slot.last_lap_started(k, t, self.period);
            while slot.span(k, lap, self.period).1 > t {
                out.push((k, lap));
                lap -= 1;
            }
        }
    }

    /// Adds a patch to the loaded region at the current time; the walkers it holds now join
    /// with new ids. Loading a patch twice is a no-op.
    pub fn load(&mut self, placed: Placed) {
        if self.by_id.contains_key(&placed.id) {
            return;
        }
        let patch = Arc::clone(&placed.patch);
        let mut input_of: Vec<Vec<u32>> = patch.faces.iter().map(|f| vec![u32::MAX; f.pattern.points.len()]).collect();
        for (k, tr) in patch.trajectories.iter().enumerate() {
            if let Some(slot) =
                input_of.get_mut(usize::from(tr.input.face)).and_then(|f| f.get_mut(usize::from(tr.input.point)))
            {
                *slot = k as u32;
            }
        }
        let id = placed.id;
        let neighbours: Vec<u64> = placed.neighbours.iter().flatten().map(|(n, _)| *n).collect();
        let s = match self.free.pop() {
            Some(s) => s,
            None => {
                self.slots.push(None);
                (self.slots.len() - 1) as u32
            }
        };
        let period = self.period;
        let phase_of = |r: crate::patch::IoRef, fallback: f64| patch.io(r).map_or(fallback, |(_, p)| p.t);
        let starts: Vec<f64> = patch.trajectories.iter().map(|tr| phase_of(tr.input, tr.t_start)).collect();
        let ends = patch
            .trajectories
            .iter()
            .zip(&starts)
            .map(|(tr, ts)| {
                let phase = phase_of(tr.output, crate::time::phase(tr.t_end, period));
                (((tr.t_end - tr.t_start - (phase - ts)) / period).round() as i64, phase)
            })
            .collect();
        self.slots[s as usize] = Some(Slot { placed, input_of, sources: Vec::new(), starts, ends });
        self.by_id.insert(id, s);
        let mut now = Vec::new();
        self.present(s, self.time, &mut now);
        for (k, lap) in now {
            self.spawn(s, k, lap);
            self.stats.loaded_with_patch += 1;
        }
        self.refresh_sources(id);
        for n in neighbours {
            self.refresh_sources(n);
        }
    }

    /// Removes patch `id` and its walkers from the loaded region.
    pub fn evict(&mut self, id: u64) {
        let Some(s) = self.by_id.remove(&id) else { return };
        let before = self.walkers.len();
        self.walkers.retain(|w| w.slot != s);
        self.stats.evicted_with_patch += (before - self.walkers.len()) as u64;
        let slot = self.slots[s as usize].take();
        self.free.push(s);
        if let Some(slot) = slot {
            for (n, _) in slot.placed.neighbours.iter().flatten() {
                self.refresh_sources(*n);
            }
        }
    }

    fn refresh_sources(&mut self, id: u64) {
        let Some(&s) = self.by_id.get(&id) else { return };
        let Some(slot) = self.slots[s as usize].as_ref() else { return };
        let faces = slot.placed.patch.polygon.len();
        let sources = slot
            .placed
            .patch
            .trajectories
            .iter()
            .enumerate()
            .filter(|(_, tr)| {
                let f = usize::from(tr.input.face);
                f >= faces
                    || slot
                        .placed
                        .neighbours
                        .get(f)
                        .copied()
                        .flatten()
                        .is_none_or(|(n, _)| !self.by_id.contains_key(&n))
            })
            .map(|(k, _)| k as u32)
            .collect();
        if let Some(slot) = self.slots[s as usize].as_mut() {
            slot.sources = sources;
        }
    }

    fn spawn(&mut self, slot: u32, trajectory: u32, lap: i64) {
        self.walkers.push(Walker { id: self.next_id, slot, trajectory, lap });
        self.next_id += 1;
    }

    /// Advances to absolute time `t` (≥ the current time): walkers start at boundary inputs,
    /// hand over at links, and leave at the boundary. Long steps are split.
    /// A non-finite `t` is ignored (nothing moves).
    pub fn advance(&mut self, t: f64) {
        if !t.is_finite() {
            return;
        }
        // A jump longer than any trajectory: nobody present now is present then, and stepping
        // through it would cost a step per quarter period. Everybody leaves; whoever is
        // present at `t` enters (new ids).
        if t - self.time > JUMP_PERIODS * self.period {
            self.stats.left += self.walkers.len() as u64;
            self.walkers.clear();
            self.time = t;
            let mut now = Vec::new();
            for s in 0..self.slots.len() as u32 {
                if self.slots[s as usize].is_some() {
                    self.present(s, t, &mut now);
                    for &(k, lap) in &now {
                        self.spawn(s, k, lap);
                        self.stats.entered += 1;
                    }
                }
            }
            return;
        }
        let max = self.period * MAX_STEP_FRACTION;
        while self.time < t {
            let next = if t - self.time > max { self.time + max } else { t };
            self.step(next);
        }
    }

    fn step(&mut self, t1: f64) {
        let t0 = self.time;
        // New walkers at boundary inputs whose instance starts in (t0, t1].
        for s in 0..self.slots.len() as u32 {
            let Some(slot) = self.slots[s as usize].as_ref() else { continue };
            for i in 0..slot.sources.len() {
                let slot = self.slot(s);
                let k = slot.sources[i];
                let lap = slot.last_lap_started(k, t1, self.period);
                let (start, _) = slot.span(k, lap, self.period);
                if start > t0 {
                    self.spawn(s, k, lap);
                    self.stats.entered += 1;
                }
            }
        }
        // Ends: hand over, or leave.
        let mut i = 0;
        while i < self.walkers.len() {
            let mut w = self.walkers[i];
            let mut gone = false;
            loop {
                let (_, end) = self.slot(w.slot).span(w.trajectory, w.lap, self.period);
                if end > t1 {
                    break;
                }
                match self.successor(&w) {
                    Some(next) => {
                        w = next;
                        self.stats.handoffs += 1;
                    }
                    None => {
                        gone = true;
                        break;
                    }
                }
            }
            if gone {
                self.walkers.swap_remove(i);
                self.stats.left += 1;
            } else {
                self.walkers[i] = w;
                i += 1;
            }
        }
        self.time = t1;
    }

    /// The instance a walker continues on after its output, if the neighbour is loaded.
    fn successor(&mut self, w: &Walker) -> Option<Walker> {
        let slot = self.slot(w.slot);
        let patch = &slot.placed.patch;
        let tr = &patch.trajectories[w.trajectory as usize];
        let face = usize::from(tr.output.face);
        let (nid, nface) = (*slot.placed.neighbours.get(face)?)?;
        let &ns = self.by_id.get(&nid)?;
        let next = self.slot(ns);
        let k = next.input_of.get(usize::from(nface)).and_then(|f| f.get(usize::from(tr.output.point))).copied();
        let Some(k) = k.filter(|&k| k != u32::MAX) else {
            self.stats.broken_links += 1;
            return None;
        };
        // Same crossing, so the same phase on both sides, and the same absolute time: the
        // next instance starts on the lap this one ends on.
        let (laps, phase) = slot.ends[w.trajectory as usize];
        if next.starts[k as usize] != phase {
            self.stats.broken_links += 1;
            return None;
        }
        Some(Walker { id: w.id, slot: ns, trajectory: k, lap: w.lap + laps })
    }

    /// Every walker's state at the current time, written into `out` (cleared first).
    pub fn evaluate(&self, out: &mut Vec<WalkerView>) {
        out.clear();
        out.reserve(self.walkers.len());
        for w in &self.walkers {
            let slot = self.slot(w.slot);
            let patch = &slot.placed.patch;
            // Exact: both terms are representable and close (see the module doc).
            let s = self.time - w.lap as f64 * self.period;
            let (local, velocity) = patch.trajectories[w.trajectory as usize].sample(s, &patch.grid);
            out.push(WalkerView {
                id: w.id,
                patch: slot.placed.id,
                trajectory: w.trajectory,
                lap: w.lap,
                local,
                origin: slot.placed.origin,
                velocity,
            });
        }
    }

    /// Recounts the walkers from the loaded patches alone and compares with the population:
    /// every present instance walked by exactly one walker, every walker on a present
    /// instance, ids unique.
    #[must_use]
    pub fn audit(&self) -> Audit {
        let mut present: HashMap<(u32, u32, i64), u32> = HashMap::new();
        let mut now = Vec::new();
        for &s in self.by_id.values() {
            self.present(s, self.time, &mut now);
            present.extend(now.iter().map(|&(k, lap)| ((s, k, lap), 0)));
        }
        let mut audit = Audit { present: present.len() as u64, ..Audit::default() };
        let mut ids = std::collections::HashSet::with_capacity(self.walkers.len());
        for w in &self.walkers {
            if !ids.insert(w.id) {
                audit.duplicated += 1;
            }
            match present.get_mut(&(w.slot, w.trajectory, w.lap)) {
                Some(n) => {
                    *n += 1;
                    if *n > 1 {
                        audit.duplicated += 1;
                    }
                }
                None => audit.duplicated += 1,
            }
        }
        audit.lost = present.values().filter(|&&n| n == 0).count() as u64;
        audit
    }

    /// The id of the next walker to appear (ids are handed out in order).
    #[must_use]
    pub fn next_id(&self) -> u64 {
        self.next_id
    }
}
