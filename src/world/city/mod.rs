//! The top-down city (book 7.7.5): building footprints read from GeoJSON ([`read_map`]) and
//! the free space between them cut into convex cells ([`partition`]), each of which becomes
//! a patch downstream. Pure geometry in f64 world metres; cells pass
//! [`crate::geom::ConvexPolygon::new`] after [`crate::geom::localize`].
//!
//! `map` defines the treatment of every messy case of footprint data (snapping, holes,
//! overlaps, narrow gaps, the boundary); `partition` triangulates the free space (spade CDT,
//! refined: angles ≥ 20°, triangles ≤ 40 m²) and merges triangles into strictly convex cells
//! of at most 20 m across (Hertel–Mehlhorn, diagonals of thin triangles first, then longest
//! first); `cells` holds what a partition is and labels each cell edge shared, façade or
//! boundary (the nearest façade from `nearest`, a grid of building boxes). `limits` bounds every size the
//! input controls (region, vertices, cells), checked before the work it bounds; a boundary
//! that keeps no building, or leaves no free space a walker fits in, is an error, never an
//! empty city. `drawing` says what the city looks like (footprints, heights, courtyards, the
//! ground of each cell) for a renderer. `streets` reads the street network the cells make
//! (corridors and their axes, junctions, squares) and the flow each shared edge carries.

mod cells;
mod drawing;
mod error;
pub(crate) mod limits;
mod map;
mod nearest;
mod partition;
mod streets;
mod synthetic;

pub use cells::{Cell, CellEdge, Partition, PartitionStats, THIN_WIDTH};
pub use drawing::{CityDrawing, DrawnBuilding, GroundKind, PAVEMENT_WIDTH, SQUARE_OPENNESS, ground_kind};
pub use error::CityError;
pub use limits::{MAX_CELLS, MAX_REGION_AREA, MAX_REGION_SIDE, MAX_RING_VERTICES, MAX_VERTICES, RegionLimits};
pub use map::{
    BuildingDetail, CityMap, EARTH_RADIUS, MapOptions, MapStats, STOREY_HEIGHT, free_space, parse_map, project_lonlat,
    read_map,
};
pub(crate) use nearest::BuildingIndex;
pub use partition::{MAX_CELL_DIAMETER, MIN_SLIVER_TURN_SINE, MIN_TURN_SINE, partition, partition_within};
pub use streets::{CORRIDOR_COHERENCE, CellPlace, EdgeFlow, FACADE_PIECE, FACADE_REACH, OPEN_WEIGHT, StreetNetwork};
pub use synthetic::synthetic_district;
