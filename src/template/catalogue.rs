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
    /// Checks every number of the catalogue; returns what is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let pos = |x: f32| x.is_finite() && x > 0.0;
        let range = |(a, b): (u32, u32), lo: u32, hi: u32| lo <= a && a <= b && b <= hi;
        for d in &self.statics {
            let ok = match &d.footprint {
                Footprint::Circle { radius } => pos(*radius),
                Footprint::Polygon(v) => v.len() >= 3 && v.iter().all(|p| p.is_finite()),
            };
            if !ok {
                return Err(format!(
                    "static object `{}`: a circle needs a radius > 0, a polygon 3 finite vertices",
                    d.name
                ));
            }
        }
        for d in &self.endogenous {
            let ok = match &d.behaviour {
                EndogenousBehaviour::Idle { radius, sway } => pos(*radius) && sway.is_finite() && *sway >= 0.0,
                EndogenousBehaviour::Talking { radius, members, circle } => {
                    pos(*radius) && pos(*circle) && range(*members, 1, 12)
                }
                EndogenousBehaviour::Seated { radius } => pos(*radius),
                EndogenousBehaviour::Loop { radius, size, laps } => {
                    pos(*radius) && pos(size.0) && size.1.is_finite() && size.0 <= size.1 && range(*laps, 1, 20)
                }
            };
            if !ok {
                return Err(format!(
                    "endogenous object `{}`: radii and sizes must be > 0, ranges (low, high) increasing, members 1–12, laps 1–20",
                    d.name
                ));
            }
        }
        Ok(())
    }

    #[must_use]
    pub fn static_def(&self, name: &str) -> Option<&StaticDef> {
        self.statics.iter().find(|d| d.name == name)
    }

    #[must_use]
    pub fn endogenous_def(&self, name: &str) -> Option<&EndogenousDef> {
        self.endogenous.iter().find(|d| d.name == name)
    }
}
