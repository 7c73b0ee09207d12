//! Patches (book 7.7.2–7.7.3): a convex piece of ground, its face patterns, its static and
//! endogenous objects and the periodic exogenous trajectories generated between them.
//!
//! * [`generate()`] builds a patch in the book's steps: assembly, crossings and holds, objects,
//!   then walkers (pairing, velocity adaptation, particle-based collision avoidance).
//! * [`verify()`] checks a finished patch independently of how it was made.

mod assembly;
mod avoidance;
mod config;
mod crossings;
mod error;
mod generate;
mod input;
mod objects;
mod pairing;
#[allow(clippy::module_inception)]
mod patch;
mod spline;
mod trajectory;
mod velocity;
mod verify;

pub use avoidance::{RELAX_AFTER, STALL_ROUNDS};
pub use config::{GenerationConfig, MAX_PASSES};
pub use crossings::corner_margin;
pub use error::GenerateError;
pub use generate::{generate, generate_unchecked};
pub use input::PatchInput;
pub use patch::{EndogenousObject, Face, Outline, Patch, StaticObject, WalkerState};
pub(crate) use trajectory::Segment;
pub use trajectory::{IoRef, Trajectory};
pub use verify::{CLEARANCE_SLACK, End, VerifyReport, VerifyStats, Violation, verify};
