//! Measured trade-offs: what accuracy costs in time. Every number comes from running the
//! code at the moment the report is made; nothing is pasted.

mod accuracy;
mod plot;

pub use accuracy::{
    AccuracyOptions, AccuracyRow, CrowdStats, accuracy_markdown, crowd_markdown, crowd_statistics, run_accuracy,
};
pub use plot::{Panel, PlotError, Series, plot_accuracy, plot_panels};

/// Value at quantile `q` (0..1) of `values` (sorted inside); 0 for no values.
#[must_use]
pub fn quantile(values: &mut [f64], q: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let i = ((values.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    values[i]
}

#[cfg(test)]
mod tests {
    #[test]
    fn quantile_picks_ranks_and_handles_empty() {
        let mut v = vec![5.0, 1.0, 3.0, 2.0, 4.0];
        assert_eq!(super::quantile(&mut v, 0.5), 3.0);
        assert_eq!(super::quantile(&mut v, 1.0), 5.0);
        assert_eq!(super::quantile(&mut [], 0.5), 0.0);
    }
}
