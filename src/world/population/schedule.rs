//! The population's two schedules, soonest first: walkers' ends ([`Due`]) and sources'
//! starts ([`Start`]).

use std::cmp::Ordering;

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
    use std::collections::BinaryHeap;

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
}
