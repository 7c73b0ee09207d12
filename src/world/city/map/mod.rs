//! Reading building footprints from GeoJSON and cleaning them into a [`CityMap`]: disjoint,
//! hole-free, counter-clockwise building rings in local metres inside one boundary ring.
//!
//! Every messy case of real footprint data has one defined treatment here (the tests name
//! each one):
//!
//! * **Projection.** WGS84 lon/lat is projected with an equirectangular projection about the
//!   centre of the map's bounding box: `x = R·Δλ·cos φ₀`, `y = R·Δφ`, R = 6 371 008.8 m. Lengths
//!   are right to a relative ~|tan φ₀·Δφ| (≈ 2·10⁻⁴ at 1 km from the centre at 50° N: a 20 m
//!   facade is right to 4 mm), which is plenty for a crowd on a city district; project larger
//!   areas yourself and pass `metres`. Projected input (`metres`) is used as it is.
//! * **Snapping.** Coordinates are rounded to the `snap` grid; consecutive vertices at most one
//!   snap step apart are merged and vertices within half a step of the line through their
//!   neighbours are dropped. Rings left with fewer than 3 vertices or less than one snap cell
//!   of area are dropped (counted in [`MapStats::degenerate_dropped`]).
//! * **Holes** (courtyards) are filled: a courtyard is not reachable from the street, so it
//!   is not walkable space. The same holds for free space that buildings enclose completely.
//!   Both are kept in [`BuildingDetail::courtyards`] for drawing, with each building's height
//!   from the map's `height` or `building:levels` properties ([`STOREY_HEIGHT`] a storey).
//! * **Overlapping or touching buildings** are united (geo's `BooleanOps`), so buildings are
//!   disjoint.
//! * **Gaps narrower than a walker** (`min_gap`, 0.6 m by default) between two buildings, or
//!   between a building and the boundary, and notches in a facade narrower than that, are not
//!   walkable: the union of buildings and the outside of the boundary is *closed*
//!   morphologically (offset out by `min_gap / 2`, then back in, with mitred corners so that
//!   rectangular footprints come back exact). Buildings that end up closer than `min_gap` are
//!   one building. The closing offsets edges along their lines, so it fills gaps between
//!   roughly parallel walls but keeps a wedge (two walls meeting at an angle) up to its apex:
//!   the narrow tip of a wedge becomes thin cells downstream.
//! * **Near-touching buildings** (a corner within one snap step of another building or of
//!   the boundary) are welded so that they touch exactly: no free sliver a hair wide.
//! * **Boundary.** An optional polygon file (read the same way); else the bounding box of all
//!   buildings grown by `margin`. Buildings crossing it are clipped; buildings outside it
//!   dropped.
//!
//! Split by job: [`geojson`] reads the file's polygons, [`project`] maps lon/lat to metres,
//! [`clean`] runs the treatment above, [`ring`] and [`weld`] are the ring geometry it (and
//! the partition) uses, [`model`] holds the options, counts and the cleaned map.

mod clean;
mod details;
mod geojson;
pub(super) mod model;
mod project;
pub(super) mod ring;
pub(super) mod weld;

pub use clean::{parse_map, read_map};
pub use geojson::STOREY_HEIGHT;
pub use model::{BuildingDetail, CityMap, MapOptions, MapStats};
pub use project::{EARTH_RADIUS, project_lonlat};
pub use ring::free_space;
