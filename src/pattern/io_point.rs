use serde::{Deserialize, Serialize};

/// Which side of an edge's canonical direction a walker crosses toward.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Side {
    /// Toward the left of the edge's canonical direction.
    Left,
    /// Toward the right of the edge's canonical direction.
    Right,
}

impl Side {
    /// The other side.
    #[must_use]
    pub fn opposite(self) -> Self {
        match self {
            Self::Left => Self::Right,
            Self::Right => Self::Left,
        }
    }
}

/// One crossing of an edge: where (`u`, metres along the canonical direction), when (`t`,
/// phase in `[0, π)`), toward which side, and how fast along the edge normal (m/s).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct IoPoint {
    /// Position along the edge from its canonical start, metres, in `[0, length]`.
    pub u: f32,
    /// Phase of the crossing, seconds, in `[0, π)`.
    pub t: f64,
    /// The side the walker crosses toward: it enters the patch that lies on that side.
    pub toward: Side,
    /// Speed along the edge normal while held at the crossing, m/s (> 0).
    pub speed: f32,
}
