//! Joining the shard files of one bake into the library a single machine would have baked
//! ([`merge`]), patch for patch.
//!
//! The files must be the `N` shards of one bake (same template, seed, period, settings, count
//! and `N`; each index once, none missing, no patch outside its shard's ids), each a typed
//! [`MergeError`]. Their patches, checked as they are read, are copied in id order into a new
//! library whose rows and meta equal a single bake's, written beside the target and moved into
//! place only when whole.

use std::path::{Path, PathBuf};

use super::shard::Shard;
use super::store::{LibraryError, LibraryMeta, LibraryStore};
use crate::output::{OutputError, Staged};
use crate::patch::Patch;

/// Patches per transaction while merging.
const MERGE_BATCH: usize = 64;

/// What a merge wrote.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MergeSummary {
    /// Shards joined: the bake's `N`.
    pub shards: u64,
    /// Patches written to the merged library.
    pub patches: u64,
    /// Ids of the bake that no shard holds (every draw failed there, as in a single bake).
    pub missing_ids: u64,
    /// Size of the merged library file, bytes (0 if it could not be measured).
    pub file_bytes: u64,
}

/// Why shard files could not be merged. Each message names the file and says what to do.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    /// The list of shard files is empty.
    #[error("nothing to merge: give the shard files of one bake")]
    NoShards,
    /// A file is a whole library, not a shard.
    #[error("{}: not a shard (it was baked without --shard); merge only the files of `bake --shard I/N`", .path.display())]
    NotAShard {
        /// The file that is no shard.
        path: PathBuf,
    },
    /// A shard belongs to another bake than the first file: another `N` or count, or another
    /// template, seed, period or generation setting.
    #[error("{}: {what}; merge only the shards of one bake (same template, seed, period, settings, count and N)", .path.display())]
    OtherBake {
        /// The shard that differs from the first file.
        path: PathBuf,
        /// Which setting differs, and how.
        what: String,
    },
    /// Two files are the same shard index.
    #[error("{} and {}: both are shard {index}; give each shard once", .first.display(), .second.display())]
    Twice {
        /// The file given first.
        first: PathBuf,
        /// The later file of the same index.
        second: PathBuf,
        /// The shard index both hold, from 0.
        index: u64,
    },
    /// No file given is shard `index` of `of`.
    #[error("shard {index}/{of} is missing: bake it with `--shard {index}/{of}` and give it too")]
    Missing {
        /// The lowest missing shard index, from 0.
        index: u64,
        /// How many shards the bake is split into.
        of: u64,
    },
    /// A shard file holds a patch whose id is not among its shard's ids: the file was changed
    /// or is damaged.
    #[error("{}: patch {id} lies outside shard {shard}'s ids; the file was changed or is damaged: bake that shard again", .path.display())]
    Stray {
        /// The shard file holding the patch.
        path: PathBuf,
        /// The stray patch's id.
        id: u64,
        /// The shard the file says it is.
        shard: Shard,
    },
    /// The output path already exists; a merge never overwrites.
    #[error("{}: the file already exists; merge into a new file", .path.display())]
    Exists {
        /// The output path given.
        path: PathBuf,
    },
    /// A shard could not be opened or read (not a library, damaged patch, …), or the merged
    /// library could not be written.
    #[error(transparent)]
    Library(#[from] LibraryError),
    /// The temporary file beside the output could not be made, or moving it into place failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Joins the shard files of one bake into a new library at `out`: the library a single bake
/// with the same options writes, patch for patch (each patch checked as it is read). Written
/// beside `out` and moved into place only when whole; `out` must not exist.
pub fn merge(shards: &[PathBuf], out: &Path) -> Result<MergeSummary, MergeError> {
    let first = shards.first().ok_or(MergeError::NoShards)?;
    if out.exists() {
        return Err(MergeError::Exists { path: out.to_owned() });
    }
    let stores = shards.iter().map(|p| LibraryStore::open_read_only(p)).collect::<Result<Vec<_>, _>>()?;
    let shard_of = |s: &LibraryStore| s.meta().shard.ok_or_else(|| MergeError::NotAShard { path: s.path().to_owned() });
    let reference = shard_of(&stores[0])?;
    let whole = LibraryMeta { shard: None, ..stores[0].meta().clone() };
    // Index order, each index once, every index of 0..N.
    let mut by_index: Vec<Option<usize>> = vec![None; reference.of as usize];
    for (k, store) in stores.iter().enumerate() {
        let shard = shard_of(store)?;
        if shard.of != reference.of || shard.count != reference.count {
            return Err(MergeError::OtherBake {
                path: store.path().to_owned(),
                what: format!("it is shard {shard}, {} is shard {reference}", first.display()),
            });
        }
        LibraryMeta { shard: None, ..store.meta().clone() }
            .differs_from(&whole)
            .map_or(Ok(()), |what| Err(MergeError::OtherBake { path: store.path().to_owned(), what }))?;
        if let Some(j) = by_index[shard.index as usize] {
            return Err(MergeError::Twice { first: shards[j].clone(), second: shards[k].clone(), index: shard.index });
        }
        by_index[shard.index as usize] = Some(k);
    }
    if let Some(index) = by_index.iter().position(Option::is_none) {
        return Err(MergeError::Missing { index: index as u64, of: reference.of });
    }

    let staged = Staged::beside(out)?;
    let mut merged = LibraryStore::create(staged.path(), &whole)?;
    let mut patches = 0u64;
    for k in by_index.into_iter().flatten() {
        let store = &stores[k];
        let shard = shard_of(store)?;
        let ids = shard.ids();
        let mut batch: Vec<(u64, Patch)> = Vec::with_capacity(MERGE_BATCH);
        let mut failure = None;
        store.for_each(|id, patch| {
            if failure.is_some() {
                return;
            }
            match patch {
                Ok(_) if !ids.contains(&id) => {
                    failure = Some(MergeError::Stray { path: store.path().to_owned(), id, shard });
                }
                Ok(p) => batch.push((id, p)),
                Err(e) => failure = Some(e.into()),
            }
            if batch.len() == MERGE_BATCH {
                let rows: Vec<(u64, &Patch)> = batch.iter().map(|(id, p)| (*id, p)).collect();
                if let Err(e) = merged.insert_batch(&rows) {
                    failure = Some(e.into());
                }
                patches += batch.len() as u64;
                batch.clear();
            }
        })?;
        if let Some(e) = failure {
            return Err(e);
        }
        let rows: Vec<(u64, &Patch)> = batch.iter().map(|(id, p)| (*id, p)).collect();
        if !rows.is_empty() {
            merged.insert_batch(&rows)?;
        }
        patches += rows.len() as u64;
    }
    drop(merged);
    let file_bytes = std::fs::metadata(staged.path()).map(|m| m.len()).unwrap_or(0);
    staged.commit()?;
    Ok(MergeSummary { shards: reference.of, patches, missing_ids: reference.count - patches, file_bytes })
}
