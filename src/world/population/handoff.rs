//! The advance in time: walkers start at boundary inputs, hand over at links and leave at
//! the boundary ([`Population::advance`]).

use super::region::Population;
use super::schedule::Due;
use super::slot::Onward;
use super::walker::Walker;

/// Largest step [`Population::advance`] takes at once (a quarter period): a walker then
/// starts at most once per source per step.
const MAX_STEP_FRACTION: f64 = 0.25;

/// Jumps in time longer than this many periods are taken at once (see `advance`); verified
/// trajectories span at most 5 periods.
const JUMP_PERIODS: f64 = 8.0;

impl Population {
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
            self.ends.clear();
            self.cursors.clear();
            self.due.clear();
            self.starting.clear();
            self.time = t;
            let mut now = Vec::new();
            for s in 0..self.slots.len() as u32 {
                if self.slots[s as usize].is_some() {
                    self.present(s, t, &mut now);
                    for &(k, lap) in &now {
                        self.spawn(s, k, lap);
                        self.stats.entered += 1;
                    }
                    let sources: Vec<(u32, u64)> = (self.slot(s).sources.iter().enumerate())
                        .filter_map(|(k, stamp)| stamp.map(|st| (k as u32, st)))
                        .collect();
                    for (k, stamp) in sources {
                        self.schedule_start(s, k, stamp, t);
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
        while let Some(&next) = self.starting.peek() {
            if next.at > t1 {
                break;
            }
            self.starting.pop();
            let live = self.slots[next.slot as usize]
                .as_ref()
                .is_some_and(|slot| slot.sources.get(next.k as usize) == Some(&Some(next.stamp)));
            if !live {
                continue; // the source stopped being one, or its patch went
            }
            if next.at > t0 {
                self.spawn(next.slot, next.k, next.lap);
                self.stats.entered += 1;
            }
            self.schedule_start(next.slot, next.k, next.stamp, next.at.max(t0));
        }
        // Ends: hand over, or leave — only the walkers whose instance ends by t1.
        while let Some(next) = self.due.pop_until(t1) {
            let i = next.index as usize;
            if i >= self.walkers.len() || self.walkers[i].id != next.id || self.ends[i] != next.end {
                continue; // an entry of a walker that moved or went on
            }
            let mut w = self.walkers[i];
            let mut end = next.end;
            let mut gone = false;
            while end <= t1 {
                match self.successor(&w) {
                    Some(n) => {
                        w = n;
                        end = self.slot(w.slot).span(w.trajectory, w.lap, self.period).1;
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
                self.ends.swap_remove(i);
                self.cursors.swap_remove(i);
                self.stats.left += 1;
                if let Some(moved) = self.walkers.get(i) {
                    self.due.push(Due { end: self.ends[i], index: i as u32, id: moved.id });
                }
            } else {
                self.cursors.reset(i, self.base(&w), self.slot(w.slot).layout);
                self.walkers[i] = w;
                self.ends[i] = end;
                self.due.push(Due { end, index: i as u32, id: w.id });
            }
        }
        self.time = t1;
    }

    /// The instance a walker continues on after its output, if the neighbour is loaded: its
    /// slot's link when that still names a live load, else resolved now.
    fn successor(&mut self, w: &Walker) -> Option<Walker> {
        let cached = self.slot(w.slot).onward[w.trajectory as usize];
        let link = match cached {
            Onward::To { slot, stamp, .. } if self.slots[slot as usize].as_ref().is_some_and(|n| n.stamp == stamp) => {
                cached
            }
            _ => match self.resolve(w.slot, w.trajectory) {
                Ok(link) => link,
                Err(Broken) => {
                    self.stats.broken_links += 1;
                    return None;
                }
            },
        };
        let Onward::To { slot, trajectory, laps, .. } = link else { return None };
        Some(Walker { id: w.id, slot, trajectory, lap: w.lap + laps })
    }

    /// Where trajectory `k` of slot `s` goes on at its output now: [`Onward::Unknown`] when no
    /// neighbour is loaded across it, `Err(Broken)` when the neighbour has no trajectory from
    /// the matching input or its crossing's phase differs.
    pub(super) fn resolve(&self, s: u32, k: u32) -> Result<Onward, Broken> {
        let slot = self.slot(s);
        let tr = &slot.placed.patch.trajectories[k as usize];
        let face = usize::from(tr.output.face);
        let Some(&Some((nid, nface))) = slot.placed.neighbours.get(face) else { return Ok(Onward::Unknown) };
        let Some(&ns) = self.by_id.get(&nid) else { return Ok(Onward::Unknown) };
        let next = self.slot(ns);
        let nk = next.input_of.get(usize::from(nface)).and_then(|f| f.get(usize::from(tr.output.point))).copied();
        let nk = nk.filter(|&nk| nk != u32::MAX).ok_or(Broken)?;
        // Same crossing, so the same phase on both sides, and the same absolute time: the
        // next instance starts on the lap this one ends on.
        let (laps, phase) = slot.ends[k as usize];
        if next.starts[nk as usize] != phase {
            return Err(Broken);
        }
        Ok(Onward::To { slot: ns, stamp: next.stamp, trajectory: nk, laps })
    }
}

/// A link that does not join: the neighbour has no matching trajectory.
#[derive(Clone, Copy, Debug)]
pub(super) struct Broken;

#[cfg(test)]
mod tests {
    use std::collections::HashSet;
    use std::sync::Arc;

    use super::*;
    use crate::patch::GenerationConfig;
    use crate::template::DataSet;
    use crate::world::export::{CameraPath, street_stretch};
    use crate::world::layout::StreetLayout;
    use crate::world::population::walker::Placed;
    use crate::world::recipe::StreetRecipe;

    /// A walker never goes on into a patch that was evicted, even where nothing told its own
    /// patch (a neighbour list that is not mutual, so the eviction refreshes nothing): the
    /// remembered onward step names a load that is gone, and the walker leaves instead.
    #[test]
    fn nobody_goes_on_into_an_evicted_patch() {
        let data = Arc::new(DataSet::embedded().unwrap());
        let recipe = StreetRecipe::endless_street(&data).unwrap();
        let layout = Arc::new(StreetLayout::new(recipe, data, 3, GenerationConfig::default()).unwrap());
        let placed = street_stretch(layout, 0.0, 48.0, 1, CameraPath::Forward).unwrap();
        let ids: HashSet<u64> = placed.iter().map(|p| p.id).collect();
        // The patch with the most loaded neighbours, and those neighbours knowing none.
        let a = placed
            .iter()
            .max_by_key(|p| p.neighbours.iter().flatten().filter(|(n, _)| ids.contains(n)).count())
            .unwrap();
        let targets: Vec<u64> = a.neighbours.iter().flatten().map(|(n, _)| *n).filter(|n| ids.contains(n)).collect();
        let mut pop = Population::new(a.patch.period(), 0.0);
        for p in placed.iter().filter(|p| targets.contains(&p.id)) {
            pop.load(Placed { neighbours: vec![None; p.neighbours.len()], ..p.clone() });
        }
        pop.load(a.clone());
        // Play until someone went on into a neighbour while others are still walking in `a`
        // (walkers of `a` who would leave it into an evicted neighbour later).
        let period = pop.period;
        let in_a = |pop: &Population| pop.walkers().iter().filter(|w| pop.places[w.slot as usize].id == a.id).count();
        let mut t = 0.0;
        while t < 4.0 * period && (pop.stats().handoffs == 0 || in_a(&pop) == 0) {
            t += 0.25;
            pop.advance(t);
        }
        assert!(pop.stats().handoffs > 0, "{:?}: nobody went on while the neighbours were there", pop.stats());
        assert!(in_a(&pop) > 0, "nobody left in the patch to test");
        for &t in &targets {
            pop.evict(t);
        }
        let before = pop.stats();
        pop.advance(t + 4.0 * period);
        let after = pop.stats();
        assert_eq!(after.handoffs, before.handoffs, "walkers went on into evicted patches");
        assert!(after.left > before.left, "{after:?}: nobody left");
        // (The audit is not asked: with lists that are not mutual, the inputs from the evicted
        // neighbours do not become sources either.)
        assert!(pop.walkers().iter().all(|w| pop.places[w.slot as usize].id == a.id), "a walker in an evicted slot");
    }
}
