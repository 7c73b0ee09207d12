//! Landmarks of the body shape that follow from the proportions alone: where the body builder
//! puts the head and how deep it makes the chest. Their own file because the accessories sit
//! on them too, and the body already depends on the accessories (its template lists them).

use glam::Vec3;

use super::skeleton::{HumanKind, Proportions};

/// Centre of the head ellipsoid (the accessories sit relative to it).
#[must_use]
pub fn head_centre(p: &Proportions) -> Vec3 {
    Vec3::new(0.0, p.height - 1.05 * p.head_radius, 0.01 * p.height / 1.78)
}

/// Half depth of the chest (the backpack rests on it).
#[must_use]
pub fn chest_half_depth(kind: HumanKind, p: &Proportions) -> f32 {
    let s = p.height / 1.78;
    let bust = if kind == HumanKind::Woman { 0.01 } else { 0.0 };
    (0.1 + bust) * s * p.girth
}
