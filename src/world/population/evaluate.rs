//! What a frame plays: every walker's motion ([`Population::play`], one core or all), the
//! walkers a view needs, and views assembled from the motions.

use glam::DVec2;

use super::cursor::{LANES, play_lanes};
use super::region::Population;
use super::slot::Place;
use super::walker::{MotionLanes, Placed, Walker, WalkerMotion, WalkerView};

/// Walkers per parallel task: whole blocks of lanes, enough to pay for a task.
const TASK: usize = 512 * LANES;

/// A played frame: every walker's [`WalkerMotion`] (in [`MotionLanes`]), beside the walkers
/// it belongs to (same order as [`Population::walkers`]) and their patches' places, so a view
/// is assembled only where one is asked for.
#[derive(Clone, Copy, Debug)]
pub struct Played<'a> {
    walkers: &'a [Walker],
    motions: &'a [MotionLanes],
    places: &'a [Place],
}

impl<'a> Played<'a> {
    /// Every walker's motion, [`MotionLanes::LANES`] walkers a block, in the order of
    /// [`Played::walkers`] (the last block's lanes past [`Played::len`] mean nothing).
    #[must_use]
    pub fn lanes(&self) -> &'a [MotionLanes] {
        self.motions
    }

    /// Walker `i`'s motion.
    ///
    /// # Panics
    /// If `i ≥ len()`.
    #[must_use]
    pub fn motion(&self, i: usize) -> WalkerMotion {
        assert!(i < self.walkers.len(), "walker {i} of {}", self.walkers.len());
        self.motions[i / MotionLanes::LANES].get(i % MotionLanes::LANES)
    }

    /// Every walker's motion, in order.
    pub fn motions(&self) -> impl ExactSizeIterator<Item = WalkerMotion> + 'a {
        let lanes = self.motions;
        (0..self.walkers.len()).map(move |i| lanes[i / MotionLanes::LANES].get(i % MotionLanes::LANES))
    }

    /// The walkers played, in the order of the motions.
    #[must_use]
    pub fn walkers(&self) -> &'a [Walker] {
        self.walkers
    }

    /// Number of walkers played.
    #[must_use]
    pub fn len(&self) -> usize {
        self.walkers.len()
    }

    /// Whether no walker was played.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.walkers.is_empty()
    }

    /// World origin of walker `i`'s patch: its world position is this + its local one.
    ///
    /// # Panics
    /// If `i` is out of range.
    #[must_use]
    pub fn origin(&self, i: usize) -> DVec2 {
        self.places[self.walkers[i].slot as usize].origin
    }

    /// Walker `i`'s full view.
    ///
    /// # Panics
    /// If `i` is out of range.
    #[must_use]
    pub fn view(&self, i: usize) -> WalkerView {
        view(&self.walkers[i], self.motion(i), self.places)
    }

    /// Every walker's view, in order.
    pub fn views(&self) -> impl ExactSizeIterator<Item = WalkerView> + 'a {
        let places = self.places;
        self.walkers.iter().zip(self.motions()).map(move |(w, m)| view(w, m, places))
    }
}

impl Population {
    /// Every walker's motion at the current time, on one core: the frame streams through
    /// the walkers' hot cursors (40 bytes each) and writes 16 bytes per walker; only the
    /// walkers whose segment ended read more (`&mut`: each cursor keeps the segment it plays).
    pub fn play(&mut self) -> Played<'_> {
        self.motions.resize(self.walkers.len().div_ceil(LANES), MotionLanes::default());
        debug_assert_eq!(self.cursors.len(), self.walkers.len());
        let c = &mut self.cursors;
        play_lanes(&mut c.hot, &mut c.cold, &self.walkers, &mut self.motions, &self.layouts, self.time);
        self.played()
    }

    /// [`Population::play`] on all cores (rayon): the same values, bit for bit.
    pub fn play_parallel(&mut self) -> Played<'_> {
        self.play_in_tasks(TASK)
    }

    /// [`Population::play_parallel`] in tasks of `task` walkers (a multiple of [`LANES`]).
    fn play_in_tasks(&mut self, task: usize) -> Played<'_> {
        use rayon::prelude::*;
        debug_assert!(task > 0 && task.is_multiple_of(LANES));
        self.motions.resize(self.walkers.len().div_ceil(LANES), MotionLanes::default());
        let (time, layouts, c) = (self.time, &self.layouts, &mut self.cursors);
        let tasks = (c.hot.par_chunks_mut(task / LANES).zip(c.cold.par_chunks_mut(task)))
            .zip(self.walkers.par_chunks(task).zip(self.motions.par_chunks_mut(task / LANES)));
        tasks.for_each(|((hot, cold), (walkers, out))| play_lanes(hot, cold, walkers, out, layouts, time));
        self.played()
    }

    /// [`Population::play`] built for the baseline CPU (no AVX2), whatever this one has.
    #[cfg(test)]
    fn play_portable(&mut self) -> Played<'_> {
        self.motions.resize(self.walkers.len().div_ceil(LANES), MotionLanes::default());
        let c = &mut self.cursors;
        super::cursor::play_lanes_body(
            &mut c.hot,
            &mut c.cold,
            &self.walkers,
            &mut self.motions,
            &self.layouts,
            self.time,
        );
        self.played()
    }

    /// What the last [`Population::play`] wrote.
    fn played(&self) -> Played<'_> {
        Played { walkers: &self.walkers, motions: &self.motions, places: &self.places }
    }

    /// Every walker's state at the current time, written into `out` (cleared first):
    /// [`Population::play`], then each view assembled.
    pub fn evaluate(&mut self, out: &mut Vec<WalkerView>) {
        out.clear();
        out.extend(self.play().views());
    }

    /// The walkers of the patches `needed` says a view needs (the book's levels of
    /// simulation: the rest are not evaluated at all), written into `out` (cleared first).
    /// `needed` is asked once per loaded patch, not per walker. Skipping costs nothing later:
    /// ids and hand-offs are kept by [`Population::advance`] whatever is evaluated, so a
    /// walker skipped for a while reappears where its trajectory says. Returns how many
    /// walkers exist (`out.len()` of them were evaluated).
    /// `shown` is asked per walker id (a density setting): a walker it hides is not evaluated.
    pub fn evaluate_needed(
        &mut self,
        mut needed: impl FnMut(&Placed) -> bool,
        shown: impl Fn(u64) -> bool,
        out: &mut Vec<WalkerView>,
    ) -> usize {
        out.clear();
        // Reused each frame: a frame allocates nothing.
        let mut wanted = std::mem::take(&mut self.wanted);
        wanted.clear();
        wanted.extend(self.slots.iter().map(|s| s.as_ref().is_some_and(|s| needed(&s.placed))));
        let n = self.walkers.len();
        self.motions.resize(n.div_ceil(LANES), MotionLanes::default());
        let (time, layouts, c) = (self.time, &self.layouts, &mut self.cursors);
        for b in 0..c.hot.len() {
            let range = b * LANES..((b + 1) * LANES).min(n);
            let walkers = &self.walkers[range.clone()];
            let mask = (walkers.iter().enumerate())
                .filter(|(_, w)| wanted[w.slot as usize] && shown(w.id))
                .fold(0u32, |m, (l, _)| m | 1 << l);
            if mask == u32::MAX >> (32 - walkers.len()) {
                // A block the view needs whole: played as `play` plays it.
                let (hot, cold, motions) = (&mut c.hot[b..=b], &mut c.cold[range], &mut self.motions[b..=b]);
                play_lanes(hot, cold, walkers, motions, layouts, time);
                out.extend(walkers.iter().enumerate().map(|(l, w)| view(w, motions[0].get(l), &self.places)));
            } else {
                for l in (0..walkers.len()).filter(|l| mask >> l & 1 == 1) {
                    let (w, i) = (&walkers[l], b * LANES + l);
                    out.push(view(w, c.play_one(layouts, w, i, time), &self.places));
                }
            }
        }
        self.wanted = wanted;
        n
    }

    /// Every walker's state at the current time, on all cores (rayon), in the order of
    /// [`Population::evaluate`]: the same values, bit for bit.
    pub fn evaluate_parallel(&mut self, out: &mut Vec<WalkerView>) {
        use rayon::prelude::*;
        let played = self.play_parallel();
        (0..played.len()).into_par_iter().with_min_len(TASK).map(|i| played.view(i)).collect_into_vec(out);
    }
}

/// A walker's view from its motion.
#[inline]
fn view(w: &Walker, motion: WalkerMotion, places: &[Place]) -> WalkerView {
    let place = places[w.slot as usize];
    WalkerView {
        id: w.id,
        patch: place.id,
        trajectory: w.trajectory,
        lap: w.lap,
        local: motion.local,
        origin: place.origin,
        velocity: motion.velocity,
    }
}

#[cfg(test)]
mod los_tests {
    use std::collections::HashMap;
    use std::sync::Arc;

    use glam::{DVec2, Vec2};

    use super::*;
    use crate::patch::GenerationConfig;
    use crate::template::DataSet;
    use crate::world::layout::StreetLayout;
    use crate::world::library::PatchLibrary;
    use crate::world::recipe::StreetRecipe;
    use crate::world::street::{StreetConfig, StreetWorld};

    fn street() -> StreetWorld {
        let data = Arc::new(DataSet::embedded().unwrap());
        let recipe = StreetRecipe::endless_street(&data).unwrap();
        let layout = Arc::new(StreetLayout::new(recipe, data, 3, GenerationConfig::default()).unwrap());
        let config = StreetConfig { view_ahead: 48.0, view_behind: 8.0, threads: 1, ..StreetConfig::default() };
        StreetWorld::new(layout, Arc::new(PatchLibrary::new()), config, 0.0).unwrap()
    }

    /// What evaluation plays (cursors kept beside the walkers through hand-offs, loads and
    /// evictions, each holding the segment it played last) against the oracle: the walker's patch looked up by id, its trajectory
    /// sampled by the grid's floor index at `T − lap·π`.
    #[test]
    fn every_walker_plays_its_own_trajectory() {
        let mut world = street();
        let mut views = Vec::new();
        let mut checked = 0;
        for step in 0..1200 {
            let t = f64::from(step) / 30.0;
            world.update(1.5 * t, 1.5, t).unwrap();
            // Frames left out and frames evaluated twice: a held segment may be many
            // segments old, or the one just played.
            if step % 7 > 3 {
                continue;
            }
            world.evaluate(&mut views);
            if step % 7 == 0 {
                // Evaluated again, by the LOS pass with everybody needed (whole blocks).
                let mut again = Vec::new();
                assert_eq!(world.evaluate_needed(|_| true, |_| true, &mut again), views.len());
                assert_eq!(again, views, "step {step}: evaluate_needed with everybody needed");
                views = again;
            }
            let pop = world.population();
            assert_eq!(views.len(), pop.walkers().len());
            for v in &views {
                let slot = pop.slot(pop.by_id[&v.patch]);
                let patch = &slot.placed.patch;
                let s = pop.time() - v.lap as f64 * patch.period();
                let (p, u) = patch.trajectories[v.trajectory as usize].sample(s, &patch.grid);
                assert_eq!((v.local, v.velocity, v.origin), (p, u, slot.placed.origin), "step {step}, walker {}", v.id);
                checked += 1;
            }
        }
        let stats = world.population().stats();
        assert!(stats.handoffs > 100 && stats.evicted_with_patch > 0, "{stats:?}");
        assert!(checked > 10_000, "{checked} checked");
    }

    /// Skipping patches and hidden walkers evaluates exactly the rest of what a full
    /// evaluation gives (the oracle: evaluate everybody, then filter), and skipping for a
    /// while changes nothing later: ids, patches and positions are those of a world that
    /// evaluated everybody every step.
    #[test]
    fn walkers_skipped_for_a_while_reappear_where_their_trajectory_says() {
        let (mut skipping, mut full) = (street(), street());
        let (mut a, mut b) = (Vec::new(), Vec::new());
        let east = |p: &Placed| p.origin.x > 16.0;
        let odd = |id: u64| id % 2 == 1;
        for step in 0..600 {
            let t = f64::from(step) / 60.0;
            skipping.update(1.5 * t, 1.5, t).unwrap();
            full.update(1.5 * t, 1.5, t).unwrap();
            full.evaluate(&mut b);
            if step < 540 {
                let existing = skipping.evaluate_needed(east, odd, &mut a);
                assert_eq!(existing, b.len());
                let origins: HashMap<u64, DVec2> = b.iter().map(|v| (v.patch, v.origin)).collect();
                let expected: Vec<&WalkerView> = b.iter().filter(|v| origins[&v.patch].x > 16.0 && odd(v.id)).collect();
                assert_eq!(a.len(), expected.len(), "step {step}");
                assert!(a.iter().zip(expected).all(|(x, y)| x == y), "step {step}");
                assert!(a.len() < b.len() / 2 + 1, "something was skipped");
            } else {
                skipping.evaluate(&mut a);
                assert_eq!(a, b, "step {step}: after skipping, the same walkers where they should be");
            }
        }
    }

    /// Playing in parallel tasks of two blocks gives what one core plays, bit for bit, frame
    /// after frame while walkers enter, leave and their segments end (a population of a
    /// dozen patches side by side, each walker's cursor in some task's middle or edge); so
    /// does the play built for the baseline CPU (no AVX2).
    #[test]
    fn tasks_play_what_one_core_plays() {
        use crate::world::population::layout::tests::patches;
        let patches: Vec<Arc<crate::patch::Patch>> = patches().into_iter().map(Arc::new).collect();
        let period = patches[0].period();
        let world = || {
            let mut pop = Population::new(period, 0.0);
            for id in 0..12u64 {
                let patch = Arc::clone(&patches[id as usize % patches.len()]);
                let neighbours = vec![None; patch.polygon.len()];
                pop.load(Placed { id, patch, origin: DVec2::new(id as f64 * 40.0, 0.0), neighbours });
            }
            pop
        };
        let (mut serial, mut tasks, mut portable) = (world(), world(), world());
        let bits =
            |p: Played<'_>| p.motions().map(|m| [m.local, m.velocity].map(|v: Vec2| v.to_array())).collect::<Vec<_>>();
        let mut frames = 0;
        for step in 1..=900 {
            let t = f64::from(step) / 60.0;
            serial.advance(t);
            tasks.advance(t);
            let one = bits(serial.play());
            let many = bits(tasks.play_in_tasks(2 * LANES));
            assert_eq!(one, many, "step {step}");
            portable.advance(t);
            // The vector build this CPU runs (AVX2 where it has it) against the baseline one.
            assert_eq!(one, bits(portable.play_portable()), "step {step}: the AVX2 build differs from the baseline");
            assert!(one.len() > 4 * LANES, "step {step}: {} walkers, too few for several tasks", one.len());
            frames += 1;
        }
        assert_eq!(frames, 900);
        assert!(serial.stats().entered > 20 && serial.stats().left > 20, "{:?}", serial.stats());
    }
}
