//! A crossing as verify computes it, from the polygon and the pattern alone, and how long a
//! crossing is held on the edge normal.

use glam::DVec2;

use super::tolerance::HOLD_DEPTH;
use crate::patch::patch::{Face, Patch};

/// A crossing as verify computes it, from the polygon and the pattern alone (deliberately
/// not with `Face::position`: a bug shared with the generator would hide itself).
pub(super) struct CrossingGeometry {
    pub(super) position: DVec2,
    pub(super) velocity: DVec2,
    pub(super) is_input: bool,
}

pub(super) fn crossing_geometry(
    patch: &Patch,
    face_index: usize,
    face: &Face,
    p: &crate::pattern::IoPoint,
) -> CrossingGeometry {
    let (a, b) = if face_index < patch.polygon.len() { patch.polygon.face(face_index) } else { (face.a, face.b) };
    let (a, b) = (a.as_dvec2(), b.as_dvec2());
    let len = a.distance(b);
    let along = if len > 0.0 { (b - a) / len } else { DVec2::ZERO };
    let u = if face.reversed { len - f64::from(p.u) } else { f64::from(p.u) };
    let inward = DVec2::new(-along.y, along.x);
    let is_input = (p.toward == crate::pattern::Side::Left) != face.reversed;
    let speed = f64::from(p.speed);
    CrossingGeometry {
        position: a + along * u,
        velocity: if is_input { inward * speed } else { -inward * speed },
        is_input,
    }
}

/// How long a crossing at `speed` is held on the edge normal at least: until the walker is a
/// body radius and [`HOLD_DEPTH`] deep (generation rounds this up to the phase grid; beyond
/// this depth the face clearance holds anyway, so no slack is needed for the rounding).
pub(super) fn held_for(r: f64, speed: f32) -> f64 {
    let speed = f64::from(speed);
    if speed > 0.0 { (r + HOLD_DEPTH) / speed } else { 0.0 }
}
