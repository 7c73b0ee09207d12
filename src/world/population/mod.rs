//! The runtime population: the walkers of the loaded region, each with a stable id, handed
//! from patch to patch along the links (the book's "parameter pointing to the neighbor
//! trajectory").
//!
//! A walker is one trajectory *instance*: trajectory `k` of a patch, lap `n`, present on
//! `[nπ + t_start, nπ + t_end)` of absolute time. When it ends at an output whose neighbour
//! is loaded, the same walker (same id) becomes the instance that starts at the matching
//! input there, at the same absolute time. Walkers appear and disappear only at the
//! boundary of the loaded region: at a face without a loaded neighbour, at a door, or with a
//! patch that is loaded or evicted (the region's boundary moving).
//!
//! Absolute time is f64; local time is `T − nπ`, exact in f64 (`nπ` and `T` are both
//! representable and close), so a walker at T = 10⁹ s plays bit for bit what it plays at
//! T = 0.
//!
//! Split by job: [`walker`] holds the public data types, [`region`] the population and the
//! loading and eviction of patches, [`handoff`] the advance in time (starts, hand-offs,
//! departures), [`evaluate`] what a frame plays, [`audit`] the recount; [`slot`],
//! [`layout`], [`cursor`] and [`schedule`] are the private bookkeeping they share.

mod audit;
mod cursor;
mod evaluate;
mod handoff;
mod layout;
mod region;
mod schedule;
mod slot;
mod walker;

pub use audit::Audit;
pub use region::Population;
pub use walker::{Placed, PopulationStats, Walker, WalkerView};
