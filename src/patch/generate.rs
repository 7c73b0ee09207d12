//! Patch creation in the book's steps (7.7.3): pattern assembly, objects, then exogenous
//! trajectories — initialization (pairing), velocity adaptation, collision avoidance — and a
//! final independent [`verify`].
//!
//! 1. **Assembly** (`assembly`), then the crossings and their holds (`crossings`): every
//!    failure is a typed [`GenerateError`].
//! 2. **Objects** (`objects`): fixed obstacles, then statics and endogenous objects.
//! 3. **Exogenous trajectories**, per attempt: pairing (`pairing`), velocity adaptation
//!    (`velocity`), collision avoidance (`avoidance`).
//! 4. **[`verify`]** on the result; on violations a new pairing, up to `attempts` (default 8:
//!    with 4, up to 4.5 % of a template's draws failed every pairing), then
//!    `GenerateError::Unresolved` naming the first violation.
//!
//! Deterministic: every choice comes from one `ChaCha8Rng` seeded by the input's seed, so the
//! same input and settings give the same patch, bit for bit.

use glam::Vec2;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use super::assembly::assemble;
use super::avoidance::{Chain, Environment, Ghost, solve};
use super::config::GenerationConfig;
use super::crossings::{Crossing, crossings, ghost_time, held_apart};
use super::error::GenerateError;
use super::input::PatchInput;
use super::objects::place_objects;
use super::pairing::pair;
use super::patch::{EndogenousObject, Outline, Patch};
use super::trajectory::{IoRef, Trajectory};
use super::velocity::{Plan, detour, lay_out, pairing_cost, plan, slowest_cruise};
use super::verify::{VerifyReport, verify, verify_first};
use crate::geom::ConvexPolygon;
use crate::limits::WalkerLimits;
use crate::template::{DataSet, PatchTemplate};
use crate::time::PhaseGrid;

/// One walker after velocity adaptation: its particle chain, its input and output crossings,
/// its start and end times, and its exact positions at both crossings.
type Walk = (Chain, IoRef, IoRef, f64, f64, Vec2, Vec2);

/// What every attempt at a patch shares: the phase grid and limits, the shape and its
/// static obstacles, the crossings, and velocity adaptation's first answer for every
/// input → output pair.
struct Scene<'a> {
    grid: PhaseGrid,
    limits: WalkerLimits,
    polygon: &'a ConvexPolygon,
    obstacles: Vec<Outline>,
    ins: Vec<Crossing>,
    outs: Vec<Crossing>,
    /// `plans[i][o]`: input `i` walking to output `o` (attempts differ only in preferences
    /// and pairing).
    plans: Vec<Vec<Option<Plan>>>,
    v_cap: f32,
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

/// The book's steps: assembly, crossings and holds (held crossings must not meet), objects,
/// then per attempt pairing, velocity adaptation, avoidance, and assembling and verifying
/// the patch.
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

    let (ins, outs) = crossings(&faces, polygon, &grid, config)?;
    held_apart(&ins, &outs, polygon, &grid, r)?;

    let (statics, endogenous) = place_objects(template, &data.catalogue, polygon, &faces, &limits, &mut rng)?;
    let obstacles: Vec<Outline> = statics.iter().map(|s| s.shape.clone()).collect();
    let v_cap = (limits.v_max * 0.9).max(limits.v_min);

    let mut last_error = None;
    // Velocity adaptation's first answer for every input → output pair (attempts differ
    // only in preferences and pairing).
    let plans: Vec<Vec<Option<Plan>>> =
        ins.iter().map(|ci| outs.iter().map(|co| plan(ci, co, &grid, v_cap, 0)).collect()).collect();

    let scene = Scene { grid, limits, polygon, obstacles, ins, outs, plans, v_cap };
    // Pairs whose velocity adaptation failed in an earlier attempt (later pairings avoid
    // them), and how often a pair's walker was named by a violation (each time costs 0.5).
    let mut refused = vec![false; scene.ins.len() * scene.outs.len()];
    let mut blamed = vec![0u8; scene.ins.len() * scene.outs.len()];
    for attempt in 0..config.attempts.max(1) {
        let Some((prefs, pairing)) = scene.pair(attempt, &refused, &blamed, &mut rng) else {
            return Err(GenerateError::NoWayOut { face: 0, inputs: scene.ins.len(), outputs_elsewhere: 0 });
        };
        let chains = match scene.adapt(&pairing, &prefs, &mut rng) {
            Ok(chains) => chains,
            Err((i, e)) => {
                refused[i * scene.outs.len() + pairing[i]] = true;
                last_error = Some(e);
                continue;
            }
        };
        let present: f64 = chains.iter().map(|c| c.4 - c.3).sum::<f64>() / period;
        let occupied = present as f32 * std::f32::consts::PI * r * r;
        if occupied > 0.3 * polygon.area() {
            return Err(GenerateError::InfeasibleDensity { walkers: present, area: polygon.area() });
        }

        let solver_chains = scene.avoid(&pairing, &chains, &endogenous, config);
        let trajectories = trajectories(&chains, &solver_chains);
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
        let report = if last || keep_violations { verify(&patch) } else { verify_first(&patch) };
        if report.is_ok() || keep_violations {
            return Ok((patch, report));
        }
        // Each walker a violation names, once per attempt.
        let mut named: Vec<usize> = report.violations.iter().flat_map(|v| v.trajectories()).flatten().collect();
        named.sort_unstable();
        named.dedup();
        for i in named.into_iter().filter(|&i| i < pairing.len()) {
            let b = &mut blamed[i * scene.outs.len() + pairing[i]];
            *b = b.saturating_add(1);
        }
        last_error = Some(GenerateError::Unresolved {
            attempts: attempt + 1,
            violations: report.violations.len(),
            first: report.violations[0].to_string(),
            faces: blamed_faces(&report, &pairing, &scene, polygon.len()),
        });
    }
    Err(last_error.unwrap_or(GenerateError::Unresolved {
        attempts: 0,
        violations: 0,
        first: String::new(),
        faces: Vec::new(),
    }))
}

/// The polygon faces (portals left out) crossed by the walkers that `report`'s violations
/// name, most named first (ties by index).
fn blamed_faces(report: &VerifyReport, pairing: &[usize], scene: &Scene<'_>, polygon_faces: usize) -> Vec<usize> {
    let mut count = vec![0usize; polygon_faces];
    for i in report.violations.iter().flat_map(|v| v.trajectories()).flatten().filter(|&i| i < pairing.len()) {
        for face in [scene.ins[i].at.face, scene.outs[pairing[i]].at.face].map(usize::from) {
            if face < polygon_faces {
                count[face] += 1;
            }
        }
    }
    let mut faces: Vec<usize> = (0..polygon_faces).filter(|&f| count[f] > 0).collect();
    faces.sort_by_key(|&f| std::cmp::Reverse(count[f]));
    faces
}

impl Scene<'_> {
    /// Step 1: initialization — a preferred speed drawn for every input, then the pairing
    /// across different faces of least cost (`pairing_cost`: turns, detours, speed away from
    /// the preferred one). Attempts after the first add a seeded jitter to every cost, up to
    /// 0.3 per attempt, so that retries try near-optimal pairings, then ever more different
    /// ones; a pair `refused` (its velocity adaptation failed before) costs as much as an
    /// impossible one, and a pair costs 0.5 more for each time a violation of an earlier
    /// attempt named its walker (`blamed`). Returns the preferences and the output of each
    /// input.
    fn pair(
        &self,
        attempt: u32,
        refused: &[bool],
        blamed: &[u8],
        rng: &mut ChaCha8Rng,
    ) -> Option<(Vec<f32>, Vec<usize>)> {
        let (limits, ins, outs, plans) = (self.limits, &self.ins, &self.outs, &self.plans);
        let prefs: Vec<f32> = ins.iter().map(|_| limits.v_pref + rng.random_range(-0.2..0.2f32)).collect();
        let jitter: Vec<f32> = if attempt == 0 {
            Vec::new()
        } else {
            let amplitude = 0.3 * attempt as f32;
            (0..ins.len() * outs.len()).map(|_| rng.random_range(0.0..amplitude)).collect()
        };
        let cost = |i: usize, o: usize| {
            let k = i * outs.len() + o;
            let c = match &plans[i][o] {
                Some(p) if !refused[k] => pairing_cost(&ins[i], &outs[o], p, prefs[i], &limits),
                _ => 1e6,
            };
            c + jitter.get(k).copied().unwrap_or(0.0) + 0.5 * f32::from(blamed[k])
        };
        let pairing = pair(ins, outs, &cost)?;
        Some((prefs, pairing))
    }

    /// Step 2: velocity adaptation of every paired walker; the first that finds no way
    /// within the limits fails the attempt (returned with its input).
    fn adapt(
        &self,
        pairing: &[usize],
        prefs: &[f32],
        rng: &mut ChaCha8Rng,
    ) -> Result<Vec<Walk>, (usize, GenerateError)> {
        let mut chains = Vec::with_capacity(self.ins.len());
        for (i, &o) in pairing.iter().enumerate() {
            chains.push(self.adapt_one(i, o, prefs[i], rng).map_err(|e| (i, e))?);
        }
        Ok(chains)
    }

    /// Velocity adaptation of input `i` walking to output `o` at preferred speed `pref`:
    /// extra periods (k) and waypoints, then the particle chain with its held ends pinned.
    fn adapt_one(&self, i: usize, o: usize, pref: f32, rng: &mut ChaCha8Rng) -> Result<Walk, GenerateError> {
        let (grid, limits, polygon, obstacles, v_cap) =
            (self.grid, self.limits, self.polygon, &self.obstacles, self.v_cap);
        let r = limits.radius;
        let (ins, outs, plans) = (&self.ins, &self.outs, &self.plans);
        let (ci, co) = (&ins[i], &outs[o]);
        let Some(p) = plans[i][o].clone() else {
            return Err(GenerateError::InfeasibleTrajectory {
                face_in: ci.at.face.into(),
                face_out: co.at.face.into(),
                why: "faster than v_max even over four periods".into(),
            });
        };
        let slow = slowest_cruise(pref, &limits);
        let mut p = p;
        let (mut knots, cruise) = loop {
            let span = (grid.time(p.g_b) - grid.time(p.g_a)) as f32;
            // Waypoints only for a walk slower than the slowest cruise: a faster one goes straight.
            let waypoints = if p.chord_speed < slow {
                detour(p.p_a, p.p_b, slow * span, polygon, obstacles, r, rng).unwrap_or_default()
            } else {
                Vec::new()
            };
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
            return Err(GenerateError::InfeasibleTrajectory {
                face_in: ci.at.face.into(),
                face_out: co.at.face.into(),
                why: format!("no path inside the patch lets it walk at a speed within limits (cruise {cruise:.2} m/s)"),
            });
        }
        // Pin the held ends exactly: every grid sample of each hold on the crossing's
        // line (from 10 ms after the crossing, so that the first segment is long enough
        // to carry the crossing velocity in f32), plus a virtual particle one step
        // outside. The whole hold is then in the solver's view: others dodge it.
        knots[0] = p.p_a;
        *knots.last_mut().expect("at least 4 knots") = p.p_b;
        let g_in = grid.ceil_index(ci.t + 0.01).min(p.g_a);
        let g_out = grid.floor_index(p.t_end - 0.01).max(p.g_b);
        let on_line = |c: &Crossing, t_cross: f64, g: i64| c.position + c.velocity * (grid.time(g) - t_cross) as f32;
        let mut x = Vec::with_capacity(knots.len() + (p.g_a - g_in + g_out - p.g_b) as usize + 2);
        x.extend((g_in - 1..p.g_a).map(|g| on_line(ci, ci.t, g)));
        x.extend(knots);
        x.extend((p.g_b + 1..=g_out + 1).map(|g| on_line(co, p.t_end, g)));
        let pinned = [(p.g_a - g_in + 2) as usize, (g_out - p.g_b + 2) as usize];
        Ok((Chain::held(g_in - 1, x, pinned), ci.at, co.at, ci.t, p.t_end, ci.position, co.position))
    }

    /// Step 3: collision avoidance in periodic space-time, ghosts included (times of the
    /// owner's own crossing: its input at t_start, its output at t_end). Returns the solved
    /// chains.
    fn avoid(
        &self,
        pairing: &[usize],
        chains: &[Walk],
        endogenous: &[EndogenousObject],
        config: &GenerationConfig,
    ) -> Vec<Chain> {
        let (grid, limits, polygon, obstacles) = (self.grid, self.limits, self.polygon, &self.obstacles);
        let r = limits.radius;
        let (ins, outs) = (&self.ins, &self.outs);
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
        let env = Environment::new(polygon, obstacles, endogenous, solver_ghosts, &grid, &limits, config);
        solve(&mut solver_chains, &env, config.max_iterations, config.passes);
        solver_chains
    }
}

/// The finished trajectories: each walker's solved chain between its exact crossings (the
/// virtual particles a step outside each end dropped).
fn trajectories(chains: &[Walk], solver_chains: &[Chain]) -> Vec<Trajectory> {
    chains
        .iter()
        .zip(solver_chains)
        .map(|(c, s)| {
            let inner = &s.x[1..s.x.len() - 1];
            let mut points = Vec::with_capacity(inner.len() + 2);
            points.push(c.5);
            points.extend_from_slice(inner);
            points.push(c.6);
            Trajectory { input: c.1, output: c.2, t_start: c.3, t_end: c.4, first_knot: s.first + 1, points }
        })
        .collect()
}
