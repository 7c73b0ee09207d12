//! World recipes: the book's *template map* for the endless street (which patch template
//! stands where, and which pattern lies on each kind of edge), read from RON.
//!
//! `templates/worlds/endless_street.ron` names, per row across the street, the template of a
//! cross-street column and the weighted templates of a lot column; `block` is the repeating
//! sequence of column kinds; `edges` gives the pattern spec on the edge between two templates
//! along an axis (`Across`: between rows, `Along`: between columns); `outer` the spec on the
//! band's long sides. A row marked `half_turn` (the south row) uses its templates turned half
//! a turn (`PatchTemplate::half_turned`, a template named `building@half_turn`), so world =
//! origin + local everywhere downstream: no rotation is ever applied at run time.
//!
//! **Σ in = Σ out by construction.** The loader refuses any pattern that is not two-way
//! balanced (as many crossings toward each side: `PatternSpec::counts`), for edges and doors
//! alike. Every face of every patch then has as many inputs as outputs, whatever the
//! orientation, so every patch is balanced without drawing or checking anything per cell.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::library::PATTERN_VARIANTS;
use crate::limits::{PERIOD_MAX, PERIOD_MIN};
use crate::ron_file;
use crate::template::{DataSet, LoadError};

/// The recipe shipped with the project (`templates/worlds/endless_street.ron`).
pub const ENDLESS_STREET: (&str, &str) =
    ("templates/worlds/endless_street.ron", include_str!("../../templates/worlds/endless_street.ron"));

/// What a column of the street is: a cross street or a lot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
pub enum ColumnKind {
    /// A cross-street column: each row holds its `cross` template.
    Cross,
    /// A lot column: each row draws one of its `lots` templates by weight.
    Lot,
}

/// Whether an edge separates two rows (walkers cross it going across the street) or two
/// columns (going along it).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
pub enum Axis {
    /// An edge between two rows (parallel to the street): walkers cross it going across.
    Across,
    /// An edge between two columns (across the street): walkers cross it going along.
    Along,
}

/// One row of cells along the street.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RowRecipe {
    /// The row's name in error messages ("south buildings").
    pub name: String,
    /// The row's templates are turned half a turn (the south side faces north).
    #[serde(default)]
    pub half_turn: bool,
    /// Template of the row's cells in a cross-street column.
    pub cross: String,
    /// Templates of the row's lots, with weights.
    pub lots: Vec<(String, f32)>,
}

/// The pattern on the edges between two templates (unordered) along one axis.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EdgeRule {
    /// Which edges the rule covers: between rows or between columns.
    pub axis: Axis,
    /// The two templates (recipe names, unturned) on either side, in either order.
    pub between: (String, String),
    /// The pattern spec on those edges; it must be two-way balanced.
    pub pattern: String,
}

/// A world grown bottom-up: an infinite street of square cells (`templates/worlds/*.ron`).
/// Unknown fields are refused here and in the types it holds, so a misspelt optional field is
/// an error rather than a silent default.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StreetRecipe {
    /// The recipe's name; part of the layout's fingerprint, so a renamed recipe gets patches of its own.
    pub name: String,
    /// Free text for whoever reads the file; the world does not use it.
    #[serde(default)]
    pub description: String,
    /// Side of a cell (and of every template's square), metres.
    pub cell_size: f32,
    /// The world's period π, seconds.
    pub period: f64,
    /// Variants per pattern spec the world draws from (a finite set: patches repeat by key).
    pub variants: u32,
    /// The repeating sequence of column kinds.
    pub block: Vec<ColumnKind>,
    /// Rows from south (y = 0) to north.
    pub rows: Vec<RowRecipe>,
    /// The pattern on each kind of inner edge; every pair of templates that can meet needs one.
    pub edges: Vec<EdgeRule>,
    /// Pattern on a template's face on the band's two long sides.
    pub outer: Vec<(String, String)>,
    /// How walkers vary their motion along the street (the book's behaviour stage).
    #[serde(default)]
    pub behaviour: BehaviourRecipe,
}

/// Largest weight of a lot or a behaviour (weights are relative; this only keeps sums finite).
pub const MAX_WEIGHT: f32 = 1000.0;
/// Largest cell of a street, metres.
pub const MAX_CELL_SIZE: f32 = 1000.0;
/// Most columns in a recipe's repeating block.
pub const MAX_BLOCK: usize = 1024;

/// The behaviours a walker's arms may show while it walks (the walk cycle itself follows the
/// trajectory's speed): the vocabulary recipes may name, mapped to motion kits by the crowd.
pub const BEHAVIOURS: [&str; 4] = ["free", "pockets", "phone", "phone_pocket"];

/// The behaviour stage: at a hand-off (and only there) a walker draws a new behaviour with
/// probability `change`, from `weights`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BehaviourRecipe {
    /// Probability, per hand-off, that the walker draws its behaviour anew.
    pub change: f32,
    /// (behaviour of [`BEHAVIOURS`], weight): how often each is drawn.
    pub weights: Vec<(String, f32)>,
}

impl Default for BehaviourRecipe {
    fn default() -> Self {
        Self {
            change: 0.2,
            weights: vec![
                ("free".into(), 0.6),
                ("pockets".into(), 0.15),
                ("phone".into(), 0.15),
                ("phone_pocket".into(), 0.1),
            ],
        }
    }
}

impl BehaviourRecipe {
    fn validate(&self) -> Result<(), String> {
        if !(0.0..=1.0).contains(&self.change) {
            return Err(format!(
                "field `behaviour.change` = {} is out of range: it must be a probability in [0, 1]",
                self.change
            ));
        }
        for (name, weight) in &self.weights {
            if !BEHAVIOURS.contains(&name.as_str()) {
                return Err(format!("behaviour `{name}` is unknown; use one of {BEHAVIOURS:?}"));
            }
            if !(weight.is_finite() && (0.0..=MAX_WEIGHT).contains(weight)) {
                return Err(format!(
                    "field `behaviour.weights` (`{name}`) = {weight} is out of range: a weight is in [0, {MAX_WEIGHT}]"
                ));
            }
        }
        if self.weights.iter().map(|w| w.1).sum::<f32>() <= 0.0 {
            return Err("behaviour.weights must name at least one behaviour with a positive weight".into());
        }
        Ok(())
    }
}

impl StreetRecipe {
    /// The shipped endless street.
    ///
    /// # Panics
    /// Never for the shipped file (a test loads it); the error path exists for edited copies.
    pub fn endless_street(data: &DataSet) -> Result<Self, LoadError> {
        Self::parse(Path::new(ENDLESS_STREET.0), ENDLESS_STREET.1, data)
    }

    /// Reads a recipe file and checks it against `data`.
    pub fn load(path: &Path, data: &DataSet) -> Result<Self, LoadError> {
        Self::parse(path, &ron_file::read_text(path)?, data)
    }

    /// Parses `text` (from `path`, for messages) and checks it against `data`.
    pub fn parse(path: &Path, text: &str, data: &DataSet) -> Result<Self, LoadError> {
        let recipe: Self = ron_file::parse(path, text, "see templates/worlds/endless_street.ron for a working recipe")?;
        recipe.validate(data).map_err(|message| LoadError::Invalid { path: PathBuf::from(path), message })?;
        Ok(recipe)
    }

    /// Templates a row may hold in a column of `kind`.
    #[must_use]
    pub fn templates_of(&self, row: usize, kind: ColumnKind) -> Vec<&str> {
        let r = &self.rows[row];
        match kind {
            ColumnKind::Cross => vec![r.cross.as_str()],
            ColumnKind::Lot => r.lots.iter().map(|(t, _)| t.as_str()).collect(),
        }
    }

    /// The edge rule's pattern between templates `a` and `b` along `axis`.
    #[must_use]
    pub fn edge_pattern(&self, axis: Axis, a: &str, b: &str) -> Option<&str> {
        self.edges
            .iter()
            .find(|e| {
                e.axis == axis && ((e.between.0 == a && e.between.1 == b) || (e.between.0 == b && e.between.1 == a))
            })
            .map(|e| e.pattern.as_str())
    }

    /// The pattern on `template`'s outer face.
    #[must_use]
    pub fn outer_pattern(&self, template: &str) -> Option<&str> {
        self.outer.iter().find(|(t, _)| t == template).map(|(_, p)| p.as_str())
    }

    /// Everything a layout relies on: names resolve, weights and sizes are sane, every pattern
    /// is two-way balanced (the Σ in = Σ out argument), and every pair of templates that can
    /// meet has an edge rule.
    fn validate(&self, data: &DataSet) -> Result<(), String> {
        self.behaviour.validate()?;
        if !(self.cell_size.is_finite() && (2.0..=MAX_CELL_SIZE).contains(&self.cell_size)) {
            return Err(format!(
                "field `cell_size` = {} is out of range: it must be in [2, {MAX_CELL_SIZE}] m",
                self.cell_size
            ));
        }
        if !(self.period.is_finite() && (PERIOD_MIN..=PERIOD_MAX).contains(&self.period)) {
            return Err(format!(
                "field `period` = {} is out of range: it must be in [{PERIOD_MIN}, {PERIOD_MAX}] s",
                self.period
            ));
        }
        if !(1..=PATTERN_VARIANTS).contains(&self.variants) {
            return Err(format!(
                "field `variants` = {} is out of range: it must be in 1..={PATTERN_VARIANTS}",
                self.variants
            ));
        }
        if !(1..=MAX_BLOCK).contains(&self.block.len()) {
            return Err(format!("field `block`: {} columns; it needs 1 to {MAX_BLOCK}", self.block.len()));
        }
        if !(1..=255).contains(&self.rows.len()) {
            return Err(format!("field `rows`: {} rows; it needs 1 to 255", self.rows.len()));
        }
        for (j, row) in self.rows.iter().enumerate() {
            if row.lots.is_empty() {
                return Err(format!("field `rows[{j}].lots` (`{}`): no lot; name at least one", row.name));
            }
            if let Some((t, w)) = row.lots.iter().find(|(_, w)| !(w.is_finite() && *w > 0.0 && *w <= MAX_WEIGHT)) {
                return Err(format!(
                    "field `rows[{j}].lots` (`{}`), lot `{t}`: weight {w} is out of range (0, {MAX_WEIGHT}]",
                    row.name
                ));
            }
            for kind in [ColumnKind::Cross, ColumnKind::Lot] {
                for t in self.templates_of(j, kind) {
                    let template = data.template(t).map_err(|e| format!("row {j} (`{}`): {e}", row.name))?;
                    let side = self.cell_size;
                    let square = [(0.0, 0.0), (side, 0.0), (side, side), (0.0, side)];
                    let fits = template.polygon.len() == 4
                        && template.polygon.iter().zip(square).all(|(v, (x, y))| v.x == x && v.y == y);
                    if !fits {
                        return Err(format!("template `{t}` is not the {side} m square a street cell is"));
                    }
                }
            }
        }
        let balanced = |name: &str| -> Result<(), String> {
            let spec = data.patterns.get(name).ok_or_else(|| format!("unknown pattern `{name}`"))?;
            let (left, right) = spec.counts();
            if left == right {
                Ok(())
            } else {
                Err(format!(
                    "pattern `{name}` crosses {left} one way and {right} the other: street edges must be two-way balanced"
                ))
            }
        };
        for e in &self.edges {
            balanced(&e.pattern)?;
        }
        // Doors too: every face of every patch, portals included, must balance.
        for (j, _) in self.rows.iter().enumerate() {
            for kind in [ColumnKind::Cross, ColumnKind::Lot] {
                for t in self.templates_of(j, kind) {
                    for portal in &data.template(t)?.portals {
                        balanced(&portal.pattern)?;
                    }
                }
            }
        }
        for (t, p) in &self.outer {
            data.template(t).map_err(|e| format!("outer: {e}"))?;
            balanced(p)?;
        }
        // Every pair that can meet has a rule.
        let n = self.block.len();
        for j in 0..self.rows.len() {
            for c in 0..n {
                let (here, next) = (self.block[c], self.block[(c + 1) % n]);
                for a in self.templates_of(j, here) {
                    for b in self.templates_of(j, next) {
                        if self.edge_pattern(Axis::Along, a, b).is_none() {
                            return Err(format!("no `Along` edge rule between `{a}` and `{b}` (row {j})"));
                        }
                    }
                    if j + 1 < self.rows.len() {
                        for b in self.templates_of(j + 1, here) {
                            if self.edge_pattern(Axis::Across, a, b).is_none() {
                                return Err(format!(
                                    "no `Across` edge rule between `{a}` and `{b}` (rows {j}, {})",
                                    j + 1
                                ));
                            }
                        }
                    }
                    if (j == 0 || j + 1 == self.rows.len()) && self.outer_pattern(a).is_none() {
                        return Err(format!("no `outer` pattern for `{a}` (row {j})"));
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_recipe_loads() {
        let data = DataSet::embedded().unwrap();
        let r = StreetRecipe::endless_street(&data).unwrap();
        assert_eq!(r.rows.len(), 4);
        assert_eq!(r.cell_size, 8.0);
        assert_eq!(r.period, 10.0);
    }

    #[test]
    fn missing_rule_and_syntax_errors_are_reported_with_a_place() {
        let data = DataSet::embedded().unwrap();
        let text =
            ENDLESS_STREET.1.replace(r#"(axis: Along, between: ("street", "street"), pattern: "lanes_two_way"),"#, "");
        let e = StreetRecipe::parse(Path::new("x.ron"), &text, &data).unwrap_err().to_string();
        assert!(e.contains("no `Along` edge rule between `street` and `street`"), "{e}");
        let e = StreetRecipe::parse(Path::new("x.ron"), "StreetRecipe(name: 3)", &data).unwrap_err().to_string();
        assert!(e.starts_with("x.ron:1:"), "{e}");
        let text = ENDLESS_STREET.1.replace(
            "\"street_sparse\"),\n        (axis: Across, between: (\"street\", \"crossing\")",
            "\"one_way_left\"),\n        (axis: Across, between: (\"street\", \"crossing\")",
        );
        let e = StreetRecipe::parse(Path::new("x.ron"), &text, &data).unwrap_err().to_string();
        assert!(e.contains("two-way balanced"), "{e}");
    }
}
