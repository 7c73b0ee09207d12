//! A world's patch library in memory: patches by key, generated on a miss.
//!
//! The book's reuse: a finite set of patterns, so a finite set of keys (template + face
//! patterns); with 2 variants per edge (the shipped street) a few hundred keys, so most
//! requests of a long walk are hits. A patch is a function of its key and the world seed
//! only, so whoever generates it, and on whichever thread, gets the same bytes: a miss tries
//! up to [`SEEDS_PER_KEY`] seeds derived from the key's seed, in order, and the first that
//! passes `verify()` wins (only for errors that depend on the seed; an assembly error fails
//! at once).

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use super::cache::PatchCache;
use super::error::WorldError;
use crate::patch::{GenerateError, GenerationConfig, Patch, PatchInput, generate};
use crate::seed::mix;
use crate::template::{DataSet, PatchTemplate};

/// Seeds a key's generation tries before it is reported as failed (each try is itself up to
/// `GenerationConfig::attempts` pairings).
pub const SEEDS_PER_KEY: u64 = 6;

/// Patches by key, shared between the world and its worker threads; optionally backed by a
/// [`PatchCache`] on disk (read on a miss, written on insert).
#[derive(Debug, Default)]
pub struct PatchLibrary {
    patches: Mutex<HashMap<String, Arc<Patch>>>,
    /// The layout the patches were made for (keys omit the seed and settings).
    owner: Mutex<Option<u64>>,
    cache: Option<PatchCache>,
    /// Patches read from the cache.
    from_cache: std::sync::atomic::AtomicU64,
}

impl PatchLibrary {
    /// An empty library with no cache, bound to no layout until its first [`Self::claim`].
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// A library backed by `cache` (opened for this world's identity, see
    /// [`super::cache_identity`]).
    #[must_use]
    pub fn with_cache(cache: PatchCache) -> Self {
        Self { cache: Some(cache), ..Self::default() }
    }

    /// Patches this library read from its cache instead of generating them.
    #[must_use]
    pub fn read_from_cache(&self) -> u64 {
        self.from_cache.load(std::sync::atomic::Ordering::Relaxed)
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

    /// The patch of `key`, if the library has it (in memory, or else in its cache).
    pub fn get(&self, key: &str) -> Result<Option<Arc<Patch>>, WorldError> {
        if let Some(p) = self.patches.lock().map_err(|_| WorldError::Poisoned)?.get(key).cloned() {
            return Ok(Some(p));
        }
        let Some(patch) = self.cache.as_ref().and_then(|c| c.get(key)) else { return Ok(None) };
        self.from_cache.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let mut patches = self.patches.lock().map_err(|_| WorldError::Poisoned)?;
        Ok(Some(Arc::clone(patches.entry(key.to_owned()).or_insert_with(|| Arc::new(patch)))))
    }

    /// Stores `patch` under `key` (the first one stored wins: they are equal by construction),
    /// and in the cache.
    pub fn insert(&self, key: String, patch: Arc<Patch>) -> Result<Arc<Patch>, WorldError> {
        if let Some(cache) = &self.cache {
            cache.put(&key, &patch);
        }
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
