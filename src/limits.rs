//! Walker limits shared by patterns, patch generation and verification.

use serde::{Deserialize, Serialize};

/// Physical limits of walking humans (exogenous objects).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WalkerLimits {
    /// Body radius in metres (default 0.3).
    pub radius: f32,
    /// Slowest walking speed, m/s (default 0.5).
    pub v_min: f32,
    /// Fastest walking speed, m/s (default 2.0).
    pub v_max: f32,
    /// Preferred speed, m/s (default 1.3); each walker draws its own around it.
    pub v_pref: f32,
    /// Largest acceleration between two trajectory segments, m/s² (default 4).
    pub a_max: f32,
}

impl WalkerLimits {
    /// The limits every command bakes with; a constant so that data files can be range-checked
    /// against them at load (a pattern's crossing speeds, see `pattern::SPEED_RANGE`).
    pub const DEFAULT: Self = Self { radius: 0.3, v_min: 0.5, v_max: 2.0, v_pref: 1.3, a_max: 4.0 };
}

impl Default for WalkerLimits {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// How long before and after a border crossing a walker is held on the edge normal, s.
/// Patterns keep their points apart over this horizon; patches pin the crossing this long.
pub const CROSSING_HORIZON: f64 = 1.0;

/// Shortest period π a library or a world may have, seconds: a crossing is held on the edge
/// normal [`CROSSING_HORIZON`] before and after it, so shorter periods leave walkers no
/// time to cross a patch (every draw is rejected).
pub const PERIOD_MIN: f64 = 2.0;
/// Longest period π, seconds (the book's is 10 s): beyond about half a minute the walkers of
/// an 8 m patch must dawdle below the slowest walking speed and most draws are rejected.
pub const PERIOD_MAX: f64 = 60.0;
/// Phase-grid steps h the command line accepts, seconds: the grid has at most
/// `PERIOD_MAX / STEP_MIN` steps, and the rounded step plus the crossing hold stays within
/// [`CROSSING_HORIZON`] for every period in range.
pub const STEP_MIN: f64 = 0.01;
/// Coarsest phase-grid step h the command line accepts, seconds.
pub const STEP_MAX: f64 = 0.5;
/// Most worker threads any command starts.
pub const MAX_THREADS: usize = 256;

/// The range of a numeric command-line flag, declared once: what it is, its inclusive
/// bounds and its unit. The command line checks every numeric flag against its entry of
/// [`FLAG_RANGES`], and a test holds the README's table of ranges to the same numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlagRange {
    /// What the value is, for the error ("the period must be a number in [2, 60] s").
    pub what: &'static str,
    /// Smallest accepted value, inclusive, in `unit`.
    pub lo: f64,
    /// Largest accepted value, inclusive, in `unit`.
    pub hi: f64,
    /// Empty for a count.
    pub unit: &'static str,
}

impl FlagRange {
    const fn new(what: &'static str, lo: f64, hi: f64, unit: &'static str) -> Self {
        Self { what, lo, hi, unit }
    }

    /// Whether `x` is a finite number in range.
    #[must_use]
    pub fn contains(&self, x: f64) -> bool {
        x.is_finite() && (self.lo..=self.hi).contains(&x)
    }
}

/// Every numeric flag's range (the flag as the README's table names it, its range).
pub mod flags {
    use super::{FlagRange, MAX_THREADS, PERIOD_MAX, PERIOD_MIN, STEP_MAX, STEP_MIN};

    /// `bake --period`: the period π, [`PERIOD_MIN`] to [`PERIOD_MAX`] seconds.
    pub const PERIOD: FlagRange = FlagRange::new("the period", PERIOD_MIN, PERIOD_MAX, "s");
    /// `bake --step`: the phase-grid step h, [`STEP_MIN`] to [`STEP_MAX`] seconds.
    pub const STEP: FlagRange = FlagRange::new("the phase step", STEP_MIN, STEP_MAX, "s");
    /// `--threads`: worker threads, 0 (one per core) to [`MAX_THREADS`].
    pub const THREADS: FlagRange = FlagRange::new("worker threads", 0.0, MAX_THREADS as f64, "");
    /// `bake --count`: patches in the library, 1 to 1 000 000.
    pub const BAKE_COUNT: FlagRange = FlagRange::new("patches in the library", 1.0, 1e6, "");
    /// `demo --count`: patches per template, 1 to 1000.
    pub const DEMO_COUNT: FlagRange = FlagRange::new("patches per template", 1.0, 1000.0, "");
    /// `--sample-dt`: sampling step of exported trajectories and glTF keyframes, 0.001 to 60 s.
    pub const SAMPLE_DT: FlagRange = FlagRange::new("the sampling step", 0.001, 60.0, "s");
    /// `--seconds` of the exports: recorded or animated time, 0 to 3600 s.
    pub const RECORDED: FlagRange = FlagRange::new("the recorded time", 0.0, 3600.0, "s");
    /// `street --duration`: simulated seconds, 0 to 86 400 (a day).
    pub const STREET_DURATION: FlagRange = FlagRange::new("the duration", 0.0, 86_400.0, "s");
    /// `street --camera-speed`: camera speed along the street, -1000 to 1000 m/s (negative: westward).
    pub const CAMERA_SPEED: FlagRange = FlagRange::new("the camera speed", -1000.0, 1000.0, "m/s");
    /// `street --view-distance`: metres of street in view ahead of the camera, 8 to 10 000.
    pub const VIEW_DISTANCE: FlagRange = FlagRange::new("the view distance", 8.0, 10_000.0, "m");
    /// `city --margin`: margin around the buildings when the map gives no boundary, 0 to 10 000 m.
    pub const MARGIN: FlagRange = FlagRange::new("the margin", 0.0, 10_000.0, "m");
    /// `--from` / `--to` of the exports: a position along the street, ±1 000 000 m.
    pub const STREET_X: FlagRange = FlagRange::new("a position along the street", -1e6, 1e6, "m");
    /// `--width` / `--height`: a window or image side, 16 to 8192 pixels.
    pub const PIXELS: FlagRange = FlagRange::new("a side in pixels", 16.0, 8192.0, "");
    /// `render --time`: the animation clock, 0 to 86 400 s.
    pub const ANIMATION_CLOCK: FlagRange = FlagRange::new("the animation clock", 0.0, 86_400.0, "s");
    /// `--screenshot-after`: frames rendered before the screenshot, 1 to 1 000 000.
    pub const SCREENSHOT_AFTER: FlagRange = FlagRange::new("frames before the screenshot", 1.0, 1e6, "");
    /// `--frames` of the render and street reports: timed frames, 1 to 1000.
    pub const FRAMES: FlagRange = FlagRange::new("timed frames", 1.0, 1000.0, "");
    /// `report render --counts`: each crowd size, 1 to 1 000 000 walkers.
    pub const CROWD_SIZE: FlagRange = FlagRange::new("a crowd size", 1.0, 1e6, "");
    /// `report realism --seconds`: seconds each source is watched after the warm-up, 10 to 3600.
    pub const WATCH: FlagRange = FlagRange::new("the watch", 10.0, 3600.0, "s");
    /// `--patches` of the accuracy and realism reports: inputs or patches drawn, 1 to 1000.
    pub const REPORT_PATCHES: FlagRange = FlagRange::new("inputs or patches", 1.0, 1000.0, "");
    /// `report street --fly-seconds`: seconds of the fly-through, 1 to 3600.
    pub const FLY_SECONDS: FlagRange = FlagRange::new("the fly-through", 1.0, 3600.0, "s");
    /// `report world --distance`: metres flown per variant count, 100 to 1 000 000.
    pub const WORLD_DISTANCE: FlagRange = FlagRange::new("the distance", 100.0, 1e6, "m");
}

/// Every flag range with the flag(s) it bounds, as the README's table of ranges names them.
pub const FLAG_RANGES: [(&str, FlagRange); 22] = [
    ("bake --period", flags::PERIOD),
    ("bake --step", flags::STEP),
    ("--threads", flags::THREADS),
    ("bake --count", flags::BAKE_COUNT),
    ("demo --count", flags::DEMO_COUNT),
    ("--sample-dt", flags::SAMPLE_DT),
    ("--seconds", flags::RECORDED),
    ("street --duration", flags::STREET_DURATION),
    ("street --camera-speed", flags::CAMERA_SPEED),
    ("street --view-distance", flags::VIEW_DISTANCE),
    ("city --margin", flags::MARGIN),
    ("export-world --from", flags::STREET_X),
    ("--width", flags::PIXELS),
    ("render --time", flags::ANIMATION_CLOCK),
    ("--screenshot-after", flags::SCREENSHOT_AFTER),
    ("--frames", flags::FRAMES),
    ("report render --counts", flags::CROWD_SIZE),
    ("report realism --seconds", flags::WATCH),
    ("report accuracy --patches", flags::REPORT_PATCHES),
    ("report realism --patches", flags::REPORT_PATCHES),
    ("report street --fly-seconds", flags::FLY_SECONDS),
    ("report world --distance", flags::WORLD_DISTANCE),
];
