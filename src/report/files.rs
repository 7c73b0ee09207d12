//! Where the reports go: each measurement's page (`OUT/<kind>.md`, beside its plot and JSON)
//! and the index that joins them (`OUT/index.md`).

use std::path::{Path, PathBuf};

use crate::output::{OutputError, write_atomic};

/// One report page: `# title`, how it was measured, the tables, and the plot if there is one.
#[derive(Clone, Copy, Debug)]
pub struct ReportPage<'a> {
    /// The report's kind, as in `crowdpatch report <kind>`; the page is `<kind>.md`, its plot
    /// `<kind>.png`.
    pub kind: &'a str,
    /// The page's `# ` heading (the index replaces it by its own section title).
    pub title: &'a str,
    /// Said after "release build" (e.g. ", one thread"), or empty.
    pub conditions: &'a str,
    /// Markdown after the "Measured by" line: the explanation and the tables.
    pub body: &'a str,
    /// Whether the page shows `<kind>.png`.
    pub plot: bool,
}

/// Creates `out` if needed and writes `page` into it (atomically); returns the page's path.
///
/// # Errors
/// The folder could not be made or the page not written.
pub fn write_page(out: &Path, page: &ReportPage<'_>) -> Result<PathBuf, OutputError> {
    ensure_dir(out)?;
    let ReportPage { kind, title, conditions, body, plot } = *page;
    let mut text = format!(
        "# {title}\n\nMeasured by `crowdpatch report {kind}` on this machine, release build{conditions}.\n\n{body}\n"
    );
    if plot {
        text += &format!("![{kind}]({kind}.png)\n");
    }
    let path = out.join(format!("{kind}.md"));
    write_atomic(&path, text.as_bytes())?;
    Ok(path)
}

/// Creates the folder `dir` (and its parents) if it is missing.
///
/// # Errors
/// What the file system said, with the path.
pub fn ensure_dir(dir: &Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::Io { path: dir.to_owned(), source })
}

/// Joins the reports in `out` (whichever exist) into `out/index.md`; returns its path.
///
/// # Errors
/// The index could not be written.
pub fn write_report_index(out: &Path) -> Result<PathBuf, OutputError> {
    let sections: &[(&str, &str, Option<&str>)] = &[
        (
            "accuracy.md",
            "Crowd patches: collision avoidance step and iterations (the trajectories' sampling), against generation time",
            Some("accuracy.png"),
        ),
        ("world.md", "Worlds: pattern variety and view distance, against streaming cost", Some("world.png")),
        ("city-scale.md", "The city at scale: streamed and built", None),
        ("assets.md", "Virtual humans: Table 7.1 on our data", None),
        (
            "render.md",
            "Rendering: LOD distances, representations, shadow quality and skinning, against frame time",
            Some("render.png"),
        ),
        ("street.md", "The endless street: frame rate and frame pacing", None),
        ("runtime.md", "Runtime: the crowd-patch street against live ORCA", None),
        ("realism.md", "Realism: the walkers against real pedestrians", Some("realism.png")),
    ];
    let mut index = String::from(
        "# crowdpatch — every accuracy-against-time measurement\n\n\
         Written by `crowdpatch report` on this machine (release build); each section below is also a file of its \
         own, written by `crowdpatch report <kind>`. Timings are what this run measured; compare ratios within one \
         table, not across machines or runs (the software GPU shares the CPU's two cores). How to read each table \
         is said in the README (\"Reading the reports\").\n\n",
    );
    for (file, title, _) in sections {
        if out.join(file).exists() {
            index.push_str(&format!("* [{title}](#{})  ([{file}]({file}))\n", anchor(title)));
        }
    }
    for (file, title, png) in sections {
        let Ok(text) = std::fs::read_to_string(out.join(file)) else { continue };
        // Each file's own title gives way to the section's; its headings move one level down.
        let body: String = text
            .lines()
            .skip_while(|l| !l.starts_with("# "))
            .skip(1)
            .map(|l| if l.starts_with('#') { format!("#{l}\n") } else { format!("{l}\n") })
            .collect();
        index.push_str(&format!("\n## {title}\n{body}"));
        if let Some(png) = png
            && !body.contains(png)
        {
            index.push_str(&format!("\n![{file}]({png})\n"));
        }
    }
    let path = out.join("index.md");
    write_atomic(&path, index.as_bytes())?;
    Ok(path)
}

/// A GitHub-style heading anchor.
pub fn anchor(title: &str) -> String {
    title
        .to_lowercase()
        .chars()
        .filter_map(|c| {
            if c.is_alphanumeric() || c == '-' {
                Some(c)
            } else if c == ' ' {
                Some('-')
            } else {
                None
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anchors_are_github_style() {
        assert_eq!(anchor("Runtime: the street against live ORCA"), "runtime-the-street-against-live-orca");
    }

    #[test]
    fn the_index_joins_the_pages_that_exist_with_their_headings_one_level_down() {
        let dir = tempfile::tempdir().unwrap();
        let page = ReportPage { kind: "world", title: "Worlds", conditions: "", body: "## t\n| a |", plot: true };
        write_page(dir.path(), &page).unwrap();
        let index = std::fs::read_to_string(write_report_index(dir.path()).unwrap()).unwrap();
        assert!(index.contains("([world.md](world.md))"), "{index}");
        assert!(index.contains("### t\n| a |"), "{index}");
        assert!(index.contains("![world](world.png)"), "{index}");
        assert!(!index.contains("accuracy.md"), "a missing page is not listed: {index}");
    }
}
