//! `crowdpatch report accuracy`: sweep the phase-grid step and the iteration cap of the
//! collision avoidance, and measure time per patch, residual violations and the distance to
//! a fine reference solution: what accuracy costs in time.

use std::time::Instant;

use serde::Serialize;

use super::table::markdown_table;
use crate::library::random_input;
use crate::patch::{GenerationConfig, MAX_PASSES, Patch, PatchInput, VerifyReport, Violation, generate_unchecked};
use crate::stats::quantile;
use crate::template::{DataSet, PatchTemplate};

/// The finite-difference window of the acceleration column, s: the coarsest step swept, so
/// that the same quantity (the mean acceleration over 0.4 s of what the runtime plays) is
/// measured at every step. Over a window shorter than a step a piecewise-linear path shows its
/// knots as spikes whatever the step.
pub const ACCEL_WINDOW: f64 = 0.4;

/// Trajectories are compared with the reference every this many seconds.
const COMPARE_DT: f64 = 0.05;

/// What to sweep.
#[derive(Clone, Debug)]
pub struct AccuracyOptions {
    /// Name of the template whose patches are generated (default `street`).
    pub template: String,
    /// Patch inputs drawn; every row solves the same ones (default 40).
    pub patches: usize,
    /// Phase-grid steps h swept, seconds (default 0.4 down to 0.025).
    pub steps: Vec<f64>,
    /// Iteration caps of the collision avoidance swept, rounds (default 10, the default cap, 150).
    pub caps: Vec<u32>,
    /// The step of the reference solution every row is compared with.
    pub reference_step: f64,
    /// Seed of the inputs: the pattern set's, and input `i` is drawn from `seed + i`.
    pub seed: u64,
    /// Period π of the patches, seconds (default 10).
    pub period: f64,
}

impl Default for AccuracyOptions {
    fn default() -> Self {
        Self {
            template: "street".into(),
            patches: 40,
            steps: vec![0.4, 0.2, 0.1, 0.05, 0.025],
            caps: vec![10, GenerationConfig::default().max_iterations, 150],
            reference_step: 0.0125,
            seed: 1,
            period: 10.0,
        }
    }
}

/// One configuration's measurements over the same set of patch inputs. Serialised as the
/// rows of `report accuracy --json`; a value that was not measured is `null`.
#[derive(Clone, Debug, Serialize)]
pub struct AccuracyRow {
    /// Phase-grid step h of this row, seconds.
    pub h: f64,
    /// Iteration cap of this row, rounds per solver pass.
    pub cap: u32,
    /// Solver passes an attempt may take in this row: all of them
    /// ([`MAX_PASSES`](crate::patch::MAX_PASSES)), or 1 for the first pass alone.
    pub passes: u32,
    /// Median time of one attempt per drawn input, ms.
    pub ms_p50: Option<f64>,
    /// 99th percentile of the time of one attempt per drawn input, ms.
    pub ms_p99: Option<f64>,
    /// Every input asked for, drawn or not.
    pub inputs: usize,
    /// Inputs whose random draw failed (no patch input: the same for every row).
    pub not_drawn: usize,
    /// Drawn inputs that gave a typed error before avoidance.
    pub errors: usize,
    /// Patches with no violation at all after one attempt.
    pub valid: usize,
    /// Clearance violations over all patches: walker–walker (ghosts across faces included),
    /// walker–obstacle, walker–face and walker–endogenous object.
    pub clearance_violations: usize,
    /// Deepest overlap below contact (2r between walkers, r to obstacles and faces), metres;
    /// `None` when there was none.
    pub deepest_overlap_m: Option<f64>,
    /// Every other `verify` violation over all patches (speed, acceleration, boundary conditions, …).
    pub other_violations: usize,
    /// Largest acceleration over all patches, finite differences over [`ACCEL_WINDOW`], m/s².
    pub max_accel: Option<f64>,
    /// The same over the valid patches only.
    pub max_accel_valid: Option<f64>,
    /// Largest knot acceleration Δv / h as `verify` checks it (valid patches), m/s².
    pub max_knot_accel_valid: Option<f64>,
    /// Mean and largest distance to the reference solution over time, metres (trajectories
    /// with the same input, output and duration as the reference's).
    pub error_vs_reference_m: Option<f64>,
    /// Largest distance to the reference solution over time, metres (see above).
    pub error_vs_reference_max_m: Option<f64>,
    /// Trajectories compared with the reference, and the trajectories of the patches made.
    pub compared: usize,
    /// Trajectories of the patches this row made.
    pub trajectories: usize,
}

/// The reference solution of every input, made once at `reference_step`.
pub struct Reference {
    /// Phase-grid step h of the reference, seconds ([`AccuracyOptions::reference_step`]).
    pub step: f64,
    /// Iteration cap of the reference: the largest cap swept.
    pub cap: u32,
    patches: Vec<Option<Patch>>,
    /// Reference patches that passed `verify`.
    pub valid: usize,
    /// Reference patches made (inputs drawn whose generation gave no typed error).
    pub made: usize,
}

/// Largest acceleration of a patch's walkers, by central differences over `window` seconds
/// sampled every quarter window along each trajectory (the runtime's interpolation).
#[must_use]
pub fn max_acceleration_over(patch: &Patch, window: f64) -> f64 {
    let mut worst = 0.0f64;
    for tr in &patch.trajectories {
        let (t0, t1) = (tr.t_start + window, tr.t_end - window);
        let n = ((t1 - t0) / (0.25 * window)).floor();
        if !(n.is_finite() && n >= 0.0) {
            continue;
        }
        for i in 0..=(n as usize) {
            let t = t0 + i as f64 * 0.25 * window;
            let x = |s: f64| tr.sample(s, &patch.grid).0.as_dvec2();
            let a = (x(t - window) - x(t) * 2.0 + x(t + window)).length() / (window * window);
            worst = worst.max(a);
        }
    }
    worst
}

/// Distances to the reference over time: (sum, count, max) over every trajectory of `patch`
/// whose input has a reference trajectory with the same output and end time.
fn distance_to(patch: &Patch, reference: &Patch) -> (f64, usize, f64, usize) {
    let (mut sum, mut count, mut max, mut compared) = (0.0, 0usize, 0.0f64, 0usize);
    for tr in &patch.trajectories {
        let Some(rt) = reference.trajectories.iter().find(|r| r.input == tr.input) else { continue };
        if rt.output != tr.output || (rt.t_end - tr.t_end).abs() > 1e-6 {
            continue;
        }
        compared += 1;
        let n = (tr.duration() / COMPARE_DT).ceil().max(1.0) as usize;
        for i in 0..=n {
            let t = (tr.t_start + i as f64 * COMPARE_DT).min(tr.t_end);
            let d = f64::from(tr.sample(t, &patch.grid).0.distance(rt.sample(t, &reference.grid).0));
            sum += d;
            count += 1;
            max = max.max(d);
        }
    }
    (sum, count, max, compared)
}

fn config_for(step: f64, cap: u32, passes: u32) -> GenerationConfig {
    GenerationConfig { step, max_iterations: cap, passes, ..GenerationConfig::default() }
}

/// Draws the inputs (every index counted: a failed draw is `None`).
fn draw_inputs(template: &PatchTemplate, data: &DataSet, opts: &AccuracyOptions) -> Vec<Option<PatchInput>> {
    let base = GenerationConfig::default();
    (0..opts.patches as u64)
        .map(|i| random_input(template, data, opts.seed, opts.seed.wrapping_add(i), opts.period, &base).ok())
        .collect()
}

/// Solves every input at the reference step with the largest cap swept.
fn reference(
    template: &PatchTemplate,
    data: &DataSet,
    inputs: &[Option<PatchInput>],
    opts: &AccuracyOptions,
) -> Reference {
    let cap = opts.caps.iter().copied().max().unwrap_or(GenerationConfig::default().max_iterations);
    let config = config_for(opts.reference_step, cap, MAX_PASSES);
    let mut reference = Reference { step: opts.reference_step, cap, patches: Vec::new(), valid: 0, made: 0 };
    for input in inputs {
        let made = input.as_ref().and_then(|i| generate_unchecked(i, template, data, &config).ok());
        if let Some((_, report)) = &made {
            reference.made += 1;
            reference.valid += usize::from(report.is_ok());
        }
        reference.patches.push(made.map(|(p, _)| p));
    }
    reference
}

fn add_violations(row: &mut AccuracyRow, patch: &Patch, report: &VerifyReport) {
    let r = f64::from(patch.limits.radius);
    let mut deepest = |d: f64| row.deepest_overlap_m = Some(row.deepest_overlap_m.unwrap_or(0.0).max(d));
    let mut clearance = 0;
    let mut other = 0;
    for v in &report.violations {
        match v {
            // Across the border too: a neighbour's walker (its ghost) keeps 2r, the edge r
            // (a walker of the neighbour may stand a radius beyond it).
            Violation::WalkerClearance { distance, .. } | Violation::GhostClearance { distance, .. } => {
                clearance += 1;
                deepest(2.0 * r - distance);
            }
            Violation::ObstacleClearance { distance, .. } | Violation::FaceClearance { distance, .. } => {
                clearance += 1;
                deepest(r - distance);
            }
            Violation::EndogenousClearance { distance, required, .. } => {
                clearance += 1;
                deepest(required + crate::patch::CLEARANCE_SLACK - distance);
            }
            _ => other += 1,
        }
    }
    row.clearance_violations += clearance;
    row.other_violations += other;
}

fn max_opt(a: Option<f64>, b: f64) -> Option<f64> {
    Some(a.map_or(b, |a| a.max(b)))
}

/// Runs the sweep. Each row uses the same inputs (seeded), one attempt per patch, and is
/// compared with the reference solution of the same inputs.
pub fn run_accuracy(data: &DataSet, opts: &AccuracyOptions) -> Result<(Vec<AccuracyRow>, Reference), String> {
    let template = data.template(&opts.template)?;
    let inputs = draw_inputs(template, data, opts);
    let reference = reference(template, data, &inputs, opts);
    let not_drawn = inputs.iter().filter(|i| i.is_none()).count();
    let mut rows = Vec::new();
    let default_cap = GenerationConfig::default().max_iterations;
    for &step in &opts.steps {
        // Every cap with all the solver's passes, then the default cap with the first pass
        // alone: what the later passes add, and what they cost.
        let settings = opts.caps.iter().map(|&cap| (cap, MAX_PASSES)).chain([(default_cap, 1)]);
        for (cap, passes) in settings {
            let config = config_for(step, cap, passes);
            let mut times = Vec::with_capacity(inputs.len());
            let mut row = AccuracyRow {
                h: step,
                cap,
                passes,
                ms_p50: None,
                ms_p99: None,
                inputs: inputs.len(),
                not_drawn,
                errors: 0,
                valid: 0,
                clearance_violations: 0,
                deepest_overlap_m: None,
                other_violations: 0,
                max_accel: None,
                max_accel_valid: None,
                max_knot_accel_valid: None,
                error_vs_reference_m: None,
                error_vs_reference_max_m: None,
                compared: 0,
                trajectories: 0,
            };
            let (mut sum, mut count) = (0.0, 0usize);
            for (input, refp) in inputs.iter().zip(&reference.patches) {
                let Some(input) = input else { continue };
                let t0 = Instant::now();
                let result = generate_unchecked(input, template, data, &config);
                times.push(t0.elapsed().as_secs_f64() * 1e3);
                let Ok((patch, report)) = result else {
                    row.errors += 1;
                    continue;
                };
                row.trajectories += patch.trajectories.len();
                add_violations(&mut row, &patch, &report);
                let accel = max_acceleration_over(&patch, ACCEL_WINDOW);
                row.max_accel = max_opt(row.max_accel, accel);
                if report.is_ok() {
                    row.valid += 1;
                    row.max_accel_valid = max_opt(row.max_accel_valid, accel);
                    row.max_knot_accel_valid = max_opt(row.max_knot_accel_valid, report.stats.max_acceleration);
                }
                if let Some(refp) = refp {
                    let (s, c, m, compared) = distance_to(&patch, refp);
                    sum += s;
                    count += c;
                    row.compared += compared;
                    if c > 0 {
                        row.error_vs_reference_max_m = max_opt(row.error_vs_reference_max_m, m);
                    }
                }
            }
            if count > 0 {
                row.error_vs_reference_m = Some(sum / count as f64);
            }
            if !times.is_empty() {
                row.ms_p50 = Some(quantile(&mut times, 0.5));
                row.ms_p99 = Some(quantile(&mut times, 0.99));
            }
            rows.push(row);
        }
    }
    Ok((rows, reference))
}

/// A measured value with `digits` decimals after scaling by `scale`, or "—" if not measured.
fn cell(v: Option<f64>, scale: f64, digits: usize) -> String {
    crate::stats::measured(v.map(|v| v * scale), digits)
}

/// The sweep as a markdown table.
#[must_use]
pub fn accuracy_markdown(rows: &[AccuracyRow], reference: &Reference, opts: &AccuracyOptions) -> String {
    let d = GenerationConfig::default();
    let mut s = format!(
        "### Collision avoidance: phase step × iteration cap × solver passes (template `{}`, {} inputs, one attempt each)\n\n\
         Defaults: h = {} s, cap {} rounds per solver pass; after {} rounds in which the violation left \
         (integrated over time) fell by less than 2 % the pushes are under-relaxed, and after {} more such \
         rounds the pass ends (after 10 in the later passes). A pass that leaves a state `verify` would refuse is followed by the next of \
         up to {} passes with other settings (no margin, wider or narrower pushes), each from the same \
         initial paths, with the same pairing (*passes*: 1 is the first pass alone); `generate` then tries \
         up to {} pairings. \
         *valid*: patches that pass `verify()` after this one attempt, of the inputs asked for \
         (*not drawn*: inputs whose random draw failed, *errors*: typed errors before avoidance). \
         *deepest overlap*: the worst residual overlap, checked between samples too. \
         *max accel*: central differences over a fixed {} s of what the runtime plays, at every h \
         (all patches / valid ones). *error vs reference*: distance to the same input solved at h = {} s \
         (cap {}; {}/{} reference patches valid), mean and max over time, sampled every {} s, over \
         the trajectories with the reference's pairing (*compared*).\n\n",
        opts.template,
        opts.patches,
        d.step,
        d.max_iterations,
        crate::patch::RELAX_AFTER,
        crate::patch::STALL_ROUNDS,
        MAX_PASSES,
        d.attempts,
        ACCEL_WINDOW,
        reference.step,
        reference.cap,
        reference.valid,
        reference.made,
        COMPARE_DT,
    );
    let header = [
        "h (s)",
        "cap",
        "passes",
        "ms/patch p50",
        "ms/patch p99",
        "valid",
        "not drawn / errors",
        "clearance violations",
        "deepest overlap (cm)",
        "other violations",
        "max accel all / valid (m/s²)",
        "error vs ref mean (cm)",
        "error vs ref max (cm)",
        "compared",
    ];
    let body = rows.iter().map(|r| {
        vec![
            r.h.to_string(),
            r.cap.to_string(),
            r.passes.to_string(),
            cell(r.ms_p50, 1.0, 2),
            cell(r.ms_p99, 1.0, 2),
            format!("{}/{}", r.valid, r.inputs),
            format!("{} / {}", r.not_drawn, r.errors),
            r.clearance_violations.to_string(),
            cell(r.deepest_overlap_m, 100.0, 1),
            r.other_violations.to_string(),
            format!("{} / {}", cell(r.max_accel, 1.0, 2), cell(r.max_accel_valid, 1.0, 2)),
            cell(r.error_vs_reference_m, 100.0, 1),
            cell(r.error_vs_reference_max_m, 100.0, 1),
            format!("{}/{}", r.compared, r.trajectories),
        ]
    });
    s.push_str(&markdown_table(&header, 0, body));
    s
}

/// Crowd statistics of baked patches, against real pedestrians (ETH/UCY: median speeds
/// 1.05–1.47 m/s; fewer than 1 % of nearest-neighbour distances under 0.36 m), and what the
/// full generation (every attempt) costs and how often it fails.
#[derive(Clone, Debug, Serialize)]
pub struct CrowdStats {
    /// Name of the template measured.
    pub template: String,
    /// Inputs drawn, and those whose draw failed.
    pub drawn: usize,
    /// Inputs whose random draw failed.
    pub not_drawn: usize,
    /// Drawn inputs that `generate` could not make in all its attempts (the share a bake
    /// draws again with other face patterns).
    pub failed: usize,
    /// Patches generated: `drawn - failed`.
    pub patches: usize,
    /// Full generation time per drawn input (failures included), ms.
    pub ms_p50: Option<f64>,
    /// 99th percentile of the same, ms.
    pub ms_p99: Option<f64>,
    /// Walkers (exogenous trajectories) over all patches generated.
    pub walkers: usize,
    /// Mean speed of each walker (path length / duration), m/s.
    pub speed_p10: f64,
    /// Median of the walkers' mean speeds, m/s (0 when no walker).
    pub speed_median: f64,
    /// 90th percentile of the walkers' mean speeds, m/s.
    pub speed_p90: f64,
    /// Distance from each walker present to its nearest other walker, sampled every 0.25 s.
    pub nn_p01: f64,
    /// Median nearest-neighbour distance, metres (0 when never two walkers at once).
    pub nn_median: f64,
    /// Share of nearest-neighbour distances under 0.36 m, 0..1 (real crowds: under 0.01).
    pub nn_below_036: f64,
    /// Mean over the patches of their mean number of walkers present (0 when none was made).
    pub mean_present: f64,
}

/// The templates whose generation statistics `report accuracy` tables ([`crowd_statistics`]).
pub const CROWD_TEMPLATES: [&str; 5] = ["street", "street_dense", "crossing", "building", "plaza"];

/// Measures [`CrowdStats`] over `inputs` random inputs generated with the default settings.
pub fn crowd_statistics(
    data: &DataSet,
    template: &str,
    inputs: usize,
    seed: u64,
    period: f64,
) -> Result<CrowdStats, String> {
    let t = data.template(template)?;
    let config = GenerationConfig::default();
    let mut speeds = Vec::new();
    let mut nn = Vec::new();
    let mut times = Vec::new();
    let mut present = 0.0;
    let (mut made, mut failed, mut not_drawn) = (0usize, 0usize, 0usize);
    let mut walkers = Vec::new();
    for i in 0..inputs as u64 {
        let Ok(input) = random_input(t, data, seed, seed.wrapping_add(i), period, &config) else {
            not_drawn += 1;
            continue;
        };
        let t0 = Instant::now();
        let result = crate::patch::generate(&input, t, data, &config);
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        let Ok(patch) = result else {
            failed += 1;
            continue;
        };
        made += 1;
        present += patch.mean_walkers_present();
        speeds.extend(patch.trajectories.iter().map(|tr| f64::from(tr.length()) / tr.duration()));
        for k in 0..(period / 0.25) as usize {
            patch.walkers_at(k as f64 * 0.25, &mut walkers);
            for (i, a) in walkers.iter().enumerate() {
                let d = walkers
                    .iter()
                    .enumerate()
                    .filter(|(j, _)| *j != i)
                    .map(|(_, b)| f64::from(a.position.distance(b.position)))
                    .fold(f64::INFINITY, f64::min);
                if d.is_finite() {
                    nn.push(d);
                }
            }
        }
    }
    let below = if nn.is_empty() { 0.0 } else { nn.iter().filter(|&&d| d < 0.36).count() as f64 / nn.len() as f64 };
    let (ms_p50, ms_p99) = if times.is_empty() {
        (None, None)
    } else {
        (Some(quantile(&mut times, 0.5)), Some(quantile(&mut times, 0.99)))
    };
    Ok(CrowdStats {
        template: template.to_owned(),
        drawn: inputs - not_drawn,
        not_drawn,
        failed,
        patches: made,
        ms_p50,
        ms_p99,
        walkers: speeds.len(),
        speed_p10: quantile(&mut speeds, 0.1),
        speed_median: quantile(&mut speeds, 0.5),
        speed_p90: quantile(&mut speeds, 0.9),
        nn_p01: quantile(&mut nn, 0.01),
        nn_median: quantile(&mut nn, 0.5),
        nn_below_036: below,
        mean_present: if made > 0 { present / made as f64 } else { 0.0 },
    })
}

/// Crowd statistics as a markdown table.
#[must_use]
pub fn crowd_markdown(stats: &[CrowdStats]) -> String {
    let mut s = String::from(
        "### Full generation and crowd statistics at default settings (every attempt; real pedestrians, ETH/UCY: median speed 1.05–1.47 m/s, < 1 % of nearest-neighbour distances under 0.36 m)\n\n",
    );
    let header = [
        "template",
        "drawn",
        "failed all attempts",
        "ms/input p50",
        "ms/input p99",
        "patches",
        "walkers",
        "present (mean)",
        "speed p10",
        "speed median",
        "speed p90",
        "NN distance p1 (m)",
        "NN median (m)",
        "NN < 0.36 m",
    ];
    let body = stats.iter().map(|c| {
        vec![
            c.template.clone(),
            c.drawn.to_string(),
            format!("{} ({:.1} %)", c.failed, 100.0 * c.failed as f64 / c.drawn.max(1) as f64),
            cell(c.ms_p50, 1.0, 2),
            cell(c.ms_p99, 1.0, 2),
            c.patches.to_string(),
            c.walkers.to_string(),
            format!("{:.1}", c.mean_present),
            format!("{:.2}", c.speed_p10),
            format!("{:.2}", c.speed_median),
            format!("{:.2}", c.speed_p90),
            format!("{:.2}", c.nn_p01),
            format!("{:.2}", c.nn_median),
            format!("{:.2} %", c.nn_below_036 * 100.0),
        ]
    });
    s.push_str(&markdown_table(&header, 1, body));
    s
}
