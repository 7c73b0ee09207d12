//! A finished crowd patch and what it holds: its faces, static and endogenous objects and
//! trajectories, and how the runtime plays it ([`Patch::walkers_at`]).
//!
//! * **Faces.** Faces `0..n` are the polygon's edges (face `i` = vertex `i` → `i + 1`, interior
//!   on the left). Each holds its edge's pattern and `reversed`: the patch walks the edge
//!   against the pattern's canonical direction (`u` mirrored, sides swapped). Faces after `n`
//!   are **portals**: doors inside the patch (a building's entrances) with their own pattern,
//!   where walkers appear and disappear. They are our answer to "a large obstacle with two
//!   entrances where people go in and come out": the door is an internal boundary of the
//!   patch, so Σ in = Σ out still holds over faces and portals, and periodicity is untouched.
//!   A portal has no neighbour: no ghosts, no face clearance (its door has obstacle clearance).
//! * **Trajectories** are piecewise linear in patch time, their interior knots on the phase
//!   grid (see `trajectory`). Every walker present at phase sample `j`, whatever lap it is on,
//!   has a knot exactly there, so the state played at `T` is `{ trajectory(phase(T) + kπ) }`,
//!   a function of the phase only: τ(0) = τ(π) by construction.
//! * **Endogenous objects** are closed sample loops over one period (π / laps for a loop run
//!   several times): closed by construction.
//! * Positions are patch-local `f32`, times `f64` (boundary times are checked to 1e-9 s). A
//!   patch knows nothing of its place in the world: a world offset (f64) is added downstream,
//!   so a patch 10⁷ m away plays exactly the local motion (regression test).

use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::trajectory::{IoRef, MAX_PERIODS, Trajectory};
use crate::geom::ConvexPolygon;
use crate::limits::WalkerLimits;
use crate::pattern::{IoPoint, Pattern, Side};
use crate::time::{PhaseGrid, phase};

/// A face of a patch seen through its pattern. Faces `0..polygon.len()` are the polygon's
/// edges (face i runs from vertex i to i + 1); later faces are *portals*: doors inside the
/// patch (a building's entrances) where walkers appear and disappear.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Face {
    /// Start and end as the patch walks the face, interior (walkable side) on the left.
    pub a: Vec2,
    /// End of the face as the patch walks it, patch-local metres.
    pub b: Vec2,
    /// The face's pattern in its canonical direction (an edge's is shared with the neighbour
    /// patch, see `reversed`), made for this face's length and the patch's period.
    pub pattern: Pattern,
    /// The pattern's canonical direction runs b → a (the neighbour owns the forward one):
    /// its `u` is mirrored and its sides swapped for this patch.
    pub reversed: bool,
}

impl Face {
    /// Unit normal pointing into the patch.
    #[must_use]
    pub fn inward_normal(&self) -> Vec2 {
        (self.b - self.a).perp().normalize_or_zero()
    }

    /// Length of the face, metres.
    #[must_use]
    pub fn length(&self) -> f32 {
        self.a.distance(self.b)
    }

    /// Whether crossing `p` enters this patch.
    #[must_use]
    pub fn is_input(&self, p: &IoPoint) -> bool {
        (p.toward == Side::Left) != self.reversed
    }

    /// Patch-local position of crossing `p`.
    #[must_use]
    pub fn position(&self, p: &IoPoint) -> Vec2 {
        let len = self.length();
        if len <= 0.0 {
            return self.a;
        }
        let u = if self.reversed { len - p.u } else { p.u };
        self.a + (self.b - self.a) * (u / len)
    }

    /// Velocity of a walker at crossing `p` (along the normal, into or out of the patch).
    #[must_use]
    pub fn crossing_velocity(&self, p: &IoPoint) -> Vec2 {
        let n = self.inward_normal() * p.speed;
        if self.is_input(p) { n } else { -n }
    }
}

/// A footprint in patch-local coordinates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Outline {
    /// A disc.
    Circle {
        /// Centre, patch-local metres.
        centre: Vec2,
        /// Radius, metres.
        radius: f32,
    },
    /// Counter-clockwise polygon (convex or not).
    Polygon(Vec<Vec2>),
}

/// An obstacle that never moves: bench, lamp, tree, bin, building.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StaticObject {
    /// What it is: the catalogue's name for it, or the template's name of a fixed obstacle.
    pub kind: String,
    /// Its footprint as placed: walkers keep a body radius from it.
    pub shape: Outline,
}

/// An object that moves inside the patch on a closed loop of period π / `laps`.
/// `samples[j]` is its position at `j · π / samples.len()`; the loop closes by construction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EndogenousObject {
    /// Name of the object in the catalogue.
    pub kind: String,
    /// Body radius, metres: walkers keep their own radius plus this from its position.
    pub radius: f32,
    /// How many times the loop runs per period (≥ 1); `samples` already hold every lap.
    pub laps: u32,
    /// Positions over one period, evenly spaced in time, patch-local metres (one for a
    /// seated person).
    pub samples: Vec<Vec2>,
}

impl EndogenousObject {
    /// Position at absolute or patch time `t`.
    #[must_use]
    pub fn position(&self, t: f64, period: f64) -> Vec2 {
        let n = self.samples.len();
        if n == 0 {
            return Vec2::NAN;
        }
        if n == 1 {
            return self.samples[0];
        }
        let x = phase(t, period) / period * n as f64;
        let i = (x.floor() as usize).min(n - 1);
        let a = (x - i as f64) as f32;
        self.samples[i].lerp(self.samples[(i + 1) % n], a)
    }

    /// Knot times and points over one period, closing point included.
    #[must_use]
    pub fn closed_track(&self, period: f64) -> (Vec<f64>, Vec<Vec2>) {
        let n = self.samples.len().max(1);
        let times = (0..=n).map(|j| j as f64 * period / n as f64).collect();
        let mut points = self.samples.clone();
        if let Some(&first) = self.samples.first() {
            points.push(first);
        }
        (times, points)
    }
}

/// One walker present at some time: which trajectory, which lap of it (0 for the first
/// period after its input), where and how fast.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkerState {
    /// Index of its trajectory in [`Patch::trajectories`].
    pub trajectory: u32,
    /// Whole periods added to the phase to reach its patch time: phase + lap · π.
    pub lap: u32,
    /// Patch-local position, metres.
    pub position: Vec2,
    /// Velocity, m/s (that of the trajectory segment it is on).
    pub velocity: Vec2,
}

/// A finished crowd patch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Patch {
    /// Name of the patch template it was generated from.
    pub template: String,
    /// Seed of the input it was generated from.
    pub seed: u64,
    /// The phase grid: period π and steps; interior trajectory knots lie on it.
    pub grid: PhaseGrid,
    /// Walker limits it was generated with and is verified against.
    pub limits: WalkerLimits,
    /// Its shape, patch-local metres.
    pub polygon: ConvexPolygon,
    /// The polygon's faces in order (face `i` = vertex `i` → `i + 1`), then the portals.
    pub faces: Vec<Face>,
    /// Obstacles that never move (fixed obstacles first).
    pub statics: Vec<StaticObject>,
    /// Objects that move on closed loops inside the patch.
    pub endogenous: Vec<EndogenousObject>,
    /// The exogenous trajectories: one per input crossing, each ending at an output crossing.
    pub trajectories: Vec<Trajectory>,
}

impl Patch {
    /// The period π, seconds.
    #[must_use]
    pub fn period(&self) -> f64 {
        self.grid.period
    }

    /// The crossing a reference points at, if it exists.
    #[must_use]
    pub fn io(&self, r: IoRef) -> Option<(&Face, &IoPoint)> {
        let face = self.faces.get(usize::from(r.face))?;
        let point = face.pattern.points.get(usize::from(r.point))?;
        Some((face, point))
    }

    /// Every crossing of the patch: (reference, is input).
    pub fn crossings(&self) -> impl Iterator<Item = (IoRef, bool)> + '_ {
        self.faces.iter().enumerate().flat_map(|(f, face)| {
            face.pattern
                .points
                .iter()
                .enumerate()
                .map(move |(p, point)| (IoRef { face: f as u16, point: p as u16 }, face.is_input(point)))
        })
    }

    /// The walkers present at time `t` (absolute f64 seconds; only its phase matters; a
    /// walker is present on `[t_start, t_end)`, so at a border it belongs to one patch),
    /// written into `out` (cleared first) so that a frame loop allocates nothing.
    pub fn walkers_at(&self, t: f64, out: &mut Vec<WalkerState>) {
        out.clear();
        let period = self.period();
        let p = phase(t, period);
        for (i, tr) in self.trajectories.iter().enumerate() {
            // A verified trajectory spans at most `MAX_PERIODS`; the cap keeps a damaged one
            // from looping for ever.
            for lap in 0..=MAX_PERIODS as u32 + 1 {
                let s = p + f64::from(lap) * period;
                if s >= tr.t_end {
                    break;
                }
                if s >= tr.t_start {
                    let (position, velocity) = tr.sample(s, &self.grid);
                    out.push(WalkerState { trajectory: i as u32, lap, position, velocity });
                }
            }
        }
    }

    /// Mean number of walkers present (Σ durations / π).
    #[must_use]
    pub fn mean_walkers_present(&self) -> f64 {
        self.trajectories.iter().map(Trajectory::duration).sum::<f64>() / self.period()
    }
}

impl Outline {
    /// A circle holding the shape: (centre, radius).
    #[must_use]
    pub fn bounding_circle(&self) -> (Vec2, f32) {
        match self {
            Outline::Circle { centre, radius } => (*centre, *radius),
            Outline::Polygon(v) => {
                let c = v.iter().copied().sum::<Vec2>() / v.len().max(1) as f32;
                (c, v.iter().map(|p| p.distance(c)).fold(0.0, f32::max))
            }
        }
    }

    /// Distance from the segment `a`–`b` to this shape's boundary-or-inside (0 if touching).
    #[must_use]
    pub fn segment_distance(&self, a: glam::DVec2, b: glam::DVec2) -> f64 {
        match self {
            Outline::Circle { centre, radius } => {
                (crate::geom::point_segment_distance(centre.as_dvec2(), a, b) - f64::from(*radius)).max(0.0)
            }
            Outline::Polygon(v) => crate::geom::segment_polygon_distance(a, b, v),
        }
    }

    /// Distance from a point to this shape (0 inside).
    #[must_use]
    pub fn point_distance(&self, p: Vec2) -> f32 {
        self.segment_distance(p.as_dvec2(), p.as_dvec2()) as f32
    }

    /// Distance between two shapes (0 where they touch or overlap).
    #[must_use]
    pub fn distance(&self, other: &Outline) -> f32 {
        match (self, other) {
            (Outline::Circle { centre, radius }, s) | (s, Outline::Circle { centre, radius }) => {
                (s.point_distance(*centre) - radius).max(0.0)
            }
            (Outline::Polygon(a), Outline::Polygon(b)) => {
                let n = b.len();
                (0..n)
                    .map(|i| self.segment_distance(b[i].as_dvec2(), b[(i + 1) % n].as_dvec2()) as f32)
                    .fold(f32::INFINITY, f32::min)
                    .min(if a.is_empty() || b.is_empty() { f32::INFINITY } else { other.point_distance(a[0]) })
            }
        }
    }

    /// Closest point of the shape's boundary to `p`, and whether `p` is inside.
    #[must_use]
    pub fn closest_boundary_point(&self, p: Vec2) -> (Vec2, bool) {
        match self {
            Outline::Circle { centre, radius } => {
                let d = p - *centre;
                let dir = d.try_normalize().unwrap_or(Vec2::X);
                (*centre + dir * *radius, d.length() < *radius)
            }
            Outline::Polygon(v) => {
                let n = v.len();
                let mut best = (Vec2::NAN, f32::INFINITY);
                for i in 0..n {
                    let (a, b) = (v[i], v[(i + 1) % n]);
                    let ab = b - a;
                    let l2 = ab.length_squared();
                    let t = if l2 > 0.0 { ((p - a).dot(ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
                    let q = a + ab * t;
                    let d = q.distance_squared(p);
                    if d < best.1 {
                        best = (q, d);
                    }
                }
                (best.0, crate::geom::point_in_polygon(p.as_dvec2(), v))
            }
        }
    }
}
