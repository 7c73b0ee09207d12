//! The top-down city's second half: every convex cell of the free space becomes a patch
//! (book 7.7.5). Patterns lie on shared edges (one per edge, seen by both cells), façades get
//! empty or door patterns, the map's boundary lets walkers enter and leave.
//!
//! Patterns follow the street network ([`StreetNetwork`](crate::world::city::StreetNetwork)): an edge across a corridor (its
//! through-route) carries lanes both ways, an edge along one a trickle, an edge where
//! junctions and squares meet a sparse crossing flow ([`CityOptions`] names them). Every edge
//! has a ladder of patterns, heavy to light ([`pattern_ladder`](edges::pattern_ladder)); before any patch the flows
//! are balanced so that no face of a cell brings more walkers than the others take away
//! ([`balance_flows`](edges::balance_flows): the heaviest face steps down, a dead end gets a door).
//!
//! Hard cases get a defined treatment, never a crash:
//! * an edge too short for a pattern (crossings keep `end_margin` from the ends, more next to
//!   a flat vertex: [`vertex_insets`](edges::vertex_insets)) takes the next that fits, or the empty one;
//! * a thin cell (no walker fits through) → all its edges empty, no objects;
//! * a cell whose patterns cannot be satisfied (a dead end: Hall's condition, crossings meeting
//!   at a sharp corner, an unresolved avoidance after every seed) → the faces its
//!   `GenerateError` names (all faces otherwise) step one rung down their ladders, past the
//!   last to empty, and the neighbours across them are regenerated, until every cell has a
//!   patch (each round steps at least one edge down, so this ends). A through-route on its
//!   last rung is emptied only after the cell's other edges, its objects and a door;
//! * a cell too small even for its objects → generated without objects.
//!
//! Deterministic: every choice is seeded from the city seed and cell/edge indices, and cells
//! are generated in parallel but collected in order. [`build_city_with_progress`] reports
//! (done, total) cells from the workers; `done` never decreases.

mod build;
mod edges;
mod generator;
pub(crate) mod options;
mod rounds;

pub use build::{build_city, build_city_journaled, build_city_with_progress};
pub use generator::CityGenerator;
pub use options::{City, CityOptions, CityStats, CityTimings};
