//! A headless run of the endless street: the camera moves along it at a constant speed and
//! every counter the issue of worlds names is gathered (`crowdpatch street --headless`).

use std::sync::Arc;
use std::time::Instant;

use super::error::WorldError;
use super::layout::StreetLayout;
use super::library::PatchLibrary;
use super::street::{StreetConfig, StreetWorld};
use crate::stats::quantile;

/// What to run.
#[derive(Clone, Debug)]
pub struct HeadlessOptions {
    /// Simulated seconds.
    pub duration: f64,
    /// Camera speed along the street, m/s (negative: westward).
    pub camera_speed: f64,
    /// Simulation steps per simulated second.
    pub steps_per_second: u32,
    /// Recount the population every this many steps (1: every step).
    pub audit_every: u32,
    /// Camera start (x, m) and absolute start time (s).
    pub start_x: f64,
    /// Absolute time of the first step, seconds.
    pub start_time: f64,
    /// Pace the steps to the wall clock (60 steps/s is 60 steps per real second), as a frame
    /// loop would: only then does "a patch in view was not ready" mean what it says. Off, the
    /// run goes as fast as it can and the workers fall behind by design.
    pub real_time: bool,
    /// How the street streams: bands, worker threads, waiting for the view.
    pub street: StreetConfig,
    /// Where patches come from: a new library by default; one backed by a
    /// [`super::PatchCache`] starts warm.
    pub library: Arc<PatchLibrary>,
}

impl Default for HeadlessOptions {
    fn default() -> Self {
        Self {
            duration: 60.0,
            camera_speed: 1.5,
            steps_per_second: 60,
            audit_every: 1,
            start_x: 0.0,
            start_time: 0.0,
            real_time: true,
            street: StreetConfig::default(),
            library: Arc::new(PatchLibrary::new()),
        }
    }
}

/// Everything a headless run measured.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct HeadlessReport {
    /// Simulated seconds, as asked.
    pub duration: f64,
    /// Camera speed along the street, m/s, as asked.
    pub camera_speed: f64,
    /// Whether the steps were paced to the wall clock.
    pub real_time: bool,
    /// Simulation steps: the duration times the steps per second, rounded.
    pub steps: u64,
    /// Patches that entered the view (the population).
    pub patches_loaded: u64,
    /// Patches generated (library misses, each key once).
    pub patches_generated: u64,
    /// Patches read from the library's cache on disk instead of generated.
    pub patches_from_cache: u64,
    /// Patches that left the view (and the population).
    pub patches_evicted: u64,
    /// Requests the library answered (or a generation already under way for the key).
    pub library_hits: u64,
    /// Requests that started a generation.
    pub library_misses: u64,
    /// `library_hits / (library_hits + library_misses)`, in [0, 1]; 0 with no request.
    pub hit_rate: f64,
    /// Distinct patches (keys) the library holds at the end.
    pub library_patches: usize,
    /// Median generation time of a miss, ms.
    pub generation_ms_p50: f64,
    /// 99th percentile generation time of a miss, ms.
    pub generation_ms_p99: f64,
    /// Walkers present at the end.
    pub walkers_alive: usize,
    /// Most walkers present at any step.
    pub walkers_alive_max: usize,
    /// Most patches in the population (the view band) at any step.
    pub patches_in_view_max: usize,
    /// Most patches held in memory (view, prefetch and keep bands) at any step.
    pub patches_in_memory_max: usize,
    /// Walkers handed to a neighbouring patch, keeping their id.
    pub handoffs: u64,
    /// Walkers that appeared: through the region's boundary or with a loaded patch.
    pub walkers_entered: u64,
    /// Walkers that disappeared: through the region's boundary or with an evicted patch.
    pub walkers_left: u64,
    /// Trajectory instances present that no walker walks, summed over the audits (must be 0).
    pub walkers_lost: u64,
    /// Walkers on an instance that is not present, or sharing an instance or an id, summed
    /// over the audits (must be 0).
    pub walkers_duplicated: u64,
    /// Outputs that pointed at a loaded neighbour without a matching input (must be 0).
    pub broken_links: u64,
    /// Steps in which a patch entering the view was not ready and the step waited (must be 0
    /// when paced to real time).
    pub not_ready_steps: u64,
    /// Time bringing in the first view before the first step, ms.
    pub warm_up_ms: f64,
    /// Wall-clock seconds of the whole run.
    pub wall_seconds: f64,
}

impl HeadlessReport {
    /// What makes this run a failure, one line each: every counter that must be zero and is
    /// not, with its value and what to do. The not-ready count matters only when the run was
    /// paced to real time (as fast as possible, the stream always waits).
    #[must_use]
    pub fn problems(&self) -> Vec<String> {
        let mut problems = Vec::new();
        for (what, n) in [
            ("walkers lost", self.walkers_lost),
            ("walkers duplicated", self.walkers_duplicated),
            ("broken links", self.broken_links),
        ] {
            if n > 0 {
                problems
                    .push(format!("{what}: {n} (must be 0); this is a bug, please report it with the command line"));
            }
        }
        if self.real_time && self.not_ready_steps > 0 {
            problems.push(format!(
                "{} of {} steps had a patch in view that was not generated in time (must be 0): the machine could not keep up in real time (is it busy?); give more workers (--threads), a shorter --view-distance or a slower --camera-speed, or run with --fast",
                self.not_ready_steps, self.steps
            ));
        }
        problems
    }
}

/// Runs the street for `opts.duration` simulated seconds.
pub fn run_headless(layout: Arc<StreetLayout>, opts: &HeadlessOptions) -> Result<HeadlessReport, WorldError> {
    run_headless_with_progress(layout, opts, &|_, _| {})
}

/// [`run_headless`], calling `progress(step, steps)` after every step.
pub fn run_headless_with_progress(
    layout: Arc<StreetLayout>,
    opts: &HeadlessOptions,
    progress: &dyn Fn(u64, u64),
) -> Result<HeadlessReport, WorldError> {
    if !(opts.duration.is_finite()
        && opts.duration >= 0.0
        && opts.camera_speed.is_finite()
        && opts.start_x.is_finite()
        && opts.start_time.is_finite())
    {
        return Err(WorldError::Recipe(
            "duration, camera speed, start and start time must be finite, duration ≥ 0".into(),
        ));
    }
    let wall = Instant::now();
    let mut world = StreetWorld::new(layout, Arc::clone(&opts.library), opts.street.clone(), opts.start_time)?;
    let steps = (opts.duration * f64::from(opts.steps_per_second.max(1))).round() as u64;
    let dt = 1.0 / f64::from(opts.steps_per_second.max(1));
    let mut r = HeadlessReport {
        duration: opts.duration,
        camera_speed: opts.camera_speed,
        real_time: opts.real_time,
        steps,
        ..Default::default()
    };
    for step in 0..=steps {
        let elapsed = step as f64 * dt;
        if opts.real_time {
            let ahead = elapsed - wall.elapsed().as_secs_f64();
            if ahead > 0.0 {
                std::thread::sleep(std::time::Duration::from_secs_f64(ahead));
            }
        }
        world.update(opts.start_x + opts.camera_speed * elapsed, opts.camera_speed, opts.start_time + elapsed)?;
        let pop = world.population();
        r.walkers_alive_max = r.walkers_alive_max.max(pop.walkers().len());
        r.patches_in_view_max = r.patches_in_view_max.max(pop.patches());
        r.patches_in_memory_max = r.patches_in_memory_max.max(world.ready_cells().count());
        if step % u64::from(opts.audit_every.max(1)) == 0 || step == steps {
            let a = pop.audit();
            r.walkers_lost += a.lost;
            r.walkers_duplicated += a.duplicated;
        }
        progress(step, steps);
    }
    let s = world.stats();
    let p = world.population().stats();
    let mut times = s.generation_ms.clone();
    r.patches_loaded = s.loaded;
    r.patches_generated = s.generated;
    r.patches_from_cache = world.library().read_from_cache();
    r.patches_evicted = s.evicted;
    r.library_hits = s.hits;
    r.library_misses = s.misses;
    r.hit_rate = if s.hits + s.misses > 0 { s.hits as f64 / (s.hits + s.misses) as f64 } else { 0.0 };
    r.library_patches = world.library().len();
    r.generation_ms_p50 = quantile(&mut times, 0.5);
    r.generation_ms_p99 = quantile(&mut times, 0.99);
    r.walkers_alive = world.population().walkers().len();
    r.handoffs = p.handoffs;
    r.walkers_entered = p.entered + p.loaded_with_patch;
    r.walkers_left = p.left + p.evicted_with_patch;
    r.broken_links = p.broken_links;
    r.not_ready_steps = s.not_ready_steps;
    r.warm_up_ms = s.warm_up_ms;
    r.wall_seconds = wall.elapsed().as_secs_f64();
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_nonzero_counter_is_named_with_its_value() {
        let clean = HeadlessReport { real_time: true, steps: 600, ..HeadlessReport::default() };
        assert!(clean.problems().is_empty());
        let late = HeadlessReport { not_ready_steps: 7, ..clean.clone() };
        let p = late.problems();
        assert_eq!(p.len(), 1);
        assert!(p[0].contains("7 of 600 steps") && p[0].contains("--threads") && p[0].contains("--view-distance"));
        // As fast as possible, late steps are not a failure (the stream waited for them).
        assert!(HeadlessReport { real_time: false, ..late.clone() }.problems().is_empty());
        let broken = HeadlessReport { walkers_lost: 2, walkers_duplicated: 1, broken_links: 3, ..late };
        let p = broken.problems();
        assert_eq!(p.len(), 4);
        for (needle, line) in ["walkers lost: 2", "walkers duplicated: 1", "broken links: 3"].iter().zip(&p) {
            assert!(line.contains(needle), "{line}");
        }
    }
}
