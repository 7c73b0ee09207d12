//! The population's two schedules, soonest first: walkers' ends ([`Due`], in a
//! [`DueWheel`]) and sources' starts ([`Start`]).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// An entry of [`Population::due`]: walker `id` at index `index` ends at `end`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Due {
    pub(super) end: f64,
    pub(super) index: u32,
    pub(super) id: u64,
}

impl PartialEq for Due {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Due {}

impl PartialOrd for Due {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Due {
    /// Reversed (the heap is a max-heap): the soonest end, then the smallest id, first.
    fn cmp(&self, other: &Self) -> Ordering {
        other.end.total_cmp(&self.end).then(other.id.cmp(&self.id)).then(other.index.cmp(&self.index))
    }
}

/// Walkers' ends, taken soonest first (then by id and index, as a heap of [`Due`] gives
/// them), in a timing wheel: an entry goes into the bucket of its end time (buckets of
/// [`DueWheel::BUCKET`] seconds in a ring of [`DueWheel::BUCKETS`]), and a step moves only the
/// buckets it reaches into a small heap. A push and a take touch one or two cache lines, where
/// one heap of every walker's end (100,000 on a long band) walks a path of cache misses.
#[derive(Debug)]
pub(super) struct DueWheel {
    /// Entries ending after `drained`, by bucket (an entry a ring's turn or more ahead waits
    /// in its bucket until a drain reaches its time).
    buckets: Vec<Vec<Due>>,
    /// Every entry ending at or before `drained`, soonest first.
    ready: BinaryHeap<Due>,
    /// The latest time the buckets were drained to.
    drained: f64,
}

impl Default for DueWheel {
    fn default() -> Self {
        Self { buckets: vec![Vec::new(); Self::BUCKETS], ready: BinaryHeap::new(), drained: f64::NEG_INFINITY }
    }
}

impl DueWheel {
    /// Seconds a bucket spans (about a frame at 60 frames/s).
    const BUCKET: f64 = 1.0 / 64.0;
    /// Buckets in the ring (a power of two): 64 s, longer than most instances last.
    const BUCKETS: usize = 4096;

    /// The ring's bucket of time `t` (any f64: a non-finite time lands somewhere and its
    /// entry is never due, as in a heap).
    fn bucket(t: f64) -> usize {
        ((t * (1.0 / Self::BUCKET)).floor() as i64 as u64 as usize) & (Self::BUCKETS - 1)
    }

    pub(super) fn push(&mut self, due: Due) {
        if due.end <= self.drained {
            self.ready.push(due);
        } else {
            self.buckets[Self::bucket(due.end)].push(due);
        }
    }

    /// The soonest entry ending at or before `t`, taken out; `None` when none ends by `t`.
    pub(super) fn pop_until(&mut self, t: f64) -> Option<Due> {
        if t > self.drained {
            self.drain(t);
        }
        if self.ready.peek().is_some_and(|d| d.end <= t) { self.ready.pop() } else { None }
    }

    /// Moves every bucketed entry ending at or before `t` (> `drained`) into `ready`.
    fn drain(&mut self, t: f64) {
        let (from, to) = ((self.drained * (1.0 / Self::BUCKET)).floor(), (t * (1.0 / Self::BUCKET)).floor());
        // The buckets from `drained`'s to `t`'s, each once (all of them for a long jump, or
        // the first drain).
        let span = if (to - from).is_finite() && to - from < Self::BUCKETS as f64 {
            (to - from) as usize + 1
        } else {
            Self::BUCKETS
        };
        let first = if span == Self::BUCKETS { 0 } else { Self::bucket(self.drained) };
        let ready = &mut self.ready;
        for b in 0..span {
            self.buckets[(first + b) & (Self::BUCKETS - 1)].retain(|d| {
                let due = d.end <= t;
                if due {
                    ready.push(*d);
                }
                !due
            });
        }
        self.drained = t;
    }

    pub(super) fn clear(&mut self) {
        self.buckets.iter_mut().for_each(Vec::clear);
        self.ready.clear();
    }
}

/// An entry of [`Population::starting`]: lap `lap` of trajectory `k` of slot `slot` starts at
/// `at`, if the source still has `stamp` (stamps are never reused, so an entry of a source
/// that stopped being one, or of an evicted patch's slot, never matches).
#[derive(Clone, Copy, Debug)]
pub(super) struct Start {
    pub(super) at: f64,
    pub(super) slot: u32,
    pub(super) k: u32,
    pub(super) lap: i64,
    pub(super) stamp: u64,
}

impl PartialEq for Start {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Start {}

impl PartialOrd for Start {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Start {
    /// Reversed (a max-heap): the soonest start, then slot and trajectory order, first.
    fn cmp(&self, other: &Self) -> Ordering {
        other.at.total_cmp(&self.at).then(other.slot.cmp(&self.slot)).then(other.k.cmp(&self.k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Due entries order by end time (soonest first), then id.
    #[test]
    fn the_soonest_end_comes_first() {
        let mut heap = BinaryHeap::new();
        for (end, id) in [(3.0, 1), (1.0, 9), (2.0, 4), (1.0, 2)] {
            heap.push(Due { end, index: 0, id });
        }
        let order: Vec<(f64, u64)> = std::iter::from_fn(|| heap.pop()).map(|d| (d.end, d.id)).collect();
        assert_eq!(order, [(1.0, 2), (1.0, 9), (2.0, 4), (3.0, 1)]);
    }

    /// The wheel against a plain heap of every entry: the same entries in the same order,
    /// through pushes between takes (some already due, some a ring's turn or more ahead, ties
    /// in time), steps of a frame, of several buckets and of more than the ring, and a clear.
    #[test]
    fn the_wheel_takes_what_a_heap_takes_in_the_same_order() {
        let (mut wheel, mut heap) = (DueWheel::default(), BinaryHeap::new());
        let mut r = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = || {
            r ^= r << 13;
            r ^= r >> 7;
            r ^= r << 17;
            r
        };
        let (mut t, mut taken) = (-3.7, 0);
        for step in 0..3000u32 {
            for _ in 0..next() % 6 {
                // Ends from a little in the past to 150 s ahead (beyond the 64 s ring), on a
                // coarse grid so that ties occur.
                let end = t - 0.05 + (next() % 15_000) as f64 * 0.01;
                let due = Due { end, index: (next() % 50) as u32, id: next() % 400 };
                wheel.push(due);
                heap.push(due);
            }
            t += match step % 97 {
                0 => 70.0,
                1..=5 => 0.3,
                _ => 1.0 / 60.0,
            };
            loop {
                let expected = heap.peek().filter(|d| d.end <= t).copied();
                if expected.is_some() {
                    heap.pop();
                }
                let got = wheel.pop_until(t);
                assert_eq!(
                    got.map(|d| (d.end, d.id, d.index)),
                    expected.map(|d| (d.end, d.id, d.index)),
                    "step {step}"
                );
                if got.is_none() {
                    break;
                }
                taken += 1;
                // A walker moved into a gap gets an entry that may be due already.
                if next() % 4 == 0 {
                    let due = Due { end: t - 0.01 * (next() % 3) as f64, index: 7, id: next() % 400 };
                    wheel.push(due);
                    heap.push(due);
                }
            }
            if step == 2000 {
                wheel.clear();
                heap.clear();
            }
        }
        assert!(taken > 5000, "{taken} entries taken");
    }
}
