//! Why a world could not be built or streamed ([`WorldError`]).

use super::city::CityError;
use crate::patch::GenerateError;
use crate::pattern::PatternError;

/// Why a world could not be built or streamed.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    #[error("world recipe: {0}")]
    Recipe(String),
    #[error("pattern `{name}`: {source}")]
    Pattern { name: String, source: PatternError },
    #[error("patch `{key}` could not be generated: {source}")]
    Generate { key: String, source: GenerateError },
    #[error("worker threads: {0}")]
    Threads(String),
    #[error("a lock was poisoned by a panicking worker")]
    Poisoned,
    #[error(transparent)]
    City(#[from] CityError),
    #[error("{}: the patch cache cannot be used: {why}", .path.display())]
    Cache { path: std::path::PathBuf, why: String },
}
