//! Patterns (book 7.7.2): the space-time boundary conditions of one edge, shared by the two
//! patches on either side of it. A pattern is made from a [`PatternSpec`] (a RON file in
//! `patterns/`) by a seeded generator.

mod io_point;
#[allow(clippy::module_inception)]
mod pattern;
mod spec;

pub use io_point::{IoPoint, Side};
pub use pattern::{Pattern, crossings_conflict};
pub use spec::{
    Lane, MAX_CROSSINGS, MAX_END_MARGIN, MAX_SPANS, PatternError, PatternKind, PatternSpec, SPEED_RANGE, Span, Timing,
    stable_hash,
};
