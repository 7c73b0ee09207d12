use glam::Vec2;
use serde::{Deserialize, Serialize};

/// A static object's footprint in its own frame (rotated and moved when placed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Footprint {
    /// A circle of `radius` around the object's origin.
    Circle {
        /// Radius, metres: positive, at most [`MAX_OBJECT_SIZE`].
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

/// A static obstacle of the catalogue (bench, lamp, tree…): what templates pick it by, and the ground it blocks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaticDef {
    /// Name a template's [`Pick`](super::Pick) refers to the object by.
    pub name: String,
    /// Ground the object blocks, in its own frame.
    pub footprint: Footprint,
}

/// How an endogenous object moves; every behaviour is closed in time by construction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum EndogenousBehaviour {
    /// A person standing, swaying by `sway` metres around a point.
    Idle {
        /// The person's radius, metres: positive, at most [`MAX_PERSON_RADIUS`].
        radius: f32,
        /// How far the person sways from the point, metres: 0 to [`MAX_PERSON_RADIUS`].
        sway: f32,
    },
    /// `members` people (a range) standing on a circle of `circle` metres, facing in.
    Talking {
        /// Each member's radius, metres: positive, at most [`MAX_PERSON_RADIUS`].
        radius: f32,
        /// `(low, high)`: how many members to draw, inclusive, 1 ≤ low ≤ high ≤ 12.
        members: (u32, u32),
        /// Radius of the circle the members stand on, metres, in (0, 20].
        circle: f32,
    },
    /// A person sitting on the front edge of a bench (needs a `bench` in the patch).
    Seated {
        /// The person's radius, metres: positive, at most [`MAX_PERSON_RADIUS`].
        radius: f32,
    },
    /// Walks an elliptic circuit of semi-axes within `size`, `laps` (a range) per period.
    Loop {
        /// The walker's radius, metres: positive, at most [`MAX_PERSON_RADIUS`].
        radius: f32,
        /// `(low, high)`: range the ellipse's two semi-axes are drawn from, metres, 0 < low ≤ high ≤ 100.
        size: (f32, f32),
        /// `(low, high)`: laps per pattern period, drawn inclusive, 1 ≤ low ≤ high ≤ 20 (a draw that
        /// would walk too fast is drawn again).
        laps: (u32, u32),
    },
}

/// An endogenous object of the catalogue: a person (or a dog) that moves inside its patch by a behaviour of its own,
/// periodic with the patch.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EndogenousDef {
    /// Name a template's [`Pick`](super::Pick) refers to the object by.
    pub name: String,
    /// How it moves, with its sizes.
    pub behaviour: EndogenousBehaviour,
}

/// The object catalogue (`templates/catalogue.ron`). Unknown fields are refused here and in
/// the types it holds, so a misspelt optional field is an error rather than a silent default.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Catalogue {
    /// Static obstacles, found by name with [`Catalogue::static_def`].
    pub statics: Vec<StaticDef>,
    /// Endogenous objects, found by name with [`Catalogue::endogenous_def`].
    pub endogenous: Vec<EndogenousDef>,
}

/// Largest radius of a person (endogenous objects), metres.
pub const MAX_PERSON_RADIUS: f32 = 2.0;
/// Largest static object: its circle's radius, or how far a polygon's vertex lies from its
/// origin, metres.
pub const MAX_OBJECT_SIZE: f32 = 50.0;

impl Catalogue {
    /// Checks every number of the catalogue; returns what is wrong, naming the object, the
    /// field and its range.
    pub fn validate(&self) -> Result<(), String> {
        // (value, lowest, highest, lowest allowed too): a range of reals, closed or half-open.
        let real = |what: &str, x: f32, lo: f32, hi: f32, lo_in: bool| -> Result<(), String> {
            let above = if lo_in { x >= lo } else { x > lo };
            if x.is_finite() && above && x <= hi {
                Ok(())
            } else {
                Err(format!("field `{what}` = {x} is out of range {}{lo}, {hi}] m", if lo_in { "[" } else { "(" }))
            }
        };
        let count = |what: &str, (a, b): (u32, u32), lo: u32, hi: u32| -> Result<(), String> {
            if lo <= a && a <= b && b <= hi {
                Ok(())
            } else {
                Err(format!(
                    "field `{what}` = ({a}, {b}) is out of range: it must be (low, high) with {lo} ≤ low ≤ high ≤ {hi}"
                ))
            }
        };
        let r = MAX_PERSON_RADIUS;
        for d in &self.statics {
            let checked = match &d.footprint {
                Footprint::Circle { radius } => real("footprint.radius", *radius, 0.0, MAX_OBJECT_SIZE, false),
                Footprint::Polygon(v) if v.len() < 3 => {
                    Err(format!("field `footprint`: a polygon of {} vertices; it needs at least 3", v.len()))
                }
                Footprint::Polygon(v) => v.iter().enumerate().try_for_each(|(i, p)| {
                    if p.is_finite() && p.length() <= MAX_OBJECT_SIZE {
                        Ok(())
                    } else {
                        Err(format!(
                            "field `footprint[{i}]` = ({}, {}) is out of range: vertices lie within {MAX_OBJECT_SIZE} m of the origin",
                            p.x, p.y
                        ))
                    }
                }),
            };
            checked.map_err(|e| format!("static object `{}`: {e}", d.name))?;
        }
        for d in &self.endogenous {
            let checked = match &d.behaviour {
                EndogenousBehaviour::Idle { radius, sway } => {
                    real("radius", *radius, 0.0, r, false).and_then(|()| real("sway", *sway, 0.0, r, true))
                }
                EndogenousBehaviour::Talking { radius, members, circle } => real("radius", *radius, 0.0, r, false)
                    .and_then(|()| real("circle", *circle, 0.0, 20.0, false))
                    .and_then(|()| count("members", *members, 1, 12)),
                EndogenousBehaviour::Seated { radius } => real("radius", *radius, 0.0, r, false),
                EndogenousBehaviour::Loop { radius, size, laps } => real("radius", *radius, 0.0, r, false)
                    .and_then(|()| real("size.0", size.0, 0.0, 100.0, false))
                    .and_then(|()| real("size.1", size.1, size.0, 100.0, true))
                    .and_then(|()| count("laps", *laps, 1, 20)),
            };
            checked.map_err(|e| format!("endogenous object `{}`: {e}", d.name))?;
        }
        Ok(())
    }

    /// The first static object called `name`, if any.
    #[must_use]
    pub fn static_def(&self, name: &str) -> Option<&StaticDef> {
        self.statics.iter().find(|d| d.name == name)
    }

    /// The first endogenous object called `name`, if any.
    #[must_use]
    pub fn endogenous_def(&self, name: &str) -> Option<&EndogenousDef> {
        self.endogenous.iter().find(|d| d.name == name)
    }
}
