//! `crowdpatch verify` as a library call: every stored patch of a library read (its checksum
//! checked) and checked fit to use ([`LibraryStore::check`]), the problems reported one line
//! each, the closest two walkers of the whole library measured.

use std::path::Path;

use super::store::{LibraryError, LibraryStore};

/// What [`audit_library`] found.
#[derive(Clone, Debug, PartialEq)]
pub struct Audit {
    /// Patches read.
    pub patches: u64,
    /// Patches damaged or not fit to use.
    pub unfit: u64,
    /// The smallest distance between two walkers over every fit-checked patch, metres
    /// (+∞ when no patch had two walkers at once).
    pub closest_walkers: f64,
    /// Whether the file's patches carry checksums (see [`LibraryStore::has_checksums`]).
    pub has_checksums: bool,
    /// The file's schema version, 1 to [`SCHEMA_VERSION`](super::SCHEMA_VERSION) (schema 1 is read unchecked).
    pub schema_version: i32,
}

impl Audit {
    /// Whether every patch was fit to use.
    #[must_use]
    pub fn is_clean(&self) -> bool {
        self.unfit == 0
    }
}

/// Reads and checks every patch of the library at `path`. `problem` gets one line per
/// problem (`patch ID: what`): only the first of each patch unless `all`; `progress` runs
/// once per patch read, after `started(audit so far, patches in the file)`.
///
/// # Errors
/// A file that cannot be opened or read as a library; a damaged patch is a problem, not an
/// error.
pub fn audit_library(
    path: &Path,
    all: bool,
    started: &mut dyn FnMut(&Audit, u64),
    progress: &mut dyn FnMut(),
    problem: &mut dyn FnMut(String),
) -> Result<Audit, LibraryError> {
    let store = LibraryStore::open_read_only(path)?;
    let mut audit = Audit {
        patches: 0,
        unfit: 0,
        closest_walkers: f64::INFINITY,
        has_checksums: store.has_checksums(),
        schema_version: store.schema_version(),
    };
    started(&audit, store.count()?);
    store.for_each(|id, patch| {
        audit.patches += 1;
        progress();
        match patch {
            Ok(p) => {
                // The library's one fitness check (its settings, then verify()), the same that
                // export applies.
                let check = store.check(&p);
                audit.closest_walkers = audit.closest_walkers.min(check.stats.min_walker_distance);
                if !check.is_fit() {
                    audit.unfit += 1;
                    let shown = if all { check.problems.len() } else { 1 };
                    for v in check.problems.iter().take(shown) {
                        problem(format!("patch {id}: {v}"));
                    }
                }
            }
            Err(e) => {
                audit.unfit += 1;
                problem(format!("patch {id}: {e}"));
            }
        }
    })?;
    Ok(audit)
}
