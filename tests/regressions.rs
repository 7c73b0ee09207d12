//! Named hard cases, kept as regression tests: each either generates a patch that verifies
//! or returns the typed error that names why. Never a panic, never NaN.

mod common;

use common::*;
use crowdpatch::geom::ConvexPolygon;
use crowdpatch::library::random_input;
use crowdpatch::patch::{GenerateError, GenerationConfig, PatchInput, generate};
use crowdpatch::pattern::{PatternError, PatternKind, PatternSpec, Side, Timing};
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
        timing: Timing::Random,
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
        timing: Timing::Random,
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

/// Closest approach (world coordinates, exact, every pair of walker instances, all period
/// shifts) between the walkers of patch `a` (the square [0, 8]²) and patch `b` (the same
/// square placed at x = 8), which share A's face 1 = B's face 3; the person handed over at
/// that edge is one person and is skipped. Panics below `2r − 1 cm`. Independent of verify.
fn cross_border_closest(a: &crowdpatch::patch::Patch, b: &crowdpatch::patch::Patch, what: &str) -> f64 {
    use crowdpatch::geom::{Motion, closest_approach};
    use crowdpatch::patch::Patch;
    let world = |p: &Patch, offset: Vec2| -> Vec<(Vec<f64>, Vec<Vec2>)> {
        p.trajectories.iter().map(|t| (t.times(&p.grid), t.points.iter().map(|q| *q + offset).collect())).collect()
    };
    let (wa, wb) = (world(a, Vec2::ZERO), world(b, Vec2::new(8.0, 0.0)));
    let need = 2.0 * f64::from(a.limits.radius) - 0.01;
    let mut closest = f64::INFINITY;
    for (ta, ma) in a.trajectories.iter().zip(&wa) {
        for (tb, mb) in b.trajectories.iter().zip(&wb) {
            let kmin = ((ma.0[0] - mb.0[mb.0.len() - 1]) / PERIOD).floor() as i64;
            let kmax = ((ma.0[ma.0.len() - 1] - mb.0[0]) / PERIOD).ceil() as i64;
            for k in kmin..=kmax {
                let shift = k as f64 * PERIOD;
                // The same person handed over at the shared edge (A face 1 = B face 3).
                let a_to_b = ta.output.face == 1
                    && tb.input.face == 3
                    && ta.output.point == tb.input.point
                    && (ta.t_end - (tb.t_start + shift)).abs() < 0.5 * PERIOD;
                let b_to_a = tb.output.face == 3
                    && ta.input.face == 1
                    && tb.output.point == ta.input.point
                    && (tb.t_end + shift - ta.t_start).abs() < 0.5 * PERIOD;
                if a_to_b || b_to_a {
                    continue;
                }
                let ma = Motion { times: &ma.0, points: &ma.1, shift: 0.0 };
                let mb = Motion { times: &mb.0, points: &mb.1, shift };
                if let Some((d, t)) = closest_approach(ma, mb) {
                    closest = closest.min(d);
                    assert!(
                        d >= need,
                        "{what}: A's walker {:?}→{:?} and B's walker {:?}→{:?} are {d:.3} m apart at t = {t:.2}",
                        ta.input,
                        ta.output,
                        tb.input,
                        tb.output
                    );
                }
            }
        }
    }
    closest
}

/// Two patches made independently whose walkers would meet across their shared edge but for
/// the ghosts: A's walker walks up 0.35 m from the edge just as B's walker crosses into A
/// there, and B's walker walks up 0.35 m on the other side as A's walker crosses into B.
/// Checked on the world motions (not with verify): never closer than 2r − 1 cm.
#[test]
fn cross_border_ghost_is_respected() {
    let data = data();
    let sq = ConvexPolygon::rectangle(8.0, 8.0);
    // The shared edge, canonical along A's face 1 ((8, 0) → (8, 8)); Left is into A.
    let shared = pattern(8.0, &[(4.0, 4.0, Side::Left), (6.0, 8.0, Side::Right)]);
    // A: up along x = 7.65 from t = 1 to 7, out at the left for the walker from B, in at the
    // left for the walker going to B.
    let a_faces = vec![
        (pattern(8.0, &[(7.65, 1.0, Side::Left)]), false),
        (shared.clone(), false),
        (pattern(8.0, &[(0.35, 7.0, Side::Right)]), false),
        (pattern(8.0, &[(4.0, 0.5, Side::Right), (2.0, 2.0, Side::Left)]), false),
    ];
    // B (local x = 0 is the shared edge): up along local x = 0.35 from t = 1 to 7, and the
    // walkers to and from A.
    let b_faces = vec![
        (pattern(8.0, &[(3.0, 0.0, Side::Left), (0.35, 1.0, Side::Left)]), false),
        (pattern(8.0, &[(6.0, 4.5, Side::Right)]), false),
        (pattern(8.0, &[(7.65, 7.0, Side::Right)]), false),
        (shared, true),
    ];
    let make = |faces| PatchInput { polygon: sq.clone(), faces, portals: vec![], seed: 3 };
    let a = generate_checked(&make(a_faces), &open_template(), &data).unwrap();
    let b = generate_checked(&make(b_faces), &open_template(), &data).unwrap();
    assert_eq!((a.trajectories.len(), b.trajectories.len()), (3, 3));
    let closest = cross_border_closest(&a, &b, "hand-made");
    eprintln!("closest cross-border approach {closest:.3} m");
    // The edge walkers really come near the other side's crossings.
    assert!(closest < 0.9, "closest cross-border approach {closest:.3} m: the case exercised nothing");
}

/// The same for random busy patterns on many seeds.
#[test]
fn cross_border_random_patterns_keep_apart() {
    let data = data();
    let spec = |per_side| PatternSpec {
        name: "street_dense".into(),
        description: String::new(),
        kind: PatternKind::Random { per_side },
        speed: (1.1, 1.5),
        end_margin: 0.8,
        timing: Timing::Random,
    };
    let sq = ConvexPolygon::rectangle(8.0, 8.0);
    let (mut tested, mut closest) = (0, f64::INFINITY);
    for seed in 0..40u64 {
        // A busy shared edge, quieter other faces.
        let shared = spec(6).generate(8.0, PERIOD, 1000 + seed, 0, 0.3).unwrap();
        let other = |i: u64| spec(3).generate(8.0, PERIOD, seed * 10 + i, 0, 0.3).unwrap();
        let a_faces = vec![(other(0), false), (shared.clone(), false), (other(1), false), (other(2), false)];
        let b_faces = vec![(other(3), false), (other(4), false), (other(5), false), (shared, true)];
        let make = |faces| PatchInput { polygon: sq.clone(), faces, portals: vec![], seed };
        let (Ok(a), Ok(b)) = (
            generate_checked(&make(a_faces), &open_template(), &data),
            generate_checked(&make(b_faces), &open_template(), &data),
        ) else {
            continue;
        };
        tested += 1;
        closest = closest.min(cross_border_closest(&a, &b, &format!("seed {seed}")));
    }
    eprintln!("{tested} patch pairs, closest cross-border approach {closest:.3} m");
    assert!(tested >= 20, "too few patch pairs generated: {tested}");
}

/// Every walker, as the runtime plays it (sampled every 5 ms), keeps a body radius (less
/// 5 mm) from the line of every face, except on its own input face just after its input and
/// its own output face just before its output, while it is held on the normal ((r + 5 cm)
/// / speed). Hand-made walkers along an edge and random street patches.
#[test]
fn walker_stays_a_radius_inside_outside_its_holds() {
    use crowdpatch::patch::Patch;
    let data = data();
    let sq = ConvexPolygon::rectangle(8.0, 8.0);
    // Along face 1 at 0.35 m, and across it at y = 4 while the first walks by.
    let edge = vec![
        pattern(8.0, &[(7.65, 1.0, Side::Left)]),
        pattern(8.0, &[(4.0, 4.0, Side::Left), (6.0, 8.0, Side::Right)]),
        pattern(8.0, &[(0.35, 7.0, Side::Right)]),
        pattern(8.0, &[(4.0, 0.5, Side::Right), (2.0, 2.0, Side::Left)]),
    ];
    let mut patches = vec![generate_checked(&input(sq, edge, 3), &open_template(), &data).unwrap()];
    let template = data.template("street").unwrap();
    let config = GenerationConfig::default();
    for seed in 0..12 {
        if let Ok(drawn) = random_input(template, &data, 1, seed, PERIOD, &config)
            && let Ok(p) = generate(&drawn, template, &data, &config)
        {
            patches.push(p);
        }
    }
    assert!(patches.len() >= 8);
    let (mut samples, mut held_close) = (0usize, 0usize);
    let mut states = Vec::new();
    for patch in &patches {
        let p: &Patch = patch;
        let r = p.limits.radius;
        let hold = |io: crowdpatch::patch::IoRef| {
            let (_, point) = p.io(io).unwrap();
            f64::from(r + 0.05) / f64::from(point.speed)
        };
        for j in 0..2000 {
            let t = j as f64 * PERIOD / 2000.0;
            p.walkers_at(t, &mut states);
            for s in &states {
                let tr = &p.trajectories[s.trajectory as usize];
                let time = t + f64::from(s.lap) * PERIOD;
                for f in 0..p.polygon.len() {
                    let d = p.polygon.face_distance(f, s.position);
                    let held_in = usize::from(tr.input.face) == f && time - tr.t_start <= hold(tr.input);
                    let held_out = usize::from(tr.output.face) == f && tr.t_end - time <= hold(tr.output);
                    samples += 1;
                    if held_in || held_out {
                        held_close += usize::from(d < r);
                        continue;
                    }
                    assert!(
                        d >= r - 0.005 - 1e-5,
                        "patch {} seed {}: trajectory {} is {d:.3} m from face {f} at t = {time:.3}",
                        p.template,
                        p.seed,
                        s.trajectory
                    );
                }
            }
        }
    }
    // The exemption was needed: held walkers do come closer than r to their own face.
    assert!(held_close > 0 && samples > 10_000, "{held_close} held samples closer than r of {samples}");
}

/// A valid patch whose walker is moved by hand to 10 cm from a face, away from its held
/// crossings, is reported with `FaceClearance` on that face.
#[test]
fn a_walker_moved_next_to_an_edge_is_reported() {
    use crowdpatch::patch::{Violation, verify};
    let data = data();
    let template = data.template("street").unwrap();
    let config = GenerationConfig::default();
    let mut tested = 0;
    for seed in 0..8 {
        let Ok(drawn) = random_input(template, &data, 1, seed, PERIOD, &config) else { continue };
        let Ok(patch) = generate(&drawn, template, &data, &config) else { continue };
        assert!(verify(&patch).is_ok());
        for t in 0..patch.trajectories.len().min(4) {
            let mut p = patch.clone();
            let tr = &mut p.trajectories[t];
            let k = tr.points.len() / 2;
            let q = tr.points[k];
            // The nearest face, and the point 10 cm inside it.
            let f = (0..p.polygon.len())
                .min_by(|&a, &b| p.polygon.face_distance(a, q).total_cmp(&p.polygon.face_distance(b, q)))
                .unwrap();
            let (a, b) = p.polygon.face(f);
            let inward = (b - a).perp().normalize();
            tr.points[k] = q - inward * (p.polygon.face_distance(f, q) - 0.1);
            let report = verify(&p);
            let found = report.violations.iter().any(|v| {
                matches!(v, Violation::FaceClearance { trajectory, face, distance, .. }
                    if *trajectory == t && *face == f && (distance - 0.1).abs() < 1e-3)
            });
            assert!(found, "seed {seed}, trajectory {t}, knot {k} 10 cm from face {f}: {:?}", report.violations);
            tested += 1;
        }
    }
    assert!(tested >= 10);
}

/// A valid patch whose walker is put by hand where a neighbour's walker is about to cross
/// into the patch (on the crossing's ghost) is reported with `GhostClearance`.
#[test]
fn a_walker_moved_onto_a_ghost_is_reported() {
    use crowdpatch::patch::{Violation, verify};
    let data = data();
    let template = data.template("street").unwrap();
    let config = GenerationConfig::default();
    let mut tested = 0;
    for seed in 0..8 {
        let Ok(drawn) = random_input(template, &data, 1, seed, PERIOD, &config) else { continue };
        let Ok(patch) = generate(&drawn, template, &data, &config) else { continue };
        let grid = patch.grid;
        for (owner, tr) in patch.trajectories.iter().enumerate() {
            let (face, point) = patch.io(tr.input).unwrap();
            if usize::from(tr.input.face) >= patch.polygon.len() {
                continue;
            }
            // A grid time 0.1–0.2 s before the input: the ghost is then outside, on the
            // normal, (t_c − t) · speed from the crossing.
            let t = grid.time(grid.ceil_index(point.t - 0.2));
            let ghost = face.position(point) - face.crossing_velocity(point) * (point.t - t) as f32;
            // Another walker with an interior knot at that phase.
            let other = patch.trajectories.iter().enumerate().filter(|&(j, _)| j != owner).find_map(|(j, o)| {
                (1..o.points.len() - 1).find_map(|i| {
                    let laps = (o.knot_time(i, &grid) - t) / PERIOD;
                    ((laps - laps.round()).abs() < 1e-9).then_some((j, i))
                })
            });
            let Some((j, i)) = other else { continue };
            let mut p = patch.clone();
            p.trajectories[j].points[i] = ghost;
            let report = verify(&p);
            let found = report.violations.iter().any(|v| {
                matches!(v, Violation::GhostClearance { trajectory, face, point, distance, .. }
                    if *trajectory == j && (*face, *point) == (tr.input.face, tr.input.point) && *distance < 1e-3)
            });
            assert!(found, "seed {seed}: walker {j} on the ghost of {:?}: {:?}", tr.input, report.violations);
            tested += 1;
        }
    }
    assert!(tested >= 10, "{tested}");
}

/// A crossing 0.25 m from a 135° corner: held there, the walker is closer than a body radius
/// to the next face, which it is not exempt from; deeper in it is farther, so only the
/// crossing itself shows it. A typed error. 0.4 m from the corner is one too: only 0.4 m from
/// the next face's segment, but 0.28 m from its line, and the neighbour across that face
/// keeps its walkers only a body radius beyond the line (the three-patch gap). 0.6 m (0.42 m
/// from the line) is fine.
#[test]
fn held_crossing_near_an_obtuse_corner_is_a_typed_error() {
    let data = data();
    let poly = bent_cell(Vec2::new(11.0, 3.0));
    for u in [7.75, 7.6] {
        let err = generate_checked(&input(poly.clone(), one_walker_faces(&poly, u, 5.0), 1), &open_template(), &data)
            .unwrap_err();
        assert!(matches!(err, GenerateError::CrossingLeavesPatch { face: 0, point: 0, .. }), "{u}: {err}");
    }
    let patch =
        generate_checked(&input(poly.clone(), one_walker_faces(&poly, 7.4, 5.0), 1), &open_template(), &data).unwrap();
    assert_eq!(patch.trajectories.len(), 1);
}

/// Three patches at a flat vertex: a cell whose bottom side bends by 5° at (8, 0), where two
/// neighbours below meet. A crossing 1.5 m from that vertex is 1.5 m from the next face's
/// segment but 0.13 m from its line, beyond which the neighbour's walkers keep only a body
/// radius: a held walker there could touch one of them. A typed error; 4 m from the vertex
/// (0.35 m from the line) is fine.
#[test]
fn held_crossing_near_a_flat_vertex_is_a_typed_error() {
    let data = data();
    let bend = 5f32.to_radians();
    let poly = bent_cell(Vec2::new(8.0 + 8.0 * bend.cos(), 8.0 * bend.sin()));
    let err = generate_checked(&input(poly.clone(), one_walker_faces(&poly, 6.5, 8.0), 1), &open_template(), &data)
        .unwrap_err();
    assert!(matches!(err, GenerateError::CrossingLeavesPatch { face: 0, point: 0, .. }), "{err}");
    let patch =
        generate_checked(&input(poly.clone(), one_walker_faces(&poly, 4.0, 8.0), 1), &open_template(), &data).unwrap();
    assert_eq!(patch.trajectories.len(), 1);
}

/// Street inputs (seed 1, inputs 3, 5, 35, 48 at the default step) on which the solver's first
/// pass stalls: with it alone the attempt does not verify; with the later passes (no margin,
/// wider pushes), each from the same initial paths, it does — with the same pairing, so it is
/// the same attempt, not a new one. (Four of the five such inputs among the first 60; the fifth, 59, is left out to keep the
/// test short.)
#[test]
fn later_solver_passes_solve_what_the_first_pass_left() {
    use crowdpatch::patch::generate_unchecked;
    let data = data();
    let template = data.template("street").unwrap();
    let all = GenerationConfig::default();
    let first = GenerationConfig { passes: 1, ..all.clone() };
    for i in [3u64, 5, 35, 48] {
        let input = random_input(template, &data, 1, 1 + i, PERIOD, &all).unwrap();
        let (alone, report) = generate_unchecked(&input, template, &data, &first).unwrap();
        assert!(!report.is_ok(), "input {i}: the first pass alone now verifies; pick another input");
        let (patch, report) = generate_unchecked(&input, template, &data, &all).unwrap();
        assert!(report.is_ok(), "input {i}: {:?}", report.violations.first());
        let pairs =
            |p: &crowdpatch::patch::Patch| p.trajectories.iter().map(|t| (t.input, t.output)).collect::<Vec<_>>();
        assert_eq!(pairs(&alone), pairs(&patch), "input {i}: the later passes keep the pairing");
        assert!(patch.trajectories.iter().all(|t| t.points.iter().all(|p| p.is_finite())));
    }
}
