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

/// The sweep as a markdown table.
#[must_use]
pub fn accuracy_markdown(rows: &[AccuracyRow], opts: &AccuracyOptions) -> String {
    let mut s = format!(
        "### Collision avoidance: phase step × iteration cap (template `{}`, {} inputs, one attempt each)\n\n",
        opts.template, opts.patches
    );
    s.push_str("| step h (s) | cap | ms/patch p50 | ms/patch p99 | valid | clearance violations | deepest overlap (cm) | other violations | max speed (m/s) | max accel (m/s²) |\n");
    s.push_str("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for r in rows {
        s.push_str(&format!(
            "| {} | {} | {:.2} | {:.2} | {}/{} | {} | {:.1} | {} | {:.2} | {:.2} |\n",
            r.step,
            r.cap,
            r.ms_median,
            r.ms_p99,
            r.valid,
            r.patches,
            r.clearance_violations,
            r.deepest_overlap * 100.0,
            r.other_violations,
            r.max_speed,
            r.max_acceleration
        ));
    }
    s
}
