//! Patch creation in the book's steps (7.7.3): pattern assembly, objects, then exogenous
//! trajectories — initialization (pairing), velocity adaptation, collision avoidance — and a
//! final independent [`verify`].

use glam::Vec2;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use super::assembly::assemble;
use super::avoidance::{Chain, Environment, Ghost, solve};
use super::objects::place_objects;
use super::pairing::pair;
use super::velocity::{Crossing, Plan, detour, lay_out, plan};
use super::{GenerateError, GenerationConfig, IoRef, Patch, Shape, Trajectory, VerifyReport, verify};
use crate::geom::{ConvexPolygon, Motion, closest_approach, segment_segment_distance};
use crate::pattern::Pattern;
use crate::template::{DataSet, PatchTemplate};

/// What a patch is made from: its shape, the pattern of each face (with the orientation flag:
/// `true` when the patch walks the edge against the pattern's canonical direction), the
/// patterns of the template's portals, and a seed.
#[derive(Clone, Debug)]
pub struct PatchInput {
    pub polygon: ConvexPolygon,
    pub faces: Vec<(Pattern, bool)>,
    pub portals: Vec<Pattern>,
    pub seed: u64,
}

/// A crossing's held stretch as a linear motion (times, positions) and its (face, point).
type HeldCrossing = ([f64; 2], [Vec2; 2], (usize, usize));

/// How long a crossing's ghost lasts (the walker a body radius and 5 cm deep on the other
/// side of the face), s; the same depth as verify's.
fn ghost_time(r: f32, speed: f32) -> f64 {
    if speed > 0.0 { f64::from(r + 0.05) / f64::from(speed) } else { 0.0 }
}

/// Generates a patch of `template` from `input`. The result passes [`verify`]; every failure
/// is a typed [`GenerateError`]. Deterministic: the same input and settings give the same
/// patch, bit for bit.
pub fn generate(
    input: &PatchInput,
    template: &PatchTemplate,
    data: &DataSet,
    config: &GenerationConfig,
) -> Result<Patch, GenerateError> {
    generate_inner(input, template, data, config, false).map(|(patch, _)| patch)
}

/// Like [`generate`], but one attempt only, and the patch is returned with its
/// [`VerifyReport`] even when it still has violations. For measuring what accuracy costs
/// (`crowdpatch report accuracy`); never hand such a patch to a world.
pub fn generate_unchecked(
    input: &PatchInput,
    template: &PatchTemplate,
    data: &DataSet,
    config: &GenerationConfig,
) -> Result<(Patch, VerifyReport), GenerateError> {
    let mut one = config.clone();
    one.attempts = 1;
    generate_inner(input, template, data, &one, true)
}

fn generate_inner(
    input: &PatchInput,
    template: &PatchTemplate,
    data: &DataSet,
    config: &GenerationConfig,
    keep_violations: bool,
) -> Result<(Patch, VerifyReport), GenerateError> {
    config.validate().map_err(GenerateError::InvalidConfig)?;
    let faces = assemble(input, template, data, config)?;
    let period = faces[0].pattern.period;
    let grid = config.validate_for(period).map_err(GenerateError::InvalidConfig)?;
    let limits = config.limits;
    let r = limits.radius;
    let polygon = &input.polygon;
    let mut rng = ChaCha8Rng::seed_from_u64(crate::seed::mix(input.seed, 0));

    // Crossings, with how long each is held on the normal: long enough to be a body radius
    // deep, and never leaving the patch (a crossing next to an acute corner cannot be used).
    // Held, a walker is exempt from its own face's clearance only: it keeps a body radius
    // from every other face's segment all along the hold (next to an obtuse corner it is
    // closest at the crossing), and from their lines at both possible ends of the hold.
    let mut ins = Vec::new();
    let mut outs = Vec::new();
    for (fi, f) in faces.iter().enumerate() {
        for (pi, p) in f.pattern.points.iter().enumerate() {
            let hold = config.crossing_hold.max(f64::from(r + 0.05) / f64::from(p.speed));
            let position = f.position(p);
            let inward = f.inward_normal();
            for depth_time in [hold, hold + grid.step()] {
                let end = position + inward * (p.speed * depth_time as f32);
                let others = (0..polygon.len())
                    .filter(|&j| j != fi)
                    .map(|j| polygon.face_distance(j, end))
                    .fold(f32::INFINITY, f32::min);
                let own_ok = fi >= polygon.len() || polygon.face_distance(fi, end) >= r - 1e-4;
                if others < r || !own_ok {
                    return Err(GenerateError::CrossingLeavesPatch { face: fi, point: pi, hold });
                }
            }
            let deepest = position + inward * (p.speed * (hold + grid.step()) as f32);
            let along_hold = (0..polygon.len())
                .filter(|&j| j != fi)
                .map(|j| {
                    let (a, b) = polygon.face(j);
                    segment_segment_distance(position.as_dvec2(), deepest.as_dvec2(), a.as_dvec2(), b.as_dvec2())
                })
                .fold(f64::INFINITY, f64::min);
            if along_hold < f64::from(r) {
                return Err(GenerateError::CrossingLeavesPatch { face: fi, point: pi, hold });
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

    // Held crossings must not meet each other, on the same face or across a corner.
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

    let (statics, endogenous) = place_objects(template, &data.catalogue, polygon, &faces, &limits, &mut rng)?;
    let obstacles: Vec<Shape> = statics.iter().map(|s| s.shape.clone()).collect();
    let v_cap = (limits.v_max * 0.9).max(limits.v_min);

    let mut last_error = None;
    // Velocity adaptation's first answer for every input → output pair (attempts differ
    // only in preferences and pairing).
    let plans: Vec<Vec<Option<Plan>>> =
        ins.iter().map(|ci| outs.iter().map(|co| plan(ci, co, &grid, v_cap, 0)).collect()).collect();
    for attempt in 0..config.attempts.max(1) {
        // Step 1: initialization — pairing across different faces.
        let prefs: Vec<f32> = ins.iter().map(|_| limits.v_pref + rng.random_range(-0.2..0.2f32)).collect();
        // Scored on the held ends before they are rounded to the grid, so that the same
        // input is paired the same way at every phase step.
        let cost = |i: usize, o: usize| match &plans[i][o] {
            Some(p) => {
                let (ci, co) = (&ins[i], &outs[o]);
                let a = ci.position + ci.velocity * ci.hold as f32;
                let b = co.position - co.velocity * co.hold as f32;
                let span = (p.t_end - co.hold - ci.t - ci.hold) as f32;
                let chord_speed = if span > 1e-3 { a.distance(b) / span } else { p.chord_speed };
                let dv = chord_speed - prefs[i];
                dv * dv + if chord_speed < limits.v_min { 4.0 } else { 0.0 }
            }
            None => 1e6,
        };
        let Some(pairing) = pair(&ins, &outs, &cost, &mut rng) else {
            return Err(GenerateError::NoWayOut { face: 0, inputs: ins.len(), outputs_elsewhere: 0 });
        };

        // Step 2: velocity adaptation — extra periods (k) and waypoints.
        let mut chains = Vec::with_capacity(ins.len());
        let mut failure = None;
        for (i, &o) in pairing.iter().enumerate() {
            let (ci, co) = (&ins[i], &outs[o]);
            let Some(p) = plans[i][o].clone() else {
                failure = Some(GenerateError::InfeasibleTrajectory {
                    face_in: ci.at.face.into(),
                    face_out: co.at.face.into(),
                    why: "faster than v_max even over four periods".into(),
                });
                break;
            };
            let slow = (prefs[i] - 0.3).max(limits.v_min * 1.6);
            let mut p = p;
            let (mut knots, cruise) = loop {
                let span = (grid.time(p.g_b) - grid.time(p.g_a)) as f32;
                let target_speed = if p.chord_speed < slow { slow } else { p.chord_speed };
                let waypoints =
                    detour(p.p_a, p.p_b, target_speed * span, polygon, &obstacles, r, &mut rng).unwrap_or_default();
                let mut pts = vec![p.p_a];
                pts.extend(&waypoints);
                pts.push(p.p_b);
                let (knots, cruise) = lay_out(&pts, ci.velocity, co.velocity, p.g_b - p.g_a, grid.step(), limits.v_min);
                // The curved path is longer than the chord: take another period if too fast.
                if cruise > limits.v_max * 0.9
                    && let Some(next) = plan(ci, co, &grid, v_cap, p.k + 1)
                {
                    p = next;
                    continue;
                }
                break (knots, cruise);
            };
            if !(limits.v_min * 1.3..=limits.v_max * 0.92).contains(&cruise) {
                failure = Some(GenerateError::InfeasibleTrajectory {
                    face_in: ci.at.face.into(),
                    face_out: co.at.face.into(),
                    why: format!(
                        "no path inside the patch lets it walk at a speed within limits (cruise {cruise:.2} m/s)"
                    ),
                });
                break;
            }
            // Pin the held ends exactly: every grid sample of each hold on the crossing's
            // line (from 10 ms after the crossing, so that the first segment is long enough
            // to carry the crossing velocity in f32), plus a virtual particle one step
            // outside. The whole hold is then in the solver's view: others dodge it.
            knots[0] = p.p_a;
            *knots.last_mut().expect("at least 4 knots") = p.p_b;
            let g_in = grid.ceil_index(ci.t + 0.01).min(p.g_a);
            let g_out = grid.floor_index(p.t_end - 0.01).max(p.g_b);
            let on_line =
                |c: &Crossing, t_cross: f64, g: i64| c.position + c.velocity * (grid.time(g) - t_cross) as f32;
            let mut x = Vec::with_capacity(knots.len() + (p.g_a - g_in + g_out - p.g_b) as usize + 2);
            x.extend((g_in - 1..p.g_a).map(|g| on_line(ci, ci.t, g)));
            x.extend(knots);
            x.extend((p.g_b + 1..=g_out + 1).map(|g| on_line(co, p.t_end, g)));
            let pinned = [(p.g_a - g_in + 2) as usize, (g_out - p.g_b + 2) as usize];
            chains.push((Chain::held(g_in - 1, x, pinned), ci.at, co.at, ci.t, p.t_end, ci.position, co.position));
        }
        if let Some(e) = failure {
            last_error = Some(e);
            continue;
        }
        let present: f64 = chains.iter().map(|c| c.4 - c.3).sum::<f64>() / period;
        let occupied = present as f32 * std::f32::consts::PI * r * r;
        if occupied > 0.3 * polygon.area() {
            return Err(GenerateError::InfeasibleDensity { walkers: present, area: polygon.area() });
        }

        // Step 3: collision avoidance in periodic space-time, ghosts included (times of the
        // owner's own crossing: its input at t_start, its output at t_end).
        let mut solver_ghosts = Vec::new();
        for (i, &o) in pairing.iter().enumerate() {
            let (ci, co, t_end) = (&ins[i], &outs[o], chains[i].4);
            if usize::from(ci.at.face) < polygon.len() {
                let g = ghost_time(r, ci.velocity.length());
                let p0 = ci.position - ci.velocity * g as f32;
                solver_ghosts.push(Ghost { t0: ci.t - g, t1: ci.t, p0, velocity: ci.velocity, owner: i });
            }
            if usize::from(co.at.face) < polygon.len() {
                let g = ghost_time(r, co.velocity.length());
                solver_ghosts.push(Ghost {
                    t0: t_end,
                    t1: t_end + g,
                    p0: co.position,
                    velocity: co.velocity,
                    owner: i,
                });
            }
        }
        let mut solver_chains: Vec<Chain> = chains.iter().map(|c| c.0.clone()).collect();
        let env = Environment::new(polygon, &obstacles, &endogenous, solver_ghosts, &grid, &limits, config);
        solve(&mut solver_chains, &env, config.max_iterations);

        let trajectories: Vec<Trajectory> = chains
            .iter()
            .zip(&solver_chains)
            .map(|(c, s)| {
                let inner = &s.x[1..s.x.len() - 1];
                let mut points = Vec::with_capacity(inner.len() + 2);
                points.push(c.5);
                points.extend_from_slice(inner);
                points.push(c.6);
                Trajectory { input: c.1, output: c.2, t_start: c.3, t_end: c.4, first_knot: s.first + 1, points }
            })
            .collect();
        let patch = Patch {
            template: template.name.clone(),
            seed: input.seed,
            grid,
            limits,
            polygon: polygon.clone(),
            faces: faces.clone(),
            statics: statics.clone(),
            endogenous: endogenous.clone(),
            trajectories,
        };
        // Later attempts may follow: stop at the first violation, except on the last one,
        // whose full report names what is left.
        let last = attempt + 1 == config.attempts.max(1);
        let report = if last || keep_violations { verify(&patch) } else { super::verify::verify_first(&patch) };
        if report.is_ok() || keep_violations {
            return Ok((patch, report));
        }
        last_error = Some(GenerateError::Unresolved {
            attempts: attempt + 1,
            violations: report.violations.len(),
            first: report.violations[0].to_string(),
        });
    }
    Err(last_error.unwrap_or(GenerateError::Unresolved { attempts: 0, violations: 0, first: String::new() }))
}
