//! The one markdown table writer of every report.

/// A markdown table: `left` first columns aligned left, the rest (numbers) right.
#[must_use]
pub fn markdown_table(header: &[&str], left: usize, rows: impl Iterator<Item = Vec<String>>) -> String {
    let right: Vec<bool> = (0..header.len()).map(|i| i >= left).collect();
    markdown_table_aligned(header, &right, rows)
}

/// A markdown table whose column `i` is aligned right where `right[i]` (missing: left).
#[must_use]
pub fn markdown_table_aligned(header: &[&str], right: &[bool], rows: impl Iterator<Item = Vec<String>>) -> String {
    let mut s = format!("| {} |\n|", header.join(" | "));
    for i in 0..header.len() {
        s.push_str(if right.get(i).copied().unwrap_or(false) { "---:|" } else { "---|" });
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
        let t = markdown_table_aligned(
            &["n", "ms", "where"],
            &[false, true],
            [vec!["a".into(), "1".into(), "b".into()]].into_iter(),
        );
        assert_eq!(t, "| n | ms | where |\n|---|---:|---|\n| a | 1 | b |\n");
    }
}
