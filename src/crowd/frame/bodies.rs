//! From the world's walkers to body entities (book 7.3.1): the bridge between a population of
//! trajectory instances and what the LOD selector, the animator and the renderer need — one
//! [`Body`] per walker (and per endogenous person), one [`PatchCell`] per patch.
//!
//! Everything a walker looks like is a pure function of its stable id (template, appearance
//! set, accessories, animation phase), so a walker handed from patch to patch keeps its looks.
//! Its motion kit is the walk of the behaviour it shows, at the speed nearest its trajectory's
//! speed now. The behaviour (hands free, in the pockets, on the phone) changes only at a
//! hand-off: when the walker's trajectory instance changes, it draws a new one with the
//! recipe's probability (the book's last pipeline stage, "behaviour").
//!
//! Coordinates: the world's (x, y) plane with y north becomes the render frame's (x, 0, −y)
//! around a render origin (f64), so positions handed on are small f32s near the camera.

use std::collections::HashMap;

use glam::{DVec2, Vec2, Vec3};

use super::lod::{Body, PatchCell};
use super::template_mix::TemplateMix;
use crate::crowd::assets::{Action, ArmAction, MotionKitTable, SubAction};
use crate::patch::Patch;
use crate::seed::mix;
use crate::world::{BEHAVIOURS, BehaviourRecipe, WalkerView};

/// A loaded patch as the crowd sees it.
#[derive(Clone, Copy, Debug)]
pub struct PatchRef<'a> {
    /// The world-unique patch id (what [`WalkerView::patch`] names).
    pub id: u64,
    /// World position of the patch's local origin.
    pub origin: DVec2,
    /// The patch itself (its polygon and endogenous objects are read).
    pub patch: &'a Patch,
}

/// What the crowd is asked to produce (the scene's effects that concern it).
#[derive(Clone, Debug, PartialEq)]
pub struct BodyOptions {
    /// The human templates people are drawn from, with their shares.
    pub templates: TemplateMix,
    /// How many appearance sets of each template to draw from (0 counts as 1).
    pub appearances: u16,
    /// Probability that a walker wears each accessory mount (0: nobody, and no work).
    pub accessories: f32,
    /// Add the patches' endogenous people (idle, talking, seated).
    pub endogenous: bool,
}

/// Why a behaviour recipe cannot be played with a motion-kit table.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum BodiesError {
    /// The named behaviour (or still clip) has no kit of its type; holds its name.
    #[error("`{0}` has no motion kit in the motion-kit table; rebuild the asset database")]
    NoKit(String),
}

/// The walk kits of one behaviour, by speed (ascending).
#[derive(Clone, Debug)]
struct WalkKits {
    speeds: Vec<(f32, u32)>,
}

impl WalkKits {
    /// The kit of the nearest speed (ties: the slower).
    fn nearest(&self, speed: f32) -> u32 {
        let i = self.speeds.partition_point(|&(s, _)| s < speed);
        match (i.checked_sub(1).map(|j| self.speeds[j]), self.speeds.get(i)) {
            (Some(lo), Some(hi)) => {
                if speed - lo.0 <= hi.0 - speed {
                    lo.1
                } else {
                    hi.1
                }
            }
            (Some(lo), None) => lo.1,
            (None, Some(hi)) => hi.1,
            (None, None) => 0,
        }
    }
}

fn arms_of(behaviour: &str) -> (ArmAction, ArmAction) {
    match behaviour {
        "pockets" => (ArmAction::Pocket, ArmAction::Pocket),
        "phone" => (ArmAction::None, ArmAction::Phone),
        "phone_pocket" => (ArmAction::Phone, ArmAction::Pocket),
        _ => (ArmAction::None, ArmAction::None),
    }
}

/// A walker's behaviour and the trajectory instance it was drawn for.
#[derive(Clone, Copy, Debug)]
struct Assigned {
    segment: (u64, u32, i64),
    behaviour: u8,
    seen: u32,
}

/// Counters of the behaviour stage.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct BehaviourStats {
    /// Hand-offs seen (a walker's trajectory instance changed).
    pub handoffs: u64,
    /// Of those, how many changed the walker's behaviour.
    pub changes: u64,
}

/// Turns walkers into bodies and patches into cells, frame after frame (buffers reused).
#[derive(Debug)]
pub struct CrowdBodies {
    recipe: BehaviourRecipe,
    /// Cumulative weights of the recipe's behaviours, in [`BEHAVIOURS`] order.
    cumulative: Vec<(f32, u8)>,
    walks: Vec<WalkKits>,
    stand_idle: Vec<u32>,
    stand_talk: u32,
    sit: u32,
    assigned: HashMap<u64, Assigned>,
    frame: u32,
    stats: BehaviourStats,
    /// One body per walker (and endogenous person), contiguous per cell.
    pub bodies: Vec<Body>,
    /// Per body: the walker's id (endogenous people: an id hashed from patch and object).
    pub ids: Vec<u64>,
    /// One cell per patch, in the order the patches were given.
    pub cells: Vec<PatchCell>,
    order: Vec<u32>,
}

/// World (x, y) → render (x, 0, −y) around `origin`.
#[must_use]
pub fn to_render(world: DVec2, origin: DVec2) -> Vec3 {
    let d = (world - origin).as_vec2();
    Vec3::new(d.x, 0.0, -d.y)
}

/// Heading (radians about +Y, 0 facing +Z) of a world-plane direction.
#[must_use]
pub fn heading_of(direction: Vec2) -> f32 {
    if direction.length_squared() > 1e-12 { direction.x.atan2(-direction.y) } else { 0.0 }
}

/// A uniform number in [0, 1) from a hash.
fn unit(h: u64) -> f32 {
    (h >> 40) as f32 / (1u64 << 24) as f32
}

const LOOKS: u64 = 0x100c5;
const ROLL: u64 = 0x0011;
const PICK: u64 = 0x91c4;

impl CrowdBodies {
    /// A crowd playing `recipe` with the kits of `kits`.
    pub fn new(recipe: &BehaviourRecipe, kits: &MotionKitTable) -> Result<Self, BodiesError> {
        let mut walks = Vec::new();
        for name in BEHAVIOURS {
            let (left, right) = arms_of(name);
            let mut speeds: Vec<(f32, u32)> = kits
                .lookup(Action::Walk, SubAction::None, left, right)
                .iter()
                .filter_map(|&id| kits.get(id).map(|k| (k.speed, id)))
                .collect();
            speeds.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let named = recipe.weights.iter().any(|(n, w)| n == name && *w > 0.0);
            if speeds.is_empty() && (named || name == "free") {
                return Err(BodiesError::NoKit(name.to_string()));
            }
            walks.push(WalkKits { speeds });
        }
        let mut cumulative = Vec::new();
        let mut sum = 0.0;
        for (name, w) in &recipe.weights {
            if let Some(i) = BEHAVIOURS.iter().position(|b| b == name) {
                sum += w.max(0.0);
                cumulative.push((sum, i as u8));
            }
        }
        if sum > 0.0 {
            cumulative.iter_mut().for_each(|c| c.0 /= sum);
        } else {
            cumulative = vec![(1.0, 0)];
        }
        // Endogenous people stand idle (hands free, in the pockets, on the phone), talk or sit.
        let still = |action: Action, sub: SubAction, left: ArmAction, right: ArmAction, name: &str| {
            kits.lookup(action, sub, left, right).first().copied().ok_or_else(|| BodiesError::NoKit(name.to_string()))
        };
        let stand_idle = vec![
            still(Action::Stand, SubAction::Idle, ArmAction::None, ArmAction::None, "stand idle")?,
            still(Action::Stand, SubAction::Idle, ArmAction::Pocket, ArmAction::Pocket, "stand idle, pockets")?,
            still(Action::Stand, SubAction::Idle, ArmAction::None, ArmAction::Phone, "stand idle, phone")?,
        ];
        Ok(Self {
            recipe: recipe.clone(),
            cumulative,
            stand_idle,
            stand_talk: still(Action::Stand, SubAction::Talk, ArmAction::None, ArmAction::None, "stand talking")?,
            sit: still(Action::Sit, SubAction::Idle, ArmAction::None, ArmAction::None, "sit")?,
            walks,
            assigned: HashMap::new(),
            frame: 0,
            stats: BehaviourStats::default(),
            bodies: Vec::new(),
            ids: Vec::new(),
            cells: Vec::new(),
            order: Vec::new(),
        })
    }

    /// Every kit this crowd may play (what the GPU upload can be limited to): the walks of
    /// the behaviours the recipe draws, and the still clips of endogenous people.
    #[must_use]
    pub fn kits_in_use(&self) -> Vec<u32> {
        let mut used: Vec<u32> = self
            .cumulative
            .iter()
            .flat_map(|&(_, b)| self.walks[usize::from(b)].speeds.iter().map(|&(_, id)| id))
            .chain(self.walks[0].speeds.iter().map(|&(_, id)| id))
            .chain(self.stand_idle.iter().copied())
            .chain([self.stand_talk, self.sit])
            .collect();
        used.sort_unstable();
        used.dedup();
        used
    }

    /// Counters of the behaviour stage since the crowd was made.
    #[must_use]
    pub fn stats(&self) -> BehaviourStats {
        self.stats
    }

    /// The behaviour a walker draws for a trajectory instance (weighted, from a hash).
    fn draw(&self, id: u64, segment: (u64, u32, i64)) -> u8 {
        let u = unit(mix(mix(mix(id ^ PICK, segment.0), u64::from(segment.1)), segment.2 as u64));
        self.cumulative.iter().find(|c| u < c.0).or(self.cumulative.last()).map_or(0, |c| c.1)
    }

    /// The behaviour of walker `id` on `segment`, drawing anew at a hand-off with the recipe's
    /// probability.
    fn behaviour(&mut self, id: u64, segment: (u64, u32, i64)) -> u8 {
        let frame = self.frame;
        let fresh = self.draw(id, segment);
        let change = self.recipe.change;
        let roll = unit(mix(mix(mix(id ^ ROLL, segment.0), u64::from(segment.1)), segment.2 as u64));
        let stats = &mut self.stats;
        let a = self.assigned.entry(id).or_insert(Assigned { segment, behaviour: fresh, seen: frame });
        if a.segment != segment {
            stats.handoffs += 1;
            if roll < change && fresh != a.behaviour {
                a.behaviour = fresh;
                stats.changes += 1;
            }
            a.segment = segment;
        }
        a.seen = frame;
        a.behaviour
    }

    /// Rebuilds [`Self::bodies`] and [`Self::cells`] for `walkers` at absolute `time`: one
    /// cell per patch of `patches` (bodies contiguous per cell), positions relative to
    /// `origin`. Walkers of a patch not in `patches` are left out.
    pub fn update<'a>(
        &mut self,
        walkers: &[WalkerView],
        patches: impl IntoIterator<Item = PatchRef<'a>>,
        origin: DVec2,
        time: f64,
        options: &BodyOptions,
    ) {
        self.frame = self.frame.wrapping_add(1);
        let patches: Vec<PatchRef<'a>> = patches.into_iter().collect();
        let index: HashMap<u64, usize> = patches.iter().enumerate().map(|(i, p)| (p.id, i)).collect();
        // Counting sort of the walkers by patch.
        let mut counts = vec![0u32; patches.len() + 1];
        for w in walkers {
            if let Some(&i) = index.get(&w.patch) {
                counts[i + 1] += 1;
            }
        }
        for i in 1..counts.len() {
            counts[i] += counts[i - 1];
        }
        let placed = counts[patches.len()] as usize;
        self.order.clear();
        self.order.resize(placed, 0);
        let mut next = counts.clone();
        for (k, w) in walkers.iter().enumerate() {
            if let Some(&i) = index.get(&w.patch) {
                self.order[next[i] as usize] = k as u32;
                next[i] += 1;
            }
        }
        // Animation clocks wrap each hour: f32 seconds stay exact to ~0.2 ms.
        let clock = time.rem_euclid(3600.0) as f32;
        let templates = &options.templates;
        let appearances = options.appearances.max(1);
        let accessories = options.accessories.clamp(0.0, 1.0);
        self.bodies.clear();
        self.ids.clear();
        self.cells.clear();
        for (i, p) in patches.iter().enumerate() {
            let start = self.bodies.len() as u32;
            for k in counts[i]..counts[i + 1] {
                let w = walkers[self.order[k as usize] as usize];
                let segment = (w.patch, w.trajectory, w.lap);
                let behaviour = self.behaviour(w.id, segment);
                let kit = self.walks[usize::from(behaviour)].nearest(w.velocity.length());
                let position = to_render(w.world(), origin);
                self.bodies.push(looks(
                    w.id,
                    position,
                    heading_of(w.velocity),
                    kit,
                    clock,
                    templates,
                    appearances,
                    accessories,
                ));
                self.ids.push(w.id);
            }
            if options.endogenous {
                self.push_endogenous(p, origin, time, clock, templates, appearances);
            }
            let size =
                p.patch.polygon.vertices().iter().fold((Vec2::MAX, Vec2::MIN), |(lo, hi), v| (lo.min(*v), hi.max(*v)));
            let centre_local = (size.0 + size.1) * 0.5;
            let centre = to_render(p.origin + centre_local.as_dvec2(), origin);
            let radius = ((size.1 - size.0).length() * 0.5).max(0.5);
            // Bodies stand up to 2 m tall: the sphere holds the patch's box.
            self.cells.push(PatchCell {
                centre: centre + Vec3::Y,
                radius: (radius * radius + 1.0).sqrt(),
                bodies: start..self.bodies.len() as u32,
            });
        }
        let frame = self.frame;
        self.assigned.retain(|_, a| a.seen == frame);
    }

    #[allow(clippy::too_many_arguments)]
    fn push_endogenous(
        &mut self,
        p: &PatchRef<'_>,
        origin: DVec2,
        time: f64,
        clock: f32,
        templates: &TemplateMix,
        appearances: u16,
    ) {
        let period = p.patch.period();
        for (j, object) in p.patch.endogenous.iter().enumerate() {
            let id = mix(mix(p.id, 0xe0d0), j as u64);
            let at = object.position(time, period);
            if !at.is_finite() {
                continue;
            }
            let centre = p.origin + at.as_dvec2();
            match object.kind.as_str() {
                "talking_group" => {
                    // Three people on a circle, facing its centre.
                    for m in 0..3u64 {
                        let a = std::f64::consts::TAU * m as f64 / 3.0 + unit(mix(id, 7)) as f64;
                        let r = f64::from(object.radius.max(0.4)) * 0.7;
                        let foot = centre + DVec2::new(a.cos(), a.sin()) * r;
                        let facing = (centre - foot).as_vec2();
                        let body = looks(
                            mix(id, m),
                            to_render(foot, origin),
                            heading_of(facing),
                            self.stand_talk,
                            clock,
                            templates,
                            appearances,
                            0.0,
                        );
                        self.bodies.push(body);
                        self.ids.push(mix(id, m));
                    }
                }
                kind => {
                    let kit = if kind == "seated_person" {
                        self.sit
                    } else {
                        self.stand_idle[(mix(id, 5) % self.stand_idle.len() as u64) as usize]
                    };
                    let heading = unit(mix(id, 3)) * std::f32::consts::TAU;
                    let body = looks(id, to_render(centre, origin), heading, kit, clock, templates, appearances, 0.0);
                    self.bodies.push(body);
                    self.ids.push(id);
                }
            }
        }
    }
}

/// A person's looks, a pure function of its id.
#[allow(clippy::too_many_arguments)]
fn looks(
    id: u64,
    position: Vec3,
    heading: f32,
    kit: u32,
    clock: f32,
    templates: &TemplateMix,
    appearances: u16,
    accessories: f32,
) -> Body {
    let h = mix(id, LOOKS);
    let mut worn = 0u8;
    if accessories > 0.0 {
        for m in 0..3u64 {
            if unit(mix(h, m)) < accessories {
                worn |= 1 << m;
            }
        }
    }
    Body {
        position,
        heading,
        template: templates.pick(h),
        appearance: ((h >> 16) % u64::from(appearances)) as u16,
        kit,
        // A per-person phase, so neighbours do not step in unison.
        time: clock + 10.0 * unit(mix(h, 9)),
        accessories: worn,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn render_frame_is_right_handed_and_headings_face_the_velocity() {
        // North (+y) is −z; a walker going north faces −z, one going east faces +x.
        assert_eq!(to_render(DVec2::new(1.0, 2.0), DVec2::ZERO), Vec3::new(1.0, 0.0, -2.0));
        let facing = |h: f32| Vec3::new(h.sin(), 0.0, h.cos());
        assert!((facing(heading_of(Vec2::Y)) - Vec3::NEG_Z).length() < 1e-6);
        assert!((facing(heading_of(Vec2::X)) - Vec3::X).length() < 1e-6);
        assert_eq!(heading_of(Vec2::ZERO), 0.0);
    }

    #[test]
    fn nearest_walk_kit() {
        let w = WalkKits { speeds: vec![(0.5, 1), (1.0, 2), (1.5, 3)] };
        assert_eq!(w.nearest(0.0), 1);
        assert_eq!(w.nearest(0.74), 1);
        assert_eq!(w.nearest(0.76), 2);
        assert_eq!(w.nearest(9.0), 3);
        assert_eq!(w.nearest(f32::NAN), 1);
    }

    #[test]
    fn looks_depend_on_the_id_only() {
        let mix = TemplateMix::uniform(3);
        let a = looks(42, Vec3::ZERO, 0.0, 1, 0.0, &mix, 8, 0.5);
        let b = looks(42, Vec3::ONE, 1.0, 2, 0.0, &mix, 8, 0.5);
        assert_eq!(
            (a.template, a.appearance, a.accessories, a.time),
            (b.template, b.appearance, b.accessories, b.time)
        );
        assert_eq!(looks(42, Vec3::ZERO, 0.0, 1, 0.0, &mix, 8, 0.0).accessories, 0);
    }
}
