//! Which central value of timed frames the reports give: the median of enough frames, else the
//! mean.

use serde::{Deserialize, Serialize};

use crate::stats::quantile;

/// Fewest timed frames whose median the reports give; with fewer, their mean.
pub const MEDIAN_MIN_FRAMES: usize = 5;

/// Which central value of timed frames a report gives: the median of at least
/// [`MEDIAN_MIN_FRAMES`], else the mean (the "median" of two frames would be the slower one).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Statistic {
    /// The median, for at least [`MEDIAN_MIN_FRAMES`] frames.
    Median,
    /// The mean, for fewer frames.
    Mean,
}

impl Statistic {
    /// The statistic for `n` timed frames.
    #[must_use]
    pub fn for_frames(n: usize) -> Self {
        if n >= MEDIAN_MIN_FRAMES { Self::Median } else { Self::Mean }
    }

    /// The central value of `values` (the statistic for their number); `None` for none:
    /// what was not measured is never 0.
    #[must_use]
    pub fn central(values: &[f64]) -> Option<f64> {
        if values.is_empty() {
            return None;
        }
        Some(match Self::for_frames(values.len()) {
            Self::Median => {
                let mut v = values.to_vec();
                quantile(&mut v, 0.5)
            }
            Self::Mean => values.iter().sum::<f64>() / values.len() as f64,
        })
    }

    /// "median of 20 timed frames", or "mean of 2 timed frames (a median needs at least 5)".
    #[must_use]
    pub fn describe(n: usize) -> String {
        match Self::for_frames(n) {
            Self::Median => format!("median of {n} timed frames"),
            Self::Mean => format!(
                "**mean** of {n} timed frame{} (fewer than {MEDIAN_MIN_FRAMES}: no median is given; ask for more with --frames)",
                if n == 1 { "" } else { "s" }
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn few_frames_give_their_mean_and_none_give_nothing() {
        assert_eq!(Statistic::central(&[]), None);
        // Two frames: the mean, not the slower one.
        assert_eq!(Statistic::central(&[1.0, 3.0]), Some(2.0));
        assert_eq!(Statistic::for_frames(2), Statistic::Mean);
        assert!(Statistic::describe(2).contains("**mean** of 2 timed frames"));
        // Five or more: the median.
        assert_eq!(Statistic::central(&[9.0, 1.0, 2.0, 3.0, 100.0]), Some(3.0));
        assert!(Statistic::describe(20).starts_with("median of 20"));
    }
}
