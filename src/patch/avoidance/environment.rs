//! What the walkers avoid, prepared once per patch: the polygon, static and endogenous
//! obstacles, and the *ghosts* (the neighbours' walkers held just across the faces), with the
//! ghosts indexed by phase interval for the solver.

use glam::Vec2;

use crate::geom::ConvexPolygon;
use crate::limits::WalkerLimits;
use crate::patch::config::GenerationConfig;
use crate::patch::patch::{EndogenousObject, Outline};
use crate::time::PhaseGrid;

/// Everything the walkers avoid, prepared once per patch.
pub(crate) struct Environment<'a> {
    pub(super) polygon: &'a ConvexPolygon,
    pub(super) obstacles: &'a [Outline],
    pub(super) obstacle_bounds: Vec<(Vec2, f32)>,
    /// Endogenous objects' positions at every phase sample 0..=N, and their radii.
    pub(super) endogenous: Vec<(f32, Vec<Vec2>)>,
    /// The neighbours' walkers held just across the faces (see [`Ghost`]).
    pub(super) ghosts: Vec<Ghost>,
    pub(super) grid: PhaseGrid,
    pub(super) limits: WalkerLimits,
    pub(super) margin: f32,
    pub(super) smoothing: f32,
}

/// A *ghost*: the part of a crossing walker that lies on the other side of a polygon face
/// (the neighbour patch's walker, held on the edge normal), a moving obstacle present only
/// during `[t0, t1]` and its shifts by whole periods. Times are those of the owner's own
/// crossing (absolute, like the owner's chain): the owner's instance is shift 0, and there
/// it is the owner itself, not an obstacle.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Ghost {
    pub t0: f64,
    pub t1: f64,
    /// Position at `t0` and the (constant) velocity.
    pub p0: Vec2,
    pub velocity: Vec2,
    /// Index of the chain whose input or output this crossing is.
    pub owner: usize,
}

impl<'a> Environment<'a> {
    pub fn new(
        polygon: &'a ConvexPolygon,
        obstacles: &'a [Outline],
        endogenous: &[EndogenousObject],
        ghosts: Vec<Ghost>,
        grid: &PhaseGrid,
        limits: &WalkerLimits,
        config: &GenerationConfig,
    ) -> Self {
        let n = grid.steps as i64;
        let endogenous = endogenous
            .iter()
            .map(|o| (o.radius, (0..=n).map(|j| o.position(grid.time(j), grid.period)).collect()))
            .collect();
        Self {
            polygon,
            obstacles,
            obstacle_bounds: obstacles.iter().map(Outline::bounding_circle).collect(),
            endogenous,
            ghosts,
            grid: *grid,
            limits: *limits,
            margin: config.clearance_margin,
            smoothing: config.smoothing,
        }
    }
}

/// One phase interval of a ghost: the interval's absolute grid index in the ghost's own
/// instance, the ghost's line through the interval (at its two ends) and the part of the
/// interval (fractions of the step) during which it is present.
#[derive(Clone, Copy, Debug)]
pub(super) struct GhostStep {
    pub(super) owner: usize,
    pub(super) g: i64,
    pub(super) b: [Vec2; 2],
    pub(super) span: [f32; 2],
}

/// For each phase interval, the ghosts present during part of it.
pub(super) fn ghost_buckets(ghosts: &[Ghost], grid: &PhaseGrid) -> Vec<Vec<GhostStep>> {
    let mut b = vec![Vec::new(); grid.steps as usize];
    let h = grid.step();
    for g in ghosts {
        if !(g.t0.is_finite() && g.t1.is_finite() && g.t1 >= g.t0) {
            continue;
        }
        // Intervals [time(j), time(j + 1)] that meet [t0, t1] (a ghost is short: a few steps).
        let lo = grid.floor_index(g.t0);
        let hi = grid.ceil_index(g.t1).max(lo + 1);
        for j in lo..hi.min(lo + i64::from(grid.steps)) {
            let tau = grid.time(j);
            let at = |t: f64| g.p0 + g.velocity * (t - g.t0) as f32;
            let span = [((g.t0 - tau) / h).clamp(0.0, 1.0) as f32, ((g.t1 - tau) / h).clamp(0.0, 1.0) as f32];
            b[grid.phase_index(j)].push(GhostStep { owner: g.owner, g: j, b: [at(tau), at(tau + h)], span });
        }
    }
    b
}
