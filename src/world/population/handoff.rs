//! The advance in time: walkers start at boundary inputs, hand over at links and leave at
//! the boundary ([`Population::advance`]).

use super::region::Population;
use super::schedule::Due;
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
        while let Some(&next) = self.due.peek() {
            if next.end > t1 {
                break;
            }
            self.due.pop();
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
}
