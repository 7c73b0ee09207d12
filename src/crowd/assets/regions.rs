//! Region labels of the segmentation map: what an appearance set colours. Their own file
//! because the body (which paints them onto its surface) and the appearance sets (which colour
//! them) both need them, and neither should depend on the other for it.

/// Region labels of the segmentation map (what an appearance set colours).
pub const SKIN: u8 = 0;
pub const HAIR: u8 = 1;
pub const TOP: u8 = 2;
pub const BOTTOM: u8 = 3;
pub const SHOES: u8 = 4;
pub const REGION_COUNT: usize = 5;
