//! PNG line charts of measured sweeps (plotters, bitmap backend, an embedded font), one
//! generic drawing routine for every report.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

use super::accuracy::AccuracyRow;

/// Why a chart could not be drawn: the PNG could not be written, or plotters failed.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {why}")]
pub struct PlotError {
    /// The PNG path asked for, as text.
    pub path: String,
    /// Plotters' (or the image writer's) reason.
    pub why: String,
}

/// One line of a chart.
pub struct Series {
    /// Its name in the chart's legend.
    pub label: String,
    /// The points `(x, y)`, joined in this order (sort them by x); each is also marked by a dot.
    pub points: Vec<(f64, f64)>,
}

/// One chart: side by side with the others in the same PNG.
pub struct Panel {
    /// Caption above the chart.
    pub title: String,
    /// Caption of the x axis (the y axis has none: say its quantity and unit in `title`).
    pub x_label: String,
    /// Whether the x axis is logarithmic; the y axis is always linear from 0.
    pub log_x: bool,
    /// The lines, coloured in turn from plotters' 99-colour palette.
    pub series: Vec<Series>,
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // egui's default font, so plots need no system fonts.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    });
}

fn bounds(panel: &Panel) -> (f64, f64, f64) {
    let xs = panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    let y1 = panel.series.iter().flat_map(|s| s.points.iter().map(|p| p.1)).fold(0.0f64, f64::max);
    let (x0, x1) = if x0.is_finite() && x1 > x0 { (x0, x1) } else { (0.1, 1.0) };
    (x0, x1, if y1 > 0.0 { y1 * 1.2 } else { 1.0 })
}

/// Draws `panels` side by side, 600 × 480 pixels each, into `path`.
pub fn plot_panels(panels: &[Panel], path: &Path) -> Result<(), PlotError> {
    register_font();
    let err = |e: &dyn std::fmt::Display| PlotError { path: path.display().to_string(), why: e.to_string() };
    let width = 600 * panels.len().max(1) as u32;
    let root = BitMapBackend::new(path, (width, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let areas = root.split_evenly((1, panels.len().max(1)));
    for (area, panel) in areas.iter().zip(panels) {
        let (x0, x1, y1) = bounds(panel);
        let mut builder = ChartBuilder::on(area);
        builder.caption(&panel.title, ("sans-serif", 18)).margin(12).x_label_area_size(36).y_label_area_size(52);
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart.map_err(|e| err(&e))?;
                chart
                    .configure_mesh()
                    .x_desc(panel.x_label.as_str())
                    .x_label_formatter(&|x| format!("{}", (x * 1000.0).round() / 1000.0))
                    .draw()
                    .map_err(|e| err(&e))?;
                for (i, s) in panel.series.iter().enumerate() {
                    let colour = Palette99::pick(i).to_rgba();
                    chart
                        .draw_series(LineSeries::new(s.points.clone(), colour.stroke_width(2)))
                        .map_err(|e| err(&e))?
                        .label(s.label.as_str())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
                    chart
                        .draw_series(s.points.iter().map(|p| Circle::new(*p, 3, colour.filled())))
                        .map_err(|e| err(&e))?;
                }
                chart
                    .configure_series_labels()
                    .background_style(WHITE.mix(0.8))
                    .border_style(BLACK)
                    .draw()
                    .map_err(|e| err(&e))?;
            }};
        }
        // Log and linear axes are different chart types in plotters.
        if panel.log_x {
            draw!(builder.build_cartesian_2d((x0 * 0.8..x1 * 1.25).log_scale(), 0.0..y1));
        } else {
            draw!(builder.build_cartesian_2d(x0..x1, 0.0..y1));
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}

/// The accuracy sweep in three charts, one line per iteration cap (and one for the first
/// solver pass alone): the Pareto curve of error
/// against the reference over time per patch, patches valid after one attempt and the
/// largest acceleration against the phase grid's resolution (samples per second, 1/h).
/// Rows with a value not measured are left out of that chart.
pub fn plot_accuracy(rows: &[AccuracyRow], path: &Path) -> Result<(), PlotError> {
    // One line per (cap, passes): every cap with all the passes, the first pass alone.
    let mut lines: Vec<(u32, std::cmp::Reverse<u32>)> =
        rows.iter().map(|r| (r.cap, std::cmp::Reverse(r.passes))).collect();
    lines.sort_unstable();
    lines.dedup();
    let series = |point: &dyn Fn(&AccuracyRow) -> Option<(f64, f64)>| -> Vec<Series> {
        lines
            .iter()
            .map(|&(cap, std::cmp::Reverse(passes))| {
                let mut points: Vec<(f64, f64)> =
                    rows.iter().filter(|r| r.cap == cap && r.passes == passes).filter_map(point).collect();
                points.sort_by(|a, b| a.0.total_cmp(&b.0));
                let label = if passes == 1 {
                    format!("cap {cap} iterations, first pass alone")
                } else {
                    format!("cap {cap} iterations")
                };
                Series { label, points }
            })
            .collect()
    };
    let per_h = "phase samples per second (1/h)";
    let panels = [
        Panel {
            title: "error vs reference (mean, cm) against ms/patch p50".into(),
            x_label: "generation time per patch, median (ms)".into(),
            log_x: true,
            series: series(&|r| Some((r.ms_p50?, r.error_vs_reference_m? * 100.0))),
        },
        Panel {
            title: "patches valid after one attempt (%)".into(),
            x_label: per_h.into(),
            log_x: false,
            series: series(&|r| (r.inputs > 0).then(|| (1.0 / r.h, 100.0 * r.valid as f64 / r.inputs as f64))),
        },
        Panel {
            title: format!("max acceleration, all patches (m/s², over {} s)", super::accuracy::ACCEL_WINDOW),
            x_label: per_h.into(),
            log_x: false,
            series: series(&|r| Some((1.0 / r.h, r.max_accel?))),
        },
    ];
    plot_panels(&panels, path)
}
