//! A world's patch library in memory: patches by key, generated on a miss.
//!
//! The book's reuse: a finite set of patterns, so a finite set of keys (template + face
//! patterns); most requests of a long walk are hits. A patch is a function of its key and the
//! world seed only, so whoever generates it, and on whichever thread, gets the same bytes.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::WorldError;
use crate::patch::{GenerateError, GenerationConfig, Patch, PatchInput, generate};
use crate::seed::mix;
use crate::template::{DataSet, PatchTemplate};

/// Seeds a key's generation tries before it is reported as failed (each try is itself up to
/// `GenerationConfig::attempts` pairings).
pub const SEEDS_PER_KEY: u64 = 6;

/// Patches by key, shared between the world and its worker threads.
#[derive(Debug, Default)]
pub struct PatchLibrary {
    patches: Mutex<HashMap<String, Arc<Patch>>>,
    /// The layout the patches were made for (keys omit the seed and settings).
    owner: Mutex<Option<u64>>,
}

impl PatchLibrary {
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Binds the library to the layout of `fingerprint` (seed, recipe, settings) on first use;
    /// a library already holding another layout's patches is refused, as keys alone would
    /// not tell them apart.
    pub fn claim(&self, fingerprint: u64) -> Result<(), WorldError> {
        let mut owner = self.owner.lock().map_err(|_| WorldError::Poisoned)?;
        match *owner {
            Some(f) if f != fingerprint => Err(WorldError::Recipe(
                "this patch library holds another world's patches (other seed, recipe or settings); use a new one"
                    .into(),
            )),
            _ => {
                *owner = Some(fingerprint);
                Ok(())
            }
        }
    }

    /// The patch of `key`, if the library has it.
    pub fn get(&self, key: &str) -> Result<Option<Arc<Patch>>, WorldError> {
        Ok(self.patches.lock().map_err(|_| WorldError::Poisoned)?.get(key).cloned())
    }

    /// Stores `patch` under `key` (the first one stored wins: they are equal by construction).
    pub fn insert(&self, key: String, patch: Arc<Patch>) -> Result<Arc<Patch>, WorldError> {
        Ok(Arc::clone(self.patches.lock().map_err(|_| WorldError::Poisoned)?.entry(key).or_insert(patch)))
    }

    /// Number of patches held.
    pub fn len(&self) -> usize {
        self.patches.lock().map(|p| p.len()).unwrap_or(0)
    }

    /// Whether the library holds no patch.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Generates the patch of `key`: up to [`SEEDS_PER_KEY`] seeds derived from the input's seed,
/// the first that passes `verify()` wins. Returns the patch and the time it took.
pub fn generate_key(
    key: &str,
    input: &PatchInput,
    template: &PatchTemplate,
    data: &DataSet,
    config: &GenerationConfig,
) -> Result<(Patch, Duration), WorldError> {
    let start = Instant::now();
    let mut last: Option<GenerateError> = None;
    for s in 0..SEEDS_PER_KEY {
        let mut try_input = input.clone();
        try_input.seed = if s == 0 { input.seed } else { mix(input.seed, s) };
        match generate(&try_input, template, data, config) {
            Ok(patch) => return Ok((patch, start.elapsed())),
            // Placement, pairing and avoidance depend on the seed; assembly errors do not, so
            // there is no use trying other seeds for those.
            Err(
                e @ (GenerateError::Unresolved { .. }
                | GenerateError::ObjectDoesNotFit { .. }
                | GenerateError::InfeasibleTrajectory { .. }),
            ) => last = Some(e),
            Err(e) => return Err(WorldError::Generate { key: key.to_owned(), source: e }),
        }
    }
    Err(WorldError::Generate {
        key: key.to_owned(),
        source: last.unwrap_or_else(|| GenerateError::InvalidConfig("no seed tried".into())),
    })
}
