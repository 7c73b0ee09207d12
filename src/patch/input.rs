//! What a patch is made from: its polygon, the pattern of each face, the portals' patterns
//! and a seed.

use crate::geom::ConvexPolygon;
use crate::pattern::Pattern;

/// What a patch is made from: its shape, the pattern of each face (with the orientation flag:
/// `true` when the patch walks the edge against the pattern's canonical direction), the
/// patterns of the template's portals, and a seed.
#[derive(Clone, Debug)]
pub struct PatchInput {
    pub polygon: ConvexPolygon,
    pub faces: Vec<(Pattern, bool)>,
    pub portals: Vec<Pattern>,
    pub seed: u64,
}
