//! What a frame plays: every walker's state, all of them, those a view needs, or in parallel.

use glam::Vec2;

use super::cursor::Cursor;
use super::region::Population;
use super::slot::Place;
use super::walker::{Placed, Walker, WalkerView};

impl Population {
    /// Every walker's state at the current time, written into `out` (cleared first).
    /// (`&mut`: each walker's cursor keeps the segment it plays, see `Cursor`.)
    pub fn evaluate(&mut self, out: &mut Vec<WalkerView>) {
        out.clear();
        out.reserve(self.walkers.len());
        let (time, layouts, places) = (self.time, &self.layouts, &self.places);
        out.extend(
            (self.walkers.iter().zip(&mut self.cursors))
                .map(|(w, c)| view(w, c.play(layouts, w.trajectory, time), c, places)),
        );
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
        let (time, layouts, places) = (self.time, &self.layouts, &self.places);
        out.extend(
            (self.walkers.iter().zip(&mut self.cursors))
                .filter(|(w, c)| wanted[c.slot as usize] && shown(w.id))
                .map(|(w, c)| view(w, c.play(layouts, w.trajectory, time), c, places)),
        );
        self.wanted = wanted;
        self.walkers.len()
    }

    /// Every walker's state at the current time, on all cores (rayon), in the order of
    /// [`Population::evaluate`]: the same values, bit for bit.
    pub fn evaluate_parallel(&mut self, out: &mut Vec<WalkerView>) {
        use rayon::prelude::*;
        out.clear();
        let (time, layouts, places) = (self.time, &self.layouts, &self.places);
        (self.walkers.par_iter().zip(&mut self.cursors))
            .with_min_len(4096)
            .map(|(w, c)| view(w, c.play(layouts, w.trajectory, time), c, places))
            .collect_into_vec(out);
    }
}

/// A walker's view from what its cursor played.
#[inline]
fn view(w: &Walker, (local, velocity): (Vec2, Vec2), c: &Cursor, places: &[Place]) -> WalkerView {
    let place = places[c.slot as usize];
    WalkerView {
        id: w.id,
        patch: place.id,
        trajectory: w.trajectory,
        lap: w.lap,
        local,
        origin: place.origin,
        velocity,
    }
}

#[cfg(test)]
mod los_tests {
    use std::collections::HashMap;
    use std::sync::Arc;

    use glam::DVec2;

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
                world.evaluate(&mut views);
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
}
