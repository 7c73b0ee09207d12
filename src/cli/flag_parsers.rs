//! The value parsers of every numeric flag: each range declared once, in
//! [`crate::limits::flags`].

use crate::limits::FlagRange;

/// The value parser of every `f64` flag: a finite number in its declared range (NaN and
/// ±∞ refused), with an error naming what the flag is, its range and its unit.
pub fn f64_in(
    range: &'static FlagRange,
) -> impl Fn(&str) -> std::result::Result<f64, String> + Clone + Send + Sync + 'static {
    move |text: &str| {
        let FlagRange { what, lo, hi, unit } = *range;
        let range_text = format!("{what} must be a number in [{lo}, {hi}] {unit}");
        match text.trim().parse::<f64>() {
            Ok(x) if range.contains(x) => Ok(x),
            Ok(_) => Err(format!("{text} is out of range: {range_text}")),
            Err(_) => Err(format!("`{text}` is not a number: {range_text}")),
        }
    }
}

/// The value parser of every whole-number flag: its declared range (a negative number gets
/// the range in its error too, not "invalid digit").
pub fn whole<T>(range: &FlagRange) -> clap::builder::RangedI64ValueParser<T>
where
    T: TryFrom<i64> + Clone + Send + Sync + 'static,
    <T as TryFrom<i64>>::Error: Send + Sync + 'static + std::error::Error + ToString,
{
    clap::builder::RangedI64ValueParser::<T>::new().range(range.lo as i64..=range.hi as i64)
}
