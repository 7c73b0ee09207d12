//! How values read from files and numbers appear in messages: one line, short.

/// A number as a person reads it in a message: plain below a million (`12.5`), in scientific
/// notation beyond (`1e300`, not 301 digits) and for tiny values (`1e-320`); NaN and ±∞ as such.
#[must_use]
pub fn readable(x: f64) -> String {
    if x.is_finite() && x != 0.0 && !(1e-4..1e6).contains(&x.abs()) { format!("{x:e}") } else { format!("{x}") }
}

/// `text` with its control characters escaped (`a\nb` stays on one line as `a\nb`), everything
/// else as it is: what a file put into a name never breaks a one-line message.
#[must_use]
pub fn one_line(text: &str) -> String {
    let mut line = String::with_capacity(text.len());
    for c in text.chars() {
        if c.is_control() {
            line.extend(c.escape_default());
        } else {
            line.push(c);
        }
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn readable_numbers_stay_short() {
        assert_eq!(readable(12.5), "12.5");
        assert_eq!(readable(-3.0), "-3");
        assert_eq!(readable(0.0), "0");
        assert_eq!(readable(1e300), "1e300");
        assert_eq!(readable(-1.5e9), "-1.5e9");
        assert_eq!(readable(1e-320), "1e-320");
        assert_eq!(readable(f64::NAN), "NaN");
        assert_eq!(readable(f64::INFINITY), "inf");
        assert!(readable(f64::MAX).len() < 30);
    }

    #[test]
    fn control_characters_are_escaped_and_nothing_else() {
        assert_eq!(one_line("a\nb\t\"c\" é"), "a\\nb\\t\"c\" é");
        assert_eq!(one_line("{\"x\":1}"), "{\"x\":1}");
        assert!(!one_line("\r\n\u{7}").contains(['\r', '\n']));
    }
}
