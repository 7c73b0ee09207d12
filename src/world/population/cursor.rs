//! What evaluating one walker reads: the [`Cursor`] holding the segment it plays.

use glam::Vec2;

use super::layout::{Layout, Layouts};
use crate::patch::Segment;

/// What evaluating one walker reads, beside `walkers` (same order). It holds the segment
/// the walker plays and the one after it: a frame plays a held segment, so evaluation
/// streams through `walkers` and `cursors` and reads no slot; the walkers whose segment
/// ended (one in six at 60 frames/s and a 0.1 s step) move on to the held next one and
/// fetch the one after it, which nothing in the frame waits for.
#[derive(Clone, Copy, Debug)]
pub(super) struct Cursor {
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
    pub(super) slot: u32,
    /// Where `next` lies in the layout's `segments`, and the track's last segment there
    /// (`u32::MAX`: nothing held yet).
    index: u32,
    last: u32,
}

impl Cursor {
    /// A cursor for lap `base` of a walker in `slot` with `layout`, holding no segment yet.
    pub(super) fn new(base: f64, layout: u32, slot: u32) -> Self {
        let none = Segment::still(f64::INFINITY, Vec2::NAN);
        Self { base, segment: none, next: none, after: f64::NEG_INFINITY, layout, slot, index: u32::MAX, last: 0 }
    }

    /// Position and velocity of trajectory `k` at absolute time `time`: from the held
    /// segment when it plays that time, else from the next, else located anew.
    #[inline]
    pub(super) fn play(&mut self, layouts: &Layouts, k: u32, time: f64) -> (Vec2, Vec2) {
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
