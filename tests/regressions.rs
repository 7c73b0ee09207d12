//! Named hard cases, kept as regression tests: each either generates a patch that verifies
//! or returns the typed error that names why. Never a panic, never NaN.

mod common;

use common::*;
use crowdpatch::geom::ConvexPolygon;
use crowdpatch::library::random_input;
use crowdpatch::patch::{GenerateError, GenerationConfig, PatchInput, generate};
use crowdpatch::pattern::{PatternError, PatternKind, PatternSpec, Side};
use glam::{DVec2, Vec2};

#[test]
fn sliver_triangle_1_to_1000() {
    let data = data();
    // 10 m base, 1 cm high.
    let tri = ConvexPolygon::new(vec![Vec2::ZERO, Vec2::new(10.0, 0.0), Vec2::new(5.0, 0.01)]).unwrap();
    let lens: Vec<f32> = (0..3)
        .map(|i| {
            let (a, b) = tri.face(i);
            a.distance(b)
        })
        .collect();
    // Walkers cannot cross it: the held crossing leaves the sliver at once.
    let faces =
        vec![pattern(lens[0], &[(5.0, 1.0, Side::Left)]), pattern(lens[1], &[(2.5, 4.0, Side::Right)]), empty(lens[2])];
    let err = generate_checked(&input(tri.clone(), faces, 1), &open_template(), &data).unwrap_err();
    assert!(matches!(err, GenerateError::CrossingLeavesPatch { .. }), "{err}");
    // Without crossings it is a valid (empty) patch.
    let faces = lens.iter().map(|l| empty(*l)).collect();
    let patch = generate_checked(&input(tri, faces, 1), &open_template(), &data).unwrap();
    assert!(patch.trajectories.is_empty());
}

#[test]
fn edge_shorter_than_a_walker_diameter() {
    let data = data();
    let spec = PatternSpec {
        name: "street_random".into(),
        description: String::new(),
        kind: PatternKind::Random { per_side: 1 },
        speed: (1.1, 1.5),
        end_margin: 0.3,
    };
    let err = spec.generate(0.5, PERIOD, 1, 0, 0.3).unwrap_err();
    assert!(matches!(err, PatternError::EdgeTooShort { .. }), "{err}");
    // A pentagon with a 0.5 m face: empty there, crossings elsewhere, still a patch.
    let poly = ConvexPolygon::new(vec![
        Vec2::new(0.0, 0.0),
        Vec2::new(8.0, 0.0),
        Vec2::new(8.0, 8.0),
        Vec2::new(0.5, 8.0),
        Vec2::new(0.0, 7.5),
    ])
    .unwrap();
    let len = |i: usize| {
        let (a, b) = poly.face(i);
        a.distance(b)
    };
    let faces = vec![
        pattern(len(0), &[(3.0, 1.0, Side::Left), (5.0, 6.0, Side::Right)]),
        pattern(len(1), &[(4.0, 3.0, Side::Left)]),
        pattern(len(2), &[(3.0, 8.0, Side::Left), (5.0, 2.0, Side::Right)]),
        empty(len(3)),
        pattern(len(4), &[(3.0, 5.0, Side::Right)]),
    ];
    let patch = generate_checked(&input(poly, faces, 3), &open_template(), &data).unwrap();
    assert_eq!(patch.trajectories.len(), 3);
}

#[test]
fn forty_walkers_in_an_8_m_square() {
    let data = data();
    let spec = PatternSpec {
        name: "street_dense".into(),
        description: String::new(),
        kind: PatternKind::Random { per_side: 10 },
        speed: (1.1, 1.5),
        end_margin: 0.8,
    };
    let sq = ConvexPolygon::rectangle(8.0, 8.0);
    let mut outcomes = Vec::new();
    for seed in 0..3u64 {
        let faces = (0..4).map(|i| spec.generate(8.0, PERIOD, seed * 10 + i, 0, 0.3).unwrap()).collect();
        match generate_checked(&input(sq.clone(), faces, seed), &open_template(), &data) {
            Ok(patch) => {
                assert_eq!(patch.trajectories.len(), 40);
                outcomes.push(format!("ok, {:.1} present", patch.mean_walkers_present()));
            }
            Err(
                e @ (GenerateError::InfeasibleDensity { .. }
                | GenerateError::Unresolved { .. }
                | GenerateError::CrossingsCollide { .. }
                | GenerateError::InfeasibleTrajectory { .. }),
            ) => outcomes.push(e.to_string()),
            Err(e) => panic!("unexpected error kind: {e}"),
        }
    }
    eprintln!("40 walkers in 64 m²: {outcomes:?}");
    // Hard, but not out of reach: at least one of the seeds must give a valid patch.
    assert!(outcomes.iter().any(|o| o.starts_with("ok")), "no 40-walker patch: {outcomes:?}");
}

#[test]
fn input_and_output_at_the_same_corner() {
    let data = data();
    let sq = ConvexPolygon::rectangle(8.0, 8.0);
    // Face 0 ends at corner (8, 0), face 1 starts there: in at u = 7.6 on face 0, out at
    // u = 0.4 on face 1, five seconds apart.
    let faces =
        vec![pattern(8.0, &[(7.6, 1.0, Side::Left)]), pattern(8.0, &[(0.4, 6.0, Side::Right)]), empty(8.0), empty(8.0)];
    match generate_checked(&input(sq, faces, 5), &open_template(), &data) {
        Ok(patch) => {
            let tr = &patch.trajectories[0];
            // 0.57 m apart and 5 s: the walker detours to keep walking.
            assert!(tr.length() / tr.duration() as f32 >= patch.limits.v_min);
        }
        Err(e @ (GenerateError::CrossingLeavesPatch { .. } | GenerateError::InfeasibleTrajectory { .. })) => {
            eprintln!("typed error: {e}")
        }
        Err(e) => panic!("unexpected error: {e}"),
    }
}

#[test]
fn input_time_equals_output_time() {
    let data = data();
    let sq = ConvexPolygon::rectangle(8.0, 8.0);
    let faces =
        vec![pattern(8.0, &[(4.0, 2.0, Side::Left)]), empty(8.0), pattern(8.0, &[(4.0, 2.0, Side::Right)]), empty(8.0)];
    let patch = generate_checked(&input(sq, faces, 2), &open_template(), &data).unwrap();
    let tr = &patch.trajectories[0];
    // t_out ≡ t_in: the walk lasts a whole number of periods, at least one.
    let periods = tr.duration() / PERIOD;
    assert!((periods - periods.round()).abs() < 1e-9 && periods >= 1.0, "{periods}");
}

#[test]
fn two_inputs_at_the_same_place_and_time() {
    let data = data();
    let sq = ConvexPolygon::rectangle(8.0, 8.0);
    let faces = vec![
        pattern(8.0, &[(4.0, 2.0, Side::Left), (4.0, 2.0, Side::Left)]),
        pattern(8.0, &[(4.0, 5.0, Side::Right)]),
        pattern(8.0, &[(4.0, 7.0, Side::Right)]),
        empty(8.0),
    ];
    let err = generate_checked(&input(sq, faces, 2), &open_template(), &data).unwrap_err();
    assert!(matches!(err, GenerateError::CrossingsCollide { .. }), "{err}");
}

#[test]
fn unbalanced_patterns_and_mismatched_periods_are_typed_errors() {
    let data = data();
    let sq = ConvexPolygon::rectangle(8.0, 8.0);
    let faces = vec![pattern(8.0, &[(4.0, 2.0, Side::Left)]), empty(8.0), empty(8.0), empty(8.0)];
    let err = generate_checked(&input(sq.clone(), faces, 1), &open_template(), &data).unwrap_err();
    assert_eq!(err, GenerateError::Unbalanced { inputs: 1, outputs: 0 });
    let mut other = empty(8.0);
    other.period = 12.0;
    let faces = vec![empty(8.0), other, empty(8.0), empty(8.0)];
    let err = generate_checked(&input(sq.clone(), faces, 1), &open_template(), &data).unwrap_err();
    assert!(matches!(err, GenerateError::PeriodMismatch { face: 1, .. }), "{err}");
    // Inputs only on the face where all outputs are: nowhere to go.
    let faces =
        vec![pattern(8.0, &[(2.0, 2.0, Side::Left), (6.0, 7.0, Side::Right)]), empty(8.0), empty(8.0), empty(8.0)];
    let err = generate_checked(&input(sq, faces, 1), &open_template(), &data).unwrap_err();
    assert!(matches!(err, GenerateError::NoWayOut { face: 0, .. }), "{err}");
}

/// A patch placed 10⁷ m from the origin and played at T = 10⁹ s shows exactly the local
/// motion of the same patch at the origin at T = 0: world coordinates (f64) are split into a
/// whole-metre origin and patch-local f32 offsets before generation, and absolute time is
/// f64 folded into the period.
#[test]
fn far_from_the_origin_and_late_in_time() {
    let data = data();
    let template = data.template("street").unwrap();
    let config = GenerationConfig::default();
    let drawn = random_input(template, &data, 1, 7, PERIOD, &config).unwrap();
    let corners: Vec<DVec2> = drawn.polygon.vertices().iter().map(|v| v.as_dvec2()).collect();
    // Inside its metre the patch sits at (0.375, 0.625): exact in f64, not representable
    // next to 10⁷ in f32 (whose spacing there is 1 m).
    let inside_metre = DVec2::new(0.375, 0.625);
    let far_corner = DVec2::new(1.0e7, -1.0e7) + inside_metre;
    let generate_at = |offset: DVec2| {
        let world: Vec<DVec2> = corners.iter().map(|c| *c + offset).collect();
        let (origin, local) = crowdpatch::geom::localize(&world);
        let input = PatchInput { polygon: ConvexPolygon::new(local).unwrap(), ..drawn.clone() };
        (origin, generate(&input, template, &data, &config).unwrap())
    };
    let (origin_near, near) = generate_at(inside_metre);
    let (origin_far, far) = generate_at(far_corner);
    assert_eq!(origin_far, DVec2::new(1.0e7, -1.0e7));
    // The same local patch, bit for bit.
    assert_eq!(near, far);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for k in 0..40 {
        // Quarter seconds are exact in f64, so 10⁹ + phase is exactly that phase.
        let phase = k as f64 * 0.25;
        near.walkers_at(phase, &mut a);
        far.walkers_at(1.0e9 + phase, &mut b);
        assert_eq!(a.len(), b.len());
        for (wa, wb) in a.iter().zip(&b) {
            // World positions: origin (f64) + local (f32).
            let world_near = origin_near + wa.position.as_dvec2();
            let world_far = origin_far + wb.position.as_dvec2();
            let err = (world_far - world_near - (far_corner - inside_metre)).length();
            assert!(err < 1e-9, "walker {} off by {err} m far from the origin", wa.trajectory);
        }
    }
    // Why not world coordinates in f32: 10⁷ m in f32 is quantised to a metre.
    assert!((1.0e7f32 + 0.3 - 1.0e7f32 - 0.3).abs() > 0.2);
}
