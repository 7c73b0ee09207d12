//! The population's public data types: a placed patch, a walker and its view, the counts.

use std::sync::Arc;

use glam::{DVec2, Vec2};

use crate::patch::Patch;

/// A patch placed in the world, ready to join the population.
#[derive(Clone, Debug)]
pub struct Placed {
    /// World-unique id of the patch (a street cell's key, a city cell's index).
    pub id: u64,
    /// The patch, shared: every street cell of one key holds the same one.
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
    /// Stable id, kept across hand-offs; never reused by the population.
    pub id: u64,
    pub(super) slot: u32,
    /// Index of the trajectory in its patch's `trajectories`.
    pub trajectory: u32,
    /// Lap `n` of the instance: present on `[nπ + t_start, nπ + t_end)` of absolute time, its
    /// patch time is `T − nπ`.
    pub lap: i64,
}

/// What a frame plays for one walker: its patch-local position and velocity (16 bytes).
/// [`Population::play`](super::Population::play) writes one per walker, in the order of
/// [`Population::walkers`](super::Population::walkers), in [`MotionLanes`]; who the walker is
/// and where its patch lies change only when it moves on, so a frame does not write them (see
/// [`Played`](super::Played)).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WalkerMotion {
    /// Patch-local position (f32): world = the patch's origin + local.
    pub local: Vec2,
    /// Velocity, m/s (patch axes are world axes: only the origin differs).
    pub velocity: Vec2,
}

/// Walkers played side by side: [`MotionLanes::LANES`] walkers' [`WalkerMotion`]s as
/// columns (16 bytes a walker), what [`Population::play`](super::Population::play) writes.
/// Walker `i` is lane `i % LANES` of block `i / LANES`; lanes past the last walker hold
/// nothing meaningful. A consumer that streams reads the columns;
/// [`Played::motion`](super::Played::motion) gives one walker's.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MotionLanes {
    /// Patch-local positions.
    pub x: [f32; MotionLanes::LANES],
    /// Patch-local y, metres, lane by lane.
    pub y: [f32; MotionLanes::LANES],
    /// Velocities.
    pub vx: [f32; MotionLanes::LANES],
    /// Velocity along y, m/s, lane by lane.
    pub vy: [f32; MotionLanes::LANES],
}

impl MotionLanes {
    /// Walkers per block.
    pub const LANES: usize = 8;

    /// Lane `l`'s motion.
    ///
    /// # Panics
    /// If `l ≥ LANES`.
    #[must_use]
    pub fn get(&self, l: usize) -> WalkerMotion {
        WalkerMotion { local: Vec2::new(self.x[l], self.y[l]), velocity: Vec2::new(self.vx[l], self.vy[l]) }
    }

    pub(super) fn set(&mut self, l: usize, m: WalkerMotion) {
        (self.x[l], self.y[l], self.vx[l], self.vy[l]) = (m.local.x, m.local.y, m.velocity.x, m.velocity.y);
    }
}

/// A walker's state at a time, in world and patch coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkerView {
    /// The walker's stable id ([`Walker::id`]).
    pub id: u64,
    /// Id of the patch it walks now ([`Placed::id`]).
    pub patch: u64,
    /// Index of the trajectory in that patch.
    pub trajectory: u32,
    /// Lap of the instance ([`Walker::lap`]).
    pub lap: i64,
    /// Patch-local position (f32) and the patch's origin (f64): world = origin + local.
    pub local: Vec2,
    /// World position of the patch's local origin (f64).
    pub origin: DVec2,
    /// Velocity, m/s.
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
    /// Walkers that went with a patch as it was evicted.
    pub evicted_with_patch: u64,
    /// Walkers handed to the neighbouring patch, keeping their id.
    pub handoffs: u64,
    /// Outputs that pointed at a loaded neighbour without a matching input (must stay 0).
    pub broken_links: u64,
}
