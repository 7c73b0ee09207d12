//! The one markdown table writer of every report.

/// A markdown table: `left` first columns aligned left, the rest (numbers) right.
#[must_use]
pub fn markdown_table(header: &[&str], left: usize, rows: impl Iterator<Item = Vec<String>>) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_columns_align_left_and_numbers_right() {
        let t = markdown_table(&["name", "ms"], 1, [vec!["a".into(), "1.5".into()]].into_iter());
        assert_eq!(t, "| name | ms |\n|---|---:|\n| a | 1.5 |\n");
    }
}
