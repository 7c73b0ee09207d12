//! Bakes spread over machines: shard `I` of `N` of a bake of `count` ids holds the ids
//! `⌊count·I/N⌋ .. ⌊count·(I+1)/N⌋`, generated exactly as a single bake generates them (an id's
//! patch depends on the options and the id alone, see [`super::bake`]). [`merge`] joins the
//! `N` shard files into the library a single machine would have baked, patch for patch.

use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use super::store::{LibraryError, LibraryMeta, LibraryStore};
use crate::output::{OutputError, Staged};
use crate::patch::Patch;

/// Patches per transaction while merging.
const MERGE_BATCH: usize = 64;

/// Shard `index` of `of` of a bake of `count` ids (the bake's `--count`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub of: u64,
    pub count: u64,
}

/// Why `I/N` is not a shard.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("`{text}` is not a shard: write I/N with 0 <= I < N <= 10000 (e.g. 0/4 for the first of four)")]
pub struct ShardParseError {
    text: String,
}

/// Most shards of one bake.
pub const MAX_SHARDS: u64 = 10_000;

/// A shard's place without its bake's count: what `--shard I/N` says.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ShardSpec {
    pub index: u64,
    pub of: u64,
}

impl FromStr for ShardSpec {
    type Err = ShardParseError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = || ShardParseError { text: crate::text::one_line(text) };
        let (i, n) = text.trim().split_once('/').ok_or_else(bad)?;
        let (index, of) = (i.trim().parse::<u64>().map_err(|_| bad())?, n.trim().parse::<u64>().map_err(|_| bad())?);
        if index >= of || of > MAX_SHARDS {
            return Err(bad());
        }
        Ok(Self { index, of })
    }
}

impl Shard {
    /// The ids this shard holds. The shards `0..of` of one count partition `0..count` in
    /// order, their sizes differing by at most one.
    #[must_use]
    pub fn ids(&self) -> Range<u64> {
        let at = |i: u64| (u128::from(self.count) * u128::from(i) / u128::from(self.of.max(1))) as u64;
        at(self.index)..at(self.index + 1)
    }

    /// The text a library's meta stores: `I/N of COUNT`.
    #[must_use]
    pub fn to_meta(&self) -> String {
        self.to_string()
    }

    /// Reads [`Shard::to_meta`]'s text back; `None` if it is not one.
    #[must_use]
    pub fn from_meta(text: &str) -> Option<Self> {
        let (spec, count) = text.split_once(" of ")?;
        let spec: ShardSpec = spec.parse().ok()?;
        Some(Self { index: spec.index, of: spec.of, count: count.parse().ok()? })
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{} of {}", self.index, self.of, self.count)
    }
}

/// What a merge wrote.
#[derive(Clone, Debug, serde::Serialize)]
pub struct MergeSummary {
    pub shards: u64,
    pub patches: u64,
    /// Ids of the bake that no shard holds (every draw failed there, as in a single bake).
    pub missing_ids: u64,
    pub file_bytes: u64,
}

/// Why shard files could not be merged. Each message names the file and says what to do.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("nothing to merge: give the shard files of one bake")]
    NoShards,
    #[error("{}: not a shard (it was baked without --shard); merge only the files of `bake --shard I/N`", .path.display())]
    NotAShard { path: PathBuf },
    #[error("{}: {what}; merge only the shards of one bake (same template, seed, period, settings, count and N)", .path.display())]
    OtherBake { path: PathBuf, what: String },
    #[error("{} and {}: both are shard {index}; give each shard once", .first.display(), .second.display())]
    Twice { first: PathBuf, second: PathBuf, index: u64 },
    #[error("shard {index}/{of} is missing: bake it with `--shard {index}/{of}` and give it too")]
    Missing { index: u64, of: u64 },
    #[error("{}: patch {id} lies outside shard {shard}'s ids; the file was changed or is damaged: bake that shard again", .path.display())]
    Stray { path: PathBuf, id: u64, shard: Shard },
    #[error("{}: the file already exists; merge into a new file", .path.display())]
    Exists { path: PathBuf },
    #[error(transparent)]
    Library(#[from] LibraryError),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_partition_the_ids_in_order_with_sizes_one_apart() {
        for count in [1u64, 2, 7, 64, 1000, 999_983] {
            for of in [1u64, 2, 3, 7, 64, 1000] {
                let (mut next, mut sizes) = (0, Vec::new());
                for index in 0..of {
                    let ids = Shard { index, of, count }.ids();
                    assert_eq!(ids.start, next, "count {count}, shard {index}/{of} starts where the last ended");
                    next = ids.end;
                    sizes.push(ids.end - ids.start);
                }
                assert_eq!(next, count, "count {count} / {of}: every id once");
                let (lo, hi) = (sizes.iter().min().unwrap(), sizes.iter().max().unwrap());
                assert!(hi - lo <= 1, "count {count} / {of}: sizes {lo}..{hi}");
            }
        }
        // No overflow near the top of the id range.
        let big = Shard { index: 2, of: 3, count: u64::MAX }.ids();
        assert_eq!(big.end, u64::MAX);
    }

    #[test]
    fn a_shard_is_i_of_n_and_round_trips_through_the_meta() {
        assert_eq!("3/8".parse(), Ok(ShardSpec { index: 3, of: 8 }));
        assert_eq!(" 0 / 1 ".parse(), Ok(ShardSpec { index: 0, of: 1 }));
        for bad in ["8/8", "1/0", "-1/4", "1", "a/b", "1/4/5", "0/10001", ""] {
            let e = bad.parse::<ShardSpec>().unwrap_err().to_string();
            assert!(e.contains("0 <= I < N"), "{bad}: {e}");
        }
        let s = Shard { index: 2, of: 5, count: 640 };
        assert_eq!(Shard::from_meta(&s.to_meta()), Some(s));
        assert_eq!(Shard::from_meta("2/5"), None);
        assert_eq!(Shard::from_meta("5/5 of 9"), None);
    }
}
