use glam::Vec2;
use serde::{Deserialize, Serialize};

/// A static object's footprint in its own frame (rotated and moved when placed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Footprint {
    Circle {
        radius: f32,
    },
    /// Counter-clockwise polygon around the object's origin.
    Polygon(Vec<Vec2>),
}

impl Footprint {
    /// Radius of a circle around the origin that holds the footprint.
    #[must_use]
    pub fn bounding_radius(&self) -> f32 {
        match self {
            Self::Circle { radius } => *radius,
            Self::Polygon(v) => v.iter().map(|p| p.length()).fold(0.0, f32::max),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StaticDef {
    pub name: String,
    pub footprint: Footprint,
}

/// How an endogenous object moves; every behaviour is closed in time by construction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum EndogenousBehaviour {
    /// A person standing, swaying by `sway` metres around a point.
    Idle { radius: f32, sway: f32 },
    /// `members` people (a range) standing on a circle of `circle` metres, facing in.
    Talking { radius: f32, members: (u32, u32), circle: f32 },
    /// A person sitting on the front edge of a bench (needs a `bench` in the patch).
    Seated { radius: f32 },
    /// Walks an elliptic circuit of semi-axes within `size`, `laps` (a range) per period.
    Loop { radius: f32, size: (f32, f32), laps: (u32, u32) },
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EndogenousDef {
    pub name: String,
    pub behaviour: EndogenousBehaviour,
}

/// The object catalogue (`templates/catalogue.ron`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Catalogue {
    pub statics: Vec<StaticDef>,
    pub endogenous: Vec<EndogenousDef>,
}

impl Catalogue {
    #[must_use]
    pub fn static_def(&self, name: &str) -> Option<&StaticDef> {
        self.statics.iter().find(|d| d.name == name)
    }

    #[must_use]
    pub fn endogenous_def(&self, name: &str) -> Option<&EndogenousDef> {
        self.endogenous.iter().find(|d| d.name == name)
    }
}
