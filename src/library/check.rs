//! "Is this stored patch fit to use?" — one answer for every command that hands patches on
//! (`crowdpatch verify`, `export`, `inspect`): the patch must match the settings of the library
//! it is stored in (template, phase grid, walker limits) and pass [`verify`].
//!
//! A patch that verifies on its own can still be unfit: one bit flipped in its stored limits
//! gives a patch that is self-consistent under the wrong limits, and an export would hand it
//! on with the library's limits in the header.

use std::fmt;

use super::store::{LibraryError, LibraryMeta, LibraryStore};
use crate::limits::WalkerLimits;
use crate::patch::{Patch, VerifyStats, Violation, verify};
use crate::time::PhaseGrid;

/// One reason a stored patch is not fit to use.
#[derive(Clone, Debug, PartialEq)]
pub enum Unfit {
    /// The patch is of another template than the library.
    Template {
        /// Template name stored in the patch.
        patch: String,
        /// Template name of the library's meta.
        library: String,
    },
    /// The patch's phase grid is not the library's period and step.
    Grid {
        /// Phase grid stored in the patch.
        patch: PhaseGrid,
        /// Phase grid of the library's period and step h.
        library: PhaseGrid,
    },
    /// The patch was generated under other walker limits than the library's.
    Limits {
        /// Walker limits stored in the patch.
        patch: WalkerLimits,
        /// Walker limits of the library's generation config.
        library: WalkerLimits,
    },
    /// The patch breaks a condition of [`verify`].
    Violation(Violation),
}

impl fmt::Display for Unfit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Unfit::Template { patch, library } => {
                write!(f, "template `{patch}` differs from the library's `{library}`")
            }
            Unfit::Grid { patch, library } => write!(f, "phase grid {patch:?} differs from the library's {library:?}"),
            Unfit::Limits { patch, library } => {
                write!(f, "walker limits {patch:?} differ from the library's {library:?}")
            }
            Unfit::Violation(v) => write!(f, "{v}"),
        }
    }
}

/// What [`check_patch`] found: every problem (settings first, then verification) and the
/// patch's measured extremes.
#[derive(Clone, Debug, PartialEq)]
pub struct PatchCheck {
    /// Every problem found, settings first, then [`verify`]'s violations; empty when fit.
    pub problems: Vec<Unfit>,
    /// The patch's measured extremes from [`verify`] (closest walkers, speeds, …).
    pub stats: VerifyStats,
}

impl PatchCheck {
    /// True when there is no problem: the patch may be played and exported.
    #[must_use]
    pub fn is_fit(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Checks `patch` against the settings of the library `meta` describes, then runs
/// [`verify`] on it (also when a setting differs: the user sees every problem at once).
#[must_use]
pub fn check_patch(meta: &LibraryMeta, patch: &Patch) -> PatchCheck {
    let mut problems = Vec::new();
    if patch.template != meta.template {
        problems.push(Unfit::Template { patch: patch.template.clone(), library: meta.template.clone() });
    }
    // The library's period and step were validated on open, so the grid is well defined.
    let grid = PhaseGrid::with_step(meta.period, meta.config.step);
    if patch.grid != grid {
        problems.push(Unfit::Grid { patch: patch.grid, library: grid });
    }
    if patch.limits != meta.config.limits {
        problems.push(Unfit::Limits { patch: patch.limits, library: meta.config.limits });
    }
    let report = verify(patch);
    problems.extend(report.violations.into_iter().map(Unfit::Violation));
    PatchCheck { problems, stats: report.stats }
}

impl LibraryStore {
    /// [`check_patch`] against this library's settings.
    #[must_use]
    pub fn check(&self, patch: &Patch) -> PatchCheck {
        check_patch(self.meta(), patch)
    }

    /// Patch `id`, read ([`LibraryStore::get`]: its checksum checked) and checked fit to use;
    /// an unfit one is [`LibraryError::Unfit`] naming its first problem. What `export` uses.
    pub fn get_fit(&self, id: u64) -> Result<Patch, LibraryError> {
        let patch = self.get(id)?;
        let check = self.check(&patch);
        match check.problems.first() {
            None => Ok(patch),
            Some(first) => Err(LibraryError::Unfit {
                path: self.path().to_owned(),
                id,
                first: first.to_string(),
                more: check.problems.len() - 1,
            }),
        }
    }
}
