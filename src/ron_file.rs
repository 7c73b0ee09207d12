//! Reading a RON data file: the one loader behind every data file's `load` (patterns,
//! templates, world recipes, scenes, effects, scripts, viewer settings), and its one error,
//! which names the file — and, for a syntax error, the line and column — and what to do.

use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;

/// A RON file that could not be read or parsed.
#[derive(Debug, thiserror::Error)]
pub enum RonFileError {
    /// The file could not be read (missing, unreadable, not UTF-8); check the path.
    #[error("{}: cannot read: {source}", .path.display())]
    Io {
        /// The file that was to be read.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// `hint` says what to do (e.g. which shipped files show a working example).
    #[error("{}:{line}:{column}: {message} ({hint})", .path.display())]
    Syntax {
        /// The file that failed to parse.
        path: PathBuf,
        /// Line of the first error, counted from 1.
        line: usize,
        /// Column of the first error, counted from 1.
        column: usize,
        /// What RON's parser objected to (a syntax error or a field serde refused).
        message: String,
        /// What to do, e.g. which shipped files show a working example.
        hint: &'static str,
    },
}

/// Reads the file at `path` as text.
///
/// # Errors
/// [`RonFileError::Io`] with what the system said.
pub fn read_text(path: &Path) -> Result<String, RonFileError> {
    std::fs::read_to_string(path).map_err(|source| RonFileError::Io { path: path.to_owned(), source })
}

/// Parses `text`, the contents of `path`, as a `T`.
///
/// # Errors
/// [`RonFileError::Syntax`] at the first error's line and column, with `hint`.
pub fn parse<T: DeserializeOwned>(path: &Path, text: &str, hint: &'static str) -> Result<T, RonFileError> {
    ron::from_str(text).map_err(|e| RonFileError::Syntax {
        path: path.to_owned(),
        line: e.span.start.line,
        column: e.span.start.col,
        message: e.code.to_string(),
        hint,
    })
}

/// Reads and parses the RON file at `path` ([`read_text`], then [`parse`]).
///
/// # Errors
/// As [`read_text`] and [`parse`].
pub fn load<T: DeserializeOwned>(path: &Path, hint: &'static str) -> Result<T, RonFileError> {
    parse(path, &read_text(path)?, hint)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_syntax_error_names_the_file_line_column_and_what_to_do() {
        let err = parse::<(u32, u32)>(Path::new("x.ron"), "(1,\n  oops)", "see y.ron").unwrap_err();
        let text = err.to_string();
        assert!(text.starts_with("x.ron:2:3: "), "{text}");
        assert!(text.ends_with("(see y.ron)"), "{text}");
        assert!(matches!(load::<u32>(Path::new("/nonexistent/z.ron"), ""), Err(RonFileError::Io { .. })));
    }
}
