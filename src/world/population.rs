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

use std::cmp::Ordering;
use std::collections::{BinaryHeap, HashMap};
use std::sync::Arc;

use glam::{DVec2, Vec2};

use crate::patch::Patch;
use crate::patch::Segment;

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

impl Placed {
    /// A circle holding the patch, world coordinates: the centre and half-diagonal of its
    /// polygon's bounding box (what a view test asks about).
    #[must_use]
    pub fn bounding_circle(&self) -> (DVec2, f64) {
        let (lo, hi) = self.patch.polygon.bounds();
        (self.origin + ((lo + hi) * 0.5).as_dvec2(), f64::from((hi - lo).length() * 0.5))
    }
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
    /// Per trajectory: `Some(stamp)` when its input lies on the region's boundary (new
    /// walkers start there), the stamp naming its entries in [`Population::starting`].
    sources: Vec<Option<u64>>,
    /// Per trajectory: the phase of its input crossing, and its output crossing as (whole
    /// periods after the start's lap, phase). Spans are `lap·π + phase` on both sides of a
    /// link, from the one shared pattern time, so a hand-over instant is the same f64 in
    /// both patches whatever the period.
    starts: Vec<f64>,
    ends: Vec<(i64, f64)>,
    /// The patch's trajectories laid out for evaluation: an index into
    /// [`Population::layouts`], shared by every slot holding the same patch (a street of
    /// 18,000 cells holds a few hundred distinct patches).
    layout: u32,
}

/// A patch's trajectories laid out for evaluation: every segment's start time, position and
/// velocity side by side (a sample reads one), each trajectory a range of them (see
/// [`Track`]) followed by a sentinel that starts just after its end (never played).
#[derive(Debug, Default)]
struct Layout {
    tracks: Vec<Track>,
    segments: Vec<Segment>,
    /// 1 / the phase-grid step: a sample's segment is a multiplication away.
    inv_step: f64,
}

/// Where one trajectory's segments lie in its layout, and its span.
#[derive(Clone, Copy, Debug, Default)]
struct Track {
    t_start: f64,
    t_end: f64,
    /// Time of knot 1 (the first on the phase grid): segment `i ≥ 1` starts `i − 1` steps
    /// after it.
    grid_start: f64,
    first: u32,
    /// Index of the last segment (`len − 1`; a trajectory of fewer than two knots is one
    /// standing segment).
    last: u32,
}

impl Layout {
    /// Lays out `patch`'s trajectories for evaluation (knot times computed once, exactly as
    /// [`crate::patch::Trajectory::knot_time`] gives them; segments made as
    /// [`crate::patch::Trajectory::sample`] makes them).
    fn new(patch: &Patch) -> Self {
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
    fn sample(&self, track: &Track, s: f64) -> (Vec2, Vec2) {
        let (i, s) = self.locate(track, s);
        self.segments[i].at(s)
    }

    /// The index (in `segments`) of the segment of `track` that plays patch time `s`, and
    /// `s` clamped to the track's span.
    #[inline]
    fn locate(&self, track: &Track, s: f64) -> (usize, f64) {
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

/// What evaluating one walker reads, beside `walkers` (same order). It holds the segment
/// the walker plays and the one after it: a frame plays a held segment, so evaluation
/// streams through `walkers` and `cursors` and reads no slot; the walkers whose segment
/// ended (one in six at 60 frames/s and a 0.1 s step) move on to the held next one and
/// fetch the one after it, which nothing in the frame waits for.
#[derive(Clone, Copy, Debug)]
struct Cursor {
    /// `lap · π`: the instance's patch time is `T − base` (exact, see the module doc).
    base: f64,
    /// The segment played last and the next one (the track's end sentinel after its last);
    /// `segment` plays every patch time in `[segment.t0, next.t0)` exactly as
    /// [`Layout::locate`] would (those times need no clamping and select it), and `next`
    /// every time in `[next.t0, after)` (`after` = −∞ for the sentinel).
    segment: Segment,
    next: Segment,
    after: f64,
    /// Its layout (in [`Population::layouts`]) and its slot.
    layout: u32,
    slot: u32,
    /// Where `next` lies in the layout's `segments`, and the track's last segment there
    /// (`u32::MAX`: nothing held yet).
    index: u32,
    last: u32,
}

impl Cursor {
    /// A cursor for lap `base` of a walker in `slot` with `layout`, holding no segment yet.
    fn new(base: f64, layout: u32, slot: u32) -> Self {
        let none = Segment::still(f64::INFINITY, Vec2::NAN);
        Self { base, segment: none, next: none, after: f64::NEG_INFINITY, layout, slot, index: u32::MAX, last: 0 }
    }

    /// Position and velocity of trajectory `k` at absolute time `time`: from the held
    /// segment when it plays that time, else from the next, else located anew.
    #[inline]
    fn play(&mut self, layouts: &Layouts, k: u32, time: f64) -> (Vec2, Vec2) {
        let s = time - self.base;
        if s >= self.segment.t0 && s < self.next.t0 {
            return self.segment.at(s);
        }
        self.relocate(layouts.get(self.layout), k, s)
    }

    #[cold]
    #[inline(never)]
    fn relocate(&mut self, layout: &Layout, k: u32, s: f64) -> (Vec2, Vec2) {
        if s >= self.next.t0 && s < self.after {
            // At frame rate the next segment is the one.
            self.hold(layout, self.index as usize);
            return self.segment.at(s);
        }
        let track = &layout.tracks[k as usize];
        let (i, clamped) = layout.locate(track, s);
        let played = layout.segments[i];
        if s >= played.t0 && s < layout.segments[i + 1].t0 {
            self.last = track.first + track.last;
            self.hold(layout, i);
        }
        played.at(clamped)
    }

    /// Holds segment `i` of the layout and the one after it.
    #[inline]
    fn hold(&mut self, layout: &Layout, i: usize) {
        let j = i + 1;
        self.segment = layout.segments[i];
        self.next = layout.segments[j];
        self.after = if j as u32 <= self.last { layout.segments[j + 1].t0 } else { f64::NEG_INFINITY };
        self.index = j as u32;
    }
}

/// A slot's patch id and world origin: what every evaluated walker of it reports, kept
/// dense beside `slots`.
#[derive(Clone, Copy, Debug, Default)]
struct Place {
    id: u64,
    origin: DVec2,
}

/// The distinct patches' layouts, by index: what slots and cursors name.
#[derive(Debug, Default)]
struct Layouts {
    /// Index by patch address (`Arc::as_ptr`); while a slot holds a layout it holds the
    /// patch, so its address is not reused for another patch.
    by_patch: HashMap<usize, u32>,
    /// Per index: the layout and how many slots use it (a free index holds an empty layout).
    table: Vec<(Arc<Layout>, u32)>,
    free: Vec<u32>,
}

impl Layouts {
    /// The index of `patch`'s layout, made on first use; counts one more user.
    fn acquire(&mut self, patch: &Arc<Patch>) -> u32 {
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
    fn release(&mut self, i: u32, patch: &Arc<Patch>) {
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
    fn len(&self) -> usize {
        self.by_patch.len()
    }

    #[inline]
    fn get(&self, i: u32) -> &Layout {
        &self.table[i as usize].0
    }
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
    /// Per slot (dense, beside `slots`): its patch id and origin.
    places: Vec<Place>,
    /// Evaluation layouts, one per distinct loaded patch.
    layouts: Layouts,
    by_id: HashMap<u64, u32>,
    walkers: Vec<Walker>,
    /// `ends[i]`: the absolute time walker `i`'s instance ends (beside `walkers`, same order).
    ends: Vec<f64>,
    /// `cursors[i]`: what evaluating walker `i` reads (beside `walkers`, same order).
    cursors: Vec<Cursor>,
    /// Per slot, whether the view asks for it ([`Population::evaluate_needed`]'s scratch).
    wanted: Vec<bool>,
    /// When walkers' instances end, soonest first: a step touches the walkers whose instance
    /// ends in it, not every walker. Entries are checked against `walkers`/`ends` when taken
    /// (a walker that moved in the vector gets a new entry; an old one no longer matches).
    due: BinaryHeap<Due>,
    /// When boundary inputs next start a walker, soonest first: a step touches the sources
    /// that start someone in it, not every source.
    starting: BinaryHeap<Start>,
    next_stamp: u64,
    next_id: u64,
    stats: PopulationStats,
}

/// An entry of [`Population::due`]: walker `id` at index `index` ends at `end`.
#[derive(Clone, Copy, Debug)]
struct Due {
    end: f64,
    index: u32,
    id: u64,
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
struct Start {
    at: f64,
    slot: u32,
    k: u32,
    lap: i64,
    stamp: u64,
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

/// Largest step [`Population::advance`] takes at once (a quarter period): a walker then
/// starts at most once per source per step.
const MAX_STEP_FRACTION: f64 = 0.25;

/// Jumps in time longer than this many periods are taken at once (see `advance`); verified
/// trajectories span at most 5 periods.
const JUMP_PERIODS: f64 = 8.0;

impl Population {
    /// Bytes the population holds per walker (the walker, its end time, its cursor), beside
    /// the trajectory layouts it shares per distinct patch.
    pub const BYTES_PER_WALKER: usize =
        std::mem::size_of::<Walker>() + std::mem::size_of::<f64>() + std::mem::size_of::<Cursor>();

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
            by_id: HashMap::new(),
            walkers: Vec::new(),
            ends: Vec::new(),
            cursors: Vec::new(),
            wanted: Vec::new(),
            due: BinaryHeap::new(),
            starting: BinaryHeap::new(),
            next_stamp: 0,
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
        self.slots[s as usize] = Some(Slot { placed, input_of, sources: vec![None; n_tracks], starts, ends, layout });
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
    fn schedule_start(&mut self, s: u32, k: u32, stamp: u64, after: f64) {
        let slot = self.slot(s);
        let lap = slot.last_lap_started(k, after, self.period) + 1;
        let (at, _) = slot.span(k, lap, self.period);
        self.starting.push(Start { at, slot: s, k, lap, stamp });
    }

    fn spawn(&mut self, slot: u32, trajectory: u32, lap: i64) {
        let w = Walker { id: self.next_id, slot, trajectory, lap };
        let (_, end) = self.slot(slot).span(trajectory, lap, self.period);
        self.due.push(Due { end, index: self.walkers.len() as u32, id: w.id });
        self.cursors.push(self.cursor(&w));
        self.walkers.push(w);
        self.ends.push(end);
        self.next_id += 1;
    }

    /// What evaluating `w` reads.
    fn cursor(&self, w: &Walker) -> Cursor {
        Cursor::new(w.lap as f64 * self.period, self.slot(w.slot).layout, w.slot)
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
                self.cursors[i] = self.cursor(&w);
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
mod tests {
    use super::*;
    use crate::patch::{GenerationConfig, generate};
    use crate::template::DataSet;

    /// A few real street patches.
    fn patches() -> Vec<Patch> {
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

#[cfg(test)]
mod los_tests {
    use super::*;
    use crate::patch::GenerationConfig;
    use crate::template::DataSet;
    use crate::world::{PatchLibrary, StreetConfig, StreetLayout, StreetRecipe, StreetWorld};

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
