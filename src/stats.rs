//! Nearest-rank quantiles, the one definition every timing table uses, and the one way a
//! table prints a value that was not measured.

/// What a report prints for a value it did not measure (`null` in JSON), never 0.
pub const NOT_MEASURED: &str = "—";

/// `x` with `digits` decimals, or [`NOT_MEASURED`] for `None` or a non-finite value.
#[must_use]
pub fn measured(x: Option<f64>, digits: usize) -> String {
    match x {
        Some(x) if x.is_finite() => format!("{x:.digits$}"),
        _ => NOT_MEASURED.to_owned(),
    }
}

/// Value at quantile `q` (0..1) of already sorted values: index `round((n − 1) · q)`; 0 for
/// none (never NaN).
#[must_use]
pub fn quantile_sorted(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let i = ((sorted.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// Value at quantile `q` (0..1) of `values` (sorted inside); 0 for no values.
#[must_use]
pub fn quantile(values: &mut [f64], q: f64) -> f64 {
    values.sort_by(f64::total_cmp);
    quantile_sorted(values, q)
}

#[cfg(test)]
mod tests {
    #[test]
    fn quantile_picks_ranks_and_handles_empty() {
        let mut v = vec![5.0, 1.0, 3.0, 2.0, 4.0];
        assert_eq!(super::quantile(&mut v, 0.5), 3.0);
        assert_eq!(super::quantile(&mut v, 1.0), 5.0);
        assert_eq!(super::quantile(&mut [], 0.5), 0.0);
        let sorted: Vec<f64> = (1..=100).map(f64::from).collect();
        assert_eq!(super::quantile_sorted(&sorted, 0.99), 99.0);
        assert_eq!(super::measured(Some(1.234), 2), "1.23");
        assert_eq!(super::measured(None, 2), super::NOT_MEASURED);
        assert_eq!(super::measured(Some(f64::NAN), 1), super::NOT_MEASURED);
    }
}
