//! Why a world could not be built or streamed ([`WorldError`]).

use super::city::CityError;
use crate::patch::GenerateError;
use crate::pattern::PatternError;

/// Why a world could not be built or streamed.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// The recipe, settings or request do not make a world: an unknown template, a missing
    /// edge rule, a value out of range, a city cell that cannot hold even an empty patch, ….
    #[error("world recipe: {0}")]
    Recipe(String),
    /// A pattern a face of the world needs could not be made (invalid, or its edge too short
    /// or too crowded for it).
    #[error("pattern `{name}`: {source}")]
    Pattern {
        /// The pattern's name in the data set.
        name: String,
        /// Why it could not be made.
        source: PatternError,
    },
    /// Every seed tried for a patch failed ([`super::SEEDS_PER_KEY`]), or it failed with an
    /// error no other seed can fix.
    #[error("patch `{key}` could not be generated: {source}")]
    Generate {
        /// The patch's key (template and face patterns), or "city cell N".
        key: String,
        /// The last generation error.
        source: GenerateError,
    },
    /// The worker pool could not be started, a worker panicked, or the workers stopped.
    #[error("worker threads: {0}")]
    Threads(String),
    /// A worker panicked while holding a shared lock; the world cannot go on.
    #[error("a lock was poisoned by a panicking worker")]
    Poisoned,
    /// The city's map could not be read, or its free space partitioned or refused.
    #[error(transparent)]
    City(#[from] CityError),
    /// A street stretch asked for that is not one: it must run west to east, be finite and
    /// at most `most` metres long.
    #[error("the stretch {x0} .. {x1} must run west to east (x0 < x1) and be at most {most} m long; narrow it")]
    Stretch {
        /// West end asked for, metres.
        x0: f64,
        /// East end asked for, metres.
        x1: f64,
        /// The longest stretch, metres (`world::MAX_STRETCH`).
        most: f64,
    },
    /// The patch cache file can be neither opened nor replaced.
    #[error("{}: the patch cache cannot be used: {why}", .path.display())]
    Cache {
        /// The cache file.
        path: std::path::PathBuf,
        /// Why: a directory, not a cache, no permission, a full disk, ….
        why: String,
    },
}
