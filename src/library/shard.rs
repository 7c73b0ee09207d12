//! Bakes spread over machines: shard `I` of `N` of a bake of `count` ids holds the ids
//! `⌊count·I/N⌋ .. ⌊count·(I+1)/N⌋`, generated exactly as a single bake generates them (an id's
//! patch depends on the options and the id alone, see [`super::bake`]). [`merge`](super::merge::merge) joins the
//! `N` shard files into the library a single machine would have baked, patch for patch.

use std::fmt;
use std::ops::Range;
use std::str::FromStr;

/// Shard `index` of `of` of a bake of `count` ids (the bake's `--count`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which shard, from 0: `index < of`.
    pub index: u64,
    /// How many shards the bake is split into, 1 to [`MAX_SHARDS`].
    pub of: u64,
    /// Ids of the whole bake: the shards together hold `0..count`.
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
    /// Which shard, from 0: `index < of`.
    pub index: u64,
    /// How many shards the bake is split into, 1 to [`MAX_SHARDS`].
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
