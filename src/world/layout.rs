//! The endless street's layout: a pure function from (recipe, seed, cell) to the patch input
//! that stands there — template, face patterns, orientation, neighbours — and its library key.
//!
//! Nothing here depends on which cells were asked before or on threads: a cell's plan reads
//! only the seed, the recipe and the cell's (and its neighbours') coordinates. Its template
//! (lot weights drawn with `seed::mix(seed, cell)`), and per face the neighbour across it, the
//! spec from the rule of the two templates, the variant `mix(seed, edge midpoint) mod
//! variants` (doors: `mix(seed, cell, door)`) and the orientation: the canonical direction is
//! the first of the two faces' rules that fixes one, else +x / +y; both cells reach the same
//! answer, and two rules fixing opposite directions are an error. So both sides of an edge
//! hold the *same* `Pattern`, the neighbour's outputs are this cell's inputs by construction,
//! and a cell's patch depends on nothing visited before it.
//!
//! The key is `input_key`, the `patch_key` of the patch it will generate (template + each
//! face's pattern id and orientation + portals), and the patch's seed is
//! `mix(seed, hash(key))`: a patch is a function of its key, so one patch serves every cell
//! with that key.

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex};

use glam::{DVec2, Vec2};

use super::error::WorldError;
use super::recipe::{Axis, ColumnKind, StreetRecipe};
use crate::geom::ConvexPolygon;
use crate::library::{input_key, pattern, seed_of_world};
use crate::patch::{GenerationConfig, PatchInput};
use crate::pattern::{Pattern, stable_hash};
use crate::seed::mix;
use crate::template::{DataSet, PatchTemplate};

/// A cell of the street: column (any integer, along x) and row (across, from the south).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct CellId {
    /// Column: the cell spans x from `col · cell_size` to `(col + 1) · cell_size` metres.
    pub col: i64,
    /// Row across the street, 0 the southernmost, below [`StreetLayout::rows`].
    pub row: u32,
}

impl CellId {
    /// A stable 64-bit id (for walker bookkeeping and exports).
    #[must_use]
    pub fn key(self) -> u64 {
        (self.col as u64).wrapping_shl(8) ^ u64::from(self.row)
    }
}

/// What stands in a cell: everything needed to generate (or look up) its patch and to link it.
#[derive(Clone, Debug)]
pub struct CellPlan {
    /// The cell planned.
    pub cell: CellId,
    /// The template (turned when its row is): `template.name` is what the patch records.
    pub template: Arc<PatchTemplate>,
    /// The recipe's name of the template (unturned), which edge rules speak of.
    pub base: String,
    /// The patch input: local polygon, each face's pattern and orientation, portals, and the
    /// seed derived from the key.
    pub input: PatchInput,
    /// Library key ([`crate::library::input_key`]).
    pub key: String,
    /// World position of the patch's local origin (the cell's south-west corner).
    pub origin: DVec2,
    /// Per polygon face: the neighbouring cell and its face on the same edge (`None`: the
    /// band's outer side).
    pub neighbours: Vec<Option<(CellId, u16)>>,
}

// Tags keep the seeds of different choices apart.
const LOT_TAG: u64 = 0x1075;
const EDGE_TAG: u64 = 0xed9e;
const DOOR_TAG: u64 = 0xd002;
const PATCH_TAG: u64 = 0x9a7c;

/// The endless street of one recipe and seed.
#[derive(Debug)]
pub struct StreetLayout {
    /// The street's recipe: rows, block of columns, edge rules, period, cell size.
    pub recipe: StreetRecipe,
    /// Patterns and templates the recipe names.
    pub data: Arc<DataSet>,
    /// The world seed: every lot, pattern variant and patch seed is drawn from it.
    pub seed: u64,
    /// Walker limits, phase step and solver settings every patch is generated with.
    pub config: GenerationConfig,
    /// Every template the recipe uses, turned where its row is, by (name, turned).
    templates: BTreeMap<(String, bool), Arc<PatchTemplate>>,
    /// Patterns are pure functions of (spec, variant, length); cached because every cell asks.
    patterns: Mutex<HashMap<(String, u32, u32), Pattern>>,
}

impl StreetLayout {
    /// A layout of `recipe` (already validated against `data`) for `seed`.
    pub fn new(
        recipe: StreetRecipe,
        data: Arc<DataSet>,
        seed: u64,
        config: GenerationConfig,
    ) -> Result<Self, WorldError> {
        let mut templates = BTreeMap::new();
        for (j, row) in recipe.rows.iter().enumerate() {
            for kind in [ColumnKind::Cross, ColumnKind::Lot] {
                for name in recipe.templates_of(j, kind) {
                    let t = data.template(name).map_err(WorldError::Recipe)?;
                    let t = if row.half_turn { t.half_turned() } else { t.clone() };
                    templates.insert((name.to_owned(), row.half_turn), Arc::new(t));
                }
            }
        }
        Ok(Self { recipe, data, seed, config, templates, patterns: Mutex::new(HashMap::new()) })
    }

    /// A fingerprint of everything a patch of this layout depends on besides its key.
    #[must_use]
    pub fn fingerprint(&self) -> u64 {
        let settings =
            format!("{}|{}|{:?}|{:?}", self.recipe.name, self.recipe.period, self.config, self.recipe.variants);
        mix(self.seed, stable_hash(settings.as_bytes()))
    }

    /// Number of rows across the street.
    #[must_use]
    pub fn rows(&self) -> u32 {
        self.recipe.rows.len() as u32
    }

    /// Side of a cell, metres.
    #[must_use]
    pub fn cell_size(&self) -> f64 {
        f64::from(self.recipe.cell_size)
    }

    /// The column holding world coordinate `x`.
    #[must_use]
    pub fn column_at(&self, x: f64) -> i64 {
        (x / self.cell_size()).floor() as i64
    }

    /// The recipe's template name in `cell`, and whether its row turns it.
    #[must_use]
    pub fn template_name(&self, cell: CellId) -> (&str, bool) {
        let block = &self.recipe.block;
        let kind = block[cell.col.rem_euclid(block.len() as i64) as usize];
        let row = &self.recipe.rows[cell.row as usize];
        let name = match kind {
            ColumnKind::Cross => row.cross.as_str(),
            ColumnKind::Lot => {
                let total: f32 = row.lots.iter().map(|(_, w)| w).sum();
                let u = (mix(self.seed ^ LOT_TAG, cell.key()) >> 11) as f64 / (1u64 << 53) as f64;
                let mut acc = 0.0;
                let mut pick = row.lots[row.lots.len() - 1].0.as_str();
                for (t, w) in &row.lots {
                    acc += f64::from(*w / total);
                    if u < acc {
                        pick = t;
                        break;
                    }
                }
                pick
            }
        };
        (name, row.half_turn)
    }

    fn template(&self, cell: CellId) -> (&str, &Arc<PatchTemplate>) {
        let (name, turned) = self.template_name(cell);
        // Present by construction: `new` turned every template the recipe names.
        (name, &self.templates[&(name.to_owned(), turned)])
    }

    fn origin(&self, cell: CellId) -> DVec2 {
        DVec2::new(cell.col as f64, f64::from(cell.row)) * self.cell_size()
    }

    /// World endpoints of every polygon face of `cell`'s template.
    fn faces(&self, cell: CellId) -> Vec<(DVec2, DVec2)> {
        let (_, t) = self.template(cell);
        let o = self.origin(cell);
        let n = t.polygon.len();
        (0..n).map(|i| (o + t.polygon[i].as_dvec2(), o + t.polygon[(i + 1) % n].as_dvec2())).collect()
    }

    /// The cell across face `(a, b)` of a cell, and its face on that edge.
    fn across(&self, a: DVec2, b: DVec2) -> Option<(CellId, u16)> {
        let mid = (a + b) * 0.5;
        let outward = (b - a).perp() * -1.0 / (b - a).length().max(1e-9);
        let probe = mid + outward * (self.cell_size() * 0.5);
        let row = (probe.y / self.cell_size()).floor();
        if row < 0.0 || row >= f64::from(self.rows()) {
            return None;
        }
        let cell = CellId { col: self.column_at(probe.x), row: row as u32 };
        let k = self.faces(cell).iter().position(|(c, d)| c.distance(b) < 1e-6 && d.distance(a) < 1e-6)?;
        Some((cell, k as u16))
    }

    fn pattern(&self, name: &str, variant: u32, length: f32) -> Result<Pattern, WorldError> {
        let id = (name.to_owned(), variant, length.to_bits());
        if let Some(p) = self.patterns.lock().map_err(|_| WorldError::Poisoned)?.get(&id) {
            return Ok(p.clone());
        }
        let p = pattern(
            &self.data,
            name,
            variant,
            length,
            self.recipe.period,
            seed_of_world(self.seed),
            self.config.limits.radius,
        )
        .map_err(|source| WorldError::Pattern { name: name.to_owned(), source })?;
        self.patterns.lock().map_err(|_| WorldError::Poisoned)?.insert(id, p.clone());
        Ok(p)
    }

    /// The plan of `cell`: a pure function of the seed, the recipe and the cell.
    pub fn plan(&self, cell: CellId) -> Result<CellPlan, WorldError> {
        if cell.row >= self.rows() {
            return Err(WorldError::Recipe(format!("row {} is outside the street's {} rows", cell.row, self.rows())));
        }
        let (base, template) = self.template(cell);
        let (base, template) = (base.to_owned(), Arc::clone(template));
        let faces = self.faces(cell);
        let n = faces.len();
        let mut patterns = Vec::with_capacity(n);
        let mut neighbours = Vec::with_capacity(n);
        for (i, &(a, b)) in faces.iter().enumerate() {
            let across = self.across(a, b);
            let axis = if (a.y - b.y).abs() < 1e-9 { Axis::Across } else { Axis::Along };
            let mine = template.rule(i, n).reversed;
            let (name, theirs) = match across {
                Some((other, k)) => {
                    let (other_base, other_t) = self.template(other);
                    let name = self.recipe.edge_pattern(axis, &base, other_base).ok_or_else(|| {
                        WorldError::Recipe(format!("no {axis:?} edge rule between `{base}` and `{other_base}`"))
                    })?;
                    (name, other_t.rule(usize::from(k), other_t.polygon.len()).reversed)
                }
                None => {
                    let name = self
                        .recipe
                        .outer_pattern(&base)
                        .ok_or_else(|| WorldError::Recipe(format!("no outer pattern for `{base}`")))?;
                    (name, None)
                }
            };
            // The pattern's canonical direction: the first face rule that fixes one, else +x
            // / +y. Both cells of an edge reach the same answer.
            let walk = b - a;
            let canonical = match (mine, theirs) {
                (Some(r), _) => {
                    if r {
                        -walk
                    } else {
                        walk
                    }
                }
                (None, Some(r)) => {
                    if r {
                        walk
                    } else {
                        -walk
                    }
                }
                (None, None) => {
                    if axis == Axis::Across {
                        DVec2::X
                    } else {
                        DVec2::Y
                    }
                }
            };
            let reversed = canonical.dot(walk) < 0.0;
            if let Some(r) = theirs
                && r == reversed
            {
                return Err(WorldError::Recipe(format!(
                    "cell {cell:?} face {i}: the templates on both sides of the edge fix opposite orientations"
                )));
            }
            let mid = (a + b) * 0.5;
            let edge = mix(
                mix(self.seed ^ EDGE_TAG, (mid.x * 2.0).round() as i64 as u64),
                (mid.y * 2.0).round() as i64 as u64,
            );
            let variant = (edge % u64::from(self.recipe.variants)) as u32;
            patterns.push((self.pattern(name, variant, a.distance(b) as f32)?, reversed));
            neighbours.push(across);
        }
        let mut portals = Vec::with_capacity(template.portals.len());
        for (p, spec) in template.portals.iter().enumerate() {
            let variant =
                (mix(mix(self.seed ^ DOOR_TAG, cell.key()), p as u64) % u64::from(self.recipe.variants)) as u32;
            portals.push(self.pattern(&spec.pattern, variant, spec.a.distance(spec.b))?);
        }
        let polygon = ConvexPolygon::new(template.polygon.clone())
            .map_err(|e| WorldError::Recipe(format!("template `{}`: {e}", template.name)))?;
        let mut input = PatchInput { polygon, faces: patterns, portals, seed: 0 };
        let key = input_key(&template.name, &input);
        // The patch is a function of its key (and the world seed) only: that is what lets
        // the library hand the same patch to every cell with this key.
        input.seed = mix(self.seed ^ PATCH_TAG, stable_hash(key.as_bytes()));
        Ok(CellPlan { cell, template, base, input, key, origin: self.origin(cell), neighbours })
    }

    /// Local position of a world point in `cell` (for tests and tools).
    #[must_use]
    pub fn local(&self, cell: CellId, world: DVec2) -> Vec2 {
        (world - self.origin(cell)).as_vec2()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout(seed: u64) -> StreetLayout {
        let data = Arc::new(DataSet::embedded().unwrap());
        let recipe = StreetRecipe::endless_street(&data).unwrap();
        StreetLayout::new(recipe, data, seed, GenerationConfig::default()).unwrap()
    }

    #[test]
    fn neighbours_are_mutual_and_share_the_pattern() {
        let l = layout(7);
        for col in -20..20 {
            for row in 0..l.rows() {
                let cell = CellId { col, row };
                let plan = l.plan(cell).unwrap();
                for (i, n) in plan.neighbours.iter().enumerate() {
                    let (a, b) = plan.input.polygon.face(i);
                    // The face's outward side, in world y: only the band's two long sides are open.
                    let outward_y = plan.origin.y + f64::from((a + b).y * 0.5) + f64::from(-(b - a).perp().y);
                    let outside = outward_y < 0.0 || outward_y > l.cell_size() * f64::from(l.rows());
                    let Some((other, k)) = *n else {
                        assert!(outside, "{cell:?} face {i} has no neighbour but faces inward");
                        continue;
                    };
                    assert!(!outside, "{cell:?} face {i} faces out of the band but has a neighbour");
                    let theirs = l.plan(other).unwrap();
                    assert_eq!(theirs.neighbours[usize::from(k)], Some((cell, i as u16)));
                    let (p, r) = &plan.input.faces[i];
                    let (q, s) = &theirs.input.faces[usize::from(k)];
                    assert_eq!(p, q, "{cell:?} face {i}");
                    assert_ne!(r, s, "the two sides walk the edge in opposite directions");
                }
            }
        }
    }

    #[test]
    fn about_three_quarters_of_the_side_cells_are_buildings() {
        let l = layout(1);
        let (mut buildings, mut side) = (0, 0);
        for col in 0..800 {
            for row in [0, l.rows() - 1] {
                side += 1;
                buildings += usize::from(l.template_name(CellId { col, row }).0 == "building");
            }
        }
        let share = buildings as f64 / f64::from(side);
        assert!((0.68..0.82).contains(&share), "{share}");
    }

    #[test]
    fn plans_are_pure_functions_of_seed_and_cell() {
        let (a, b) = (layout(3), layout(3));
        for col in [-1_000_000_i64, -3, 0, 5, 1_250_000] {
            let cell = CellId { col, row: 1 };
            // Ask b about other cells first: nothing is remembered that changes the answer.
            let _ = b.plan(CellId { col: col + 1, row: 2 }).unwrap();
            assert_eq!(a.plan(cell).unwrap().key, b.plan(cell).unwrap().key);
        }
        assert_ne!(
            layout(3).plan(CellId { col: 1, row: 1 }).unwrap().input.seed,
            layout(4).plan(CellId { col: 1, row: 1 }).unwrap().input.seed
        );
    }
}
