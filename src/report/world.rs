//! What a world's choices cost (`crowdpatch report world`): pattern variants per edge
//! (variety) against library reuse and generation time, and view distance against the cost
//! of a streaming step. Measured when the report runs, one release build, this machine.

use std::sync::Arc;
use std::time::Instant;

use super::plot::{Panel, Series};
use super::table::markdown_table;
use crate::patch::GenerationConfig;
use crate::stats::quantile;
use crate::template::DataSet;
use crate::world::{PatchLibrary, StreetConfig, StreetLayout, StreetRecipe, StreetWorld, WorldError};

/// What to sweep.
#[derive(Clone, Debug)]
pub struct WorldReportOptions {
    /// Seed of the street layout, the same for every row (default 1).
    pub seed: u64,
    /// Metres of street flown (at 30 m/s) for each variant count.
    pub distance: f64,
    /// Pattern variants per spec swept, one row each (default 1 to 4).
    pub variants: Vec<u32>,
    /// View distances ahead of the camera, metres.
    pub views: Vec<f64>,
    /// Streaming steps timed per view distance (at 60 steps/s, walking).
    pub steps: u32,
}

impl Default for WorldReportOptions {
    fn default() -> Self {
        Self {
            seed: 1,
            distance: 3000.0,
            variants: vec![1, 2, 3, 4],
            views: vec![80.0, 160.0, 320.0, 640.0],
            steps: 600,
        }
    }
}

/// One variant count: variety against reuse and time.
#[derive(Clone, Debug, serde::Serialize)]
pub struct VariantRow {
    /// Pattern variants per spec the street drew from.
    pub variants: u32,
    /// Patches requested (cells that entered the prefetch band).
    pub requests: u64,
    /// Distinct patches generated (library misses): the variety the camera saw.
    pub generated: u64,
    /// Share of requests the library already held, 0..1 (0 when nothing was requested).
    pub hit_rate: f64,
    /// CPU seconds spent generating, and its share per metre flown (ms/m).
    pub generation_s: f64,
    /// Generation CPU time per metre of street flown, ms/m.
    pub generation_ms_per_m: f64,
}

/// One view distance: what a step costs with the library warm.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ViewRow {
    /// View distance ahead of the camera, metres.
    pub view: f64,
    /// Patches loaded after the last timed step.
    pub patches: usize,
    /// Walkers present after the last timed step.
    pub walkers: usize,
    /// Median time of one streaming step (band, loads, evictions, population), µs.
    pub step_us_median: f64,
    /// 99th percentile of the streaming step time, µs.
    pub step_us_p99: f64,
}

fn layout(data: &DataSet, seed: u64, variants: u32) -> Result<Arc<StreetLayout>, WorldError> {
    let mut recipe = StreetRecipe::endless_street(data).map_err(|e| WorldError::Recipe(e.to_string()))?;
    recipe.variants = variants;
    Ok(Arc::new(StreetLayout::new(recipe, Arc::new(data.clone()), seed, GenerationConfig::default())?))
}

/// Flies `opts.distance` metres at 30 m/s (the world settling every cell) for each variant
/// count, then times streaming steps for each view distance.
pub fn run_world_report(
    data: &DataSet,
    opts: &WorldReportOptions,
) -> Result<(Vec<VariantRow>, Vec<ViewRow>), WorldError> {
    let mut variants = Vec::new();
    let mut warm = None;
    for &v in &opts.variants {
        let l = layout(data, opts.seed, v)?;
        let library = Arc::new(PatchLibrary::new());
        let config = StreetConfig { threads: 1, ..StreetConfig::default() };
        let mut w = StreetWorld::new(Arc::clone(&l), Arc::clone(&library), config, 0.0)?;
        let dt = 1.0 / 60.0;
        let steps = (opts.distance / (30.0 * dt)).ceil() as u64;
        for k in 0..=steps {
            let t = k as f64 * dt;
            w.update(30.0 * t, 30.0, t)?;
        }
        w.settle()?;
        let s = w.stats();
        let total = s.hits + s.misses;
        let generation_s = s.generation_ms.iter().sum::<f64>() / 1e3;
        variants.push(VariantRow {
            variants: v,
            requests: total,
            generated: s.generated,
            hit_rate: if total > 0 { s.hits as f64 / total as f64 } else { 0.0 },
            generation_s,
            generation_ms_per_m: generation_s * 1e3 / opts.distance.max(1.0),
        });
        if v == 2 || warm.is_none() {
            warm = Some((l, library));
        }
    }
    let mut views = Vec::new();
    if let Some((l, library)) = warm {
        for &view in &opts.views {
            let config = StreetConfig { view_ahead: view, threads: 1, ..StreetConfig::default() };
            let mut w = StreetWorld::new(Arc::clone(&l), Arc::clone(&library), config, 0.0)?;
            let dt = 1.0 / 60.0;
            w.update(0.0, 1.5, 0.0)?;
            w.settle()?;
            let mut us = Vec::with_capacity(opts.steps as usize);
            for k in 1..=opts.steps {
                let t = f64::from(k) * dt;
                let t0 = Instant::now();
                w.update(1.5 * t, 1.5, t)?;
                us.push(t0.elapsed().as_secs_f64() * 1e6);
            }
            views.push(ViewRow {
                view,
                patches: w.population().patches(),
                walkers: w.population().walkers().len(),
                step_us_median: quantile(&mut us, 0.5),
                step_us_p99: quantile(&mut us, 0.99),
            });
        }
    }
    Ok((variants, views))
}

/// The report's tables.
#[must_use]
pub fn world_markdown(variants: &[VariantRow], views: &[ViewRow], opts: &WorldReportOptions) -> String {
    let a = markdown_table(
        &[
            "variants per edge",
            "patches requested",
            "distinct patches generated",
            "hit rate",
            "generation CPU s",
            "generation ms / m",
        ],
        1,
        variants.iter().map(|r| {
            vec![
                r.variants.to_string(),
                r.requests.to_string(),
                r.generated.to_string(),
                format!("{:.1} %", 100.0 * r.hit_rate),
                format!("{:.2}", r.generation_s),
                format!("{:.2}", r.generation_ms_per_m),
            ]
        }),
    );
    let b = markdown_table(
        &["view ahead (m)", "patches in view", "walkers", "step µs (median)", "step µs (p99)"],
        1,
        views.iter().map(|r| {
            vec![
                format!("{:.0}", r.view),
                r.patches.to_string(),
                r.walkers.to_string(),
                format!("{:.0}", r.step_us_median),
                format!("{:.0}", r.step_us_p99),
            ]
        }),
    );
    format!(
        "## Variety against reuse\n\n{:.0} m of the endless street flown at 30 m/s, library empty at the start, one worker thread. \
More variants per edge is more variety (distinct patches) and fewer library hits, paid in generation time.\n\n{a}\n\
## View distance against step cost\n\nWalking at 1.5 m/s, library warm, {} steps timed (the band, loads, evictions and the population; no generation).\n\n{b}",
        opts.distance, opts.steps
    )
}

/// The report's plots: generation cost and hit rate against variants; step cost against view.
#[must_use]
pub fn world_panels(variants: &[VariantRow], views: &[ViewRow]) -> Vec<Panel> {
    vec![
        Panel {
            title: "variety costs generation".into(),
            x_label: "pattern variants per edge".into(),
            log_x: false,
            series: vec![
                Series {
                    label: "generation ms per metre flown".into(),
                    points: variants.iter().map(|r| (f64::from(r.variants), r.generation_ms_per_m)).collect(),
                },
                Series {
                    label: "library hit rate × 10".into(),
                    points: variants.iter().map(|r| (f64::from(r.variants), 10.0 * r.hit_rate)).collect(),
                },
            ],
        },
        Panel {
            title: "view distance costs step time".into(),
            x_label: "view ahead (m)".into(),
            log_x: true,
            series: vec![
                Series {
                    label: "step µs, median".into(),
                    points: views.iter().map(|r| (r.view, r.step_us_median)).collect(),
                },
                Series {
                    label: "step µs, p99".into(),
                    points: views.iter().map(|r| (r.view, r.step_us_p99)).collect(),
                },
            ],
        },
    ]
}
