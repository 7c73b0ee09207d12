//! The constraint projections of one avoidance round: walker–walker, endogenous, static and
//! ghost clearance, staying inside the patch, and the acceleration limit, with every limit
//! prepared once per patch ([`Solver`]); `solve` in the module root runs the rounds.

use glam::Vec2;

use super::chain::{Chain, PushWindow};
use super::environment::{Environment, GhostStep, ghost_buckets};
use crate::patch::patch::Outline;
use crate::time::PhaseGrid;

/// Over-relaxation of contact pushes (measured: 2.0 resolves crowded patches in fewer rounds
/// than 1.0 or 1.5 at every step; the stall rule catches an oscillation).
const OVER_RELAXATION: f32 = 2.0;
/// What pushes are scaled by once progress stalls ([`RELAX_AFTER`](super::RELAX_AFTER)
/// rounds without a 2 % fall): near the end over-relaxed pushes overshoot into the next
/// contact or speed limit, and a walker is thrown back and forth.
pub(super) const UNDER_RELAXATION: f32 = 0.5;

/// Gauss–Seidel sweeps of the acceleration projection per round at h = 0.1 s; scaled by
/// 0.1 / h for finer steps, so that a sweep set spreads a turn over the same time.
const ACCELERATION_SWEEPS: f64 = 3.0;

/// What one projection round found: hard-limit violations by kind, how much violation is
/// left integrated over time (for the stall rule), and which chains still turn too sharply.
#[derive(Debug, Default)]
pub(super) struct Round {
    contacts: u32,
    pub(super) sharp: u32,
    /// Σ excess · h: contacts in units of 1 cm below the hard limit, turns in units of
    /// 10 % of `a_max` above it. The same violation counts the same at every step.
    pub(super) excess: f64,
    pub(super) rough: Vec<bool>,
}

impl Round {
    pub(super) fn new(chains: usize) -> Self {
        Self { contacts: 0, sharp: 0, excess: 0.0, rough: vec![false; chains] }
    }
}

/// How one solver pass is set: the distance it keeps beyond contact (`None`: the
/// configuration's [`clearance_margin`](crate::patch::GenerationConfig::clearance_margin)),
/// how far along a path a push is spread (seconds on each side), and after how many rounds
/// without progress it gives up.
#[derive(Clone, Copy, Debug)]
pub(super) struct Pass {
    pub(super) margin: Option<f32>,
    pub(super) push_width: f64,
    pub(super) stall_rounds: u32,
}

/// What counts as a hard violation: a contact short of its target by more than the margin
/// and `slack`, a face clearance short of `r` by more than `face_slack`, a segment outside
/// `[v_min, v_max]` (speeds × h), a second difference over `a` (a_max × h²).
#[derive(Clone, Copy, Debug)]
pub(super) struct Hard {
    slack: f32,
    face_slack: f32,
    pub(super) v_min: f32,
    pub(super) v_max: f32,
    a: f32,
}

impl Hard {
    /// `slack` metres short of contact (half that at faces, as in verify), speeds the share
    /// `speed_in` inside their limits, turns at `turn` × a_max.
    fn new(l: &crate::limits::WalkerLimits, h: f32, slack: f32, speed_in: f32, turn: f32) -> Self {
        Self {
            slack,
            face_slack: 0.5 * slack,
            v_min: l.v_min * h * (1.0 + speed_in),
            v_max: l.v_max * h * (1.0 - speed_in),
            a: l.a_max * turn * h * h,
        }
    }

    /// What the rounds aim inside of: 5 mm short of contact (verify allows 1 cm), speeds 1 %
    /// and turns 10 % inside the limits.
    fn strict(l: &crate::limits::WalkerLimits, h: f32) -> Self {
        Self::new(l, h, 0.005, 0.01, 0.9)
    }

    /// Just inside what `verify` allows (1 mm, 0.1 % of each speed limit and 0.5 % of a_max
    /// to spare for f32).
    fn loose(l: &crate::limits::WalkerLimits, h: f32) -> Self {
        Self::new(l, h, 0.009, 0.001, 0.995)
    }
}

/// The closest approach of two linearly moving points over the part `span` (fractions of
/// the step, `0 ≤ span[0] ≤ span[1] ≤ 1`) of one step: distance, the fraction `u` where it
/// is reached, and the unit normal from `b` to `a` there.
fn closest(a: [Vec2; 2], b: [Vec2; 2], span: [f32; 2]) -> (f32, f32, Vec2) {
    let d0 = a[0] - b[0];
    let e = (a[1] - b[1]) - d0;
    let len2 = e.length_squared();
    let u = if len2 > 1e-12 { (-d0.dot(e) / len2).clamp(span[0], span[1]) } else { span[0] };
    let d = d0 + e * u;
    let dist = d.length();
    let n = if dist > 1e-6 { d / dist } else { (a[1] - a[0]).perp().try_normalize().unwrap_or(Vec2::X) };
    (dist, u, n)
}

/// Index of the segments (chain, k: particles k → k+1) active in each phase interval.
fn buckets(chains: &[Chain], grid: &PhaseGrid) -> Vec<Vec<(u32, u32)>> {
    let mut b = vec![Vec::new(); grid.steps as usize];
    for (c, ch) in chains.iter().enumerate() {
        for k in 0..ch.x.len().saturating_sub(1) {
            b[grid.phase_index(ch.first + k as i64)].push((c as u32, k as u32));
        }
    }
    b
}

/// Longest stretch of a segment between the points checked against a polygon obstacle,
/// metres (a segment is at most 0.2 m at the default step, so there it is its ends and
/// middle).
const POLYGON_SPACING: f32 = 0.1;

/// Below this mobility a contact point is taken to move no more than this would (a push at
/// a nearly pinned point would otherwise throw the rest of the chain far away).
const MIN_MOBILITY: f32 = 0.25;

/// The constraint projections, with every limit prepared once per patch.
pub(super) struct Solver<'e, 'a> {
    env: &'e Environment<'a>,
    buckets: Vec<Vec<(u32, u32)>>,
    pub(super) h: f64,
    r: f32,
    /// Distance kept beyond contact, metres (this pass's).
    margin: f32,
    /// Walker–walker distance the projection aims for (contact plus margin).
    ww_target: f32,
    /// What counts as a violation now: [`Solver::strict`] in the rounds and their check,
    /// [`Solver::loose`] when a pass that ended unclean is judged.
    hard: std::cell::Cell<Hard>,
    pub(super) strict: Hard,
    pub(super) loose: Hard,
    /// Segment length bounds (speed limits × h, slightly inside).
    pub(super) v_lo: f32,
    pub(super) v_hi: f32,
    /// Second-difference bound the projection aims at.
    a_aim: f32,
    /// How a push is spread along a chain.
    pub(super) window: PushWindow,
    /// The ghosts present in each phase interval, prepared once.
    ghost_buckets: Vec<Vec<GhostStep>>,
    /// Over-relaxation of contact pushes.
    pub(super) omega: std::cell::Cell<f32>,
    /// Gauss–Seidel sweeps of the acceleration projection per round.
    sweeps: u32,
    /// Set while [`Solver::clean`] checks the state: contacts are counted, not pushed.
    dry: std::cell::Cell<bool>,
    /// Set while a check needs only to know whether there is a violation: the contact
    /// passes stop at the first (most checks of a pass that goes on find one early).
    first_only: std::cell::Cell<bool>,
    /// This pass's stall rule: rounds without a 2 % fall before it gives up.
    pub(super) stall_rounds: u32,
}

impl<'e, 'a> Solver<'e, 'a> {
    pub(super) fn new(chains: &[Chain], env: &'e Environment<'a>, pass: Pass) -> Self {
        let h = env.grid.step();
        let margin = pass.margin.unwrap_or(env.margin);
        let hf = h as f32;
        let r = env.limits.radius;
        Self {
            env,
            buckets: buckets(chains, &env.grid),
            h,
            r,
            ww_target: 2.0 * r + margin,
            margin,
            hard: std::cell::Cell::new(Hard::strict(&env.limits, hf)),
            strict: Hard::strict(&env.limits, hf),
            loose: Hard::loose(&env.limits, hf),
            v_lo: env.limits.v_min * hf * 1.02,
            v_hi: env.limits.v_max * hf * 0.98,
            a_aim: env.limits.a_max * 0.7 * hf * hf,
            window: PushWindow::new(pass.push_width, h),
            ghost_buckets: ghost_buckets(&env.ghosts, &env.grid),
            sweeps: ((ACCELERATION_SWEEPS * (0.1 / h).max(1.0)).ceil() as u32).clamp(1, 100),
            omega: std::cell::Cell::new(OVER_RELAXATION),
            dry: std::cell::Cell::new(false),
            first_only: std::cell::Cell::new(false),
            stall_rounds: pass.stall_rounds,
        }
    }

    /// Notes a contact of penetration `pen` (below its target): a violation when it breaks
    /// the hard limit by more than the slack.
    fn note_contact(&self, round: &mut Round, pen: f32) {
        let over = pen - self.margin - self.hard.get().slack;
        if over > 0.0 {
            round.contacts += 1;
            round.excess += f64::from(over / 0.01) * self.h;
        }
    }

    /// Whether a check that needs only one violation has found it (never while pushing).
    fn found_one(&self, round: &Round) -> bool {
        self.first_only.get() && round.contacts > 0
    }

    /// Springs: smooth each chain's displacement from its initial layout.
    pub(super) fn springs(&self, chains: &mut [Chain]) {
        let s = self.env.smoothing;
        if s <= 0.0 {
            return;
        }
        for ch in chains.iter_mut() {
            for k in 2..ch.x.len().saturating_sub(2) {
                let dm = ch.x[k - 1] - ch.base[k - 1];
                let dp = ch.x[k + 1] - ch.base[k + 1];
                let d = ch.x[k] - ch.base[k];
                ch.x[k] += ((dm + dp) * 0.5 - d) * s;
            }
        }
    }

    /// Pushes segment `k` of `ch` along `n` so that its point at `u` moves by `pen` (as far
    /// as its mobility allows): for an obstacle that does not move.
    fn push_off(&self, ch: &mut Chain, k: usize, u: f32, n: Vec2, pen: f32) {
        if self.dry.get() {
            return;
        }
        let m = ch.mobility(k, u, &self.window);
        if m > 0.0 {
            ch.push_segment(k, u, n * (self.omega.get() * pen / m.max(MIN_MOBILITY)), &self.window);
        }
    }

    /// Walker–walker clearance in every phase interval, between samples too.
    pub(super) fn walkers(&self, chains: &mut [Chain], round: &mut Round, starts: &mut Vec<Vec2>) {
        let reach = (self.ww_target + 2.0 * self.v_hi + 0.1).powi(2);
        for bucket in &self.buckets {
            if self.found_one(round) {
                return;
            }
            // Segment starts gathered once per bucket for the quick reject (kept up to date
            // below when a push moves them).
            starts.clear();
            starts.extend(bucket.iter().map(|&(c, k)| chains[c as usize].x[k as usize]));
            for i in 0..bucket.len() {
                for j in i + 1..bucket.len() {
                    if (starts[i] - starts[j]).length_squared() > reach {
                        continue;
                    }
                    let (ca, ka) = (bucket[i].0 as usize, bucket[i].1 as usize);
                    let (cb, kb) = (bucket[j].0 as usize, bucket[j].1 as usize);
                    let a = [chains[ca].x[ka], chains[ca].x[ka + 1]];
                    let b = [chains[cb].x[kb], chains[cb].x[kb + 1]];
                    let (dist, u, n) = closest(a, b, [0.0, 1.0]);
                    let pen = self.ww_target - dist;
                    if pen <= 0.0 {
                        continue;
                    }
                    let (ma, mb) = (chains[ca].mobility(ka, u, &self.window), chains[cb].mobility(kb, u, &self.window));
                    // Both held: outside the patch that is the neighbour's business, inside
                    // it the patterns keep held walkers apart.
                    if ma + mb == 0.0 {
                        continue;
                    }
                    self.note_contact(round, pen);
                    if self.dry.get() {
                        continue;
                    }
                    let lambda = self.omega.get() * pen / (ma + mb).max(MIN_MOBILITY);
                    chains[ca].push_segment(ka, u, n * lambda, &self.window);
                    chains[cb].push_segment(kb, u, -n * lambda, &self.window);
                    starts[i] = chains[ca].x[ka];
                    starts[j] = chains[cb].x[kb];
                }
            }
        }
    }

    /// Endogenous objects: moving, and never moved.
    pub(super) fn endogenous(&self, chains: &mut [Chain], round: &mut Round) {
        for (ph, bucket) in self.buckets.iter().enumerate() {
            if self.found_one(round) {
                return;
            }
            for &(c, k) in bucket {
                let (c, k) = (c as usize, k as usize);
                if chains[c].w(k) + chains[c].w(k + 1) == 0.0 {
                    continue;
                }
                for (radius, track) in &self.env.endogenous {
                    let b = [track[ph], track[ph + 1]];
                    let a = [chains[c].x[k], chains[c].x[k + 1]];
                    let reach = self.r + radius + self.margin + 2.0 * self.v_hi + 0.1;
                    if a[0].distance_squared(b[0]) > reach * reach {
                        continue;
                    }
                    let (dist, u, n) = closest(a, b, [0.0, 1.0]);
                    let pen = self.r + radius + self.margin - dist;
                    if pen > 0.0 {
                        self.note_contact(round, pen);
                        self.push_off(&mut chains[c], k, u, n, pen);
                    }
                }
            }
        }
    }

    /// Static obstacles: circles exactly along each segment; polygons pushed from points at
    /// most [`POLYGON_SPACING`] apart (at least the ends and the middle) and judged exactly
    /// when nothing is pushed.
    pub(super) fn statics(&self, ch: &mut Chain, round: &mut Round) {
        let env = self.env;
        for k in 0..ch.x.len() - 1 {
            if ch.w(k) + ch.w(k + 1) == 0.0 {
                continue;
            }
            let seg2 = ch.x[k].distance_squared(ch.x[k + 1]);
            let seg = seg2.sqrt();
            for (shape, (bc, br)) in env.obstacles.iter().zip(&env.obstacle_bounds) {
                // Quick reject: the segment is far from the obstacle's bounding circle
                // (compared squared: |start − centre| > reach + length).
                let reach = br + self.r + self.margin;
                if ch.x[k].distance_squared(*bc) > (reach + seg).powi(2) {
                    continue;
                }
                match shape {
                    Outline::Circle { centre, radius } => {
                        let (dist, u, n) = closest([ch.x[k], ch.x[k + 1]], [*centre, *centre], [0.0, 1.0]);
                        let pen = self.r + radius + self.margin - dist;
                        if pen > 0.0 {
                            self.note_contact(round, pen);
                            self.push_off(ch, k, u, n, pen);
                        }
                    }
                    Outline::Polygon(_) if self.dry.get() => {
                        // Judging a state: exactly, as verify does.
                        let d = shape.segment_distance(ch.x[k].as_dvec2(), ch.x[k + 1].as_dvec2()) as f32;
                        let target = self.r + self.margin;
                        if d < target {
                            self.note_contact(round, target - d);
                        }
                    }
                    Outline::Polygon(_) => {
                        // Every 10 cm at most (at least the ends and the middle): at coarse
                        // steps three samples left a corner's overlap between them.
                        let parts = ((seg / POLYGON_SPACING).ceil() as usize).max(2);
                        for j in 0..=parts {
                            self.polygon_push(ch, k, j as f32 / parts as f32, shape, *bc, round);
                        }
                    }
                }
            }
        }
    }

    /// Pushes the point at `u` along segment `k` out of a polygon obstacle, sideways to the
    /// walker's motion (a push along it would only squeeze and stretch the chain).
    fn polygon_push(&self, ch: &mut Chain, k: usize, u: f32, shape: &Outline, centre: Vec2, round: &mut Round) {
        let p = ch.x[k].lerp(ch.x[k + 1], u);
        let (q, inside) = shape.closest_boundary_point(p);
        let dist = if inside { -p.distance(q) } else { p.distance(q) };
        let target = self.r + self.margin;
        if dist >= target {
            return;
        }
        self.note_contact(round, target - dist);
        if self.dry.get() {
            return;
        }
        let out = if inside { (q - p).try_normalize() } else { (p - q).try_normalize() };
        let out = out.unwrap_or(Vec2::Y);
        let along = (ch.x[k + 1] - ch.x[k]).try_normalize().unwrap_or(Vec2::ZERO);
        let lateral = out - along * along.dot(out);
        let delta = if lateral.length() > 0.3 {
            lateral.normalize() * ((target - dist) / lateral.length()).min(1.0)
        } else {
            // Heading straight at it: go round on the side the walker already is.
            let side = along.perp();
            let sign = if side.dot(p - centre) >= 0.0 { 1.0 } else { -1.0 };
            side * sign * (target - dist).max(0.05)
        };
        let m = ch.mobility(k, u, &self.window);
        if m > 0.0 {
            ch.push_segment(k, u, delta / m.max(MIN_MOBILITY), &self.window);
        }
    }

    /// Ghosts: the neighbours' walkers held across the faces, moving obstacles present only
    /// in their time window (the owner's own instance is the owner, not an obstacle).
    pub(super) fn ghosts(&self, chains: &mut [Chain], round: &mut Round) {
        let target = self.ww_target;
        let reach = (target + 2.0 * self.v_hi + 0.1).powi(2);
        for (bucket, here) in self.buckets.iter().zip(&self.ghost_buckets) {
            if self.found_one(round) {
                return;
            }
            for gs in here {
                for &(c, k) in bucket {
                    let (c, k) = (c as usize, k as usize);
                    let a = [chains[c].x[k], chains[c].x[k + 1]];
                    if a[0].distance_squared(gs.b[0]) > reach {
                        continue;
                    }
                    // Same phase interval: the instances differ by whole periods, and the
                    // owner's own instance is the owner itself.
                    if gs.owner == c && chains[c].first + k as i64 == gs.g {
                        continue;
                    }
                    if chains[c].w(k) + chains[c].w(k + 1) == 0.0 {
                        continue;
                    }
                    let (dist, u, n) = closest(a, gs.b, gs.span);
                    let pen = target - dist;
                    if pen > 0.0 {
                        self.note_contact(round, pen);
                        self.push_off(&mut chains[c], k, u, n, pen);
                    }
                }
            }
        }
    }

    /// A body radius (plus the margin) inside every face, a hard limit for the free
    /// particles: past its held crossing a walker is deeper than that already, and a walker
    /// of the next patch keeps as far on its side, so the two never meet across the edge.
    /// The distance to a face's line is linear along a segment: the particles are exact.
    /// Pushed smoothly, like every push (a particle projected alone is a kink).
    pub(super) fn inside(&self, ch: &mut Chain, round: &mut Round) {
        let target = self.r;
        let (lo, hi) = ch.free_range();
        for k in lo..=hi {
            let d = self.env.polygon.inside_distance(ch.x[k]);
            if d < target {
                let over = self.r - self.hard.get().face_slack - d;
                if over > 0.0 {
                    round.contacts += 1;
                    round.excess += f64::from(over / 0.01) * self.h;
                }
                if self.dry.get() {
                    continue;
                }
                let mut goal = ch.x[k];
                self.env.polygon.project_inside(&mut goal, target);
                let delta = goal - ch.x[k];
                let m = ch.fade[k];
                if m > 0.0 {
                    ch.push(k, delta / m.max(MIN_MOBILITY), &self.window);
                }
            }
        }
    }

    /// Whether the chains as they stand break no hard limit (the strict thresholds): every
    /// speed, turn and contact checked, nothing moved. A round's own count proves nothing
    /// about the state it leaves: each contact is judged when its phase interval is reached,
    /// and a later push (whose window spans 2·[`PUSH_WIDTH`] seconds, many intervals at a fine
    /// step) can undo what an earlier one fixed — a round that "found none" left walkers 9 cm
    /// too close on street inputs at h = 0.025 s.
    pub(super) fn clean(&self, chains: &mut [Chain]) -> bool {
        self.residual(chains, self.strict, true) == 0.0
    }

    /// The violation the chains as they stand leave against `hard`, integrated over time,
    /// nothing moved: contacts and turns in the units of [`Round::excess`], speeds as the
    /// relative overshoot of each segment (a NaN counts as 1). With `first_only`, any
    /// positive value as soon as one is found. Polygon obstacles are measured exactly here
    /// (the pushes sample them), so that a state judged inside verify's tolerances is.
    pub(super) fn residual(&self, chains: &mut [Chain], hard: Hard, first_only: bool) -> f64 {
        let mut excess = 0.0;
        let a_unit = 0.1 * self.env.limits.a_max * (self.h * self.h) as f32;
        for ch in chains.iter() {
            let (first, last) = ch.movable_range();
            for i in first..last {
                let l = ch.x[i].distance(ch.x[i + 1]);
                if !(hard.v_min..=hard.v_max).contains(&l) {
                    let over = (hard.v_min - l).max(l - hard.v_max) / hard.v_min.max(1e-9);
                    excess += if over.is_finite() { f64::from(over) } else { 1.0 } * self.h;
                    if first_only {
                        return excess;
                    }
                }
            }
            for k in 1..ch.x.len() - 1 {
                if ch.w(k - 1) + ch.w(k) + ch.w(k + 1) == 0.0 {
                    continue;
                }
                let len = (ch.x[k - 1] - ch.x[k] * 2.0 + ch.x[k + 1]).length();
                if len > hard.a || len.is_nan() {
                    let over = (len - hard.a) / a_unit;
                    excess += if over.is_finite() { f64::from(over) } else { 1.0 } * self.h;
                    if first_only {
                        return excess;
                    }
                }
            }
        }
        let mut round = Round::new(chains.len());
        self.dry.set(true);
        self.first_only.set(first_only);
        self.hard.set(hard);
        self.walkers(chains, &mut round, &mut Vec::new());
        self.endogenous(chains, &mut round);
        self.ghosts(chains, &mut round);
        for ch in chains.iter_mut() {
            if self.found_one(&round) {
                break;
            }
            self.statics(ch, &mut round);
            self.inside(ch, &mut round);
        }
        self.hard.set(self.strict);
        self.first_only.set(false);
        self.dry.set(false);
        excess + round.excess
    }

    /// Acceleration: second differences bounded, a few Gauss–Seidel sweeps. Returns
    /// whether a hard violation was found.
    pub(super) fn acceleration(&self, ch: &mut Chain, round: &mut Round) -> bool {
        let n = ch.x.len();
        let mut rough = false;
        let a_unit = 0.1 * self.env.limits.a_max * (self.h * self.h) as f32;
        let sweeps = self.sweeps;
        for sweep in 0..sweeps {
            let mut moved = false;
            for k in 1..n - 1 {
                // Away from the pinned ends all three particles move (the common case).
                let (wm, w0, wp) = if ch.free(k - 1) && ch.free(k + 1) {
                    (1.0, 1.0, 1.0)
                } else {
                    (ch.w(k - 1), ch.w(k), ch.w(k + 1))
                };
                let denom = wm + 4.0 * w0 + wp;
                if denom == 0.0 {
                    continue;
                }
                let s = ch.x[k - 1] - ch.x[k] * 2.0 + ch.x[k + 1];
                let len2 = s.length_squared();
                if len2 > self.a_aim * self.a_aim {
                    let len = len2.sqrt();
                    let a_hard = self.strict.a;
                    if len > a_hard && sweep == 0 {
                        round.sharp += 1;
                        round.excess += f64::from((len - a_hard) / a_unit) * self.h;
                        rough = true;
                    }
                    let dir = s / len;
                    let lambda = (len - self.a_aim) / denom;
                    ch.x[k - 1] -= dir * (lambda * wm);
                    ch.x[k] += dir * (2.0 * lambda * w0);
                    ch.x[k + 1] -= dir * (lambda * wp);
                    moved = true;
                }
            }
            // A sweep that changed nothing leaves nothing for the next one.
            if !moved {
                break;
            }
        }
        rough
    }
}
