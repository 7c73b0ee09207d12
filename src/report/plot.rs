//! PNG plots of measured sweeps (plotters, bitmap backend, an embedded font).

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

use super::AccuracyRow;

#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {why}")]
pub struct PlotError {
    pub path: String,
    pub why: String,
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // egui's default font, so plots need no system fonts.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, epaint_default_fonts::UBUNTU_LIGHT);
    });
}

/// Two panels: time per patch and deepest overlap against the phase step, one line per cap.
pub fn plot_accuracy(rows: &[AccuracyRow], path: &Path) -> Result<(), PlotError> {
    register_font();
    let err = |e: &dyn std::fmt::Display| PlotError { path: path.display().to_string(), why: e.to_string() };
    let root = BitMapBackend::new(path, (1200, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (left, right) = root.split_horizontally(600);
    let mut caps: Vec<u32> = rows.iter().map(|r| r.cap).collect();
    caps.sort_unstable();
    caps.dedup();
    let steps: Vec<f64> = rows.iter().map(|r| r.step).collect();
    let (smin, smax) = steps.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &s| (a.min(s), b.max(s)));
    let tmax = rows.iter().map(|r| r.ms_median).fold(0.01f64, f64::max) * 1.5;
    let omax = rows.iter().map(|r| r.deepest_overlap * 100.0).fold(0.5f64, f64::max) * 1.2;
    let panels: [(&DrawingArea<BitMapBackend, plotters::coord::Shift>, &str, f64, fn(&AccuracyRow) -> f64); 2] = [
        (&left, "generation time per patch, median (ms)", tmax, |r| r.ms_median.max(1e-3)),
        (&right, "deepest overlap after the cap (cm)", omax, |r| r.deepest_overlap * 100.0),
    ];
    for (area, title, ymax, value) in panels {
        let mut chart = ChartBuilder::on(area)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(52)
            .build_cartesian_2d((smin * 0.8..smax * 1.25).log_scale(), 0.0..ymax)
            .map_err(|e| err(&e))?;
        chart.configure_mesh().x_desc("phase-grid step h (s)").draw().map_err(|e| err(&e))?;
        for (i, cap) in caps.iter().enumerate() {
            let colour = Palette99::pick(i).to_rgba();
            let mut pts: Vec<(f64, f64)> = rows.iter().filter(|r| r.cap == *cap).map(|r| (r.step, value(r))).collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            chart
                .draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(format!("cap {cap} iterations"))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2)));
            chart.draw_series(pts.iter().map(|p| Circle::new(*p, 3, colour.filled()))).map_err(|e| err(&e))?;
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(|e| err(&e))?;
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
