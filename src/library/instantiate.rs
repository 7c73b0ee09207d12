//! Drawing a patch's inputs from its template: which pattern on which face, balanced.
//!
//! [`random_input`] draws a template's face patterns from a **finite pattern set**:
//! [`PATTERN_VARIANTS`] variants per spec, seeded by the library seed only
//! ([`seed_of_world`]), so `street_random#3` is the same edge condition in every patch of a
//! library (for one edge length), and patches are keyed (and later reused by the world) by
//! `template|pattern#variant@length±|…` (`patch_key`). Balance Σ in = Σ out holds by
//! construction for two-way patterns (each has as many crossings each way); other draws are
//! redrawn until balanced, and a template that no draw balances is an
//! [`InstantiateError::NoBalance`].

use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use crate::geom::ConvexPolygon;
use crate::patch::{GenerationConfig, PatchInput};
use crate::pattern::{Pattern, PatternError, Side};
use crate::template::{DataSet, PatchTemplate};

/// How many variants of each pattern spec a library draws from: a finite pattern set, as in
/// the book (its endless street used 10 patterns), so that patches can be reused by key.
pub const PATTERN_VARIANTS: u32 = 8;

/// Why a template could not be instantiated.
#[derive(Debug, thiserror::Error)]
pub enum InstantiateError {
    /// A face or portal pattern drawn for the template could not be generated for its edge
    /// (edge too short, too dense, invalid spec); fix the pattern spec or the template's shape.
    #[error("template `{template}`: {source}")]
    Pattern {
        /// Name of the template being instantiated.
        template: String,
        /// Why the pattern failed.
        source: PatternError,
    },
    /// A face rule of the template names a pattern the data set does not define; fix the
    /// name in the template or add the pattern spec.
    #[error("template `{template}`: unknown pattern `{name}`")]
    UnknownPattern {
        /// Name of the template being instantiated.
        template: String,
        /// The pattern name its rule gives.
        name: String,
    },
    /// 64 draws of face patterns never made Σ in = Σ out: the template's rules cannot balance
    /// (give it two-way patterns or rules that can pair up).
    #[error("template `{template}`: no draw of its face patterns balances inputs and outputs")]
    NoBalance {
        /// Name of the template being instantiated.
        template: String,
    },
    /// The template's default polygon is not a valid convex counter-clockwise polygon; fix its
    /// vertices in the data file.
    #[error("template `{template}`: {source}")]
    Polygon {
        /// Name of the template being instantiated.
        template: String,
        /// What is wrong with the polygon.
        #[source]
        source: crate::geom::PolygonError,
    },
}

/// Pattern `name`, variant `variant`, for an edge of `length` metres.
pub fn pattern(
    data: &DataSet,
    name: &str,
    variant: u32,
    length: f32,
    period: f64,
    seed: u64,
    radius: f32,
) -> Result<Pattern, PatternError> {
    let spec = data
        .patterns
        .get(name)
        .ok_or_else(|| PatternError::Invalid { name: name.to_owned(), what: "unknown pattern".into() })?;
    spec.generate(length, period, seed, variant, radius)
}

/// Draws face patterns (and portal patterns) for the template's default shape so that
/// Σ in = Σ out, seeded by `seed`. The pattern variants come from the library's finite set,
/// which depends on `world_seed` only: `street_random#3` is the same pattern in every patch
/// of a world, so patches are interchangeable by key.
pub fn random_input(
    template: &PatchTemplate,
    data: &DataSet,
    world_seed: u64,
    seed: u64,
    period: f64,
    config: &GenerationConfig,
) -> Result<PatchInput, InstantiateError> {
    let polygon = ConvexPolygon::new(template.polygon.clone())
        .map_err(|source| InstantiateError::Polygon { template: template.name.clone(), source })?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x005e_ed0f_7a11_u64.rotate_left(17));
    let r = config.limits.radius;
    let make = |name: &str, variant: u32, length: f32| {
        pattern(data, name, variant, length, period, seed_of_world(world_seed), r)
            .map_err(|source| InstantiateError::Pattern { template: template.name.clone(), source })
    };
    for _draw in 0..64 {
        let mut faces = Vec::with_capacity(polygon.len());
        let (mut ins, mut outs) = (0usize, 0usize);
        for i in 0..polygon.len() {
            let rule = template.rule(i, polygon.len());
            let name = &rule.patterns[rng.random_range(0..rule.patterns.len())];
            if !data.patterns.contains_key(name) {
                return Err(InstantiateError::UnknownPattern { template: template.name.clone(), name: name.clone() });
            }
            let reversed = rule.reversed.unwrap_or_else(|| rng.random_bool(0.5));
            let (a, b) = polygon.face(i);
            let p = make(name, rng.random_range(0..PATTERN_VARIANTS), a.distance(b))?;
            let (left, right) = (p.count_toward(Side::Left), p.count_toward(Side::Right));
            let (i_n, o_n) = if reversed { (right, left) } else { (left, right) };
            ins += i_n;
            outs += o_n;
            faces.push((p, reversed));
        }
        let mut portals = Vec::with_capacity(template.portals.len());
        for spec in &template.portals {
            let p = make(&spec.pattern, rng.random_range(0..PATTERN_VARIANTS), spec.a.distance(spec.b))?;
            ins += p.count_toward(Side::Left);
            outs += p.count_toward(Side::Right);
            portals.push(p);
        }
        if ins == outs {
            return Ok(PatchInput { polygon, faces, portals, seed: rng.random() });
        }
    }
    Err(InstantiateError::NoBalance { template: template.name.clone() })
}

/// Patterns are shared by the whole library: their seed depends on the library seed only.
#[must_use]
pub fn seed_of_world(seed: u64) -> u64 {
    seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ 0x0c0f_fee0
}
