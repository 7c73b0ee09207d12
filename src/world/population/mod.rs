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
//! that start someone in it ([`schedule`]: `due`, end time → walker, in a timing wheel whose
//! buckets a step drains into a small heap, so taking the ends in order costs no walk through
//! a heap of every walker; `starting`, start time → source, a heap), each entry checked
//! against the state when taken, so stale entries (a walker that moved, a source that stopped
//! being one, an evicted slot) are skipped; a hand-off reads where its trajectory goes on from
//! its slot (resolved when the region around the slot changes, and taken only while the load
//! it names is still there); an eviction removes its walkers one by one (each moved walker
//! gets a new `due` entry). A distinct patch's trajectories are laid out once for evaluation
//! ([`layout`], shared by every slot holding it). A frame is [`Population::play`]: each
//! walker's cursor ([`cursor`]) keeps the segment it plays in a hot part laid out eight
//! walkers side by side (struct of arrays per block, 40 bytes a walker), so a frame streams
//! through the hot parts and writes each walker's position and velocity (16 bytes,
//! [`MotionLanes`]) in vector operations (AVX2 where the CPU has it, the same bits), with no
//! branch per walker; only in a block where a walker's segment ended (one frame in six at 60
//! frames/s, for nearly all walkers at once) are the misses found and each reads where its
//! next segment lies in its patch's layout (12 bytes; the layouts are shared, so they stay in
//! cache, and the reads of the block four blocks on are prefetched). A walker whose cursor
//! holds nothing useful locates its segment by one multiplication by 1/h. Who each walker is and where its patch lies change only when it
//! moves on, so [`Played`] assembles a [`WalkerView`] only where one is asked for
//! ([`Population::evaluate`] assembles them all). Playing therefore takes `&mut self`. Tested
//! against the oracle `Trajectory::sample` (floor-index search) bit for bit, over hand-offs,
//! evictions, skipped and repeated frames, and the AVX2 build against the baseline one. [`Population::evaluate_needed`] evaluates only the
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
