//! What a patch is made from: its polygon, the pattern of each face, the portals' patterns
//! and a seed.

use crate::geom::ConvexPolygon;
use crate::pattern::Pattern;

/// What a patch is made from: its shape, the pattern of each face (with the orientation flag:
/// `true` when the patch walks the edge against the pattern's canonical direction), the
/// patterns of the template's portals, and a seed.
#[derive(Clone, Debug)]
pub struct PatchInput {
    /// The patch's shape, patch-local metres; its face `i` runs from vertex `i` to `i + 1`.
    pub polygon: ConvexPolygon,
    /// One (pattern, reversed) per polygon face, in face order; each pattern as long as its
    /// face and of the patch's period.
    pub faces: Vec<(Pattern, bool)>,
    /// One pattern per portal of the template, in the template's order.
    pub portals: Vec<Pattern>,
    /// Seeds every random choice of generation: the same input gives the same patch.
    pub seed: u64,
}
