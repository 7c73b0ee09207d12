use serde::{Deserialize, Serialize};

/// Which side of an edge's canonical direction a walker crosses toward.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Side {
    Left,
    Right,
}

impl Side {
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
    pub u: f32,
    pub t: f64,
    pub toward: Side,
    pub speed: f32,
}
