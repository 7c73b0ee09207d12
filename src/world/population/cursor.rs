//! What evaluating the walkers reads: [`Cursors`], each walker's held segment, split into
//! the part every frame reads ([`HotLanes`], 40 bytes a walker, eight walkers side by side)
//! and the part only a walker whose segment ended reads ([`Cold`]).

use glam::Vec2;

use super::layout::Layouts;
use super::walker::{MotionLanes, Walker, WalkerMotion};
use crate::patch::Segment;

/// Walkers side by side in one [`HotLanes`]: a frame computes eight at once, in the vector
/// registers the compiler picks.
pub(super) const LANES: usize = MotionLanes::LANES;

/// What every frame reads of one walker: the segment it plays and where that play ends.
/// `segment` plays every patch time in `[segment.t0, end)` exactly as
/// [`Layout::locate`](super::layout::Layout::locate) would (those times need no clamping and
/// select it).
#[derive(Clone, Copy, Debug)]
struct Hot {
    /// `lap · π`: the instance's patch time is `T − base` (exact, see the module doc).
    base: f64,
    end: f64,
    segment: Segment,
}

/// Eight walkers' [`Hot`] parts as columns (struct of arrays in blocks of [`LANES`]): a frame
/// streams through them with no gather and no branch per walker. Lanes past the last walker
/// hold a cursor that never plays (NaN base).
#[derive(Clone, Copy, Debug)]
pub(super) struct HotLanes {
    base: [f64; LANES],
    t0: [f64; LANES],
    end: [f64; LANES],
    x: [f32; LANES],
    y: [f32; LANES],
    vx: [f32; LANES],
    vy: [f32; LANES],
}

impl HotLanes {
    const EMPTY: Self = Self {
        base: [f64::NAN; LANES],
        t0: [f64::INFINITY; LANES],
        end: [f64::INFINITY; LANES],
        x: [f32::NAN; LANES],
        y: [f32::NAN; LANES],
        vx: [0.0; LANES],
        vy: [0.0; LANES],
    };

    fn get(&self, l: usize) -> Hot {
        let segment = Segment {
            t0: self.t0[l],
            p0: Vec2::new(self.x[l], self.y[l]),
            velocity: Vec2::new(self.vx[l], self.vy[l]),
        };
        Hot { base: self.base[l], end: self.end[l], segment }
    }

    fn set(&mut self, l: usize, h: Hot) {
        self.base[l] = h.base;
        self.hold(l, h.segment, h.end);
    }

    /// Lane `l` holds `segment`, playing until `end`.
    #[inline]
    fn hold(&mut self, l: usize, segment: Segment, end: f64) {
        (self.t0[l], self.end[l]) = (segment.t0, end);
        (self.x[l], self.y[l]) = (segment.p0.x, segment.p0.y);
        (self.vx[l], self.vy[l]) = (segment.velocity.x, segment.velocity.y);
    }

    /// Every lane's motion at absolute time `time` from its held segment (the arithmetic of
    /// `Segment::at`), and whether some lane does not play it (see [`HotLanes::misses`]; the
    /// motion of such a lane is meaningless).
    // Index loops: each walks several columns in step, which is what the compiler turns into
    // vector operations.
    #[allow(clippy::needless_range_loop)]
    #[inline(always)]
    fn play(&self, time: f64, out: &mut MotionLanes) -> bool {
        // Column by column: each loop a few vector operations.
        let mut s = [0.0f64; LANES];
        for l in 0..LANES {
            s[l] = time - self.base[l];
        }
        let mut dt = [0.0f32; LANES];
        for l in 0..LANES {
            dt[l] = (s[l] - self.t0[l]) as f32;
        }
        for l in 0..LANES {
            out.x[l] = self.x[l] + self.vx[l] * dt[l];
            out.y[l] = self.y[l] + self.vy[l] * dt[l];
        }
        (out.vx, out.vy) = (self.vx, self.vy);
        // Whether any lane misses, a reduction the compiler keeps in vector registers (a
        // bit per lane would be assembled lane by lane, costing more than the play).
        let mut any = false;
        for l in 0..LANES {
            any |= !((s[l] >= self.t0[l]) & (s[l] < self.end[l]));
        }
        any
    }

    /// The lanes whose held segment does not play absolute time `time`, bit `l` for lane `l`
    /// (asked only of a block [`HotLanes::play`] found a miss in).
    #[inline(always)]
    fn misses(&self, time: f64) -> u32 {
        let mut miss = 0u32;
        for l in 0..LANES {
            let s = time - self.base[l];
            miss |= u32::from(!((s >= self.t0[l]) & (s < self.end[l]))) << l;
        }
        miss
    }
}

/// What only a walker whose held segment ended reads (one in six at 60 frames/s and a 0.1 s
/// step): where its next segment lies in its layout, which distinct patches share (a long
/// band's walkers play a few hundred layouts, which stay in cache, while a copy of segments
/// per walker would be streamed from memory at every segment change).
#[derive(Clone, Copy, Debug)]
pub(super) struct Cold {
    /// Its layout (in [`Population::layouts`](super::region::Population)).
    layout: u32,
    /// Where the segment after the held one lies in the layout's `segments`, and where the
    /// track's end sentinel lies (never held: `at < stop` means `at` is a segment to play).
    at: u32,
    stop: u32,
}

/// Every walker's cursor, beside `walkers` (same order): walker `i`'s hot part is lane
/// `i % LANES` of `hot[i / LANES]`, its cold part `cold[i]`. A frame streams through the hot
/// lanes and writes one [`WalkerMotion`] per walker; only its misses touch the cold part, the
/// walkers and the layouts.
#[derive(Debug, Default)]
pub(super) struct Cursors {
    pub(super) hot: Vec<HotLanes>,
    pub(super) cold: Vec<Cold>,
}

impl Cursors {
    /// Adds a cursor for lap `base` of a walker whose patch has `layout`, holding no segment
    /// yet (its first play misses and locates one).
    pub(super) fn push(&mut self, base: f64, layout: u32) {
        let i = self.cold.len();
        if i.is_multiple_of(LANES) {
            self.hot.push(HotLanes::EMPTY);
        }
        let (hot, cold) = fresh(base, layout);
        self.hot[i / LANES].set(i % LANES, hot);
        self.cold.push(cold);
    }

    /// Replaces cursor `i` by a fresh one (the walker moved on to another instance).
    pub(super) fn reset(&mut self, i: usize, base: f64, layout: u32) {
        let (hot, cold) = fresh(base, layout);
        self.hot[i / LANES].set(i % LANES, hot);
        self.cold[i] = cold;
    }

    /// Removes cursor `i`; the last one takes its place (as `Vec::swap_remove`).
    pub(super) fn swap_remove(&mut self, i: usize) {
        let last = self.cold.len() - 1;
        let moved = self.hot[last / LANES].get(last % LANES);
        self.hot[i / LANES].set(i % LANES, moved);
        self.hot[last / LANES].set(last % LANES, HotLanes::EMPTY.get(0));
        self.cold.swap_remove(i);
        if last.is_multiple_of(LANES) {
            self.hot.pop();
        }
    }

    pub(super) fn clear(&mut self) {
        self.hot.clear();
        self.cold.clear();
    }

    pub(super) fn len(&self) -> usize {
        self.cold.len()
    }

    /// Walker `i`'s motion at absolute time `time` (one walker: what the LOS pass plays).
    pub(super) fn play_one(&mut self, layouts: &Layouts, walker: &Walker, i: usize, time: f64) -> WalkerMotion {
        let (lanes, l) = (&mut self.hot[i / LANES], i % LANES);
        let hot = lanes.get(l);
        let s = time - hot.base;
        if s >= hot.segment.t0 && s < hot.end {
            return motion_at(&hot.segment, s);
        }
        relocate(lanes, l, &mut self.cold[i], layouts, walker, time)
    }
}

fn fresh(base: f64, layout: u32) -> (Hot, Cold) {
    let none = Segment::still(f64::INFINITY, Vec2::NAN);
    (Hot { base, end: f64::INFINITY, segment: none }, Cold { layout, at: 0, stop: 0 })
}

/// Plays walkers at absolute time `time` into `out`: `cold` and `walkers` have one entry per
/// walker, `hot` and `out` one per block of [`LANES`] (walker 0 in lane 0 of block 0). First
/// every lane from its held segment; then, in a block with a miss, the misses from the next
/// segment or a fresh location. The serial frame is one call; a parallel task is one call on
/// whole blocks.
pub(super) fn play_lanes(
    hot: &mut [HotLanes],
    cold: &mut [Cold],
    walkers: &[Walker],
    out: &mut [MotionLanes],
    layouts: &Layouts,
    time: f64,
) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU running this has AVX2 (just checked).
        unsafe { play_lanes_avx2(hot, cold, walkers, out, layouts, time) };
        return;
    }
    play_lanes_body(hot, cold, walkers, out, layouts, time);
}

/// [`play_lanes`] compiled for AVX2 (eight f32 or four f64 a vector instead of SSE2's four or
/// two): the same operations in the same order, so the same bits (no fused multiply-add).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn play_lanes_avx2(
    hot: &mut [HotLanes],
    cold: &mut [Cold],
    walkers: &[Walker],
    out: &mut [MotionLanes],
    layouts: &Layouts,
    time: f64,
) {
    play_lanes_body(hot, cold, walkers, out, layouts, time);
}

/// [`play_lanes`]'s loop, inlined into each caller and built for its CPU features: the
/// baseline build where called from an ordinary function (the fallback, and the test that
/// compares it with the AVX2 build), the AVX2 build inside [`play_lanes_avx2`].
#[inline(always)]
pub(super) fn play_lanes_body(
    hot: &mut [HotLanes],
    cold: &mut [Cold],
    walkers: &[Walker],
    out: &mut [MotionLanes],
    layouts: &Layouts,
    time: f64,
) {
    debug_assert!(cold.len() == walkers.len() && hot.len() == walkers.len().div_ceil(LANES) && out.len() == hot.len());
    for (b, (lanes, out)) in hot.iter_mut().zip(out.iter_mut()).enumerate() {
        if !lanes.play(time, out) {
            continue;
        }
        // Lanes past the last walker never play: only the block's own lanes count.
        let own = (walkers.len() - b * LANES).min(LANES);
        let mut miss = lanes.misses(time) & (u32::MAX >> (32 - own));
        if miss != 0 {
            // Segments end for most walkers in the same frames: the layout reads of a block
            // `PREFETCH_BLOCKS` on are started now, so they overlap this block's work.
            let ahead = (b + PREFETCH_BLOCKS) * LANES;
            for c in cold.get(ahead..(ahead + LANES).min(cold.len())).unwrap_or_default() {
                prefetch(layouts.get(c.layout).segments.as_ptr().wrapping_add(c.at as usize));
            }
        }
        while miss != 0 {
            let l = miss.trailing_zeros() as usize;
            miss &= miss - 1;
            let i = b * LANES + l;
            out.set(l, relocate(lanes, l, &mut cold[i], layouts, &walkers[i], time));
        }
    }
}

/// Blocks between the one played and the one whose next segments are prefetched.
const PREFETCH_BLOCKS: usize = 4;

/// Asks the CPU to bring `segment` (and the start of the one after it: where its play
/// ends) into cache; it may be any address, a prefetch never faults.
#[inline(always)]
fn prefetch(segment: *const Segment) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        // SAFETY: a prefetch reads nothing the program sees and never faults, whatever the
        // address.
        unsafe {
            _mm_prefetch::<_MM_HINT_T0>(segment.cast());
            _mm_prefetch::<_MM_HINT_T0>(segment.wrapping_add(1).cast());
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = segment;
}

/// Lane `l`, whose held segment does not play `time`: the next segment when it does (at
/// frame rate it is the one), else the segment located anew by one multiplication.
#[inline(always)]
fn relocate(
    lanes: &mut HotLanes,
    l: usize,
    cold: &mut Cold,
    layouts: &Layouts,
    walker: &Walker,
    time: f64,
) -> WalkerMotion {
    let s = time - lanes.base[l];
    if cold.at < cold.stop {
        let segments = &layouts.get(cold.layout).segments;
        let (next, end) = (segments[cold.at as usize], segments[cold.at as usize + 1].t0);
        if s >= next.t0 && s < end {
            lanes.hold(l, next, end);
            cold.at += 1;
            return motion_at(&next, s);
        }
    }
    locate(lanes, l, cold, layouts, walker, s)
}

/// Lane `l`, whose held segment and the next do not play patch time `s`: the segment
/// located anew by one multiplication, held (with the ones after it) when it plays `s`
/// unclamped.
#[cold]
#[inline(never)]
fn locate(lanes: &mut HotLanes, l: usize, cold: &mut Cold, layouts: &Layouts, walker: &Walker, s: f64) -> WalkerMotion {
    let layout = layouts.get(cold.layout);
    let track = &layout.tracks[walker.trajectory as usize];
    let (i, clamped) = layout.locate(track, s);
    let played = layout.segments[i];
    let end = layout.segments[i + 1].t0;
    if s >= played.t0 && s < end {
        lanes.hold(l, played, end);
        (cold.at, cold.stop) = (i as u32 + 1, track.first + track.last + 1);
    }
    motion_at(&played, clamped)
}

/// `segment`'s motion at patch time `s` (`Segment::at`, the arithmetic the lanes repeat).
#[inline(always)]
fn motion_at(segment: &Segment, s: f64) -> WalkerMotion {
    let (local, velocity) = segment.at(s);
    WalkerMotion { local, velocity }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The lanes against a plain vector of what each cursor was given, through pushes,
    /// resets and removals from anywhere: walker `i` is always lane `i % LANES` of block
    /// `i / LANES`, and lanes past the last walker never play.
    #[test]
    fn lanes_follow_the_walkers_through_pushes_and_removals() {
        let (mut cursors, mut model) = (Cursors::default(), Vec::new());
        // Each operation gives its cursor the step's number as its base and layout.
        for step in 0..2000u32 {
            // A fixed, uneven mix: more pushes than removals at first, then the reverse.
            let r = step.wrapping_mul(2_654_435_761) >> 7;
            let grow = step < 1200;
            if model.is_empty() || r % 5 < if grow { 3 } else { 1 } {
                cursors.push(f64::from(step), step);
                model.push(step);
            } else if r % 5 == 3 {
                let i = r as usize % model.len();
                cursors.reset(i, f64::from(step), step);
                model[i] = step;
            } else {
                let i = r as usize % model.len();
                cursors.swap_remove(i);
                model.swap_remove(i);
            }
            assert_eq!(cursors.len(), model.len());
            assert_eq!(cursors.hot.len(), model.len().div_ceil(LANES), "step {step}");
            for (i, &m) in model.iter().enumerate() {
                assert_eq!(cursors.hot[i / LANES].base[i % LANES], f64::from(m), "step {step}, walker {i}");
                assert_eq!(cursors.cold[i].layout, m, "step {step}, walker {i}");
            }
            for i in model.len()..cursors.hot.len() * LANES {
                assert!(cursors.hot[i / LANES].base[i % LANES].is_nan(), "step {step}: lane {i} past the end plays");
            }
        }
    }
}
