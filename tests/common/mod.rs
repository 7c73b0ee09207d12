//! Helpers shared by the integration tests: hand-made patterns and patch inputs.
#![allow(dead_code)]

pub mod cli;

use crowdpatch::geom::ConvexPolygon;
use crowdpatch::patch::{GenerateError, GenerationConfig, Patch, PatchInput, generate, verify};
use crowdpatch::pattern::{IoPoint, Pattern, Side};
use crowdpatch::template::{DataSet, FaceRule, KindTag, PatchTemplate};
use glam::Vec2;

pub const PERIOD: f64 = 10.0;

pub fn data() -> DataSet {
    DataSet::embedded().expect("the embedded data loads")
}

/// A template that accepts every pattern kind on every face and places no objects.
pub fn open_template() -> PatchTemplate {
    PatchTemplate {
        name: "open".into(),
        description: String::new(),
        polygon: vec![Vec2::ZERO, Vec2::X, Vec2::Y],
        faces: vec![],
        other_faces: FaceRule {
            kinds: vec![KindTag::Empty, KindTag::OneWay, KindTag::Space, KindTag::Time, KindTag::Random],
            patterns: vec!["street_random".into()],
            reversed: None,
        },
        fixed: vec![],
        portals: vec![],
        statics: vec![],
        endogenous: vec![],
    }
}

/// A hand-made pattern (named like a shipped spec so kind checks pass).
pub fn pattern(length: f32, points: &[(f32, f64, Side)]) -> Pattern {
    Pattern {
        name: "street_random".into(),
        variant: 0,
        length,
        period: PERIOD,
        points: points.iter().map(|&(u, t, toward)| IoPoint { u, t, toward, speed: 1.3 }).collect(),
    }
}

pub fn empty(length: f32) -> Pattern {
    Pattern::empty(length, PERIOD)
}

/// Patch input for `polygon` with the given face patterns, all in canonical orientation.
pub fn input(polygon: ConvexPolygon, faces: Vec<Pattern>, seed: u64) -> PatchInput {
    PatchInput { polygon, faces: faces.into_iter().map(|p| (p, false)).collect(), portals: vec![], seed }
}

/// Generates and, when it succeeds, checks that the result verifies.
pub fn generate_checked(input: &PatchInput, template: &PatchTemplate, data: &DataSet) -> Result<Patch, GenerateError> {
    let result = generate(input, template, data, &GenerationConfig::default());
    if let Ok(patch) = &result {
        let report = verify(patch);
        assert!(report.is_ok(), "a generated patch must verify: {:?}", report.violations.first());
    }
    result
}

/// A five-sided cell: its bottom side (face 0, from the origin) turns at (8, 0) into face 1,
/// which ends at `corner`; then (16 or `corner.x`, 8) and (0, 8). For crossings next to an
/// obtuse or a flat vertex.
pub fn bent_cell(corner: Vec2) -> ConvexPolygon {
    let top = Vec2::new(corner.x, 8.0);
    ConvexPolygon::new(vec![Vec2::ZERO, Vec2::new(8.0, 0.0), corner, top, Vec2::new(0.0, 8.0)]).expect("convex")
}

/// One walker's faces for [`bent_cell`]: an input at `u_in` on face 0 (t = 1 s), an output at
/// `u_out` on face 3 (t = 7 s), every other face empty.
pub fn one_walker_faces(poly: &ConvexPolygon, u_in: f32, u_out: f32) -> Vec<Pattern> {
    let len = |i: usize| {
        let (a, b) = poly.face(i);
        a.distance(b)
    };
    (0..poly.len())
        .map(|i| match i {
            0 => pattern(len(0), &[(u_in, 1.0, Side::Left)]),
            3 => pattern(len(3), &[(u_out, 7.0, Side::Right)]),
            _ => empty(len(i)),
        })
        .collect()
}
