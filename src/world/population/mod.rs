//! The runtime population: the walkers of the loaded region, each with a stable id, handed
//! from patch to patch along the links (the book's "parameter pointing to the neighbor
//! trajectory").
//!
//! A walker is one trajectory *instance*: trajectory `k` of a patch, lap `n`, present on
//! `[nπ + t_start, nπ + t_end)` of absolute time. When it ends at an output whose neighbour
//! is loaded, the same walker (same id) becomes the instance that starts at the matching
//! input there, at the same absolute time. Walkers appear and disappear only at the
//! boundary of the loaded region: at a face without a loaded neighbour, at a door, or with a
//! patch that is loaded or evicted (the region's boundary moving). [`Population::audit`]
//! recounts every instance present from the patches alone: lost = present but unwalked,
//! duplicated = walked twice, walked but absent, or a repeated id (tests and the headless run
//! require both 0).
//!
//! Absolute time is f64; local time is `T − nπ`, exact in f64 (`nπ` and `T` are both
//! representable and close); positions are patch-local f32, origins f64. A patch 10⁷ m out
//! at T = 10⁹ s plays bit for bit the local motion it plays at the origin at T = 0 (test).
//!
//! **Runtime cost.** A step touches only the walkers whose instance ends in it and the sources
//! that start someone in it: two heaps ([`schedule`]: `due`, end time → walker; `starting`,
//! start time → source), each entry checked against the state when taken, so stale entries (a
//! walker that moved, a source that stopped being one, an evicted slot) are skipped; an
//! eviction removes its walkers one by one (each moved walker gets a new `due` entry). A
//! distinct patch's trajectories are laid out once for evaluation ([`layout`], shared by
//! every slot holding it). A frame is [`Population::play`]: each walker's cursor
//! ([`cursor`]) keeps the segment it plays in a hot part laid out eight walkers side by side
//! (struct of arrays per block, 40 bytes a walker), so a frame streams through the hot parts
//! and writes each walker's position and velocity (16 bytes, [`MotionLanes`]) in vector
//! operations, with no branch per walker; only the walkers whose segment ended (one in six at
//! 60 frames/s) read their cold part, which holds the next four segments, and every fourth
//! time the layout. A walker whose cursor holds nothing useful locates its segment by one
//! multiplication by 1/h. Who each walker is and where its patch lies change only when it
//! moves on, so [`Played`] assembles a [`WalkerView`] only where one is asked for
//! ([`Population::evaluate`] assembles them all). Playing therefore takes `&mut self`. Tested
//! against the oracle `Trajectory::sample` (floor-index search) bit for bit, over hand-offs,
//! evictions, skipped and repeated frames. [`Population::evaluate_needed`] evaluates only the
//! patches a view needs (`world::SimulationView`: a ground view cone and reach, conservative,
//! tested against a sampling oracle) and the walkers the density shows (the book's LOS);
//! [`Population::play_parallel`] uses every core in tasks of whole blocks (same values).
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
pub use evaluate::Played;
pub use region::Population;
pub use walker::{MotionLanes, Placed, PopulationStats, Walker, WalkerMotion, WalkerView};
