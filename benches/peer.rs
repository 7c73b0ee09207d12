//! Peer benchmark (issue 18): what a frame of the streamed street crowd costs against what a
//! user would run instead, live ORCA (`dodgy_2d`, an RVO2 port) on the same walkers.
//!
//! `cargo bench --bench peer --no-default-features`; `cargo test --bench peer
//! --no-default-features` runs each case once (CI). One core for the measured loops; the patch
//! library is filled beforehand, so generation is not measured.
//!
//! - crowdpatch, per frame of 1/60 s: `StreetWorld::update` with a camera walking at 1.5 m/s,
//!   then `Population::evaluate` (also measured apart).
//! - ORCA, per frame: a uniform grid (2 m cells) rebuilt from every position, the 10 nearest
//!   neighbours within the horizon's reach (max speed · horizon + 2r = 4.6 m), one
//!   `Agent::compute_avoiding_velocity` per walker (radius 0.3 m, preferred velocity the
//!   walker's own velocity when the run started, max speed 2 m/s, horizon 2 s, no obstacles),
//!   then every position integrated with its new velocity. ORCA restarts from the street's
//!   snapshot every 600 frames (untimed), so it is always timed on a street's crowd.
//!
//! - `Population::evaluate_parallel` (rayon, all cores) beside `evaluate` (one core), as walker
//!   evaluations per second.
//! - LOS: `Population::evaluate_needed` with the predicate the window's camera would give
//!   (`app::world_scene::SimulationView::may_see`, restated here because `app` needs the
//!   `render` feature): eye 1.7 m above the middle of the street at the band's west end,
//!   looking east, 60° vertical field at 16:9, the last LOD tier at 400 m; a patch is needed when
//!   its bounding circle is within 400 m and within the horizontal half-angle widened by the
//!   circle's angular radius. Timed per *existing* walker, with the share it evaluates.
//! - In bench mode (`cargo bench`) or with `--report`, a band of ≥ 100,000 walkers (about
//!   33 km of street) as well; never in test mode, so CI stays quick.
//!
//! After criterion's output a table gives ns per walker per frame for each stage, from the
//! very timings criterion took (warm-up included), and the overlaps (pairs closer than
//! 2r − 1 cm) on both sides. `-- --report DIR` also writes `DIR/runtime.md` and
//! `DIR/runtime.json` (criterion then runs in bench mode with this file's settings; criterion's
//! own options are not read).

use std::borrow::Cow;
use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use criterion::{BenchmarkGroup, Criterion, Throughput, measurement::WallTime};
use crowdpatch::patch::Patch;
use crowdpatch::world::{
    MotionLanes, PatchLibrary, Placed, Population, SimulationView, StreetConfig, StreetLayout, StreetWorld, ViewCone,
    WalkerMotion, WalkerView,
};
use dodgy_2d::{Agent, AvoidanceOptions};
use glam::{DVec2, DVec3};

mod common;
use common::{layout, warm_library};

/// Frame length, s.
const DT: f64 = 1.0 / 60.0;
/// Camera speed, m/s (walking).
const SPEED: f64 = 1.5;
/// Absolute time of the first frame, s.
const T0: f64 = 123.4;
const RADIUS: f32 = 0.3;
const MAX_SPEED: f32 = 2.0;
const HORIZON: f32 = 2.0;
const NEIGHBOURS: usize = 10;
const CELL: f32 = 2.0;
/// How far a neighbour can matter within the horizon: both closing at full speed.
const REACH: f32 = MAX_SPEED * HORIZON + 2.0 * RADIUS;
/// Pairs closer than this overlap.
const OVERLAP: f32 = 2.0 * RADIUS - 0.01;
const VIEWS: [f64; 2] = [320.0, 2000.0];
/// ORCA restarts from the street's snapshot every this many frames (10 s, untimed): left to
/// run for minutes, walkers keeping their own preferred velocities leave the street and the
/// opposing flows part, and avoidance gets cheaper than it is in a street.
const ORCA_RUN: u64 = 600;

/// Stages timed on the street, indexes into `Row::ns`.
const UPDATE: usize = 0;
/// `Population::play`: every walker's motion (what a frame produces).
const PLAY: usize = 1;
/// Update + play, timed together.
const FRAME: usize = 2;
/// `Population::play_parallel`.
const PARALLEL: usize = 3;
/// `evaluate_needed` with the LOS predicate; its walker-frames count the *existing* walkers.
const NEEDED: usize = 4;
/// The memory floor: copying the frame's `WalkerMotion`s (what `play` writes) into another
/// vector, per walker. No evaluation of a frame's walkers can cost less than writing them.
const COPY: usize = 5;
/// `Population::evaluate`: play, then every walker's full `WalkerView` assembled.
const ASSEMBLE: usize = 6;
const STAGES: usize = 7;

/// The LOS camera: eye height (m), vertical field of view (degrees), aspect, last LOD tier (m).
const EYE_HEIGHT: f64 = 1.7;
const FOV_Y_DEG: f64 = 60.0;
const ASPECT: f64 = 16.0 / 9.0;
const FAR: f64 = 400.0;

/// The window's LOS test (`SimulationView`) for a camera `EYE_HEIGHT` above `eye` looking
/// horizontally east.
#[derive(Clone, Copy)]
struct Los {
    cone: ViewCone,
}

impl Los {
    fn new(eye: DVec2) -> Self {
        let view = SimulationView {
            eye: DVec3::new(eye.x, EYE_HEIGHT, -eye.y),
            forward: DVec3::X,
            half_angle: ((FOV_Y_DEG / 2.0).to_radians().tan() * ASPECT).atan(),
            far: FAR,
        };
        Self { cone: view.cone() }
    }

    fn needed(&self, p: &Placed) -> bool {
        let (centre, radius) = p.bounding_circle();
        self.cone.may_see(centre, radius)
    }
}

/// The streamed street with a walking camera.
struct Street {
    world: StreetWorld,
    frame: u64,
    views: Vec<WalkerView>,
    scratch: Vec<WalkerView>,
    /// The last frame's motions (copied out of the world, untimed) and the copy floor's target.
    motions: Vec<MotionLanes>,
    motion_scratch: Vec<MotionLanes>,
    /// The middle of the street across (m): the LOS eye's y.
    middle: f64,
    /// Walker-frames per stage (the population changes as the camera walks).
    /// Walker-frames `evaluate_needed` evaluated, of `needed_existing` existing.
    needed_existing: u64,
    needed_evaluated: u64,
}

impl Street {
    fn camera(&self) -> (f64, f64) {
        let i = self.frame as f64;
        (SPEED * DT * i, T0 + DT * i)
    }

    fn step(&mut self) {
        self.frame += 1;
        let (x, t) = self.camera();
        self.world.update(x, SPEED, t).expect("update");
    }

    fn evaluate(&mut self) {
        self.world.evaluate(&mut self.views);
    }

    /// Plays the frame; returns the walkers played.
    fn play(&mut self) -> usize {
        self.world.play().len()
    }

    /// The camera at the band's west end (the view has nothing behind it).
    fn los(&self) -> Los {
        Los::new(DVec2::new(self.camera().0, self.middle))
    }

    /// Untimed: `evaluate_parallel` and `evaluate_needed` (all needed) agree with `evaluate`,
    /// and LOS evaluates a subset of it.
    fn check_evaluations(&mut self) {
        self.evaluate();
        let motions: Vec<WalkerMotion> = self.world.play().motions().collect();
        assert!(
            motions.iter().zip(&self.views).all(|(m, v)| (m.local, m.velocity) == (v.local, v.velocity))
                && motions.len() == self.views.len(),
            "play differs from evaluate"
        );
        assert!(self.world.play_parallel().motions().eq(motions.iter().copied()), "play_parallel differs from play");
        self.motions = self.world.play().lanes().to_vec();
        self.world.evaluate_parallel(&mut self.scratch);
        assert!(self.scratch == self.views, "evaluate_parallel differs from evaluate");
        let existing = self.world.evaluate_needed(|_| true, |_| true, &mut self.scratch);
        assert_eq!(existing, self.views.len(), "evaluate_needed: existing walkers");
        assert!(self.scratch == self.views, "evaluate_needed (all needed) differs from evaluate");
        let los = self.los();
        self.world.evaluate_needed(|p| los.needed(p), |_| true, &mut self.scratch);
        let all: HashSet<u64> = self.views.iter().map(|v| v.id).collect();
        assert!(self.scratch.iter().all(|v| all.contains(&v.id)), "LOS evaluated a walker that does not exist");
    }

    /// Positions relative to the camera (f32) and velocities.
    fn walkers(&self) -> Vec<([f32; 2], [f32; 2])> {
        let (x, _) = self.camera();
        self.views
            .iter()
            .map(|v| {
                let p = v.world() - DVec2::new(x, 0.0);
                ([p.x as f32, p.y as f32], [v.velocity.x, v.velocity.y])
            })
            .collect()
    }
}

/// A uniform grid over the positions' bounding box, rebuilt from scratch (counting sort).
#[derive(Default)]
struct Grid {
    min: [f32; 2],
    cols: usize,
    rows: usize,
    /// `start[c]..start[c + 1]` indexes `items` for cell `c`.
    start: Vec<u32>,
    items: Vec<u32>,
    cell_of: Vec<u32>,
}

impl Grid {
    fn cell(&self, p: [f32; 2]) -> (usize, usize) {
        let cx = ((p[0] - self.min[0]) / CELL) as usize;
        let cy = ((p[1] - self.min[1]) / CELL) as usize;
        (cx.min(self.cols - 1), cy.min(self.rows - 1))
    }

    fn build(&mut self, n: usize, pos: impl Fn(usize) -> [f32; 2]) {
        let (mut lo, mut hi) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
        for i in 0..n {
            let p = pos(i);
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        if n == 0 {
            (lo, hi) = ([0.0; 2], [0.0; 2]);
        }
        self.min = lo;
        self.cols = ((hi[0] - lo[0]) / CELL) as usize + 1;
        self.rows = ((hi[1] - lo[1]) / CELL) as usize + 1;
        self.start.clear();
        self.start.resize(self.cols * self.rows + 1, 0);
        self.cell_of.clear();
        for i in 0..n {
            let (cx, cy) = self.cell(pos(i));
            let c = cy * self.cols + cx;
            self.cell_of.push(c as u32);
            self.start[c + 1] += 1;
        }
        for c in 0..self.cols * self.rows {
            self.start[c + 1] += self.start[c];
        }
        self.items.clear();
        self.items.resize(n, 0);
        let mut fill = self.start.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.items[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
    }

    /// Every index within `r` of `p` (cells overlapping the square of side 2r around it).
    fn for_near(&self, p: [f32; 2], r: f32, mut f: impl FnMut(u32)) {
        let x0 = ((p[0] - r - self.min[0]) / CELL).floor().max(0.0) as usize;
        let y0 = ((p[1] - r - self.min[1]) / CELL).floor().max(0.0) as usize;
        let x1 = (((p[0] + r - self.min[0]) / CELL).floor().max(0.0) as usize).min(self.cols - 1);
        let y1 = (((p[1] + r - self.min[1]) / CELL).floor().max(0.0) as usize).min(self.rows - 1);
        for cy in y0..=y1 {
            let row = cy * self.cols;
            let (a, b) = (self.start[row + x0] as usize, self.start[row + x1 + 1] as usize);
            for &j in &self.items[a..b] {
                f(j);
            }
        }
    }
}

/// Pairs closer than 2r − 1 cm.
fn overlaps(points: &[[f32; 2]]) -> usize {
    let mut grid = Grid::default();
    grid.build(points.len(), |i| points[i]);
    let mut count = 0;
    for (i, p) in points.iter().enumerate() {
        grid.for_near(*p, OVERLAP, |j| {
            let q = points[j as usize];
            if (j as usize) > i && (p[0] - q[0]).hypot(p[1] - q[1]) < OVERLAP {
                count += 1;
            }
        });
    }
    count
}

/// Live ORCA on the same walkers.
struct Orca {
    start: Vec<Agent>,
    agents: Vec<Agent>,
    /// Frames since the last restart.
    run: u64,
    /// Neighbours handed to ORCA, summed over walkers and frames.
    neighbour_sum: u64,
    preferred: Vec<dodgy_2d::Vec2>,
    velocities: Vec<dodgy_2d::Vec2>,
    grid: Grid,
    frames: u64,
}

impl Orca {
    fn new(walkers: &[([f32; 2], [f32; 2])]) -> Self {
        let v2 = |a: [f32; 2]| dodgy_2d::Vec2::new(a[0], a[1]);
        let agents: Vec<Agent> = walkers
            .iter()
            .map(|&(p, v)| Agent { position: v2(p), velocity: v2(v), radius: RADIUS, avoidance_responsibility: 1.0 })
            .collect();
        Self {
            start: agents.clone(),
            agents,
            run: 0,
            neighbour_sum: 0,
            preferred: walkers.iter().map(|&(_, v)| v2(v)).collect(),
            velocities: Vec::with_capacity(walkers.len()),
            grid: Grid::default(),
            frames: 0,
        }
    }

    fn restart(&mut self) {
        self.agents.clone_from(&self.start);
        self.run = 0;
    }

    fn step(&mut self) {
        self.run += 1;
        let options =
            AvoidanceOptions { obstacle_margin: RADIUS, time_horizon: HORIZON, obstacle_time_horizon: HORIZON };
        let agents = &self.agents;
        let p = |i: usize| agents[i].position.to_array();
        self.grid.build(agents.len(), p);
        self.velocities.clear();
        let mut neighbours: Vec<Cow<'_, Agent>> = Vec::with_capacity(NEIGHBOURS);
        let mut best: Vec<(f32, u32)> = Vec::with_capacity(NEIGHBOURS + 1);
        for (i, agent) in agents.iter().enumerate() {
            // The 10 nearest within reach, kept sorted by insertion.
            best.clear();
            let me = agent.position;
            self.grid.for_near(me.to_array(), REACH, |j| {
                if j as usize == i {
                    return;
                }
                let d2 = me.distance_squared(agents[j as usize].position);
                if d2 > REACH * REACH || (best.len() == NEIGHBOURS && d2 >= best[NEIGHBOURS - 1].0) {
                    return;
                }
                let at = best.partition_point(|&(e, _)| e <= d2);
                best.insert(at, (d2, j));
                best.truncate(NEIGHBOURS);
            });
            self.neighbour_sum += best.len() as u64;
            neighbours.clear();
            neighbours.extend(best.iter().map(|&(_, j)| Cow::Borrowed(&agents[j as usize])));
            self.velocities.push(agent.compute_avoiding_velocity(
                &neighbours,
                &[],
                self.preferred[i],
                MAX_SPEED,
                DT as f32,
                &options,
            ));
        }
        drop(neighbours);
        for (a, &v) in self.agents.iter_mut().zip(&self.velocities) {
            a.velocity = v;
            a.position += v * DT as f32;
        }
    }

    /// The neighbour search against brute force on the first `k` walkers: same counts, same
    /// farthest distance (untimed; the grid must not starve ORCA of neighbours).
    fn check_neighbours(&self, k: usize) {
        let mut grid = Grid::default();
        grid.build(self.agents.len(), |i| self.agents[i].position.to_array());
        for (i, a) in self.agents.iter().enumerate().take(k) {
            let mut brute: Vec<f32> = (0..self.agents.len())
                .filter(|&j| j != i)
                .map(|j| a.position.distance_squared(self.agents[j].position))
                .filter(|&d2| d2 <= REACH * REACH)
                .collect();
            brute.sort_by(f32::total_cmp);
            brute.truncate(NEIGHBOURS);
            let mut near = Vec::new();
            grid.for_near(a.position.to_array(), REACH, |j| {
                let d2 = a.position.distance_squared(self.agents[j as usize].position);
                if j as usize != i && d2 <= REACH * REACH {
                    near.push(d2);
                }
            });
            near.sort_by(f32::total_cmp);
            near.truncate(NEIGHBOURS);
            assert_eq!(near, brute, "walker {i}: grid neighbours differ from brute force");
        }
    }

    fn points(&self) -> Vec<[f32; 2]> {
        self.agents.iter().map(|a| a.position.to_array()).collect()
    }
}

struct Row {
    /// The band ahead of the camera, m.
    view: f64,
    /// The 100,000-walker band (sized from the walkers per metre of the last view).
    big: bool,
    /// Walkers in the first frame.
    walkers: usize,
    /// Patches in the first frame.
    patches: usize,
    /// ns per walker per frame, per stage (`UPDATE` … `NEEDED`; `NEEDED` per existing walker).
    ns: [Option<f64>; STAGES],
    /// ns per walker per ORCA frame.
    orca: Option<f64>,
    /// ORCA / crowdpatch measured in pairs ([`paired`]): quartiles over rounds.
    paired: Option<[f64; 3]>,
    /// Walkers LOS evaluated / walkers existing, over the timed frames.
    share: Option<f64>,
    overlaps_start: usize,
    overlaps_street: usize,
    /// After `ORCA_RUN` frames of ORCA, untimed (not run on the big band: minutes).
    overlaps_orca: Option<usize>,
    /// Mean neighbours per ORCA walker.
    neighbours: f64,
    street_frames: u64,
    orca_frames: u64,
    /// Seconds from `StreetWorld::new` to the first frame's population being loaded and every
    /// prefetched patch generated (untimed by criterion), and the patches generated then.
    load_s: f64,
    generated_load: u64,
    /// The segments and tracks the loaded patches' trajectories make (24 B a segment, 32 B a track),
    /// summed over loaded patches and over distinct ones, bytes, and the distinct patches:
    /// what one `evaluate` walks through, against the cache.
    knot_bytes: (usize, usize, usize),
}

/// Knot and track bytes of the population's patches: (every loaded patch, distinct patches,
/// distinct count).
fn knot_bytes(world: &StreetWorld) -> (usize, usize, usize) {
    // A segment per pair of knots and the track's end sentinel: one per knot (at least 2).
    let bytes = |p: &Patch| p.trajectories.iter().map(|t| 24 * t.points.len().max(2) + 32).sum::<usize>();
    let (mut all, mut distinct, mut seen) = (0, 0, HashSet::new());
    for (cell, _, patch) in world.ready_cells() {
        if world.population().contains(cell.key()) {
            all += bytes(patch);
            if seen.insert(Arc::as_ptr(patch)) {
                distinct += bytes(patch);
            }
        }
    }
    (all, distinct, seen.len())
}

/// Millions of walker evaluations per second from ns per walker.
fn rate(ns: Option<f64>) -> Option<f64> {
    ns.filter(|&v| v > 0.0).map(|v| 1e3 / v)
}

/// Times `frame` (which returns its time and the walkers it handled) under criterion and
/// returns the median over criterion's samples (warm-up included) of each sample's ns per
/// walker-frame: a shared machine's bursts move a mean, not a median.
fn timed(
    group: &mut BenchmarkGroup<'_, WallTime>,
    name: &str,
    mut frame: impl FnMut() -> (Duration, u64),
) -> Option<f64> {
    let mut samples = Vec::new();
    group.bench_function(name, |b| {
        b.iter_custom(|iters| {
            let (mut total, mut walkers) = (Duration::ZERO, 0);
            for _ in 0..iters {
                let (d, m) = frame();
                total += d;
                walkers += m;
            }
            if walkers > 0 {
                samples.push(total.as_nanos() as f64 / walkers as f64);
            }
            total
        })
    });
    samples.sort_by(f64::total_cmp);
    samples.get(samples.len() / 2).copied()
}

/// Which band a case streams.
#[derive(Clone, Copy)]
enum Band {
    /// This many metres ahead of the camera.
    View(f64),
    /// At least `min` walkers: the view sized from `per_metre` (with a margin, at least
    /// `BIG_VIEW` m), widened until it holds them.
    Walkers { min: usize, per_metre: f64 },
}

/// The big band's least view, m (about 120,000 walkers on the shipped street).
const BIG_VIEW: f64 = 33_000.0;
const BIG_WALKERS: usize = 100_000;
/// `StreetConfig`'s bands accept up to this, m.
const MAX_BAND: f64 = 1e6;

/// Rounds of the paired measurement, and the street frames and ORCA frames of each (about a
/// millisecond of each side at 320 m).
const PAIRED_ROUNDS: usize = 200;
const PAIRED_STREET_FRAMES: usize = 60;
const PAIRED_ORCA_FRAMES: usize = 1;

/// The ratio ORCA / crowdpatch (update + evaluate) measured in pairs: each round times a few
/// street frames and then an ORCA frame, back to back, so both sides of a round see the same
/// machine; returns the quartiles of the rounds' ratios. (Criterion times the stages one
/// after another, seconds apart, and a shared machine's load changes in between.)
fn paired(s: &mut Street, orca: &mut Orca, walkers: usize) -> Option<[f64; 3]> {
    let mut ratios = Vec::with_capacity(PAIRED_ROUNDS);
    for _ in 0..PAIRED_ROUNDS {
        let (mut street_ns, mut street_walkers) = (0.0, 0usize);
        for _ in 0..PAIRED_STREET_FRAMES {
            let at = Instant::now();
            s.step();
            let played = s.play();
            street_ns += at.elapsed().as_nanos() as f64;
            street_walkers += played;
        }
        let mut orca_ns = 0.0;
        for _ in 0..PAIRED_ORCA_FRAMES {
            if orca.run == ORCA_RUN {
                orca.restart();
            }
            let at = Instant::now();
            orca.step();
            orca_ns += at.elapsed().as_nanos() as f64;
            orca.frames += 1;
        }
        let street = street_ns / street_walkers.max(1) as f64;
        let live = orca_ns / (PAIRED_ORCA_FRAMES * walkers.max(1)) as f64;
        if street > 0.0 {
            ratios.push(live / street);
        }
    }
    ratios.sort_by(f64::total_cmp);
    let q = |f: f64| ratios.get(((ratios.len() as f64 - 1.0) * f).round() as usize).copied();
    Some([q(0.25)?, q(0.5)?, q(0.75)?])
}

fn case(c: &mut Criterion, layout: &Arc<StreetLayout>, library: &Arc<PatchLibrary>, band: Band) -> Row {
    let (mut view, big) = match band {
        Band::View(v) => (v, false),
        Band::Walkers { min, per_metre } => {
            let want = (min as f64 * 1.1 / per_metre.max(1e-3) / 1000.0).ceil() * 1000.0;
            (want.clamp(BIG_VIEW, MAX_BAND), true)
        }
    };
    // The big band loads on every core (generation only; the timed stages are one thread
    // each but `evaluate_parallel`).
    let config = StreetConfig {
        view_ahead: view,
        view_behind: 0.0,
        threads: if big { 0 } else { 1 },
        ..StreetConfig::default()
    };
    let loading = Instant::now();
    let world = StreetWorld::new(Arc::clone(layout), Arc::clone(library), config, T0).expect("world");
    let middle = f64::from(layout.rows()) * layout.cell_size() / 2.0;
    let mut s = Street {
        world,
        frame: 0,
        views: Vec::new(),
        scratch: Vec::new(),
        motions: Vec::new(),
        motion_scratch: Vec::new(),
        middle,
        needed_existing: 0,
        needed_evaluated: 0,
    };
    let (x, t) = s.camera();
    s.world.update(x, SPEED, t).expect("update");
    if let Band::Walkers { min, .. } = band {
        while s.world.population().walkers().len() < min && view < MAX_BAND {
            let n = s.world.population().walkers().len().max(1);
            view = ((view * min as f64 * 1.1 / n as f64 / 1000.0).ceil() * 1000.0).min(MAX_BAND);
            s.world.set_view_ahead(view).expect("view");
            s.world.update(x, SPEED, t).expect("update");
        }
    }
    // Whatever the prefetch band asked for is generated now, not while measuring.
    s.world.settle().expect("settle");
    let load_s = loading.elapsed().as_secs_f64();
    let generated = s.world.stats().generated;
    s.check_evaluations();
    s.evaluate();
    let start = s.walkers();
    let n = start.len();
    let patches = s.world.population().patches();
    let knots = knot_bytes(&s.world);
    if big {
        assert!(n >= BIG_WALKERS, "the big band holds {n} walkers, fewer than {BIG_WALKERS}");
        println!(
            "peer: {view} m band, {n} walkers in {patches} patches, loaded in {load_s:.1} s ({generated} generated); \
             trajectory data {:.1} MB laid out per patch, {:.1} MB in {} distinct patches",
            knots.0 as f64 / 1048576.0,
            knots.1 as f64 / 1048576.0,
            knots.2
        );
    }
    let points: Vec<[f32; 2]> = start.iter().map(|w| w.0).collect();
    let overlaps_start = overlaps(&points);

    let name = if big { format!("peer_band_{view}m_{n}_walkers") } else { format!("peer_{view}m_{n}_walkers") };
    let mut group = c.benchmark_group(name);
    group.throughput(Throughput::Elements(n as u64));
    let mut ns = [None; STAGES];
    ns[UPDATE] = timed(&mut group, "street_update", || {
        let at = Instant::now();
        s.step();
        (at.elapsed(), s.world.population().walkers().len() as u64)
    });
    // Each evaluation stage steps the world first, untimed: evaluating a new time each frame
    // is what a frame does (walkers whose segment ended fetch the next one).
    ns[PLAY] = timed(&mut group, "population_play", || {
        s.step();
        let at = Instant::now();
        let played = s.play();
        (at.elapsed(), played as u64)
    });
    ns[ASSEMBLE] = timed(&mut group, "population_evaluate_views", || {
        s.step();
        let at = Instant::now();
        s.evaluate();
        (at.elapsed(), s.views.len() as u64)
    });
    s.motions.clear();
    s.motions.extend_from_slice(s.world.play().lanes());
    ns[COPY] = timed(&mut group, "copy_floor", || {
        let at = Instant::now();
        s.motion_scratch.clear();
        s.motion_scratch.extend_from_slice(&s.motions);
        std::hint::black_box(&s.motion_scratch);
        (at.elapsed(), (s.motions.len() * MotionLanes::LANES) as u64)
    });
    ns[PARALLEL] = timed(&mut group, "population_play_parallel", || {
        s.step();
        let at = Instant::now();
        let played = s.world.play_parallel().len();
        (at.elapsed(), played as u64)
    });
    ns[NEEDED] = timed(&mut group, "evaluate_needed_los", || {
        s.step();
        let los = s.los();
        let at = Instant::now();
        let existing = s.world.evaluate_needed(|p| los.needed(p), |_| true, &mut s.scratch);
        let d = at.elapsed();
        s.needed_existing += existing as u64;
        s.needed_evaluated += s.scratch.len() as u64;
        (d, existing as u64)
    });
    ns[FRAME] = timed(&mut group, "crowdpatch_frame", || {
        let at = Instant::now();
        s.step();
        let played = s.play();
        (at.elapsed(), played as u64)
    });
    let mut orca = Orca::new(&start);
    orca.check_neighbours(300);
    let orca_ns = timed(&mut group, "orca_dodgy_2d", || {
        if orca.run == ORCA_RUN {
            orca.restart();
        }
        let at = Instant::now();
        orca.step();
        orca.frames += 1;
        (at.elapsed(), n as u64)
    });
    group.finish();
    let paired = paired(&mut s, &mut orca, n);
    assert_eq!(s.world.stats().generated, generated, "a patch was generated while measuring: warm the library further");

    let neighbours = orca.neighbour_sum as f64 / (orca.frames * n as u64).max(1) as f64;
    // Overlaps after a whole run of ORCA_RUN frames from the snapshot, untimed (minutes on the
    // big band: left out there).
    let overlaps_orca = (!big).then(|| {
        orca.restart();
        for _ in 0..ORCA_RUN {
            orca.step();
        }
        overlaps(&orca.points())
    });
    s.evaluate();
    let street_points: Vec<[f32; 2]> = s.walkers().iter().map(|w| w.0).collect();
    Row {
        view,
        big,
        walkers: n,
        patches,
        ns,
        orca: orca_ns,
        paired,
        share: (s.needed_existing > 0).then(|| s.needed_evaluated as f64 / s.needed_existing as f64),
        overlaps_start,
        overlaps_street: overlaps(&street_points),
        overlaps_orca,
        neighbours,
        street_frames: s.frame,
        orca_frames: orca.frames,
        load_s,
        generated_load: generated,
        knot_bytes: knots,
    }
}

/// /proc/loadavg's 1, 5 and 15 minute averages ("—" where it cannot be read).
fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .map(|l| l.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .filter(|l| !l.is_empty())
        .unwrap_or_else(|| "—".to_string())
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|c| {
            c.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".to_string())
}

/// Now, UTC, as `YYYY-MM-DD HH:MM UTC` (civil from days, H. Hinnant).
fn utc_now() -> String {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, tod) = ((secs / 86_400) as i64, secs % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02} {:02}:{:02} UTC", tod / 3600, tod % 3600 / 60)
}

fn fmt(x: Option<f64>, digits: usize) -> String {
    x.map_or_else(|| "—".to_string(), |v| format!("{v:.digits$}"))
}

fn ratio(r: &Row) -> Option<f64> {
    orca_over(r, FRAME)
}

/// ORCA over the memory floor: the most any runtime writing these views could reach.
fn floor_ratio(r: &Row) -> Option<f64> {
    orca_over(r, COPY)
}

fn orca_over(r: &Row, stage: usize) -> Option<f64> {
    match (r.orca, r.ns[stage]) {
        (Some(o), Some(t)) if t > 0.0 => Some(o / t),
        _ => None,
    }
}

fn label(r: &Row) -> String {
    if r.big { format!("{} m band", r.view) } else { format!("{} m", r.view) }
}

struct Machine {
    cores: usize,
    model: String,
    l3: String,
    load_start: String,
    load_end: String,
    date: String,
}

fn write_report(dir: &Path, rows: &[Row], m: &Machine) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let cores = m.cores;
    let mut md = String::new();
    let _ = writeln!(md, "# Runtime: the crowd-patch street against live ORCA\n");
    let _ = writeln!(
        md,
        "Measured by `cargo bench --no-default-features --bench peer -- --report {}` (release, criterion) on {}.\n",
        dir.display(),
        m.date
    );
    let _ = writeln!(
        md,
        "Machine: {cores} cores ({}, L3 {}); load average (1, 5, 15 min, /proc/loadavg) {} at the start, {} at \
         the end.\n",
        m.model, m.l3, m.load_start, m.load_end
    );
    let _ = writeln!(
        md,
        "Set-up: the shipped endless street (seed 1) streamed around a camera walking east at {SPEED} m/s, \
         frames of 1/60 s, nothing behind the camera, the patch library filled beforehand so no patch is \
         generated while measuring; crowdpatch total = `StreetWorld::update` + `Population::play` (every \
         walker's position and velocity, {motion_bytes} B each, beside the walker list that says who it is and \
         which patch it is in) on one core, timed together each frame (the update and play columns are timed \
         alone, each play of a new frame: the world steps first, untimed); views = `Population::evaluate`, \
         play and then every walker's {view_bytes}-byte `WalkerView` (id, patch, lap, origin) assembled, what a \
         consumer that wants them all pays; LOS = `Population::evaluate_needed` for a camera {EYE_HEIGHT} m above the middle of the street \
         at the band's west end looking east ({FOV_Y_DEG}° vertical field at 16:9, last LOD tier at {FAR} m), \
         per existing walker; ORCA = `dodgy_2d` on the same walkers, one core ({NEIGHBOURS} nearest within \
         {REACH} m from a {CELL} m grid rebuilt every frame, {HORIZON} s horizon, restarted from the street's \
         snapshot every {ORCA_RUN} frames); evaluations/s from `play` (1 core) and `play_parallel` \
         (rayon, {cores} cores). Times are ns per walker per frame: the median over criterion's samples \
         (warm-up included) of each sample's time over its walker-frames (a shared machine's bursts move a mean, \
         not a median). *Copy floor*: copying the frame's `MotionLanes` ({motion_bytes} B a walker), what `play` \
         writes, into another vector: no evaluation can cost less, so ORCA / floor bounds the ratio any runtime \
         with this output reaches on this machine. *Paired*: {PAIRED_ROUNDS} rounds, each timing \
         {PAIRED_STREET_FRAMES} street frames (update + play) and then {PAIRED_ORCA_FRAMES} ORCA frame back to \
         back, so both sides of a round see the same machine; the quartiles of the rounds' ratios (the criterion \
         columns time each stage seconds apart, and this machine's load changes in between).\n",
        view_bytes = std::mem::size_of::<WalkerView>(),
        motion_bytes = std::mem::size_of::<WalkerMotion>()
    );
    let _ = writeln!(
        md,
        "| view | walkers | update ns | play ns | copy floor ns | crowdpatch total ns | views ns | LOS `evaluate_needed` ns | \
         LOS share | ORCA ns | ORCA / crowdpatch | ORCA / crowdpatch, paired (p25 / median / p75) | ORCA / copy floor | \
         M evaluations/s, 1 core | M evaluations/s, {cores} cores |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            label(r),
            r.walkers,
            fmt(r.ns[UPDATE], 1),
            fmt(r.ns[PLAY], 1),
            fmt(r.ns[COPY], 1),
            fmt(r.ns[FRAME], 1),
            fmt(r.ns[ASSEMBLE], 1),
            fmt(r.ns[NEEDED], 1),
            r.share.map_or_else(|| "—".to_string(), |v| format!("{:.1} %", v * 100.0)),
            fmt(r.orca, 0),
            ratio(r).map_or_else(|| "—".to_string(), |v| format!("{v:.0}×")),
            r.paired.map_or_else(|| "—".to_string(), |[a, b, c]| format!("{a:.0}× / **{b:.0}×** / {c:.0}×")),
            floor_ratio(r).map_or_else(|| "—".to_string(), |v| format!("{v:.0}×")),
            fmt(rate(r.ns[PLAY]), 0),
            fmt(rate(r.ns[PARALLEL]), 0),
        );
    }
    let _ = writeln!(md);
    // The total is timed on its own: on a shared machine it can disagree with its stages.
    let off: Vec<String> = rows
        .iter()
        .filter_map(|r| {
            let (total, sum) = (r.ns[FRAME]?, r.ns[UPDATE]? + r.ns[PLAY]?);
            (!(0.8 * sum..=1.5 * sum).contains(&total))
                .then(|| format!("{} (total {total:.1}, stages {sum:.1})", label(r)))
        })
        .collect();
    let _ = writeln!(
        md,
        "Consistency: {}.\n",
        if off.is_empty() {
            "every total lies within 0.8–1.5× the sum of its update and play stages".to_string()
        } else {
            format!(
                "the total of {} is outside 0.8–1.5× the sum of its stages, timed apart in the same run: the machine's \
                 load changed while measuring, so read that row's ratio as noise, not as a result",
                off.join(", ")
            )
        }
    );
    for r in rows.iter().filter(|r| r.big) {
        let _ = writeln!(
            md,
            "The band: {} m of street, {} walkers in {} patches; loading it (the first frame's population and \
             every prefetched patch, {} generated) took {:.1} s, untimed.\n",
            r.view, r.walkers, r.patches, r.generated_load, r.load_s
        );
        let target = 200.0;
        let _ = writeln!(
            md,
            "Issue 18's target, ≥ {target:.0} M walker evaluations/s on {cores} cores on that band: {} M/s measured \
             ({}).\n",
            fmt(rate(r.ns[PARALLEL]), 0),
            match rate(r.ns[PARALLEL]) {
                Some(v) if v >= target => "met",
                Some(_) => "not met",
                None => "not measured",
            }
        );
    }
    let _ = writeln!(
        md,
        "Overlaps (pairs closer than 2r − 1 cm, r = {RADIUS} m), street's first frame / its last / ORCA after \
         {ORCA_RUN} frames: {}.",
        rows.iter()
            .map(|r| format!(
                "{} {}/{}/{}",
                label(r),
                r.overlaps_start,
                r.overlaps_street,
                r.overlaps_orca.map_or_else(|| "—".to_string(), |o| o.to_string())
            ))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mb = |b: usize| b as f64 / (1 << 20) as f64;
    let _ = writeln!(
        md,
        "\nTrajectory data (segments 24 B, tracks 32 B) if it were laid out per loaded patch / as `Population` \
         holds it, once per distinct patch: {}. Per walker, `Population` holds {} B (`Population::BYTES_PER_WALKER`: \
         the walker, its end time, its cursor with the segment it plays and where the next one lies, its motion), of \
         which a frame streams {} B (`Population::FRAME_BYTES_PER_WALKER`: the hot cursor read, the motion written).",
        rows.iter()
            .map(|r| {
                let (all, distinct, n) = r.knot_bytes;
                format!("{} {:.1} MB / {:.1} MB in {n}", label(r), mb(all), mb(distinct))
            })
            .collect::<Vec<_>>()
            .join(", "),
        Population::BYTES_PER_WALKER,
        Population::FRAME_BYTES_PER_WALKER
    );
    std::fs::write(dir.join("runtime.md"), md)?;

    let json = serde_json::json!({
        "date": m.date,
        "machine": { "cores": cores, "cpu": m.model, "l3": m.l3, "load_average_start": m.load_start, "load_average_end": m.load_end },
        "setup": {
            "dt_s": DT, "camera_speed_m_s": SPEED, "los": { "eye_height_m": EYE_HEIGHT, "fov_y_deg": FOV_Y_DEG,
            "aspect": ASPECT, "far_m": FAR }, "orca": { "neighbours": NEIGHBOURS, "reach_m": REACH,
            "horizon_s": HORIZON, "radius_m": RADIUS, "max_speed_m_s": MAX_SPEED, "restart_frames": ORCA_RUN }
        },
        "rows": rows.iter().map(|r| serde_json::json!({
            "view_m": r.view,
            "band": r.big,
            "walkers": r.walkers,
            "patches": r.patches,
            "ns_per_walker_frame": {
                "street_update": r.ns[UPDATE],
                "population_play": r.ns[PLAY],
                "population_evaluate_views": r.ns[ASSEMBLE],
                "crowdpatch_total": r.ns[FRAME],
                "play_parallel": r.ns[PARALLEL],
                "evaluate_needed_per_existing": r.ns[NEEDED],
                "copy_floor": r.ns[COPY],
                "orca": r.orca,
            },
            "los_share": r.share,
            "orca_over_crowdpatch": ratio(r),
            "orca_over_copy_floor": floor_ratio(r),
            "orca_over_crowdpatch_paired": r.paired.map(|[p25, median, p75]| serde_json::json!({ "p25": p25, "median": median, "p75": p75 })),
            "m_evaluations_per_s": { "one_core": rate(r.ns[PLAY]), "all_cores": rate(r.ns[PARALLEL]) },
            "overlaps": { "start": r.overlaps_start, "street_end": r.overlaps_street, "orca": r.overlaps_orca },
            "orca_neighbours_mean": r.neighbours,
            "frames": { "street": r.street_frames, "orca": r.orca_frames },
            "load_s": r.load_s,
            "generated_while_loading": r.generated_load,
            "trajectory_bytes": { "loaded": r.knot_bytes.0, "distinct": r.knot_bytes.1, "distinct_patches": r.knot_bytes.2 },
        })).collect::<Vec<_>>(),
    });
    std::fs::write(dir.join("runtime.json"), serde_json::to_string_pretty(&json).map_err(std::io::Error::other)? + "\n")
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    // `--report DIR` is this bench's own: criterion's parser would refuse it, so with it the
    // run is a plain bench run with the settings below.
    let report = args
        .iter()
        .position(|a| a == "--report")
        .map(|i| PathBuf::from(args.get(i + 1).filter(|d| !d.starts_with('-')).expect("--report needs a directory")));
    let load_start = load_average();
    let base = Criterion::default()
        .sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    let mut c = if report.is_some() { base } else { base.configure_from_args() };
    // The big band only when benchmarking (criterion's test mode is `cargo test`: no `--bench`).
    let has = |flag: &str| args.iter().any(|a| a == flag);
    let band = report.is_some() || (has("--bench") && !has("--test") && !has("--list"));
    assert_eq!(overlaps(&[[0.0, 0.0], [0.58, 0.0], [1.5, 0.0], [1.5, 0.6]]), 1, "overlap count");
    let layout = layout();
    let library = warm_library(&layout);
    let mut rows: Vec<Row> = VIEWS.iter().map(|&v| case(&mut c, &layout, &library, Band::View(v))).collect();
    if band {
        let last = rows.last().expect("a view");
        let per_metre = last.walkers as f64 / last.view;
        rows.push(case(&mut c, &layout, &library, Band::Walkers { min: BIG_WALKERS, per_metre }));
    }
    c.final_summary();

    let cores = std::thread::available_parallelism().map_or(1, std::num::NonZero::get);
    println!();
    println!(
        "peer: ns per walker per frame (dt = 1/60 s, camera {SPEED} m/s, one core but `parallel`: {cores}); ORCA = \
         dodgy_2d, {NEIGHBOURS} nearest within {REACH} m, {HORIZON} s horizon, {CELL} m grid; LOS per existing walker"
    );
    println!(
        "{:>13} {:>7} {:>8} {:>8} {:>6} {:>10} {:>6} {:>8} {:>8} {:>6} {:>8} {:>7} {:>7} {:>5} {:>7} {:>7}   {:>22} {:>13}",
        "view",
        "walkers",
        "update",
        "play",
        "copy",
        "crowdpatch",
        "views",
        "parallel",
        "LOS",
        "share",
        "ORCA",
        "ratio",
        "paired",
        "nbrs",
        "M/s 1",
        format!("M/s {cores}"),
        "overlaps start/cp/ORCA",
        "frames cp/ORCA"
    );
    for r in &rows {
        println!(
            "{:>13} {:>7} {:>8} {:>8} {:>6} {:>10} {:>6} {:>8} {:>8} {:>6} {:>8} {:>7} {:>7} {:>5.1} {:>7} {:>7}   {:>22} {:>13}",
            label(r),
            r.walkers,
            fmt(r.ns[UPDATE], 1),
            fmt(r.ns[PLAY], 1),
            fmt(r.ns[COPY], 1),
            fmt(r.ns[FRAME], 1),
            fmt(r.ns[ASSEMBLE], 1),
            fmt(r.ns[PARALLEL], 1),
            fmt(r.ns[NEEDED], 1),
            r.share.map_or_else(|| "—".to_string(), |v| format!("{:.1}%", v * 100.0)),
            fmt(r.orca, 0),
            ratio(r).map_or_else(|| "—".to_string(), |v| format!("{v:.1}×")),
            r.paired.map_or_else(|| "—".to_string(), |p| format!("{:.1}×", p[1])),
            r.neighbours,
            fmt(rate(r.ns[PLAY]), 0),
            fmt(rate(r.ns[PARALLEL]), 0),
            format!(
                "{}/{}/{}",
                r.overlaps_start,
                r.overlaps_street,
                r.overlaps_orca.map_or_else(|| "—".to_string(), |o| o.to_string())
            ),
            format!("{}/{}", r.street_frames, r.orca_frames),
        );
    }
    println!(
        "ratio = ORCA / crowdpatch (update + play); paired = the median ratio of rounds timing both back to back; copy = copying the frame's motions (the memory floor); views = evaluate (play + WalkerViews assembled); parallel = play_parallel; LOS = evaluate_needed per \
         existing walker, share = evaluated / existing; nbrs = mean neighbours per ORCA walker; overlaps = pairs \
         closer than 2r − 1 cm in the street's first frame / its last frame / ORCA after {ORCA_RUN} frames from \
         the first (ORCA restarts from it every {ORCA_RUN} frames, untimed)"
    );
    if let Some(dir) = report {
        let l3 = std::fs::read_to_string("/sys/devices/system/cpu/cpu0/cache/index3/size")
            .map_or_else(|_| "—".to_string(), |s| s.trim().to_string());
        let machine = Machine { cores, model: cpu_model(), l3, load_start, load_end: load_average(), date: utc_now() };
        write_report(&dir, &rows, &machine).expect("write the report");
        println!("peer: wrote {} and {}", dir.join("runtime.md").display(), dir.join("runtime.json").display());
    }
}
