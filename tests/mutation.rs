//! Mutation tests: `verify()` must catch each kind of damage to a valid patch. One test per
//! kind of [`Violation`]: each damages valid generated patches in a targeted way and asserts
//! that *that* kind is reported (other kinds the damage trips as well are allowed), so that
//! deleting any one check of `verify` fails the test that guards it.
//!
//! [`Violation::Periodicity`] cannot be reached through a patch's public data: `walkers_at`
//! plays the data at the phase of any time, and the structure check bounds every span to
//! the laps it looks at, so no damage makes T and T + π differ. Its check is guarded in
//! `src/patch/verify.rs` (`periodicity_catches_a_broken_runtime_evaluation`, which hands
//! the check a broken runtime evaluation), and [`periodicity_is_not_broken_by_any_damage`]
//! below makes sure the damages here never report it.

mod common;

use std::sync::OnceLock;

use common::*;
use crowdpatch::library::random_input;
use crowdpatch::patch::{
    EndogenousObject, GenerationConfig, IoRef, Outline, Patch, StaticObject, Trajectory, Violation, generate, verify,
};
use crowdpatch::time::{PhaseGrid, circular_difference};
use glam::Vec2;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

/// Valid generated patches of three templates (2 street, 2 plaza, 2 crossing), made once.
fn valid_patches() -> &'static [Patch] {
    static PATCHES: OnceLock<Vec<Patch>> = OnceLock::new();
    PATCHES.get_or_init(|| {
        let data = data();
        let config = GenerationConfig::default();
        let mut out = Vec::new();
        for template in ["street", "plaza", "crossing"] {
            let t = data.template(template).unwrap();
            let mut made = 0;
            let mut seed = 0;
            while made < 2 {
                assert!(seed < 200, "template {template}: too few patches generate");
                if let Ok(input) = random_input(t, &data, 1, seed, PERIOD, &config)
                    && let Ok(p) = generate(&input, t, &data, &config)
                {
                    let report = verify(&p);
                    assert!(report.is_ok(), "{template} seed {seed}: {:?}", report.violations);
                    out.push(p);
                    made += 1;
                }
                seed += 1;
            }
        }
        out
    })
}

/// Asserts that `p` reports a violation that `kind` matches, naming the damage.
#[track_caller]
fn assert_reports(p: &Patch, what: &str, kind: impl Fn(&Violation) -> bool) {
    let report = verify(p);
    assert!(report.violations.iter().any(kind), "{what}: not reported; got {:?}", report.violations);
}

/// Knot times of a trajectory, recomputed here from the data model (first knot at `t_start`,
/// inner knots on the grid from `first_knot`, last knot at `t_end`).
fn knot_times(tr: &Trajectory, grid: &PhaseGrid) -> Vec<f64> {
    let n = tr.points.len();
    (0..n)
        .map(|i| {
            if i == 0 {
                tr.t_start
            } else if i + 1 == n {
                tr.t_end
            } else {
                (tr.first_knot + i as i64 - 1) as f64 * grid.period / f64::from(grid.steps)
            }
        })
        .collect()
}

/// Inner knots (index, time) of trajectory `i` at least `margin` seconds from both its ends:
/// knots no crossing holds.
fn free_knots(p: &Patch, i: usize, margin: f64) -> Vec<(usize, f64)> {
    let tr = &p.trajectories[i];
    knot_times(tr, &p.grid)
        .into_iter()
        .enumerate()
        .filter(|&(_, t)| t > tr.t_start + margin && t < tr.t_end - margin)
        .collect()
}

// ---- Structure -----------------------------------------------------------------------

/// Guards the structure check: damage to what verify relies on — limits, faces, patterns,
/// objects, spans — is reported as broken structure, never accepted, never a panic or hang.
#[test]
fn broken_structure_is_caught() {
    type Damage = fn(&mut Patch);
    let damages: Vec<(&str, Damage)> = vec![
        ("NaN radius", |p| p.limits.radius = f32::NAN),
        ("NaN v_max", |p| p.limits.v_max = f32::NAN),
        ("v_min above v_max", |p| p.limits.v_min = 3.0),
        ("NaN a_max", |p| p.limits.a_max = f32::NAN),
        ("pattern of another period", |p| p.faces[0].pattern.period = 20.0),
        ("pattern of another length", |p| p.faces[1].pattern.length = 1.0),
        ("face moved off the polygon", |p| p.faces[2].a.x += 0.5),
        ("faces missing", |p| p.faces.truncate(1)),
        ("NaN crossing time", |p| {
            let f = p.faces.iter_mut().find(|f| !f.pattern.points.is_empty()).unwrap();
            f.pattern.points[0].t = f64::NAN;
        }),
        ("crossing beyond its face", |p| {
            let f = p.faces.iter_mut().find(|f| !f.pattern.points.is_empty()).unwrap();
            f.pattern.points[0].u = 100.0;
        }),
        ("negative crossing speed", |p| {
            let f = p.faces.iter_mut().find(|f| !f.pattern.points.is_empty()).unwrap();
            f.pattern.points[0].speed = -1.0;
        }),
        ("trajectory spanning a million periods", |p| p.trajectories[0].t_end += 1.0e6 * PERIOD),
        ("grid of no steps", |p| p.grid.steps = 0),
        ("NaN knot", |p| p.trajectories[0].points[3].x = f32::NAN),
        ("NaN end time", |p| p.trajectories[0].t_end = f64::NAN),
        ("static circle of no radius", |p| {
            p.statics
                .push(StaticObject { kind: "lamp".into(), shape: Outline::Circle { centre: Vec2::ONE, radius: 0.0 } })
        }),
        ("static polygon of two vertices", |p| {
            p.statics.push(StaticObject { kind: "bench".into(), shape: Outline::Polygon(vec![Vec2::ZERO, Vec2::ONE]) })
        }),
        ("endogenous object without samples", |p| {
            p.endogenous.push(EndogenousObject { kind: "dog".into(), radius: 0.3, laps: 1, samples: vec![] })
        }),
        ("endogenous object of NaN radius", |p| {
            p.endogenous.push(EndogenousObject {
                kind: "dog".into(),
                radius: f32::NAN,
                laps: 1,
                samples: vec![Vec2::ONE],
            })
        }),
        ("endogenous object at infinity", |p| {
            p.endogenous.push(EndogenousObject {
                kind: "dog".into(),
                radius: 0.3,
                laps: 1,
                samples: vec![Vec2::ONE, Vec2::new(f32::INFINITY, 0.0), Vec2::ONE],
            })
        }),
    ];
    for patch in valid_patches() {
        for (name, damage) in &damages {
            let mut p = patch.clone();
            damage(&mut p);
            let report = verify(&p);
            // Nothing else is checked on broken data: only structure is reported.
            assert!(
                !report.violations.is_empty()
                    && report.violations.iter().all(|v| matches!(v, Violation::Structure { .. })),
                "{name}: {:?}",
                report.violations
            );
        }
    }
}

// ---- References and boundary conditions -----------------------------------------------

/// Guards the reference check: an end that points at no crossing (a missing point, a
/// missing face) is reported as such.
#[test]
fn a_reference_to_no_crossing_is_caught() {
    for patch in valid_patches() {
        let mut p = patch.clone();
        p.trajectories[0].input.point = 999;
        assert_reports(
            &p,
            "input point 999",
            |v| matches!(v, Violation::BadReference { trajectory: 0, end } if format!("{end:?}") == "Input"),
        );
        let mut p = patch.clone();
        p.trajectories[0].output.face = 999;
        assert_reports(&p, "output face 999", |v| matches!(v, Violation::BadReference { trajectory: 0, .. }));
    }
}

/// Guards the direction check: a trajectory whose ends are swapped enters through an output
/// crossing and leaves through an input.
#[test]
fn an_end_on_a_crossing_of_the_other_way_is_caught() {
    for patch in valid_patches() {
        let mut p = patch.clone();
        let tr = &mut p.trajectories[0];
        std::mem::swap(&mut tr.input, &mut tr.output);
        assert_reports(&p, "swapped ends", |v| matches!(v, Violation::WrongDirection { trajectory: 0, .. }));
    }
}

/// Guards the same-face check: a walker that leaves through the face it entered by.
#[test]
fn entering_and_leaving_through_one_face_is_caught() {
    for patch in valid_patches() {
        let mut p = patch.clone();
        let tr = &mut p.trajectories[0];
        tr.output = IoRef { face: tr.input.face, point: tr.input.point };
        assert_reports(&p, "output on the input's face", |v| matches!(v, Violation::SameFace { trajectory: 0, .. }));
    }
}

/// Guards the crossing-use count: a crossing used by two trajectories, and one used by none.
#[test]
fn a_crossing_used_twice_or_never_is_caught() {
    for patch in valid_patches() {
        let mut p = patch.clone();
        let copy = p.trajectories[0].clone();
        p.trajectories.push(copy);
        assert_reports(&p, "duplicated trajectory", |v| matches!(v, Violation::CrossingUse { uses: 2, .. }));
        let mut p = patch.clone();
        p.trajectories.remove(0);
        assert_reports(&p, "removed trajectory", |v| matches!(v, Violation::CrossingUse { uses: 0, .. }));
    }
}

/// Guards the boundary position check: an end of a trajectory 0.1 mm off its crossing, along
/// its face. The knots of the first (last) half second move with it, so that no velocity changes beyond
/// its tolerance and the hold stays on its line to within 1 mm: only the position is wrong.
#[test]
fn an_end_off_its_crossing_is_caught() {
    for patch in valid_patches() {
        for end in [0, 1] {
            let mut p = patch.clone();
            let times = knot_times(&p.trajectories[0], &p.grid);
            // Along the crossing's face, so that the end stays on the patch's edge.
            let face = usize::from(if end == 0 { p.trajectories[0].input.face } else { p.trajectories[0].output.face });
            let v = p.polygon.vertices();
            let along = if face < v.len() { (v[(face + 1) % v.len()] - v[face]).normalize() } else { Vec2::X };
            let tr = &mut p.trajectories[0];
            let (t_start, t_end) = (tr.t_start, tr.t_end);
            for (k, t) in times.into_iter().enumerate() {
                if (end == 0 && t <= t_start + 0.5) || (end == 1 && t >= t_end - 0.5) {
                    tr.points[k] += along * 1e-4;
                }
            }
            let report = verify(&p);
            assert!(
                report.violations.iter().any(|v| matches!(v, Violation::BoundaryPosition { trajectory: 0, .. })),
                "end {end}: {:?}",
                report.violations
            );
            assert!(
                report.violations.iter().all(|v| matches!(v, Violation::BoundaryPosition { .. })),
                "end {end}: {:?}",
                report.violations
            );
        }
    }
}

/// Guards the boundary time check: end times shifted by 1 µs to 0.5 s.
#[test]
fn a_shifted_end_time_is_caught() {
    for patch in valid_patches() {
        for shift in [1e-6, -1e-6, 0.01, 0.5] {
            let mut p = patch.clone();
            p.trajectories[0].t_end += shift;
            assert_reports(&p, &format!("t_end shifted by {shift}"), |v| {
                matches!(v, Violation::BoundaryTime { trajectory: 0, .. })
            });
        }
    }
}

/// Guards the boundary velocity check: a crossing's pattern speed 2 % off the walker's.
#[test]
fn a_wrong_crossing_velocity_is_caught() {
    for patch in valid_patches() {
        let mut p = patch.clone();
        let input = p.trajectories[0].input;
        p.faces[usize::from(input.face)].pattern.points[usize::from(input.point)].speed *= 1.02;
        assert_reports(&p, "input speed +2 %", |v| matches!(v, Violation::BoundaryVelocity { trajectory: 0, .. }));
    }
}

/// Guards the knot layout check: a start outside [0, π), knot times that do not increase
/// (an end before the last grid knot), too few knots.
#[test]
fn knots_out_of_order_are_caught() {
    type Damage = fn(&mut Trajectory);
    let damages: Vec<(&str, Damage)> = vec![
        ("start after the period", |t| t.t_start += PERIOD),
        ("start before 0", |t| t.t_start -= PERIOD),
        ("end before the inner knots", |t| t.t_end = t.t_start + 0.01),
        ("first grid knot before the start", |t| t.first_knot -= 10),
        ("two knots", |t| t.points.truncate(2)),
    ];
    for patch in valid_patches() {
        for (name, damage) in &damages {
            let mut p = patch.clone();
            damage(&mut p.trajectories[0]);
            assert_reports(&p, name, |v| matches!(v, Violation::KnotLayout { trajectory: 0, .. }));
        }
    }
}

/// Trajectory `tr` with a knot on every grid step of its held ends from 10 ms after (before)
/// the crossing, on the line through its first (last) segment: knots are inserted where
/// the trajectory has none. Returns it with the index of the second knot after the input
/// and of the second knot before the output, both inside the holds (`None` for an end on a
/// portal or a trajectory too short).
fn on_grid_holds(tr: &Trajectory, grid: &PhaseGrid) -> (Trajectory, Option<usize>, Option<usize>) {
    let mut out = tr.clone();
    let times = knot_times(tr, grid);
    let n = tr.points.len();
    let v_in = (tr.points[1] - tr.points[0]) / (times[1] - times[0]) as f32;
    let v_out = (tr.points[n - 1] - tr.points[n - 2]) / (times[n - 1] - times[n - 2]) as f32;
    let g_in = grid.ceil_index(tr.t_start + 0.01);
    let g_out = grid.floor_index(tr.t_end - 0.01);
    let last_inner = tr.first_knot + n as i64 - 3;
    if g_in >= last_inner || g_out <= tr.first_knot {
        return (out, None, None);
    }
    let after: Vec<Vec2> =
        (last_inner + 1..=g_out).map(|g| tr.points[n - 1] - v_out * (tr.t_end - grid.time(g)) as f32).collect();
    out.points.splice(n - 1..n - 1, after);
    let before: Vec<Vec2> =
        (g_in..tr.first_knot).map(|g| tr.points[0] + v_in * (grid.time(g) - tr.t_start) as f32).collect();
    out.points.splice(1..1, before);
    out.first_knot = out.first_knot.min(g_in);
    let m = out.points.len();
    (out, Some(2), Some(m - 3))
}

/// Guards the held-crossing check: at an end on a polygon face the walker stays on the
/// crossing's line for `(r + 5 cm) / speed`. The damages keep the first (last) segment exact
/// (so the boundary velocity holds) and change the knot after it, one grid step into the
/// hold: bent 2 cm sideways, or stopped (the hold cut short).
#[test]
fn a_bent_or_shortened_hold_is_caught() {
    let mut tested = 0;
    for patch in valid_patches() {
        for i in 0..patch.trajectories.len() {
            let tr = &patch.trajectories[i];
            let (held, k_in, k_out) = on_grid_holds(tr, &patch.grid);
            let mut p = patch.clone();
            p.trajectories[i] = held.clone();
            let report = verify(&p);
            assert!(report.is_ok(), "knots added on the held lines are no damage: {:?}", report.violations);
            let polygon_end = |r: IoRef| usize::from(r.face) < patch.polygon.len();
            let ends = [(polygon_end(tr.input), k_in, 1isize), (polygon_end(tr.output), k_out, -1)];
            for (on_polygon, k, toward) in ends {
                let (true, Some(k)) = (on_polygon, k) else { continue };
                let outer = (k as isize - toward) as usize;
                let dir = held.points[k] - held.points[outer];
                let mut bent = p.clone();
                bent.trajectories[i].points[k] += dir.perp().normalize() * 0.02;
                let mut stopped = p.clone();
                stopped.trajectories[i].points[k] = held.points[outer];
                for (what, damaged) in [("bent", &bent), ("stopped", &stopped)] {
                    assert_reports(
                        damaged,
                        &format!("trajectory {i}: hold {what} at knot {k}"),
                        |x| matches!(x, Violation::HeldCrossing { trajectory, .. } if *trajectory == i),
                    );
                    let report = verify(damaged);
                    assert!(
                        !report.violations.iter().any(|x| matches!(x, Violation::BoundaryVelocity { .. })),
                        "the damage should keep the boundary velocity: {:?}",
                        report.violations
                    );
                }
                tested += 1;
            }
        }
    }
    assert!(tested >= 12, "only {tested} held ends could be damaged");
}

// ---- Clearances ----------------------------------------------------------------------

/// Guards the walker–walker clearance: two walkers present together, one pulled onto the
/// other over two seconds.
#[test]
fn an_overlap_is_caught() {
    let mut tested = 0;
    for patch in valid_patches() {
        let mut p = patch.clone();
        let grid = p.grid;
        let mut done = false;
        'search: for a in 0..p.trajectories.len() {
            for b in 0..p.trajectories.len() {
                if a == b {
                    continue;
                }
                let (ta, tb) = (&p.trajectories[a], &p.trajectories[b]);
                let lo = ta.t_start.max(tb.t_start) + 1.5;
                let hi = ta.t_end.min(tb.t_end) - 1.5;
                if lo < hi {
                    let t_mid = 0.5 * (lo + hi);
                    let times = tb.times(&grid);
                    let target: Vec<Vec2> = times.iter().map(|&t| ta.sample(t, &grid).0).collect();
                    let tb = &mut p.trajectories[b];
                    for (k, &t) in times.iter().enumerate() {
                        let w = (1.0 - ((t - t_mid).abs() / 1.0)).max(0.0) as f32;
                        tb.points[k] = tb.points[k].lerp(target[k], w);
                    }
                    done = true;
                    break 'search;
                }
            }
        }
        if !done {
            continue;
        }
        assert_reports(&p, "pulled together", |v| matches!(v, Violation::WalkerClearance { .. }));
        tested += 1;
    }
    assert!(tested >= 3, "only {tested} patches had two walkers present together");
}

/// Guards the static obstacle clearance: a lamp (circle) and a bench (polygon) put onto a
/// walker's path.
#[test]
fn an_obstacle_on_a_path_is_caught() {
    for patch in valid_patches() {
        let tr = &patch.trajectories[0];
        let at = tr.points[tr.points.len() / 2];
        let shapes = [
            Outline::Circle { centre: at + Vec2::new(0.2, 0.0), radius: 0.1 },
            Outline::Polygon(vec![
                at + Vec2::new(-0.1, 0.15),
                at + Vec2::new(0.1, 0.15),
                at + Vec2::new(0.1, 0.35),
                at + Vec2::new(-0.1, 0.35),
            ]),
        ];
        for shape in shapes {
            let mut p = patch.clone();
            p.statics.push(StaticObject { kind: "lamp".into(), shape });
            let o = p.statics.len() - 1;
            assert_reports(
                &p,
                "obstacle on the path",
                |v| matches!(v, Violation::ObstacleClearance { trajectory: 0, obstacle, .. } if *obstacle == o),
            );
        }
    }
}

/// Guards the endogenous clearance: a seated person put onto a walker's path (at all times,
/// so the walker meets it when it passes).
#[test]
fn an_endogenous_object_on_a_path_is_caught() {
    for patch in valid_patches() {
        let tr = &patch.trajectories[0];
        let at = tr.points[tr.points.len() / 2];
        let mut p = patch.clone();
        p.endogenous.push(EndogenousObject {
            kind: "seated_person".into(),
            radius: 0.3,
            laps: 1,
            samples: vec![at + Vec2::new(0.0, 0.4)],
        });
        let o = p.endogenous.len() - 1;
        assert_reports(
            &p,
            "endogenous object on the path",
            |v| matches!(v, Violation::EndogenousClearance { trajectory: 0, object, .. } if *object == o),
        );
    }
}

/// Guards the face clearance: a free knot (away from the held crossings) moved to 10 cm from
/// the nearest face, still inside the patch.
#[test]
fn a_walker_brushing_a_face_is_caught() {
    let mut tested = 0;
    for patch in valid_patches() {
        for i in 0..patch.trajectories.len() {
            let Some(&(k, _)) = free_knots(patch, i, 1.0).get(3) else { continue };
            let q = patch.trajectories[i].points[k];
            let (f, d) = (0..patch.polygon.len())
                .map(|f| (f, patch.polygon.face_distance(f, q)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .unwrap();
            let (a, b) = patch.polygon.face(f);
            let inward = (b - a).perp().normalize();
            let mut p = patch.clone();
            p.trajectories[i].points[k] = q - inward * (d - 0.1);
            assert_reports(
                &p,
                &format!("trajectory {i}, knot {k} 10 cm from face {f}"),
                |v| matches!(v, Violation::FaceClearance { trajectory, face, .. } if *trajectory == i && *face == f),
            );
            // Not outside: the face clearance alone must see it.
            assert!(!verify(&p).violations.iter().any(|v| matches!(v, Violation::Outside { .. })));
            tested += 1;
            break;
        }
    }
    assert!(tested >= 5);
}

/// Guards the ghost clearance: another walker put next to a crossing (inside, a body radius
/// and 2 cm from the face) at the moment the neighbour's walker, held on the other side of
/// the face, reaches it.
#[test]
fn a_walker_meeting_a_ghost_is_caught() {
    let mut tested = 0;
    for patch in valid_patches() {
        let grid = patch.grid;
        let r = patch.limits.radius;
        let mut done = false;
        'search: for (fi, face) in patch.faces.iter().enumerate().take(patch.polygon.len()) {
            for (pi, c) in face.pattern.points.iter().enumerate() {
                let me = IoRef { face: fi as u16, point: pi as u16 };
                let is_input = face.is_input(c);
                let at = face.position(c);
                for (b, tr) in patch.trajectories.iter().enumerate() {
                    if tr.input == me || tr.output == me {
                        continue;
                    }
                    let times = knot_times(tr, &grid);
                    // An inner knot within one grid step of the crossing, on the ghost's side
                    // of it in time (before an input, after an output).
                    let found = (2..tr.points.len() - 2).find(|&k| {
                        let d = circular_difference(times[k], c.t, PERIOD);
                        if is_input { (-0.1..=0.0).contains(&d) } else { (0.0..=0.1).contains(&d) }
                    });
                    let Some(k) = found else { continue };
                    let mut p = patch.clone();
                    p.trajectories[b].points[k] = at + face.inward_normal() * (r + 0.02);
                    assert_reports(&p, &format!("trajectory {b} at crossing {fi}/{pi}"), |v| {
                        matches!(v, Violation::GhostClearance { trajectory, face, point, .. }
                            if *trajectory == b && usize::from(*face) == fi && usize::from(*point) == pi)
                    });
                    done = true;
                    break 'search;
                }
            }
        }
        tested += usize::from(done);
    }
    assert!(tested >= 4, "only {tested} patches had a walker near a crossing's time");
}

// ---- Speeds, accelerations, inside ---------------------------------------------------

/// Guards the speed check: limits tightened below the fastest and above the slowest walker,
/// and a knot moved 1 m (10 m/s over a 0.1 s step).
#[test]
fn a_speed_out_of_limits_is_caught() {
    for patch in valid_patches() {
        let stats = verify(patch).stats;
        let mut p = patch.clone();
        p.limits.v_max = (stats.max_speed - 0.05) as f32;
        assert_reports(&p, "v_max below the fastest", |v| matches!(v, Violation::Speed { .. }));
        let mut p = patch.clone();
        p.limits.v_min = (stats.min_speed + 0.05) as f32;
        assert_reports(&p, "v_min above the slowest", |v| matches!(v, Violation::Speed { .. }));
        let mut p = patch.clone();
        let (k, _) = free_knots(&p, 0, 0.5)[0];
        p.trajectories[0].points[k] += Vec2::new(0.0, 1.0);
        assert_reports(
            &p,
            "knot moved 1 m",
            |v| matches!(v, Violation::Speed { trajectory: 0, segment, .. } if *segment == k || *segment + 1 == k),
        );
    }
}

/// Guards the acceleration check: the limit halved below what the walkers do.
#[test]
fn an_acceleration_out_of_limits_is_caught() {
    for patch in valid_patches() {
        let stats = verify(patch).stats;
        let mut p = patch.clone();
        p.limits.a_max = (0.5 * stats.max_acceleration) as f32;
        assert_reports(&p, "a_max halved", |v| matches!(v, Violation::Acceleration { .. }));
    }
}

/// Any knot moved by 5 cm is caught by some check (the acceleration one at least).
#[test]
fn a_sample_moved_by_5_cm_is_caught() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for patch in valid_patches() {
        for _ in 0..40 {
            let mut p = patch.clone();
            let t = rng.random_range(0..p.trajectories.len());
            let k = rng.random_range(0..p.trajectories[t].points.len());
            let a = rng.random_range(0.0..std::f32::consts::TAU);
            p.trajectories[t].points[k] += Vec2::new(a.cos(), a.sin()) * 0.05;
            let report = verify(&p);
            assert!(!report.is_ok(), "moving knot {k} of trajectory {t} by 5 cm went unnoticed");
        }
    }
}

/// Guards the inside check: a free knot moved 30 cm beyond its nearest face.
#[test]
fn a_knot_outside_the_patch_is_caught() {
    for patch in valid_patches() {
        let (k, _) = free_knots(patch, 0, 0.5)[0];
        let q = patch.trajectories[0].points[k];
        let (f, d) = (0..patch.polygon.len())
            .map(|f| (f, patch.polygon.face_distance(f, q)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        let (a, b) = patch.polygon.face(f);
        let inward = (b - a).perp().normalize();
        let mut p = patch.clone();
        p.trajectories[0].points[k] = q - inward * (d + 0.3);
        assert_reports(
            &p,
            "knot outside",
            |v| matches!(v, Violation::Outside { trajectory: 0, knot, distance } if *knot == k && (distance - 0.3).abs() < 1e-3),
        );
    }
}

// ---- Endogenous objects --------------------------------------------------------------

/// A patch's moving endogenous objects (more than one sample).
fn moving(p: &Patch) -> impl Iterator<Item = usize> + '_ {
    p.endogenous.iter().enumerate().filter(|(_, o)| o.samples.len() > 2).map(|(i, _)| i)
}

/// Guards the endogenous inside check: an object whose loop is moved out of the patch, and
/// one standing outside.
#[test]
fn an_endogenous_object_outside_is_caught() {
    for patch in valid_patches() {
        let mut p = patch.clone();
        p.endogenous.push(EndogenousObject {
            kind: "seated_person".into(),
            radius: 0.3,
            laps: 1,
            samples: vec![Vec2::new(-50.0, -50.0)],
        });
        let o = p.endogenous.len() - 1;
        assert_reports(
            &p,
            "standing outside",
            |v| matches!(v, Violation::EndogenousOutside { object, .. } if *object == o),
        );
        for o in moving(patch) {
            let mut p = patch.clone();
            for s in &mut p.endogenous[o].samples {
                *s += Vec2::new(100.0, 0.0);
            }
            assert_reports(
                &p,
                "loop moved away",
                |v| matches!(v, Violation::EndogenousOutside { object, .. } if *object == o),
            );
        }
    }
}

/// Guards the endogenous speed check: one sample of a moving loop jumps 1 m (at least 4 m/s
/// over its 0.05–0.25 s step, faster than any endogenous object may move).
#[test]
fn a_too_fast_endogenous_object_is_caught() {
    let mut tested = 0;
    for patch in valid_patches() {
        for o in moving(patch) {
            let mut p = patch.clone();
            let n = p.endogenous[o].samples.len();
            p.endogenous[o].samples[n / 2] += Vec2::new(1.0, 0.0);
            assert_reports(
                &p,
                "sample jumps 1 m",
                |v| matches!(v, Violation::EndogenousSpeed { object, .. } if *object == o),
            );
            tested += 1;
        }
    }
    assert!(tested >= 1, "no patch had a moving endogenous object");
}

/// Guards the endogenous loop closure: the loop cut to a third (the object walks a third of
/// its loop and jumps back at the period's wrap), and its last three samples dropped (a seam
/// of four steps). For the slow loops (an idle person's sway, a talking group) both jumps
/// are far below the speed limit: only the closure check sees them.
#[test]
fn an_open_endogenous_loop_is_caught() {
    let mut tested = 0;
    let mut below_speed_limit = 0;
    for patch in valid_patches() {
        for o in moving(patch) {
            let n = patch.endogenous[o].samples.len();
            let mut cut = patch.clone();
            cut.endogenous[o].samples.truncate(n / 3 + 1);
            let mut dropped = patch.clone();
            dropped.endogenous[o].samples.truncate(n - 3);
            for (what, p) in [("cut to a third", &cut), ("last three samples dropped", &dropped)] {
                assert_reports(p, what, |v| matches!(v, Violation::EndogenousOpen { object, .. } if *object == o));
                let report = verify(p);
                if !report.violations.iter().any(|v| matches!(v, Violation::EndogenousSpeed { .. })) {
                    below_speed_limit += 1;
                }
            }
            tested += 1;
        }
    }
    assert!(tested >= 2, "only {tested} moving endogenous objects");
    assert!(below_speed_limit >= 1, "no damage here was one the speed check misses");
}

/// Periodicity cannot be broken through the data (see the file's header). None of the
/// damages of this file reports it: the check compares the runtime with the data, whatever
/// the data (a walker starting exactly at an instant the check samples is tested in
/// `tests/periodicity.rs`).
#[test]
fn periodicity_is_not_broken_by_any_damage() {
    for patch in valid_patches() {
        let mut damaged = Vec::new();
        let mut p = patch.clone();
        p.trajectories[0].points[4] += Vec2::new(0.3, 0.0);
        damaged.push(p);
        let mut p = patch.clone();
        p.trajectories[0].t_end += 0.5;
        damaged.push(p);
        let mut p = patch.clone();
        p.trajectories[0].t_start += PERIOD;
        damaged.push(p);
        for p in &damaged {
            let report = verify(p);
            assert!(!report.is_ok());
            assert!(
                !report.violations.iter().any(|v| matches!(v, Violation::Periodicity { .. })),
                "{:?}",
                report.violations
            );
        }
    }
}

/// Guards the face clearance *while held*: a walker held at its input keeps a body radius
/// from the other faces' lines (not only their segments). The patch's bottom side bends by
/// 5° at (8, 0), a flat vertex where two neighbours below would meet; its crossing, made
/// 4 m from that vertex, is moved (with the whole walk) to 1.5 m, where the held walker is
/// 1.5 m from the next face's segment but 0.13 m from its line.
#[test]
fn a_walker_held_next_to_a_flat_vertex_is_caught() {
    let bend = 5f32.to_radians();
    let poly = bent_cell(Vec2::new(8.0 + 8.0 * bend.cos(), 8.0 * bend.sin()));
    let faces = one_walker_faces(&poly, 4.0, 4.0);
    let valid = generate_checked(&input(poly, faces, 1), &open_template(), &data()).expect("4 m from the vertex");
    let mut p = valid.clone();
    p.faces[0].pattern.points[0].u += 2.5;
    p.faces[3].pattern.points[0].u -= 2.5;
    for q in &mut p.trajectories[0].points {
        q.x += 2.5;
    }
    assert_reports(
        &p,
        "held 1.5 m from a 175° vertex",
        |v| matches!(v, Violation::FaceClearance { trajectory: 0, face: 1, distance, .. } if *distance < 0.2),
    );
}
