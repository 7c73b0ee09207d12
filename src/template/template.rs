use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::catalogue::Footprint;
use crate::pattern::{PatternKind, PatternSpec};

/// The pattern types by name, for face rules.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum KindTag {
    /// [`PatternKind::Empty`]: no crossings.
    Empty,
    /// [`PatternKind::OneWay`]: all crossings toward one side.
    OneWay,
    /// [`PatternKind::Space`]: crossings limited in space (lanes, doors).
    Space,
    /// [`PatternKind::Time`]: crossings limited to time windows of the period.
    Time,
    /// [`PatternKind::Random`]: crossings anywhere, any time.
    Random,
}

impl KindTag {
    /// The tag of `kind`.
    #[must_use]
    pub fn of(kind: &PatternKind) -> Self {
        match kind {
            PatternKind::Empty => Self::Empty,
            PatternKind::OneWay { .. } => Self::OneWay,
            PatternKind::Space { .. } => Self::Space,
            PatternKind::Time { .. } => Self::Time,
            PatternKind::Random { .. } => Self::Random,
        }
    }
}

/// Which patterns a face accepts: pattern kinds, and the specs a bake draws from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FaceRule {
    /// Pattern kinds the face accepts.
    pub kinds: Vec<KindTag>,
    /// Names of the pattern specs (`patterns/*.ron`) a bake draws the face's pattern from: at least one, each of
    /// an accepted kind.
    pub patterns: Vec<String>,
    /// Orientation a bake gives the face's pattern (`true`: the patch walks the edge against
    /// the pattern's canonical direction); `None`: drawn at random.
    #[serde(default)]
    pub reversed: Option<bool>,
}

impl FaceRule {
    /// Whether the face accepts `spec`, judged by its kind alone.
    #[must_use]
    pub fn accepts(&self, spec: &PatternSpec) -> bool {
        self.kinds.contains(&KindTag::of(&spec.kind))
    }
}

/// A door inside the patch: walkers come out of (and go into) the segment `a`–`b`, whose
/// left side is the walkable one.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PortalSpec {
    /// One end of the door, template coordinates, metres.
    pub a: Vec2,
    /// The other end, metres; the walkable side is on the left going from `a` to `b`.
    pub b: Vec2,
    /// Name of the pattern spec of the door's crossings.
    pub pattern: String,
}

/// How many of a catalogue object to draw: a count range, inclusive.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pick {
    /// Name of the catalogue object (static or endogenous, as the list that holds the pick).
    pub object: String,
    /// `(low, high)`: how many to draw, inclusive, 0 ≤ low ≤ high ≤ 100; one that finds no free spot is left out.
    pub count: (u32, u32),
}

/// A patch template (`templates/NAME.ron`). Unknown fields are refused here and in the types
/// it holds, so a misspelt optional field is an error rather than a silent default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PatchTemplate {
    /// Name the template is looked up by, unique among a data set's templates.
    pub name: String,
    /// Free text on the template for people (empty by default).
    #[serde(default)]
    pub description: String,
    /// Default shape (counter-clockwise), used when baking a library of this template.
    pub polygon: Vec<Vec2>,
    /// Rule per face of the default shape.
    pub faces: Vec<FaceRule>,
    /// Rule for the faces of any other shape (city cells).
    pub other_faces: FaceRule,
    /// Obstacles fixed in template coordinates (a building's block), as polygons.
    #[serde(default)]
    pub fixed: Vec<(String, Vec<Vec2>)>,
    /// Doors inside the patch (none by default).
    #[serde(default)]
    pub portals: Vec<PortalSpec>,
    /// Static obstacles drawn from the catalogue (none by default).
    #[serde(default)]
    pub statics: Vec<Pick>,
    /// Endogenous objects drawn from the catalogue (none by default).
    #[serde(default)]
    pub endogenous: Vec<Pick>,
}

impl PatchTemplate {
    /// The rule for face `i` of a polygon with `faces` faces.
    #[must_use]
    pub fn rule(&self, i: usize, faces: usize) -> &FaceRule {
        if faces == self.polygon.len() { self.faces.get(i).unwrap_or(&self.other_faces) } else { &self.other_faces }
    }

    /// This template turned half a turn about the centre of its polygon's bounding box (the
    /// far side of a street faces the other way). Face `i` stays face `i`, with its rule;
    /// turning keeps the polygon counter-clockwise and every portal's walkable side on its left.
    #[must_use]
    pub fn half_turned(&self) -> Self {
        let (lo, hi) =
            self.polygon.iter().fold((Vec2::INFINITY, Vec2::NEG_INFINITY), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
        let turn = |v: &Vec2| lo + hi - *v;
        Self {
            name: format!("{}@half_turn", self.name),
            polygon: self.polygon.iter().map(turn).collect(),
            fixed: self.fixed.iter().map(|(k, p)| (k.clone(), p.iter().map(turn).collect())).collect(),
            portals: self
                .portals
                .iter()
                .map(|p| PortalSpec { a: turn(&p.a), b: turn(&p.b), pattern: p.pattern.clone() })
                .collect(),
            ..self.clone()
        }
    }

    /// The fixed obstacles as footprints (for drawing and placement).
    #[must_use]
    pub fn fixed_footprints(&self) -> Vec<(String, Footprint)> {
        self.fixed.iter().map(|(k, p)| (k.clone(), Footprint::Polygon(p.clone()))).collect()
    }
}
