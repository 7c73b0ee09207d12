//! A loaded patch's bookkeeping: its slot (input lookup, sources, spans) and its place.

use glam::DVec2;

use super::walker::Placed;

#[derive(Debug)]
pub(super) struct Slot {
    pub(super) placed: Placed,
    /// `input_of[face][point]`: the trajectory starting at that input (`u32::MAX`: none).
    pub(super) input_of: Vec<Vec<u32>>,
    /// Per trajectory: `Some(stamp)` when its input lies on the region's boundary (new
    /// walkers start there), the stamp naming its entries in [`Population::starting`].
    pub(super) sources: Vec<Option<u64>>,
    /// Per trajectory: the phase of its input crossing, and its output crossing as (whole
    /// periods after the start's lap, phase). Spans are `lap·π + phase` on both sides of a
    /// link, from the one shared pattern time, so a hand-over instant is the same f64 in
    /// both patches whatever the period.
    pub(super) starts: Vec<f64>,
    pub(super) ends: Vec<(i64, f64)>,
    /// The patch's trajectories laid out for evaluation: an index into
    /// [`Population::layouts`], shared by every slot holding the same patch (a street of
    /// 18,000 cells holds a few hundred distinct patches).
    pub(super) layout: u32,
    /// This load's stamp (from the population's never-reused stamps): an [`Onward::To`]
    /// names the load it leads to, so one into a patch since evicted, or reloaded, never
    /// matches.
    pub(super) stamp: u64,
    /// Per trajectory: where its walker goes on at its output, resolved when the region
    /// around the slot changes (a hand-off then reads one entry, not the neighbour's id
    /// lookup and input table).
    pub(super) onward: Vec<Onward>,
}

/// Where a trajectory's walker goes on at its output, as resolved when its slot's region
/// last changed. Only [`Onward::To`] is taken as it is (after checking that the load it
/// names is still there); [`Onward::Unknown`] is resolved again when used (a walker leaving
/// the region is rare).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Onward {
    /// Resolved to nowhere (no loaded neighbour across the output, or a broken link), or not
    /// resolved yet.
    Unknown,
    /// Trajectory `trajectory` of slot `slot` (its load `stamp`), `laps` periods on from the
    /// lap the walker started on.
    To { slot: u32, stamp: u64, trajectory: u32, laps: i64 },
}

impl Slot {
    /// The absolute span of lap `lap` of trajectory `k`.
    pub(super) fn span(&self, k: u32, lap: i64, period: f64) -> (f64, f64) {
        let (laps, phase) = self.ends[k as usize];
        (lap as f64 * period + self.starts[k as usize], (lap + laps) as f64 * period + phase)
    }

    /// The last lap of trajectory `k` starting at or before `t`.
    pub(super) fn last_lap_started(&self, k: u32, t: f64, period: f64) -> i64 {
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

/// A slot's patch id and world origin: what every evaluated walker of it reports, kept
/// dense beside `slots`.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Place {
    pub(super) id: u64,
    pub(super) origin: DVec2,
}
