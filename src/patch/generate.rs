//! Patch creation in the book's steps (7.7.3): pattern assembly, objects, then exogenous
//! trajectories — initialization (pairing), velocity adaptation, collision avoidance — and a
//! final independent [`verify`].

use glam::Vec2;
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use super::avoidance::{Chain, Environment, solve};
use super::objects::place_objects;
use super::spline::clamped_spline;
use super::{Face, GenerateError, GenerationConfig, IoRef, Patch, Shape, Trajectory, VerifyReport, verify};
use crate::geom::{ConvexPolygon, Motion, closest_approach};
use crate::pattern::Pattern;
use crate::template::{DataSet, PatchTemplate};
use crate::time::PhaseGrid;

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

/// A crossing seen from the patch: where, when, with which velocity.
#[derive(Clone, Copy, Debug)]
struct Crossing {
    at: IoRef,
    position: Vec2,
    velocity: Vec2,
    t: f64,
    /// How long the walker is held on the normal inside the patch, s.
    hold: f64,
}

/// A crossing's held stretch as a linear motion (times, positions) and its (face, point).
type HeldCrossing = ([f64; 2], [Vec2; 2], (usize, usize));

/// Velocity adaptation's answer for one input→output pair.
#[derive(Clone, Debug)]
struct Plan {
    t_end: f64,
    g_a: i64,
    g_b: i64,
    p_a: Vec2,
    p_b: Vec2,
    /// Speed of the straight path between the held ends.
    chord_speed: f32,
    /// Extra periods.
    k: u32,
}

fn plan(cin: &Crossing, cout: &Crossing, grid: &PhaseGrid, v_cap: f32, k_min: u32) -> Option<Plan> {
    let period = grid.period;
    let base = (cout.t - cin.t).rem_euclid(period);
    for k in k_min..4 {
        let t_end = cin.t + base + f64::from(k) * period;
        let g_a = grid.ceil_index(cin.t + cin.hold);
        let g_b = grid.floor_index(t_end - cout.hold);
        if g_b - g_a < 3 {
            continue;
        }
        let p_a = cin.position + cin.velocity * (grid.time(g_a) - cin.t) as f32;
        let p_b = cout.position - cout.velocity * (t_end - grid.time(g_b)) as f32;
        let span = (grid.time(g_b) - grid.time(g_a)) as f32;
        let chord_speed = p_a.distance(p_b) / span.max(1e-6);
        if chord_speed <= v_cap {
            return Some(Plan { t_end, g_a, g_b, p_a, p_b, chord_speed, k });
        }
    }
    None
}

/// Bipartite matching of inputs to outputs of other faces (Kuhn's augmenting paths in a
/// seeded order), then random swaps that bring walkers closer to their preferred speed.
fn pair(
    ins: &[Crossing],
    outs: &[Crossing],
    cost: &dyn Fn(usize, usize) -> f32,
    rng: &mut ChaCha8Rng,
) -> Option<Vec<usize>> {
    let n = ins.len();
    let allowed = |i: usize, o: usize| ins[i].at.face != outs[o].at.face;
    let mut order: Vec<usize> = (0..n).collect();
    let mut out_order: Vec<usize> = (0..n).collect();
    shuffle(&mut order, rng);
    shuffle(&mut out_order, rng);
    let mut owner: Vec<Option<usize>> = vec![None; n];
    fn augment(
        i: usize,
        seen: &mut [bool],
        owner: &mut [Option<usize>],
        out_order: &[usize],
        allowed: &dyn Fn(usize, usize) -> bool,
    ) -> bool {
        for &o in out_order {
            if allowed(i, o) && !seen[o] {
                seen[o] = true;
                if owner[o].is_none_or(|j| augment(j, seen, owner, out_order, allowed)) {
                    owner[o] = Some(i);
                    return true;
                }
            }
        }
        false
    }
    // Most inputs find a free output at once; augmenting paths only for the rest.
    let mut seen = vec![false; n];
    for &i in &order {
        if let Some(&o) = out_order.iter().find(|&&o| owner[o].is_none() && allowed(i, o)) {
            owner[o] = Some(i);
            continue;
        }
        seen.fill(false);
        if !augment(i, &mut seen, &mut owner, &out_order, &allowed) {
            return None;
        }
    }
    let mut of_input = vec![0usize; n];
    for (o, i) in owner.iter().enumerate() {
        of_input[i.expect("perfect matching")] = o;
    }
    if n >= 2 {
        for _ in 0..(n * n * 4).min(4000) {
            let i = rng.random_range(0..n);
            let j = rng.random_range(0..n);
            let (oi, oj) = (of_input[i], of_input[j]);
            if i == j || !allowed(i, oj) || !allowed(j, oi) {
                continue;
            }
            if cost(i, oj) + cost(j, oi) < cost(i, oi) + cost(j, oj) {
                of_input.swap(i, j);
            }
        }
    }
    Some(of_input)
}

fn shuffle<T>(v: &mut [T], rng: &mut ChaCha8Rng) {
    for i in (1..v.len()).rev() {
        let j = rng.random_range(0..=i);
        v.swap(i, j);
    }
}

/// Clearance score of a waypoint: how far it is from the walls and obstacles beyond what a
/// walker needs (negative: unusable).
fn waypoint_score(w: Vec2, polygon: &ConvexPolygon, obstacles: &[Shape], r: f32) -> f32 {
    let wall = polygon.inside_distance(w) - (r + 0.3);
    let obstacle = obstacles.iter().map(|s| s.point_distance(w)).fold(f32::INFINITY, f32::min) - (r + 0.2);
    wall.min(obstacle)
}

/// Waypoints that lengthen the path `a → b` to `target` metres (book: velocity adaptation).
fn detour(
    a: Vec2,
    b: Vec2,
    target: f32,
    polygon: &ConvexPolygon,
    obstacles: &[Shape],
    r: f32,
    rng: &mut ChaCha8Rng,
) -> Option<Vec<Vec2>> {
    let chord = a.distance(b);
    if target <= chord {
        return Some(Vec::new());
    }
    // One waypoint on the ellipse with foci a, b whose string is `target`.
    let (ha, c) = (target * 0.5, chord * 0.5);
    let hb = (ha * ha - c * c).max(0.0).sqrt();
    let e1 = (b - a).try_normalize().unwrap_or(Vec2::X);
    let e2 = e1.perp();
    let mid = (a + b) * 0.5;
    let offset = rng.random_range(0.0..std::f32::consts::TAU);
    let mut best: Option<(f32, Vec2)> = None;
    for i in 0..24 {
        let th = offset + std::f32::consts::TAU * i as f32 / 24.0;
        let w = mid + e1 * (ha * th.cos()) + e2 * (hb * th.sin());
        // Prefer the flanks of the ellipse: its tips make hairpin turns.
        let s = waypoint_score(w, polygon, obstacles, r);
        let s = if s >= 0.0 { s + 2.0 * th.sin().abs() } else { s };
        if s >= 0.0 && best.is_none_or(|(bs, _)| s > bs) {
            best = Some((s, w));
        }
    }
    if let Some((_, w)) = best {
        return Some(vec![w]);
    }
    // Two waypoints pulled toward anchors near the corners, scaled to the length wanted.
    let centre = polygon.centroid();
    let mut anchors: Vec<Vec2> = polygon
        .vertices()
        .iter()
        .filter_map(|&v| {
            (0..20).map(|k| v.lerp(centre, k as f32 / 20.0)).find(|&p| waypoint_score(p, polygon, obstacles, r) >= 0.0)
        })
        .collect();
    anchors.push(centre);
    let q1 = a.lerp(b, 1.0 / 3.0);
    let q2 = a.lerp(b, 2.0 / 3.0);
    let mut pairs: Vec<(Vec2, Vec2)> = Vec::new();
    for &p in &anchors {
        for &q in &anchors {
            if p != q {
                pairs.push((p, q));
            }
        }
    }
    shuffle(&mut pairs, rng);
    let path_len = |w1: Vec2, w2: Vec2| a.distance(w1) + w1.distance(w2) + w2.distance(b);
    for (p, q) in pairs {
        if path_len(p, q) < target {
            continue;
        }
        let (mut lo, mut hi) = (0.0f32, 1.0f32);
        for _ in 0..30 {
            let m = 0.5 * (lo + hi);
            if path_len(q1.lerp(p, m), q2.lerp(q, m)) < target { lo = m } else { hi = m }
        }
        let (w1, w2) = (q1.lerp(p, hi), q2.lerp(q, hi));
        if waypoint_score(w1, polygon, obstacles, r) >= -0.2 && waypoint_score(w2, polygon, obstacles, r) >= -0.2 {
            return Some(vec![w1, w2]);
        }
    }
    None
}

/// Lays out the particle chain of one walker: a smooth path through `pts` (leaving along
/// `v_in`, arriving along `v_out`), walked with a speed profile that ramps from the crossing
/// speed to a cruising speed and back, so that speed and acceleration start within limits.
/// Returns `steps + 1` positions, one per grid step, and the cruising speed.
fn lay_out(pts: &[Vec2], v_in: Vec2, v_out: Vec2, steps: i64, h: f64, v_min: f32) -> (Vec<Vec2>, f32) {
    // Geometry: clamped spline in a pseudo-time proportional to chord length, sampled densely.
    let lens: Vec<f32> = pts.windows(2).map(|w| w[0].distance(w[1])).collect();
    let total: f32 = lens.iter().sum::<f32>().max(1e-4);
    let (s_in, s_out) = (v_in.length().max(1e-3), v_out.length().max(1e-3));
    let mean_speed = 0.5 * (s_in + s_out);
    let tau_total = f64::from(total / mean_speed);
    let mut times = vec![0.0];
    let mut acc = 0.0;
    for l in &lens[..lens.len() - 1] {
        acc += l;
        times.push(tau_total * f64::from(acc / total));
    }
    times.push(tau_total);
    let dense_n = (steps as usize * 8).max(16);
    let at: Vec<f64> = (0..=dense_n).map(|i| tau_total * i as f64 / dense_n as f64).collect();
    let dir_in = v_in / s_in * mean_speed;
    let dir_out = v_out / s_out * mean_speed;
    let curve = clamped_spline(&times, pts, dir_in, dir_out, &at);
    let mut arc = Vec::with_capacity(curve.len());
    let mut l = 0.0f32;
    arc.push(0.0);
    for w in curve.windows(2) {
        l += w[0].distance(w[1]);
        arc.push(l);
    }
    let length = l.max(1e-4);
    // Timing: ramps of acceleration `a` from the crossing speeds to a cruise speed `vc`
    // chosen (by bisection) so that the distance walked is the path length.
    let duration = steps as f64 * h;
    let walked = |vc: f64, a: f64| -> f64 {
        let (vi, vo) = (f64::from(s_in), f64::from(s_out));
        let t1 = ((vc - vi).abs() / a).min(duration * 0.5);
        let t2 = ((vc - vo).abs() / a).min(duration * 0.5);
        let v1 = vi + (vc - vi).signum() * a * t1;
        let v2 = vo + (vc - vo).signum() * a * t2;
        0.5 * (vi + v1) * t1 + 0.5 * (v2 + vo) * t2 + vc * (duration - t1 - t2).max(0.0)
    };
    let a = 0.8;
    let (mut lo, mut hi) = (f64::from(v_min) * 0.5, 4.0f64);
    for _ in 0..50 {
        let m = 0.5 * (lo + hi);
        if walked(m, a) < f64::from(length) { lo = m } else { hi = m }
    }
    let vc = 0.5 * (lo + hi);
    let distance_at = |t: f64| -> f64 {
        let (vi, vo) = (f64::from(s_in), f64::from(s_out));
        let t1 = ((vc - vi).abs() / a).min(duration * 0.5);
        let t2 = ((vc - vo).abs() / a).min(duration * 0.5);
        let ai = (vc - vi).signum() * a;
        let ao = (vc - vo).signum() * a;
        let v1 = vi + ai * t1;
        let mut d = if t < t1 {
            vi * t + 0.5 * ai * t * t
        } else {
            0.5 * (vi + v1) * t1 + vc * (t - t1).min((duration - t1 - t2).max(0.0))
        };
        let t_cruise_end = duration - t2;
        if t > t_cruise_end && t1 <= t_cruise_end {
            let u = t - t_cruise_end;
            d = 0.5 * (vi + v1) * t1 + vc * (t_cruise_end - t1).max(0.0) + vc * u - 0.5 * ao * u * u;
        }
        d
    };
    let scale = f64::from(length) / distance_at(duration).max(1e-6);
    let knots = (0..=steps)
        .map(|k| {
            let d = (distance_at(k as f64 * h) * scale).clamp(0.0, f64::from(length)) as f32;
            let i = arc.partition_point(|&x| x <= d).clamp(1, arc.len() - 1);
            let seg = (arc[i] - arc[i - 1]).max(1e-9);
            curve[i - 1].lerp(curve[i], ((d - arc[i - 1]) / seg).clamp(0.0, 1.0))
        })
        .collect();
    (knots, (vc * scale) as f32)
}

fn splitmix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    x = (x ^ (x >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}

/// Checks the book's two assembly conditions and everything a patch needs of its faces.
fn assemble(
    input: &PatchInput,
    template: &PatchTemplate,
    data: &DataSet,
    config: &GenerationConfig,
) -> Result<Vec<Face>, GenerateError> {
    let n = input.polygon.len();
    if input.faces.len() != n {
        return Err(GenerateError::FaceCount { polygon: n, patterns: input.faces.len() });
    }
    if input.portals.len() != template.portals.len() {
        return Err(GenerateError::PortalCount {
            template: template.name.clone(),
            expected: template.portals.len(),
            got: input.portals.len(),
        });
    }
    let mut faces: Vec<Face> = input
        .faces
        .iter()
        .enumerate()
        .map(|(i, (pattern, reversed))| {
            let (a, b) = input.polygon.face(i);
            Face { a, b, pattern: pattern.clone(), reversed: *reversed }
        })
        .collect();
    for (spec, pattern) in template.portals.iter().zip(&input.portals) {
        faces.push(Face { a: spec.a, b: spec.b, pattern: pattern.clone(), reversed: false });
    }
    let period = faces[0].pattern.period;
    if !(period.is_finite() && period > 0.0) {
        return Err(GenerateError::InvalidConfig(format!("period {period} s must be positive")));
    }
    let (mut inputs, mut outputs) = (0usize, 0usize);
    for (i, f) in faces.iter().enumerate() {
        if (f.pattern.period - period).abs() > 1e-9 {
            return Err(GenerateError::PeriodMismatch {
                face: i,
                pattern: f.pattern.id(),
                period: f.pattern.period,
                expected: period,
            });
        }
        let len = f.length();
        if (f.pattern.length - len).abs() > 1e-3 * len.max(1.0) {
            return Err(GenerateError::LengthMismatch {
                face: i,
                pattern: f.pattern.id(),
                pattern_length: f.pattern.length,
                face_length: len,
            });
        }
        if i < n {
            let spec = data.patterns.get(&f.pattern.name).ok_or_else(|| GenerateError::Unknown {
                what: "pattern",
                name: f.pattern.name.clone(),
                template: template.name.clone(),
            })?;
            if !template.rule(i, n).accepts(spec) {
                return Err(GenerateError::PatternNotAccepted {
                    face: i,
                    template: template.name.clone(),
                    pattern: f.pattern.id(),
                });
            }
        }
        for p in &f.pattern.points {
            if !(p.t.is_finite()
                && (0.0..period).contains(&p.t)
                && p.u.is_finite()
                && p.speed.is_finite()
                && p.speed > 0.0)
            {
                return Err(GenerateError::InvalidConfig(format!("face {i}: crossing {p:?} is out of range")));
            }
            if f.is_input(p) { inputs += 1 } else { outputs += 1 }
        }
    }
    if inputs != outputs {
        return Err(GenerateError::Unbalanced { inputs, outputs });
    }
    for (i, f) in faces.iter().enumerate() {
        let here_in = f.pattern.points.iter().filter(|p| f.is_input(p)).count();
        let here_out = f.pattern.points.len() - here_in;
        if here_in > outputs - here_out {
            return Err(GenerateError::NoWayOut { face: i, inputs: here_in, outputs_elsewhere: outputs - here_out });
        }
    }
    let _ = config;
    Ok(faces)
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
    let mut rng = ChaCha8Rng::seed_from_u64(splitmix(input.seed));

    // Crossings, with how long each is held on the normal: long enough to be a body radius
    // deep, and never leaving the patch (a crossing next to an acute corner cannot be used).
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
            let h = (c.hold + grid.step() + 0.3) as f32;
            let id = (usize::from(c.at.face), usize::from(c.at.point));
            if is_in {
                ([c.t, c.t + f64::from(h)], [c.position, c.position + c.velocity * h], id)
            } else {
                ([c.t - f64::from(h), c.t], [c.position - c.velocity * h, c.position], id)
            }
        })
        .collect();
    let longest = held.iter().map(|h| h.0[1] - h.0[0]).fold(0.0, f64::max);
    let shifts = (2.0 * longest / period).ceil() as i32 + 1;
    for (i, a) in held.iter().enumerate() {
        for b in &held[i + 1..] {
            for k in -shifts..=shifts {
                let ma = Motion { times: &a.0, points: &a.1, shift: 0.0 };
                let mb = Motion { times: &b.0, points: &b.1, shift: f64::from(k) * period };
                if let Some((d, _)) = closest_approach(ma, mb)
                    && d < f64::from(2.0 * r + 0.05)
                {
                    return Err(GenerateError::CrossingsCollide { a: a.2, b: b.2, distance: d });
                }
            }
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
        let cost = |i: usize, o: usize| match &plans[i][o] {
            Some(p) => {
                let dv = p.chord_speed - prefs[i];
                dv * dv + if p.chord_speed < limits.v_min { 4.0 } else { 0.0 }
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
            // Pin the held ends exactly, and add the virtual knots one step outside.
            knots[0] = p.p_a;
            *knots.last_mut().expect("at least 4 knots") = p.p_b;
            let h = grid.step() as f32;
            let mut x = Vec::with_capacity(knots.len() + 2);
            x.push(p.p_a - ci.velocity * h);
            x.extend(knots);
            x.push(p.p_b + co.velocity * h);
            chains.push((Chain::new(p.g_a - 1, x), ci.at, co.at, ci.t, p.t_end, ci.position, co.position));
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

        // Step 3: collision avoidance in periodic space-time.
        let mut solver_chains: Vec<Chain> = chains.iter().map(|c| c.0.clone()).collect();
        let env = Environment::new(polygon, &obstacles, &endogenous, &grid, &limits, config);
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
