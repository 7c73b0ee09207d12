//! Trajectories laid out for evaluation: one [`Layout`] per distinct patch, shared by index.
//!
//! Segments (start time f64, position and velocity f32, made by the same `Segment::new` as
//! `Trajectory::sample`) lie in one array, each trajectory's track ended by a sentinel, so
//! evaluation plays exactly what the patch's own sampling plays and reads one segment.

use std::collections::HashMap;
use std::sync::Arc;

use glam::Vec2;

use crate::patch::Patch;
use crate::patch::Segment;

/// A patch's trajectories laid out for evaluation: every segment's start time, position and
/// velocity side by side (a sample reads one), each trajectory a range of them (see
/// [`Track`]) followed by a sentinel that starts just after its end (never played).
#[derive(Debug, Default)]
pub(super) struct Layout {
    pub(super) tracks: Vec<Track>,
    pub(super) segments: Vec<Segment>,
    /// 1 / the phase-grid step: a sample's segment is a multiplication away.
    inv_step: f64,
}

/// Where one trajectory's segments lie in its layout, and its span.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Track {
    t_start: f64,
    t_end: f64,
    /// Time of knot 1 (the first on the phase grid): segment `i ≥ 1` starts `i − 1` steps
    /// after it.
    grid_start: f64,
    pub(super) first: u32,
    /// Index of the last segment (`len − 1`; a trajectory of fewer than two knots is one
    /// standing segment).
    pub(super) last: u32,
}

impl Layout {
    /// Lays out `patch`'s trajectories for evaluation (knot times computed once, exactly as
    /// [`crate::patch::Trajectory::knot_time`] gives them; segments made as
    /// [`crate::patch::Trajectory::sample`] makes them).
    pub(super) fn new(patch: &Patch) -> Self {
        let total: usize = patch.trajectories.iter().map(|t| t.points.len().max(2)).sum();
        let (mut tracks, mut segments) = (Vec::with_capacity(patch.trajectories.len()), Vec::with_capacity(total));
        for tr in &patch.trajectories {
            let first = segments.len() as u32;
            if tr.points.len() < 2 {
                segments.push(Segment::still(tr.t_start, tr.points.first().copied().unwrap_or(Vec2::NAN)));
            } else {
                let times = tr.times(&patch.grid);
                segments.extend(
                    (times.windows(2).zip(tr.points.windows(2))).map(|(t, p)| Segment::new(t[0], t[1], p[0], p[1])),
                );
            }
            let last = segments.len() as u32 - first - 1;
            // The end's sentinel: a segment's play ends where the next one starts.
            segments.push(Segment::still(tr.t_end.next_up(), Vec2::NAN));
            tracks.push(Track {
                t_start: tr.t_start,
                t_end: tr.t_end,
                grid_start: patch.grid.time(tr.first_knot),
                first,
                last,
            });
        }
        Self { tracks, segments, inv_step: 1.0 / patch.grid.step() }
    }

    /// Position and velocity of `track` at patch time `s`: the segment
    /// [`crate::patch::Trajectory::sample`] plays (tested bit for bit), found by one
    /// multiplication instead of a search.
    #[cfg(test)]
    pub(super) fn sample(&self, track: &Track, s: f64) -> (Vec2, Vec2) {
        let (i, s) = self.locate(track, s);
        self.segments[i].at(s)
    }

    /// The index (in `segments`) of the segment of `track` that plays patch time `s`, and
    /// `s` clamped to the track's span.
    #[inline]
    pub(super) fn locate(&self, track: &Track, s: f64) -> (usize, f64) {
        let segments = &self.segments[track.first as usize..][..=track.last as usize];
        let last = track.last as usize;
        let s = s.clamp(track.t_start, track.t_end);
        let mut i =
            if s < track.grid_start { 0 } else { (((s - track.grid_start) * self.inv_step) as usize + 1).min(last) };
        // The product can land one segment off either way; the stored times decide.
        while i < last && segments[i + 1].t0 <= s {
            i += 1;
        }
        while i > 0 && segments[i].t0 > s {
            i -= 1;
        }
        (track.first as usize + i, s)
    }
}

/// The distinct patches' layouts, by index: what slots and cursors name.
#[derive(Debug, Default)]
pub(super) struct Layouts {
    /// Index by patch address (`Arc::as_ptr`); while a slot holds a layout it holds the
    /// patch, so its address is not reused for another patch.
    by_patch: HashMap<usize, u32>,
    /// Per index: the layout and how many slots use it (a free index holds an empty layout).
    table: Vec<(Arc<Layout>, u32)>,
    free: Vec<u32>,
}

impl Layouts {
    /// The index of `patch`'s layout, made on first use; counts one more user.
    pub(super) fn acquire(&mut self, patch: &Arc<Patch>) -> u32 {
        let key = Arc::as_ptr(patch) as usize;
        let i = match self.by_patch.get(&key) {
            Some(&i) => i,
            None => {
                let layout = (Arc::new(Layout::new(patch)), 0);
                let i = match self.free.pop() {
                    Some(i) => {
                        self.table[i as usize] = layout;
                        i
                    }
                    None => {
                        self.table.push(layout);
                        (self.table.len() - 1) as u32
                    }
                };
                self.by_patch.insert(key, i);
                i
            }
        };
        self.table[i as usize].1 += 1;
        i
    }

    /// One user of layout `i` (of `patch`) fewer; the last one gone, so is the layout.
    pub(super) fn release(&mut self, i: u32, patch: &Arc<Patch>) {
        let entry = &mut self.table[i as usize];
        entry.1 -= 1;
        if entry.1 == 0 {
            *entry = (Arc::default(), 0);
            self.free.push(i);
            self.by_patch.remove(&(Arc::as_ptr(patch) as usize));
        }
    }

    /// Distinct layouts held.
    #[cfg(test)]
    pub(super) fn len(&self) -> usize {
        self.by_patch.len()
    }

    #[inline]
    pub(super) fn get(&self, i: u32) -> &Layout {
        &self.table[i as usize].0
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::patch::{GenerationConfig, generate};
    use crate::template::DataSet;

    /// A few real street patches.
    pub(crate) fn patches() -> Vec<Patch> {
        let data = DataSet::embedded().unwrap();
        let config = GenerationConfig::default();
        let template = &data.templates["street"];
        (0..30u64)
            .filter_map(|seed| {
                let input = crate::library::random_input(template, &data, 5, seed, 10.0, &config).ok()?;
                generate(&input, template, &data, &config).ok()
            })
            .take(4)
            .collect()
    }

    /// The slot's sampling (segment by multiplication) against the trajectory's own (segment
    /// by the grid's floor index): the same bits at knots, between them, at and beyond ends.
    #[test]
    fn slot_sampling_is_the_trajectorys_bit_for_bit() {
        let mut compared = 0;
        for patch in patches() {
            let layout = Layout::new(&patch);
            for (k, tr) in patch.trajectories.iter().enumerate() {
                let mut probes: Vec<f64> = tr.times(&patch.grid);
                probes.extend(probes.clone().iter().map(|t| t + 1e-9));
                probes.extend(probes.clone().iter().map(|t| t - 1e-12));
                probes.extend((0..400).map(|j| tr.t_start - 0.5 + (tr.duration() + 1.0) * f64::from(j) / 399.0));
                for s in probes {
                    let (p, v) = layout.sample(&layout.tracks[k], s);
                    let (q, u) = tr.sample(s, &patch.grid);
                    assert_eq!((p.to_array(), v.to_array()), (q.to_array(), u.to_array()), "trajectory {k} at {s}");
                    compared += 1;
                }
            }
        }
        assert!(compared > 10_000, "{compared} samples compared");
    }
}
