//! The population and its loaded region: loading and evicting patches, the walkers they
//! bring and take, and which trajectories are sources (their input on the region's boundary).

use std::collections::BinaryHeap;

use rustc_hash::FxHashMap;
use std::sync::Arc;

use super::cursor::{Cold, Cursors, HotLanes, LANES};
use super::layout::Layouts;
use super::schedule::{Due, DueWheel, Start};
use super::slot::{Onward, Place, Slot};
use super::walker::{MotionLanes, Placed, PopulationStats, Walker};

/// The walkers of a loaded region.
#[derive(Debug)]
pub struct Population {
    pub(super) period: f64,
    pub(super) time: f64,
    pub(super) slots: Vec<Option<Slot>>,
    pub(super) free: Vec<u32>,
    /// Per slot (dense, beside `slots`): its patch id and origin.
    pub(super) places: Vec<Place>,
    /// Evaluation layouts, one per distinct loaded patch.
    pub(super) layouts: Layouts,
    /// Slot by patch id: asked at every hand-off, so hashed with Fx (a multiplication; the
    /// ids are the world's, not an adversary's).
    pub(super) by_id: FxHashMap<u64, u32>,
    pub(super) walkers: Vec<Walker>,
    /// `ends[i]`: the absolute time walker `i`'s instance ends (beside `walkers`, same order).
    pub(super) ends: Vec<f64>,
    /// Cursor `i`: what evaluating walker `i` reads (beside `walkers`, same order).
    pub(super) cursors: Cursors,
    /// What the last frame played, per walker (beside `walkers`; see [`Population::play`]).
    pub(super) motions: Vec<MotionLanes>,
    /// Per slot, whether the view asks for it ([`Population::evaluate_needed`]'s scratch).
    pub(super) wanted: Vec<bool>,
    /// When walkers' instances end, soonest first: a step touches the walkers whose instance
    /// ends in it, not every walker. Entries are checked against `walkers`/`ends` when taken
    /// (a walker that moved in the vector gets a new entry; an old one no longer matches).
    pub(super) due: DueWheel,
    /// When boundary inputs next start a walker, soonest first: a step touches the sources
    /// that start someone in it, not every source.
    pub(super) starting: BinaryHeap<Start>,
    pub(super) next_stamp: u64,
    pub(super) next_id: u64,
    pub(super) stats: PopulationStats,
}

impl Population {
    /// Bytes the population holds per walker (the walker, its end time, its cursor, its
    /// played motion), beside the trajectory layouts it shares per distinct patch.
    pub const BYTES_PER_WALKER: usize = std::mem::size_of::<Walker>()
        + std::mem::size_of::<f64>()
        + std::mem::size_of::<HotLanes>() / LANES
        + std::mem::size_of::<Cold>()
        + std::mem::size_of::<MotionLanes>() / LANES;

    /// Bytes a frame reads and writes per walker that keeps its segment: its hot cursor and
    /// its motion (see [`Population::play`]).
    pub const FRAME_BYTES_PER_WALKER: usize =
        (std::mem::size_of::<HotLanes>() + std::mem::size_of::<MotionLanes>()) / LANES;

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
            places: Vec::new(),
            layouts: Layouts::default(),
            by_id: FxHashMap::default(),
            walkers: Vec::new(),
            ends: Vec::new(),
            cursors: Cursors::default(),
            motions: Vec::new(),
            wanted: Vec::new(),
            due: DueWheel::default(),
            starting: BinaryHeap::new(),
            next_stamp: 0,
            next_id: 0,
            stats: PopulationStats::default(),
        }
    }

    /// Absolute time the population stands at, seconds (from [`Population::new`], moved on by
    /// [`Population::advance`]).
    #[must_use]
    pub fn time(&self) -> f64 {
        self.time
    }

    /// What happened to walkers so far.
    #[must_use]
    pub fn stats(&self) -> PopulationStats {
        self.stats
    }

    /// The walkers present now, in the order [`Population::play`] writes their motions.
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

    pub(super) fn slot(&self, s: u32) -> &Slot {
        // Walkers and `by_id` only ever name live slots.
        self.slots[s as usize].as_ref().expect("a live slot")
    }

    /// Every lap of every trajectory of slot `s` present at `t`: (trajectory, lap).
    pub(super) fn present(&self, s: u32, t: f64, out: &mut Vec<(u32, i64)>) {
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
                self.places.push(Place::default());
                (self.slots.len() - 1) as u32
            }
        };
        self.places[s as usize] = Place { id, origin: placed.origin };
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
        let n_tracks = patch.trajectories.len();
        let layout = self.layouts.acquire(&patch);
        let stamp = self.next_stamp;
        self.next_stamp += 1;
        let onward = vec![Onward::Unknown; n_tracks];
        self.slots[s as usize] =
            Some(Slot { placed, input_of, sources: vec![None; n_tracks], starts, ends, layout, stamp, onward });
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
        // From the back, so the walker each removal moves into the gap was checked already;
        // it gets a new `due` entry (its old one no longer matches).
        for i in (0..before).rev() {
            if self.walkers[i].slot == s {
                self.walkers.swap_remove(i);
                self.ends.swap_remove(i);
                self.cursors.swap_remove(i);
                if let Some(moved) = self.walkers.get(i) {
                    self.due.push(Due { end: self.ends[i], index: i as u32, id: moved.id });
                }
            }
        }
        self.stats.evicted_with_patch += (before - self.walkers.len()) as u64;
        let slot = self.slots[s as usize].take();
        self.free.push(s);
        if let Some(slot) = slot {
            self.layouts.release(slot.layout, &slot.placed.patch);
            for (n, _) in slot.placed.neighbours.iter().flatten() {
                self.refresh_sources(*n);
            }
        }
    }

    /// Patch `id`'s sources (which trajectories start walkers: their input on the region's
    /// boundary) and where its walkers go on at their outputs, after the region around it changed.
    fn refresh_sources(&mut self, id: u64) {
        let Some(&s) = self.by_id.get(&id) else { return };
        let Some(slot) = self.slots[s as usize].as_ref() else { return };
        let faces = slot.placed.patch.polygon.len();
        let is_source: Vec<bool> = slot
            .placed
            .patch
            .trajectories
            .iter()
            .map(|tr| {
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
            .collect();
        let onward: Vec<Onward> =
            (0..is_source.len() as u32).map(|k| self.resolve(s, k).unwrap_or(Onward::Unknown)).collect();
        if let Some(slot) = self.slots[s as usize].as_mut() {
            slot.onward = onward;
        }
        for (k, now) in is_source.into_iter().enumerate() {
            let was = self.slot(s).sources[k].is_some();
            if was == now {
                continue;
            }
            // A new stamp either way: the entries of what it was no longer match.
            let stamp = self.next_stamp;
            self.next_stamp += 1;
            if now {
                self.schedule_start(s, k as u32, stamp, self.time);
            }
            if let Some(slot) = self.slots[s as usize].as_mut() {
                slot.sources[k] = now.then_some(stamp);
            }
        }
    }

    /// Schedules the first lap of source `k` of slot `s` that starts after `after`.
    pub(super) fn schedule_start(&mut self, s: u32, k: u32, stamp: u64, after: f64) {
        let slot = self.slot(s);
        let lap = slot.last_lap_started(k, after, self.period) + 1;
        let (at, _) = slot.span(k, lap, self.period);
        self.starting.push(Start { at, slot: s, k, lap, stamp });
    }

    pub(super) fn spawn(&mut self, slot: u32, trajectory: u32, lap: i64) {
        let w = Walker { id: self.next_id, slot, trajectory, lap };
        let (_, end) = self.slot(slot).span(trajectory, lap, self.period);
        self.due.push(Due { end, index: self.walkers.len() as u32, id: w.id });
        self.cursors.push(self.base(&w), self.slot(slot).layout);
        self.walkers.push(w);
        self.ends.push(end);
        self.next_id += 1;
    }

    /// `lap · π` of `w`'s instance: its patch time is `T − base`.
    pub(super) fn base(&self, w: &Walker) -> f64 {
        w.lap as f64 * self.period
    }

    /// The id of the next walker to appear (ids are handed out in order).
    #[must_use]
    pub fn next_id(&self) -> u64 {
        self.next_id
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec2;

    use super::*;
    use crate::world::population::layout::tests::patches;

    /// Slots holding the same patch share one evaluation layout, dropped with the last.
    #[test]
    fn one_layout_per_distinct_patch() {
        let patch = Arc::new(patches().remove(0));
        let mut pop = Population::new(patch.period(), 0.0);
        let place = |id| Placed {
            id,
            patch: Arc::clone(&patch),
            origin: DVec2::new(id as f64 * 50.0, 0.0),
            neighbours: vec![None; 4],
        };
        pop.load(place(1));
        pop.load(place(2));
        assert_eq!((pop.patches(), pop.layouts.len()), (2, 1));
        pop.evict(1);
        assert_eq!(pop.layouts.len(), 1, "still used by patch 2");
        pop.evict(2);
        assert_eq!(pop.layouts.len(), 0);
    }
}
