//! The crossings of a patch as generation uses them (book 7.7.3, before pairing): where, when
//! and how fast each walker crosses, how long it is held on the edge normal, and the check
//! that held crossings never meet each other nor another crossing's ghost.
//!
//! **C¹ borders.** A walker is *held* on the edge normal at the pattern's speed from its
//! crossing for at least `crossing_hold` (default 0.2 s) and a body radius (+ 5 cm) deep, up to
//! the next grid knot. The neighbour's trajectory holds the same line on its side, so position
//! *and* velocity are continuous across the border (the book only asks C⁰). A hold must stay
//! inside the patch and a body radius from every other face's *line* along its whole stretch,
//! so a crossing next to an acute corner, or nearer a flat vertex than r / sin θ, cannot be
//! used (`GenerateError::CrossingLeavesPatch`). Held walkers cannot dodge, so no
//! two held crossings of the patch may meet, nor a held crossing another one's ghost (across
//! corners too): `GenerateError::CrossingsCollide`.

use glam::{DVec2, Vec2};

use super::config::GenerationConfig;
use super::error::GenerateError;
use super::patch::Face;
use super::trajectory::IoRef;
use crate::geom::{ConvexPolygon, Motion, closest_approach};
use crate::time::PhaseGrid;

/// How far from a patch vertex a crossing must lie for generation to accept it (else
/// `GenerateError::CrossingLeavesPatch`): a walker held `s` from a vertex of interior angle θ
/// (between `to_prev` and `to_next`, the directions to the neighbouring vertices) is `s · sin θ`
/// from the next face's line, less `depth · cos θ` deeper in at an acute vertex (a hold
/// reaches at most 0.6 m deep), and must keep a body radius `radius` (+ 1 cm) from it.
/// Infinite for a vertex that does not turn.
#[must_use]
pub fn corner_margin(to_prev: DVec2, to_next: DVec2, radius: f64) -> f64 {
    let (a, b) = (to_prev.normalize_or_zero(), to_next.normalize_or_zero());
    let (sin, cos) = (a.perp_dot(b).abs(), a.dot(b));
    if sin <= 1e-3 { f64::INFINITY } else { (radius + 0.01 + HOLD_DEPTH * cos.max(0.0)) / sin }
}

/// How deep a hold reaches for [`corner_margin`], metres: a body radius (+ 5 cm), then at
/// most one grid step.
const HOLD_DEPTH: f64 = 0.6;

/// A crossing seen from the patch: where, when, with which velocity.
#[derive(Clone, Copy, Debug)]
pub(super) struct Crossing {
    pub at: IoRef,
    pub position: Vec2,
    pub velocity: Vec2,
    pub t: f64,
    /// How long the walker is held on the normal inside the patch, s.
    pub hold: f64,
}

/// A crossing's held stretch as a linear motion (times, positions) and its (face, point).
type HeldCrossing = ([f64; 2], [Vec2; 2], (usize, usize));

/// How long a crossing's ghost lasts (the walker a body radius and 5 cm deep on the other
/// side of the face), s; the same depth as verify's.
pub(super) fn ghost_time(r: f32, speed: f32) -> f64 {
    if speed > 0.0 { f64::from(r + 0.05) / f64::from(speed) } else { 0.0 }
}

/// Crossings, with how long each is held on the normal: long enough to be a body radius
/// deep, and never leaving the patch (a crossing next to an acute corner cannot be used).
/// Held, a walker is exempt from its own face's clearance only: it keeps a body radius
/// from every other face's line all along the hold (checked at the crossing and at both
/// possible ends of the hold: the distance to a line is linear along it).
/// Returns the inputs and the outputs.
pub(super) fn crossings(
    faces: &[Face],
    polygon: &ConvexPolygon,
    grid: &PhaseGrid,
    config: &GenerationConfig,
) -> Result<(Vec<Crossing>, Vec<Crossing>), GenerateError> {
    let r = config.limits.radius;
    let mut ins = Vec::new();
    let mut outs = Vec::new();
    for (fi, f) in faces.iter().enumerate() {
        for (pi, p) in f.pattern.points.iter().enumerate() {
            let hold = config.crossing_hold.max(f64::from(r + 0.05) / f64::from(p.speed));
            let position = f.position(p);
            let inward = f.inward_normal();
            // The distance to a line is linear along the hold: its ends are exact. Other
            // faces' *lines*, not segments: next to a flat vertex a segment's end is far
            // while its line — beyond which the neighbour's walkers keep a body radius —
            // passes within reach (three patches at an obtuse vertex).
            for depth_time in [0.0, hold, hold + grid.step()] {
                let end = position + inward * (p.speed * depth_time as f32);
                let others = (0..polygon.len())
                    .filter(|&j| j != fi)
                    .map(|j| polygon.face_distance(j, end))
                    .fold(f32::INFINITY, f32::min);
                let own_ok = depth_time == 0.0 || fi >= polygon.len() || polygon.face_distance(fi, end) >= r - 1e-4;
                if others < r || !own_ok {
                    return Err(GenerateError::CrossingLeavesPatch { face: fi, point: pi, hold });
                }
            }
            let c = Crossing {
                at: IoRef { face: fi as u16, point: pi as u16 },
                position,
                velocity: f.crossing_velocity(p),
                t: p.t,
                hold,
            };
            if f.is_input(p) { ins.push(c) } else { outs.push(c) }
        }
    }
    Ok((ins, outs))
}

/// Held crossings must not meet each other, on the same face or across a corner, nor the
/// ghost of another crossing (its walker held on the neighbour's side of a face, see
/// `verify`): a held walker cannot dodge it.
pub(super) fn held_apart(
    ins: &[Crossing],
    outs: &[Crossing],
    polygon: &ConvexPolygon,
    grid: &PhaseGrid,
    r: f32,
) -> Result<(), GenerateError> {
    let period = grid.period;
    let held: Vec<HeldCrossing> = ins
        .iter()
        .map(|c| (c, true))
        .chain(outs.iter().map(|c| (c, false)))
        .map(|(c, is_in)| {
            // The hold as the grid rounds it (an output's end is congruent to its crossing
            // time modulo the period, which the grid divides), and 0.3 s in which the walker
            // is barely free yet (the bound hold + h rejected one more street input in 40 at
            // h = 0.4 s and at 0.2 s, for crossings that never meet).
            let rounded = if is_in {
                grid.time(grid.ceil_index(c.t + c.hold)) - c.t
            } else {
                c.t - grid.time(grid.floor_index(c.t - c.hold))
            };
            let h = (rounded + 0.3) as f32;
            let id = (usize::from(c.at.face), usize::from(c.at.point));
            if is_in {
                ([c.t, c.t + f64::from(h)], [c.position, c.position + c.velocity * h], id)
            } else {
                ([c.t - f64::from(h), c.t], [c.position - c.velocity * h, c.position], id)
            }
        })
        .collect();
    // Nor the ghost of another crossing (its walker held on the neighbour's side of a face,
    // see `verify`): a held walker cannot dodge it.
    let ghosts: Vec<HeldCrossing> = ins
        .iter()
        .map(|c| (c, true))
        .chain(outs.iter().map(|c| (c, false)))
        .filter(|(c, _)| usize::from(c.at.face) < polygon.len())
        .map(|(c, is_in)| {
            let g = ghost_time(r, c.velocity.length());
            let id = (usize::from(c.at.face), usize::from(c.at.point));
            let depth = c.velocity * g as f32;
            if is_in {
                ([c.t - g, c.t], [c.position - depth, c.position], id)
            } else {
                ([c.t, c.t + g], [c.position, c.position + depth], id)
            }
        })
        .collect();
    let longest = held.iter().chain(&ghosts).map(|h| h.0[1] - h.0[0]).fold(0.0, f64::max);
    let shifts = (2.0 * longest / period).ceil() as i32 + 1;
    let apart = f64::from(2.0 * r + 0.05);
    let meet = |a: &HeldCrossing, b: &HeldCrossing| -> Result<(), GenerateError> {
        // Quick reject: the two stretches' bounding circles are farther apart than that.
        let (ca, cb) = ((a.1[0] + a.1[1]) * 0.5, (b.1[0] + b.1[1]) * 0.5);
        let reach = 0.5 * (a.1[0].distance(a.1[1]) + b.1[0].distance(b.1[1])) + apart as f32 + 1e-3;
        if ca.distance_squared(cb) > reach * reach {
            return Ok(());
        }
        for k in -shifts..=shifts {
            let ma = Motion { times: &a.0, points: &a.1, shift: 0.0 };
            let mb = Motion { times: &b.0, points: &b.1, shift: f64::from(k) * period };
            if let Some((d, _)) = closest_approach(ma, mb)
                && d < apart
            {
                return Err(GenerateError::CrossingsCollide { a: a.2, b: b.2, distance: d });
            }
        }
        Ok(())
    };
    for (i, a) in held.iter().enumerate() {
        for b in &held[i + 1..] {
            meet(a, b)?;
        }
        for b in ghosts.iter().filter(|b| b.2 != a.2) {
            meet(a, b)?;
        }
    }
    Ok(())
}
