//! `crowdpatch report accuracy`: sweep the phase-grid step and the iteration cap of the
//! collision avoidance, and measure time per patch against the residual violations.

use std::time::Instant;

use serde::Serialize;

use super::quantile;
use crate::library::random_input;
use crate::patch::{GenerationConfig, Violation, generate_unchecked};
use crate::template::DataSet;

/// What to sweep.
#[derive(Clone, Debug)]
pub struct AccuracyOptions {
    pub template: String,
    pub patches: usize,
    pub steps: Vec<f64>,
    pub caps: Vec<u32>,
    pub seed: u64,
    pub period: f64,
}

impl Default for AccuracyOptions {
    fn default() -> Self {
        Self {
            template: "street".into(),
            patches: 40,
            steps: vec![0.4, 0.2, 0.1, 0.05, 0.025],
            caps: vec![10, 40, 150],
            seed: 1,
            period: 10.0,
        }
    }
}

/// One configuration's measurements over the same set of patch inputs.
#[derive(Clone, Debug, Serialize)]
pub struct AccuracyRow {
    pub step: f64,
    pub cap: u32,
    pub patches: usize,
    /// Patches with no violation at all.
    pub valid: usize,
    /// Inputs that gave a typed error before avoidance (the same for every row).
    pub errors: usize,
    pub ms_median: f64,
    pub ms_p99: f64,
    pub clearance_violations: usize,
    /// Deepest overlap below contact (2r between walkers, r to obstacles), metres.
    pub deepest_overlap: f64,
    pub other_violations: usize,
    pub max_speed: f64,
    pub max_acceleration: f64,
}

/// Runs the sweep. Each row uses the same inputs (seeded), one attempt per patch.
pub fn run_accuracy(data: &DataSet, opts: &AccuracyOptions) -> Result<Vec<AccuracyRow>, String> {
    let template = data.template(&opts.template)?;
    let base = GenerationConfig::default();
    let inputs: Vec<_> = (0..opts.patches as u64)
        .filter_map(|i| random_input(template, data, opts.seed, opts.seed.wrapping_add(i), opts.period, &base).ok())
        .collect();
    let mut rows = Vec::new();
    for &step in &opts.steps {
        for &cap in &opts.caps {
            let config = GenerationConfig { step, max_iterations: cap, ..base.clone() };
            let mut times = Vec::with_capacity(inputs.len());
            let mut row = AccuracyRow {
                step,
                cap,
                patches: 0,
                valid: 0,
                errors: 0,
                ms_median: 0.0,
                ms_p99: 0.0,
                clearance_violations: 0,
                deepest_overlap: 0.0,
                other_violations: 0,
                max_speed: 0.0,
                max_acceleration: 0.0,
            };
            for input in &inputs {
                let t0 = Instant::now();
                let result = generate_unchecked(input, template, data, &config);
                times.push(t0.elapsed().as_secs_f64() * 1e3);
                let Ok((patch, report)) = result else {
                    row.errors += 1;
                    continue;
                };
                row.patches += 1;
                row.valid += usize::from(report.is_ok());
                let r = f64::from(patch.limits.radius);
                for v in &report.violations {
                    match v {
                        Violation::WalkerClearance { distance, .. } => {
                            row.clearance_violations += 1;
                            row.deepest_overlap = row.deepest_overlap.max(2.0 * r - distance);
                        }
                        Violation::ObstacleClearance { distance, .. } => {
                            row.clearance_violations += 1;
                            row.deepest_overlap = row.deepest_overlap.max(r - distance);
                        }
                        Violation::EndogenousClearance { distance, required, .. } => {
                            row.clearance_violations += 1;
                            row.deepest_overlap = row.deepest_overlap.max(required + 0.01 - distance);
                        }
                        // Across the border: a neighbour's walker (its ghost), or the edge itself
                        // (where a walker of the neighbour may stand a radius beyond).
                        Violation::GhostClearance { distance, .. } => {
                            row.clearance_violations += 1;
                            row.deepest_overlap = row.deepest_overlap.max(2.0 * r - distance);
                        }
                        Violation::FaceClearance { distance, .. } => {
                            row.clearance_violations += 1;
                            row.deepest_overlap = row.deepest_overlap.max(r - distance);
                        }
                        _ => row.other_violations += 1,
                    }
                }
                row.max_speed = row.max_speed.max(report.stats.max_speed);
                row.max_acceleration = row.max_acceleration.max(report.stats.max_acceleration);
            }
            row.ms_median = quantile(&mut times, 0.5);
            row.ms_p99 = quantile(&mut times, 0.99);
            rows.push(row);
        }
    }
    Ok(rows)
}

/// A markdown table: `left` first columns aligned left, the rest (numbers) right.
pub(crate) fn markdown_table(header: &[&str], left: usize, rows: impl Iterator<Item = Vec<String>>) -> String {
    let mut s = format!("| {} |\n|", header.join(" | "));
    for i in 0..header.len() {
        s.push_str(if i < left { "---|" } else { "---:|" });
    }
    s.push('\n');
    for row in rows {
        s.push_str(&format!("| {} |\n", row.join(" | ")));
    }
    s
}

/// The sweep as a markdown table.
#[must_use]
pub fn accuracy_markdown(rows: &[AccuracyRow], opts: &AccuracyOptions) -> String {
    let mut s = format!(
        "### Collision avoidance: phase step × iteration cap (template `{}`, {} inputs, one attempt each)\n\n\
         Defaults: h = 0.1 s, cap 60 rounds, and an attempt also ends after 8 rounds without fewer violations \
         (so caps above about 40 rarely change anything); `generate` then tries up to 4 pairings. \
         *valid*: patches that pass `verify()` after this one attempt. *deepest overlap*: the worst residual \
         overlap among the others, checked between samples too.\n\n",
        opts.template, opts.patches
    );
    let header = [
        "step h (s)",
        "cap",
        "ms/patch p50",
        "ms/patch p99",
        "valid",
        "clearance violations",
        "deepest overlap (cm)",
        "other violations",
        "max speed (m/s)",
        "max accel (m/s²)",
    ];
    let body = rows.iter().map(|r| {
        vec![
            r.step.to_string(),
            r.cap.to_string(),
            format!("{:.2}", r.ms_median),
            format!("{:.2}", r.ms_p99),
            format!("{}/{}", r.valid, r.patches),
            r.clearance_violations.to_string(),
            format!("{:.1}", r.deepest_overlap * 100.0),
            r.other_violations.to_string(),
            format!("{:.2}", r.max_speed),
            format!("{:.2}", r.max_acceleration),
        ]
    });
    s.push_str(&markdown_table(&header, 0, body));
    s
}

/// Crowd statistics of baked patches, against real pedestrians (ETH/UCY: median speeds
/// 1.05–1.47 m/s; fewer than 1 % of nearest-neighbour distances under 0.36 m).
#[derive(Clone, Debug, Serialize)]
pub struct CrowdStats {
    pub template: String,
    pub patches: usize,
    pub walkers: usize,
    /// Mean speed of each walker (path length / duration), m/s.
    pub speed_p10: f64,
    pub speed_median: f64,
    pub speed_p90: f64,
    /// Distance from each walker present to its nearest other walker, sampled every 0.25 s.
    pub nn_p01: f64,
    pub nn_median: f64,
    pub nn_below_036: f64,
    pub mean_present: f64,
}

/// Measures [`CrowdStats`] over up to `patches` patches generated with the default settings.
pub fn crowd_statistics(
    data: &DataSet,
    template: &str,
    patches: usize,
    seed: u64,
    period: f64,
) -> Result<CrowdStats, String> {
    let t = data.template(template)?;
    let config = GenerationConfig::default();
    let mut speeds = Vec::new();
    let mut nn = Vec::new();
    let mut present = 0.0;
    let mut made = 0usize;
    let mut walkers = Vec::new();
    for i in 0..(patches as u64 * 4) {
        if made == patches {
            break;
        }
        let Ok(input) = random_input(t, data, seed, seed.wrapping_add(i), period, &config) else { continue };
        let Ok(patch) = crate::patch::generate(&input, t, data, &config) else { continue };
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
    Ok(CrowdStats {
        template: template.to_owned(),
        patches: made,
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
        "### Crowd statistics at default settings (real pedestrians, ETH/UCY: median speed 1.05–1.47 m/s, < 1 % of nearest-neighbour distances under 0.36 m)\n\n",
    );
    let header = [
        "template",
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
