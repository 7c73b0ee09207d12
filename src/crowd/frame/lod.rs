//! The LOD selector (book 7.3.2, the first stage of Fig. 7.4): frustum-culls patches, scores
//! the visible ones for a level of simulation (LOS) and every human in them for a level of
//! detail (LOD) from distance and eccentricity, with hysteresis against popping, and sorts the
//! humans into slots by template → representation → appearance set (book Algorithm 7.1), so
//! every later stage walks contiguous groups and the renderer issues one draw per group.
//!
//! Pure and allocation-free once warm: all buffers live in [`LodSelector`] and [`Slots`] and
//! are reused frame after frame (counting sort, no `Vec` grows after the first frames).

use std::ops::Range;

use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

use super::frustum::Frustum;

/// Deformable mesh LODs a template may have (the body meshes' LOD count).
pub const DEFORMABLE_LODS: usize = 4;

/// Levels of representation, finest first: deformable LOD 0–3, rigid, impostor.
pub const LEVELS: usize = DEFORMABLE_LODS + 2;

/// The level of a human that is not drawn (beyond the impostors' range).
const HIDDEN: u8 = LEVELS as u8;

/// How a human is drawn (book 7.2).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Representation {
    /// Skinned on the GPU; the mesh LOD (0 = finest).
    Deformable(u8),
    /// Pre-deformed keyframes.
    Rigid,
    /// Two triangles with baked normal and UV atlases.
    Impostor,
}

impl Representation {
    /// 0..[`LEVELS`], finest first.
    #[must_use]
    pub fn level(self) -> u8 {
        match self {
            Self::Deformable(l) => l.min(DEFORMABLE_LODS as u8 - 1),
            Self::Rigid => DEFORMABLE_LODS as u8,
            Self::Impostor => DEFORMABLE_LODS as u8 + 1,
        }
    }

    /// The representation of a level; levels past the last are impostors.
    #[must_use]
    pub fn from_level(level: u8) -> Self {
        match level {
            l if usize::from(l) < DEFORMABLE_LODS => Self::Deformable(l),
            l if usize::from(l) == DEFORMABLE_LODS => Self::Rigid,
            _ => Self::Impostor,
        }
    }
}

/// LOD thresholds, metres of *score* (distance scaled up by eccentricity).
///
/// A human whose score is below `deformable[i]` uses deformable LOD `i` (the first such `i`);
/// then rigid below `rigid`, impostor below `impostor`, and beyond it is not drawn. Fewer
/// deformable thresholds than mesh LODs leave the coarser mesh LODs unused; a `rigid` threshold
/// not above the last deformable one skips the rigid tier (likewise impostors), so "all rigid"
/// is `deformable: [], rigid: ∞`, and "all impostors" `deformable: [], rigid: 0, impostor: ∞`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LodConfig {
    /// Upper score of each deformable mesh LOD, metres, finest first, non-decreasing; at most [`DEFORMABLE_LODS`].
    pub deformable: Vec<f32>,
    /// Upper score of the rigid tier, metres (∞ allowed).
    pub rigid: f32,
    /// Upper score of the impostor tier, metres (∞ allowed); beyond it a human is not drawn.
    pub impostor: f32,
    /// Half-width of the dead band around each threshold, metres: a human keeps its level
    /// until its score leaves the band, so one walking along a threshold does not flicker.
    pub hysteresis: f32,
    /// Score = distance · (1 + eccentricity · e), e ∈ [0, 1] the eccentricity from the middle of
    /// the screen (book 7.3.2): max(|x|, |y|) in normalised device coordinates, 1 at the
    /// screen's edge and beyond or behind: people at the edge of the screen get coarser sooner.
    pub eccentricity: f32,
    /// LOS thresholds (score, metres) of visible patches; invisible patches get the lowest LOS.
    pub los: Vec<f32>,
}

impl Default for LodConfig {
    fn default() -> Self {
        Self {
            deformable: vec![6.0, 10.0, 15.0, 20.0],
            rigid: 40.0,
            impostor: 400.0,
            hysteresis: 0.5,
            eccentricity: 0.5,
            los: vec![20.0, 60.0],
        }
    }
}

/// Why an [`LodConfig`] is refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LodConfigError {
    #[error("{what} = {value} must be a number ≥ 0 (∞ allowed for thresholds)")]
    Negative { what: &'static str, value: f32 },
    #[error("{count} deformable thresholds given; at most {max} (one per mesh LOD)")]
    TooManyLods { count: usize, max: usize },
    #[error("thresholds must not decrease: {what}")]
    Decreasing { what: String },
}

impl LodConfig {
    /// Checks the thresholds: non-negative, non-decreasing, at most [`DEFORMABLE_LODS`].
    pub fn validate(&self) -> Result<(), LodConfigError> {
        if self.deformable.len() > DEFORMABLE_LODS {
            return Err(LodConfigError::TooManyLods { count: self.deformable.len(), max: DEFORMABLE_LODS });
        }
        let finite = [("hysteresis", self.hysteresis), ("eccentricity", self.eccentricity)];
        for (what, value) in finite {
            if !(value.is_finite() && value >= 0.0) {
                return Err(LodConfigError::Negative { what, value });
            }
        }
        let mut prev = 0.0f32;
        let all = self.deformable.iter().chain(&self.los).copied().chain([self.rigid, self.impostor]);
        for value in all {
            if value.is_nan() || value < 0.0 {
                return Err(LodConfigError::Negative { what: "threshold", value });
            }
        }
        for (i, &d) in self.deformable.iter().enumerate() {
            if d < prev {
                return Err(LodConfigError::Decreasing { what: format!("deformable[{i}] = {d} < {prev}") });
            }
            prev = d;
        }
        for w in self.los.windows(2) {
            if w[1] < w[0] {
                return Err(LodConfigError::Decreasing { what: format!("los {} then {}", w[0], w[1]) });
            }
        }
        Ok(())
    }

    /// Upper score of each level (non-decreasing; unused levels get their predecessor's).
    fn uppers(&self) -> [f32; LEVELS] {
        let mut u = [0.0f32; LEVELS];
        let mut prev = 0.0f32;
        for (i, slot) in u.iter_mut().enumerate().take(DEFORMABLE_LODS) {
            prev = self.deformable.get(i).copied().unwrap_or(prev).max(prev);
            *slot = prev;
        }
        prev = self.rigid.max(prev);
        u[DEFORMABLE_LODS] = prev;
        u[DEFORMABLE_LODS + 1] = self.impostor.max(prev);
        u
    }
}

/// The camera as the selector sees it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// Camera position, metres, relative to the render origin.
    pub eye: Vec3,
    /// Projection × view matrix: the frustum to cull with and the screen for eccentricity.
    pub view_proj: Mat4,
}

/// A body entity (book 7.3.1): what every frame needs of one human. Positions are relative to
/// the render origin (f32 near the camera; the world keeps f64 offsets).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
pub struct Body {
    /// Feet position, metres.
    pub position: Vec3,
    /// Facing, radians about +Y; 0 faces +Z.
    pub heading: f32,
    /// Template index.
    pub template: u16,
    /// Appearance set index within its template.
    pub appearance: u16,
    /// Motion kit id: which skeletal, rigid and impostor animation it plays.
    pub kit: u32,
    /// Seconds into the animation.
    pub time: f32,
    /// Bit i: wears the template's i-th accessory mount (hat, glasses, backpack). Drawn on
    /// deformable and rigid meshes; impostors do not carry them.
    #[serde(default)]
    pub accessories: u8,
}

/// A patch as the selector sees it: a bounding sphere and its bodies (a contiguous range of
/// the body array).
#[derive(Clone, Debug, PartialEq)]
pub struct PatchCell {
    /// Centre of the bounding sphere, metres, relative to the render origin.
    pub centre: Vec3,
    /// Radius of the bounding sphere, metres.
    pub radius: f32,
    /// The patch's bodies: indices into the body array.
    pub bodies: Range<u32>,
}

/// One slot: humans of the same template, representation and appearance set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SlotGroup {
    /// Template index.
    pub template: u16,
    /// How its humans are drawn.
    pub representation: Representation,
    /// Appearance set index within the template.
    pub appearance: u16,
    /// Range in [`Slots::order`].
    pub start: u32,
    /// Number of humans.
    pub len: u32,
}

/// The selector's two lists (book 7.3.2): humans sorted by template → LOD → appearance, and
/// the occupied patches sorted by LOS.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Slots {
    /// Body indices, grouped.
    pub order: Vec<u32>,
    /// The slot groups by (template, level, appearance) ascending; their ranges tile `order`.
    pub groups: Vec<SlotGroup>,
    /// Occupied patches (index, LOS) sorted by LOS; invisible ones last with LOS = `los.len()`.
    pub cells_by_los: Vec<(u32, u8)>,
    /// Counters of the last selection.
    pub visible_cells: u32,
    /// Occupied patches outside the frustum.
    pub culled_cells: u32,
    /// Humans per level (deformable 0–3, rigid, impostor).
    pub per_level: [u32; LEVELS],
}

impl Slots {
    /// Groups of one representation kind, in order.
    pub fn groups_of(&self, deformable: bool, rigid: bool, impostor: bool) -> impl Iterator<Item = &SlotGroup> {
        self.groups.iter().filter(move |g| match g.representation {
            Representation::Deformable(_) => deformable,
            Representation::Rigid => rigid,
            Representation::Impostor => impostor,
        })
    }
}

/// The LOD selector, holding last frame's level of every body (hysteresis) and the sort's
/// scratch buffers.
#[derive(Clone, Debug, Default)]
pub struct LodSelector {
    /// Last level per body index; `u8::MAX` = unknown.
    previous: Vec<u8>,
    /// Level per body this frame (`HIDDEN` when culled).
    level: Vec<u8>,
    counts: Vec<u32>,
}

impl LodSelector {
    /// A selector with no hysteresis state yet.
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the hysteresis state (after a camera cut).
    pub fn reset(&mut self) {
        self.previous.iter_mut().for_each(|l| *l = u8::MAX);
    }

    /// Selects and sorts. A body's index in `bodies` is its identity for hysteresis, so keep
    /// it stable from frame to frame. Bodies outside every cell are not drawn; template and
    /// appearance indices are clamped to `templates` and `appearances` (both ≥ 1).
    ///
    /// Precondition: `config` passed [`LodConfig::validate`] (otherwise levels are still
    /// monotonic in score, but may skip tiers oddly).
    #[allow(clippy::too_many_arguments)]
    pub fn select(
        &mut self,
        config: &LodConfig,
        view: &View,
        cells: &[PatchCell],
        bodies: &[Body],
        templates: usize,
        appearances: usize,
        slots: &mut Slots,
    ) {
        let (templates, appearances) = (templates.max(1), appearances.max(1));
        let n = bodies.len();
        if self.previous.len() < n {
            self.previous.resize(n, u8::MAX);
        }
        self.level.clear();
        self.level.resize(n, HIDDEN);
        let uppers = config.uppers();
        let h = config.hysteresis.max(0.0);
        let frustum = Frustum::from_view_proj(view.view_proj);
        let los_lowest = config.los.len().min(u8::MAX as usize) as u8;

        slots.cells_by_los.clear();
        slots.visible_cells = 0;
        slots.culled_cells = 0;
        slots.per_level = [0; LEVELS];
        for (ci, cell) in cells.iter().enumerate() {
            let range = cell.bodies.start.min(n as u32) as usize..cell.bodies.end.min(n as u32) as usize;
            if range.is_empty() {
                continue; // empty patches are not even scored (book)
            }
            if !frustum.intersects_sphere(cell.centre, cell.radius) {
                slots.culled_cells += 1;
                slots.cells_by_los.push((ci as u32, los_lowest));
                continue;
            }
            slots.visible_cells += 1;
            let cell_score = score(cell.centre, view, config.eccentricity);
            let los = config.los.iter().position(|&t| cell_score < t).unwrap_or(config.los.len()) as u8;
            slots.cells_by_los.push((ci as u32, los.min(los_lowest)));
            for i in range {
                let s = score(bodies[i].position, view, config.eccentricity);
                let finer = level_of(&uppers, s - h);
                let coarser = level_of(&uppers, s + h);
                let prev = self.previous[i];
                let level = if prev == u8::MAX { level_of(&uppers, s) } else { prev.clamp(finer, coarser) };
                self.level[i] = level;
            }
        }
        // Bodies not visible this frame forget their level (they re-enter without bias).
        for (p, &l) in self.previous.iter_mut().zip(&self.level) {
            *p = if l == HIDDEN { u8::MAX } else { l };
        }
        slots.cells_by_los.sort_unstable_by_key(|&(c, los)| (los, c));

        // Counting sort by (template, level, appearance).
        let keys = templates * LEVELS * appearances;
        self.counts.clear();
        self.counts.resize(keys + 1, 0);
        let key_of = |b: &Body, level: u8| {
            let t = usize::from(b.template).min(templates - 1);
            let a = usize::from(b.appearance).min(appearances - 1);
            (t * LEVELS + usize::from(level)) * appearances + a
        };
        for (b, &l) in bodies.iter().zip(&self.level) {
            if l != HIDDEN {
                self.counts[key_of(b, l) + 1] += 1;
                slots.per_level[usize::from(l)] += 1;
            }
        }
        slots.groups.clear();
        for k in 0..keys {
            let len = self.counts[k + 1];
            let start = self.counts[k];
            if len > 0 {
                let a = k % appearances;
                let level = (k / appearances) % LEVELS;
                let t = k / (appearances * LEVELS);
                slots.groups.push(SlotGroup {
                    template: t as u16,
                    representation: Representation::from_level(level as u8),
                    appearance: a as u16,
                    start,
                    len,
                });
            }
            self.counts[k + 1] += start;
        }
        let total = self.counts[keys] as usize;
        slots.order.clear();
        slots.order.resize(total, 0);
        for (i, (b, &l)) in bodies.iter().zip(&self.level).enumerate() {
            if l != HIDDEN {
                let k = key_of(b, l);
                slots.order[self.counts[k] as usize] = i as u32;
                self.counts[k] += 1;
            }
        }
    }

    /// The level each body got in the last selection (`None`: not drawn).
    #[must_use]
    pub fn representation(&self, body: usize) -> Option<Representation> {
        self.level.get(body).filter(|&&l| l != HIDDEN).map(|&l| Representation::from_level(l))
    }
}

/// Sorts bodies by their `cell_size` square cell on the ground (stable) and returns the cells,
/// each a bounding sphere of its square plus a human's reach. Bodies with a non-finite position
/// go last, in one cell centred at NaN (never visible).
#[must_use]
pub fn bin_cells(mut bodies: Vec<Body>, cell_size: f32) -> (Vec<Body>, Vec<PatchCell>) {
    let size = if cell_size.is_finite() && cell_size > 0.0 { cell_size } else { 8.0 };
    let key = |b: &Body| {
        let cx = (b.position.x / size).floor();
        let cz = (b.position.z / size).floor();
        if cx.is_finite() && cz.is_finite() { (cx as i64, cz as i64) } else { (i64::MAX, i64::MAX) }
    };
    bodies.sort_by_key(key);
    let mut cells = Vec::new();
    let mut start = 0usize;
    while start < bodies.len() {
        let k = key(&bodies[start]);
        let end = start + bodies[start..].iter().take_while(|b| key(b) == k).count();
        let centre = if k.0 == i64::MAX {
            Vec3::splat(f32::NAN)
        } else {
            Vec3::new((k.0 as f32 + 0.5) * size, 1.0, (k.1 as f32 + 0.5) * size)
        };
        let radius = size * std::f32::consts::FRAC_1_SQRT_2 + 1.5;
        cells.push(PatchCell { centre, radius, bodies: start as u32..end as u32 });
        start = end;
    }
    (bodies, cells)
}

/// Distance scaled by eccentricity. NaN positions score +∞ (not drawn).
fn score(p: Vec3, view: &View, eccentricity: f32) -> f32 {
    let dist = (p - view.eye).length();
    if !dist.is_finite() {
        return f32::INFINITY;
    }
    if eccentricity == 0.0 {
        return dist;
    }
    let c = view.view_proj * p.extend(1.0);
    let e = if c.w > 1e-6 { (c.x.abs().max(c.y.abs()) / c.w).min(1.0) } else { 1.0 };
    dist * (1.0 + eccentricity * e)
}

/// The first level whose upper score is above `s` (`HIDDEN` beyond all).
fn level_of(uppers: &[f32; LEVELS], s: f32) -> u8 {
    uppers.iter().position(|&u| s < u).map_or(HIDDEN, |i| i as u8)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::camera::rh::{proj::directx::perspective, view::look_at_mat4};

    fn view_from(eye: Vec3, target: Vec3) -> View {
        let proj = perspective(60f32.to_radians(), 16.0 / 9.0, 0.1, 1000.0);
        let v = look_at_mat4(eye, target, Vec3::Y);
        View { eye, view_proj: proj * v }
    }

    /// A line of bodies along −Z, one cell each, templates and appearances cycling.
    fn line(n: usize, spacing: f32) -> (Vec<PatchCell>, Vec<Body>) {
        let bodies: Vec<Body> = (0..n)
            .map(|i| Body {
                position: Vec3::new(0.0, 0.0, -(i as f32 + 1.0) * spacing),
                template: (i % 3) as u16,
                appearance: (i % 4) as u16,
                ..Body::default()
            })
            .collect();
        let cells = bodies
            .iter()
            .enumerate()
            .map(|(i, b)| PatchCell { centre: b.position, radius: 1.0, bodies: i as u32..i as u32 + 1 })
            .collect();
        (cells, bodies)
    }

    #[test]
    fn slots_are_sorted_by_template_level_appearance_and_cover_every_visible_body() {
        let (cells, bodies) = line(300, 1.0);
        let view = view_from(Vec3::new(0.0, 1.7, 0.0), Vec3::new(0.0, 1.7, -10.0));
        let (mut sel, mut slots) = (LodSelector::new(), Slots::default());
        sel.select(&LodConfig::default(), &view, &cells, &bodies, 3, 4, &mut slots);
        assert_eq!(slots.order.len(), 300);
        let mut seen = vec![false; 300];
        let mut last = None;
        for g in &slots.groups {
            let key = (g.template, g.representation.level(), g.appearance);
            assert!(last < Some(key), "groups ascend");
            last = Some(key);
            for &i in &slots.order[g.start as usize..(g.start + g.len) as usize] {
                let b = &bodies[i as usize];
                assert_eq!((b.template, b.appearance), (g.template, g.appearance));
                assert_eq!(sel.representation(i as usize), Some(g.representation));
                assert!(!seen[i as usize]);
                seen[i as usize] = true;
            }
        }
        assert!(slots.per_level.iter().all(|&c| c > 0), "every level used: {:?}", slots.per_level);
    }

    #[test]
    fn levels_follow_distance_and_far_bodies_are_hidden() {
        let (cells, bodies) = line(500, 1.0);
        let view = view_from(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0));
        let cfg = LodConfig { hysteresis: 0.0, eccentricity: 0.0, ..LodConfig::default() };
        let (mut sel, mut slots) = (LodSelector::new(), Slots::default());
        sel.select(&cfg, &view, &cells, &bodies, 3, 4, &mut slots);
        assert_eq!(sel.representation(2), Some(Representation::Deformable(0))); // 3 m
        assert_eq!(sel.representation(11), Some(Representation::Deformable(2))); // 12 m
        assert_eq!(sel.representation(29), Some(Representation::Rigid)); // 30 m
        assert_eq!(sel.representation(99), Some(Representation::Impostor)); // 100 m
        assert_eq!(sel.representation(450), None); // 451 m
    }

    #[test]
    fn hysteresis_keeps_the_level_inside_the_dead_band() {
        let view = view_from(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0));
        let cfg = LodConfig { hysteresis: 1.0, eccentricity: 0.0, ..LodConfig::default() };
        let (mut sel, mut slots) = (LodSelector::new(), Slots::default());
        let at = |z: f32| vec![Body { position: Vec3::new(0.0, 0.0, -z), ..Body::default() }];
        let cells = [PatchCell { centre: Vec3::new(0.0, 0.0, -40.0), radius: 100.0, bodies: 0..1 }];
        let mut level_at = |z: f32| {
            sel.select(&cfg, &view, &cells, &at(z), 1, 1, &mut slots);
            sel.representation(0)
        };
        assert_eq!(level_at(39.0), Some(Representation::Rigid));
        assert_eq!(level_at(40.5), Some(Representation::Rigid), "inside the band: kept");
        assert_eq!(level_at(41.5), Some(Representation::Impostor), "past the band: switches");
        assert_eq!(level_at(39.5), Some(Representation::Impostor), "back inside the band: kept");
        assert_eq!(level_at(38.5), Some(Representation::Rigid));
    }

    #[test]
    fn culled_patches_are_listed_with_the_lowest_los() {
        let view = view_from(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0));
        let bodies = vec![
            Body { position: Vec3::new(0.0, 0.0, -5.0), ..Body::default() },
            Body { position: Vec3::new(0.0, 0.0, 30.0), ..Body::default() },
        ];
        let cells = [
            PatchCell { centre: bodies[0].position, radius: 1.0, bodies: 0..1 },
            PatchCell { centre: bodies[1].position, radius: 1.0, bodies: 1..2 },
            PatchCell { centre: Vec3::ZERO, radius: 1.0, bodies: 2..2 },
        ];
        let (mut sel, mut slots) = (LodSelector::new(), Slots::default());
        sel.select(&LodConfig::default(), &view, &cells, &bodies, 1, 1, &mut slots);
        assert_eq!(slots.cells_by_los, vec![(0, 0), (1, 2)]);
        assert_eq!((slots.visible_cells, slots.culled_cells), (1, 1));
        assert_eq!(slots.order, vec![0]);
        assert_eq!(sel.representation(1), None);
    }

    #[test]
    fn nan_positions_are_not_drawn_and_do_not_poison_the_rest() {
        let view = view_from(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0));
        let bodies = vec![
            Body { position: Vec3::new(f32::NAN, 0.0, -5.0), ..Body::default() },
            Body { position: Vec3::new(0.0, 0.0, -5.0), ..Body::default() },
        ];
        let cells = [PatchCell { centre: Vec3::new(0.0, 0.0, -5.0), radius: 2.0, bodies: 0..2 }];
        let (mut sel, mut slots) = (LodSelector::new(), Slots::default());
        sel.select(&LodConfig::default(), &view, &cells, &bodies, 1, 1, &mut slots);
        assert_eq!(slots.order, vec![1]);
    }

    #[test]
    fn selection_does_not_allocate_once_warm() {
        let (cells, bodies) = line(1000, 0.5);
        let view = view_from(Vec3::ZERO, Vec3::new(0.0, 0.0, -1.0));
        let (mut sel, mut slots) = (LodSelector::new(), Slots::default());
        sel.select(&LodConfig::default(), &view, &cells, &bodies, 3, 4, &mut slots);
        // Capacities and addresses: a reallocation moves the buffer.
        let state = |sel: &LodSelector, slots: &Slots| {
            (
                (slots.order.capacity(), slots.order.as_ptr() as usize),
                (slots.groups.capacity(), slots.groups.as_ptr() as usize),
                (sel.counts.capacity(), sel.counts.as_ptr() as usize),
                (sel.level.capacity(), sel.level.as_ptr() as usize),
            )
        };
        let caps = state(&sel, &slots);
        for _ in 0..5 {
            sel.select(&LodConfig::default(), &view, &cells, &bodies, 3, 4, &mut slots);
        }
        let after = state(&sel, &slots);
        assert_eq!(caps, after);
    }

    #[test]
    fn bad_configs_are_refused() {
        let bad = LodConfig { deformable: vec![10.0, 5.0], ..LodConfig::default() };
        assert!(matches!(bad.validate(), Err(LodConfigError::Decreasing { .. })));
        let bad = LodConfig { rigid: f32::NAN, ..LodConfig::default() };
        assert!(matches!(bad.validate(), Err(LodConfigError::Negative { .. })));
        let bad = LodConfig { deformable: vec![1.0; 5], ..LodConfig::default() };
        assert!(matches!(bad.validate(), Err(LodConfigError::TooManyLods { .. })));
        assert!(LodConfig::default().validate().is_ok());
        let all_rigid = LodConfig { deformable: vec![], rigid: f32::INFINITY, ..LodConfig::default() };
        assert!(all_rigid.validate().is_ok());
    }
}
