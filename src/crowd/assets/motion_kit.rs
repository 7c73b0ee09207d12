//! Motion kits (book 7.4): one per skeletal animation, each linking to the nearest rigid and
//! the nearest impostor animation, sorted into the 4-D table
//! `[action][subaction][left arm][right arm]` for random choice under constraints.
//!
//! A kit is independent of the human templates thanks to the book's two rules: (1) every
//! template has the animations of every kit, (2) every animation of every template has its
//! kit. All templates hold their skeletal, rigid and impostor animations in the same order
//! (the [`Catalogue`]'s), so a kit links to its animations by index, for every template.

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

/// The general kind of movement (book 7.4.1).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Action {
    /// Standing in place (speed 0).
    Stand,
    /// Sitting on a bench (speed 0).
    Sit,
    /// Walking (0.5 to 2.0 m/s in the default catalogue).
    Walk,
    /// Running (2.5 to 4.0 m/s in the default catalogue).
    Run,
}

/// What the character does on top of its action; `None` when nothing more specific fits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum SubAction {
    /// Nothing beyond the action: every walk and run.
    None,
    /// Talking: jaw, head nods and hand gestures.
    Talk,
    /// Dancing (no clip of the default catalogue).
    Dance,
    /// At rest: weight shift, breathing, small head motion.
    Idle,
}

/// What one arm does, common to both arms.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum ArmAction {
    /// Free: the arm follows the action (swings when walking).
    None,
    /// Hand in the trouser pocket.
    Pocket,
    /// Hand holding a phone, at the ear or before the chest.
    Phone,
}

/// Stable numeric ids (the database columns) and names of the identifier enums.
macro_rules! ids {
    ($t:ty, [$($v:ident => $name:literal),+]) => {
        impl $t {
            /// Every value, in id order.
            pub const ALL: &'static [$t] = &[$(<$t>::$v),+];
            /// Number of values (a dimension of the kit table).
            pub const COUNT: usize = Self::ALL.len();

            /// Index in [`Self::ALL`]: the id stored in the database.
            #[must_use]
            pub fn id(self) -> u8 {
                self as u8
            }

            /// The value of database id `id`; `None` when out of range.
            #[must_use]
            pub fn from_id(id: i64) -> Option<Self> {
                usize::try_from(id).ok().and_then(|i| Self::ALL.get(i).copied())
            }

            /// Lower-case name, as in clip names (`walk`, `idle`, `pocket`, …).
            #[must_use]
            pub fn name(self) -> &'static str {
                match self {
                    $(<$t>::$v => $name),+
                }
            }
        }
    };
}
ids!(Action, [Stand => "stand", Sit => "sit", Walk => "walk", Run => "run"]);
ids!(SubAction, [None => "none", Talk => "talk", Dance => "dance", Idle => "idle"]);
ids!(ArmAction, [None => "none", Pocket => "pocket", Phone => "phone"]);

/// The four identifiers that sort animations and kits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Category {
    pub action: Action,
    pub subaction: SubAction,
    pub left: ArmAction,
    pub right: ArmAction,
}

impl Category {
    #[must_use]
    pub const fn new(action: Action, subaction: SubAction, left: ArmAction, right: ArmAction) -> Self {
        Self { action, subaction, left, right }
    }

    /// Flat index into the 4-D table.
    #[must_use]
    pub fn cell(self) -> usize {
        ((usize::from(self.action.id()) * SubAction::COUNT + usize::from(self.subaction.id())) * ArmAction::COUNT
            + usize::from(self.left.id()))
            * ArmAction::COUNT
            + usize::from(self.right.id())
    }
}

/// One animation every template has, at one position of its list: what it is, not its data.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnimSpec {
    /// Unique within its list, e.g. `walk_1.5ms` or `walk_1.5ms_pocket_phone`.
    pub name: String,
    pub category: Category,
    /// m/s; 0 for standing and sitting.
    pub speed: f32,
    /// Seconds of one cycle (or of the whole clip when it does not loop).
    pub duration: f32,
}

/// The three animation lists, in the order every template stores them (book 7.4.2).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Catalogue {
    /// Skeletal animations, one per motion kit, in kit id order.
    pub skeletal: Vec<AnimSpec>,
    /// Rigid animations, each baked from the skeletal animation of its type and speed.
    pub rigid: Vec<AnimSpec>,
    /// Impostor animations, each baked from the skeletal animation of its type and speed.
    pub impostor: Vec<AnimSpec>,
}

/// Speeds of the default catalogue, in cm/s (integers, so names and speeds are exact).
pub const WALK_SKELETAL_CM: (u32, u32, u32) = (50, 200, 10);
/// Skeletal runs: (lowest, highest, step), cm/s.
pub const RUN_SKELETAL_CM: (u32, u32, u32) = (250, 400, 25);
/// Rigid animations of walks (up to 200) and runs (from 250), cm/s.
pub const RIGID_CM: [u32; 8] = [50, 100, 150, 200, 250, 300, 350, 400];
/// Impostor animations of walks (up to 200) and runs (from 250), cm/s.
pub const IMPOSTOR_CM: [u32; 6] = [50, 100, 150, 200, 300, 400];

/// Arm variants of the walks (left, right); runs have free arms only.
pub const WALK_ARMS: [(ArmAction, ArmAction); 4] = [
    (ArmAction::None, ArmAction::None),
    (ArmAction::Pocket, ArmAction::Pocket),
    (ArmAction::None, ArmAction::Phone),
    (ArmAction::Phone, ArmAction::Pocket),
];

/// The standing and sitting clips (speed 0).
pub const STILL: [Category; 5] = [
    Category::new(Action::Stand, SubAction::Idle, ArmAction::None, ArmAction::None),
    Category::new(Action::Stand, SubAction::Idle, ArmAction::Pocket, ArmAction::Pocket),
    Category::new(Action::Stand, SubAction::Talk, ArmAction::None, ArmAction::None),
    Category::new(Action::Stand, SubAction::Idle, ArmAction::None, ArmAction::Phone),
    Category::new(Action::Sit, SubAction::Idle, ArmAction::None, ArmAction::None),
];

/// The canonical name of a clip: action (or subaction when standing/sitting), speed for
/// moving clips, then the arms unless both are free.
#[must_use]
pub fn clip_name(category: Category, speed_cm: u32) -> String {
    let mut name = match category.action {
        Action::Walk | Action::Run => {
            let (whole, frac) = (speed_cm / 100, speed_cm % 100);
            let frac = if frac % 10 == 0 { format!("{}", frac / 10) } else { format!("{frac:02}") };
            format!("{}_{whole}.{frac}ms", category.action.name())
        }
        Action::Stand | Action::Sit => format!("{}_{}", category.action.name(), category.subaction.name()),
    };
    if matches!(category.action, Action::Walk | Action::Run) && category.subaction != SubAction::None {
        name.push('_');
        name.push_str(category.subaction.name());
    }
    if (category.left, category.right) != (ArmAction::None, ArmAction::None) {
        name.push('_');
        name.push_str(category.left.name());
        name.push('_');
        name.push_str(category.right.name());
    }
    name
}

impl Catalogue {
    /// The default catalogue: walks every 0.1 m/s from 0.5 to 2.0 (each arm variant of
    /// [`WALK_ARMS`]), runs every 0.25 m/s from 2.5 to 4.0, the [`STILL`] clips; rigid
    /// animations every 0.5 m/s ([`RIGID_CM`]), impostors fewer still ([`IMPOSTOR_CM`]); every
    /// still clip in all three. `duration(category, speed)` gives the cycle length.
    #[must_use]
    pub fn default_set(duration: impl Fn(Category, f32) -> f32) -> Self {
        let mut c = Catalogue::default();
        let push = |list: &mut Vec<AnimSpec>, category: Category, cm: u32| {
            let speed = cm as f32 / 100.0;
            list.push(AnimSpec { name: clip_name(category, cm), category, speed, duration: duration(category, speed) });
        };
        for (left, right) in WALK_ARMS {
            let category = Category::new(Action::Walk, SubAction::None, left, right);
            let (lo, hi, step) = WALK_SKELETAL_CM;
            for cm in (lo..=hi).step_by(step as usize) {
                push(&mut c.skeletal, category, cm);
            }
            for &cm in RIGID_CM.iter().filter(|&&cm| cm <= hi) {
                push(&mut c.rigid, category, cm);
            }
            for &cm in IMPOSTOR_CM.iter().filter(|&&cm| cm <= hi) {
                push(&mut c.impostor, category, cm);
            }
        }
        let run = Category::new(Action::Run, SubAction::None, ArmAction::None, ArmAction::None);
        let (lo, hi, step) = RUN_SKELETAL_CM;
        for cm in (lo..=hi).step_by(step as usize) {
            push(&mut c.skeletal, run, cm);
        }
        for &cm in RIGID_CM.iter().filter(|&&cm| cm >= lo) {
            push(&mut c.rigid, run, cm);
        }
        for &cm in IMPOSTOR_CM.iter().filter(|&&cm| cm >= lo) {
            push(&mut c.impostor, run, cm);
        }
        for category in STILL {
            push(&mut c.skeletal, category, 0);
            push(&mut c.rigid, category, 0);
            push(&mut c.impostor, category, 0);
        }
        c
    }
}

/// A motion kit: the type of one skeletal animation and its links (indices into every
/// template's skeletal, rigid and impostor lists).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotionKit {
    /// Index in the table's kit list (= `skeletal`: kits and skeletal animations are 1:1).
    pub id: u32,
    /// Name of its skeletal animation, e.g. `walk_1.5ms_pocket_pocket`.
    pub name: String,
    /// Action: the table's first index.
    pub action: Action,
    /// Subaction: the table's second index.
    pub subaction: SubAction,
    /// What the left arm does: the table's third index.
    pub left: ArmAction,
    /// What the right arm does: the table's fourth index.
    pub right: ArmAction,
    /// Seconds of one cycle of its skeletal animation (of the whole clip when it does not loop); positive.
    pub duration: f32,
    /// Speed of its skeletal animation, m/s; 0 for standing and sitting.
    pub speed: f32,
    /// Index of its skeletal animation in every template's skeletal list.
    pub skeletal: u32,
    /// Index of the rigid animation of its type nearest in speed, in every template's rigid list.
    pub rigid: u32,
    /// Index of the impostor animation of its type nearest in speed, in every template's impostor list.
    pub impostor: u32,
}

impl MotionKit {
    /// Its type: action, subaction and both arms.
    #[must_use]
    pub fn category(&self) -> Category {
        Category::new(self.action, self.subaction, self.left, self.right)
    }
}

/// Why a set of kits breaks the book's rules.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MotionKitError {
    #[error("kit `{kit}`: no {list} animation of the same action, subaction and arms; add one to the catalogue")]
    NoLink { kit: String, list: &'static str },
    #[error("kit `{kit}`: links {list} animation {index} but {why}")]
    BadLink { kit: String, list: &'static str, index: u32, why: String },
    #[error(
        "{list} animation `{name}` has no kit of the same type and exact speed (rule 2); add its skeletal animation"
    )]
    Orphan { list: &'static str, name: String },
    #[error("kit {index}: {why}")]
    Malformed { index: usize, why: String },
    #[error("template `{template}`: {why} (rule 1: every template has every kit's animations, in the same order)")]
    Template { template: String, why: String },
}

/// The names of one template's three animation lists, as it stores them.
#[derive(Clone, Debug, PartialEq)]
pub struct TemplateAnimations<'a> {
    pub template: &'a str,
    pub skeletal: Vec<&'a str>,
    pub rigid: Vec<&'a str>,
    pub impostor: Vec<&'a str>,
}

/// What to choose: a cell of the table and, optionally, the speed to be nearest to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KitQuery {
    /// Action wanted.
    pub action: Action,
    /// Subaction wanted.
    pub subaction: SubAction,
    /// Left-arm action wanted.
    pub left: ArmAction,
    /// Right-arm action wanted.
    pub right: ArmAction,
    /// m/s; `Some`: only the kits of the nearest speed (ties drawn at random); `None`: any.
    pub speed: Option<f32>,
}

/// All motion kits and the 4-D table `[action][subaction][left arm][right arm]` of kit ids.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionKitTable {
    kits: Vec<MotionKit>,
    /// Flattened 4-D table ([`Category::cell`]), ids ascending in each cell.
    cells: Vec<Vec<u32>>,
}

/// Index of the animation of `list` in `category` whose speed is nearest `speed` (ties: the
/// first in list order).
fn nearest(list: &[AnimSpec], category: Category, speed: f32) -> Option<u32> {
    list.iter()
        .enumerate()
        .filter(|(_, a)| a.category == category)
        .min_by(|(i, a), (j, b)| (a.speed - speed).abs().total_cmp(&(b.speed - speed).abs()).then(i.cmp(j)))
        .map(|(i, _)| i as u32)
}

impl MotionKitTable {
    /// One kit per skeletal animation of `catalogue`, linked to the nearest rigid and impostor
    /// animation of the same type; then checks the rules ([`Self::validate`]).
    pub fn build(catalogue: &Catalogue) -> Result<Self, MotionKitError> {
        let mut kits = Vec::with_capacity(catalogue.skeletal.len());
        for (i, s) in catalogue.skeletal.iter().enumerate() {
            let link = |list: &[AnimSpec], name: &'static str| {
                nearest(list, s.category, s.speed).ok_or(MotionKitError::NoLink { kit: s.name.clone(), list: name })
            };
            kits.push(MotionKit {
                id: i as u32,
                name: s.name.clone(),
                action: s.category.action,
                subaction: s.category.subaction,
                left: s.category.left,
                right: s.category.right,
                duration: s.duration,
                speed: s.speed,
                skeletal: i as u32,
                rigid: link(&catalogue.rigid, "rigid")?,
                impostor: link(&catalogue.impostor, "impostor")?,
            });
        }
        let table = Self::from_kits(kits)?;
        table.validate(catalogue)?;
        Ok(table)
    }

    /// The table of already-linked kits (as loaded from the database); ids must be 0, 1, 2, ….
    pub fn from_kits(kits: Vec<MotionKit>) -> Result<Self, MotionKitError> {
        let mut cells = vec![Vec::new(); Action::COUNT * SubAction::COUNT * ArmAction::COUNT * ArmAction::COUNT];
        for (i, k) in kits.iter().enumerate() {
            if k.id as usize != i {
                return Err(MotionKitError::Malformed { index: i, why: format!("id {} out of order", k.id) });
            }
            if !(k.speed.is_finite() && k.speed >= 0.0 && k.duration.is_finite() && k.duration > 0.0) {
                return Err(MotionKitError::Malformed {
                    index: i,
                    why: format!("speed {} or duration {} is not a finite, positive number", k.speed, k.duration),
                });
            }
            cells[k.category().cell()].push(k.id);
        }
        Ok(Self { kits, cells })
    }

    /// The book's rules against `catalogue`: every kit has exactly one skeletal animation (its
    /// own, 1:1, same type and speed), its rigid and impostor links are the nearest in speed of
    /// the same type, and every rigid and impostor animation is the exact match of some kit.
    pub fn validate(&self, catalogue: &Catalogue) -> Result<(), MotionKitError> {
        if self.kits.len() != catalogue.skeletal.len() {
            return Err(MotionKitError::Malformed {
                index: self.kits.len().min(catalogue.skeletal.len()),
                why: format!("{} kits for {} skeletal animations", self.kits.len(), catalogue.skeletal.len()),
            });
        }
        let mut skeletal_used = vec![false; catalogue.skeletal.len()];
        for k in &self.kits {
            let bad = |list: &'static str, index: u32, why: String| MotionKitError::BadLink {
                kit: k.name.clone(),
                list,
                index,
                why,
            };
            let s = catalogue
                .skeletal
                .get(k.skeletal as usize)
                .ok_or_else(|| bad("skeletal", k.skeletal, "out of range".into()))?;
            if s.category != k.category() || s.speed != k.speed || s.name != k.name {
                return Err(bad("skeletal", k.skeletal, format!("it is `{}`, not the kit's own clip", s.name)));
            }
            if std::mem::replace(&mut skeletal_used[k.skeletal as usize], true) {
                return Err(bad(
                    "skeletal",
                    k.skeletal,
                    "another kit links it too (kits and skeletal clips are 1:1)".into(),
                ));
            }
            for (list, anims, index) in
                [("rigid", &catalogue.rigid, k.rigid), ("impostor", &catalogue.impostor, k.impostor)]
            {
                let a = anims.get(index as usize).ok_or_else(|| bad(list, index, "out of range".into()))?;
                if a.category != k.category() {
                    return Err(bad(list, index, format!("`{}` is of another type", a.name)));
                }
                let best = nearest(anims, k.category(), k.speed)
                    .ok_or(MotionKitError::NoLink { kit: k.name.clone(), list })?;
                let best_gap = (anims[best as usize].speed - k.speed).abs();
                if (a.speed - k.speed).abs() > best_gap {
                    return Err(bad(list, index, format!("`{}` is nearer in speed", anims[best as usize].name)));
                }
            }
        }
        // Rule 2 at the level of the lists: each rigid and impostor clip is baked from the
        // skeletal clip of one kit (same type, same speed).
        for (list, anims) in [("rigid", &catalogue.rigid), ("impostor", &catalogue.impostor)] {
            for a in anims.iter() {
                if self.source_kit(a).is_none() {
                    return Err(MotionKitError::Orphan { list, name: a.name.clone() });
                }
            }
        }
        Ok(())
    }

    /// The kit whose skeletal clip `anim` (a rigid or impostor animation) is baked from: same
    /// type and speed. The book's "rigid motion kit id" and "impostor motion kit id".
    #[must_use]
    pub fn source_kit(&self, anim: &AnimSpec) -> Option<&MotionKit> {
        self.cell(anim.category).iter().map(|&id| &self.kits[id as usize]).find(|k| k.speed == anim.speed)
    }

    /// Rule 1: every template stores the catalogue's three lists, same length and order, so
    /// every kit's links are valid for every template.
    pub fn validate_templates(
        &self,
        catalogue: &Catalogue,
        templates: &[TemplateAnimations],
    ) -> Result<(), MotionKitError> {
        for t in templates {
            for (list, have, want) in [
                ("skeletal", &t.skeletal, &catalogue.skeletal),
                ("rigid", &t.rigid, &catalogue.rigid),
                ("impostor", &t.impostor, &catalogue.impostor),
            ] {
                let err = |why: String| MotionKitError::Template { template: t.template.to_owned(), why };
                if have.len() != want.len() {
                    return Err(err(format!("{} {list} animations, the kits need {}", have.len(), want.len())));
                }
                if let Some((i, (h, w))) = have.iter().zip(want).enumerate().find(|(_, (h, w))| **h != w.name) {
                    return Err(err(format!("{list} animation {i} is `{h}`, the kits need `{}`", w.name)));
                }
            }
        }
        Ok(())
    }

    /// All kits, by id.
    #[must_use]
    pub fn kits(&self) -> &[MotionKit] {
        &self.kits
    }

    /// The kit of id `id`, if any.
    #[must_use]
    pub fn get(&self, id: u32) -> Option<&MotionKit> {
        self.kits.get(id as usize)
    }

    /// The kit ids of one cell of the 4-D table (empty for types nobody animates).
    #[must_use]
    pub fn cell(&self, category: Category) -> &[u32] {
        &self.cells[category.cell()]
    }

    /// `table[action][subaction][left][right]`.
    #[must_use]
    pub fn lookup(&self, action: Action, subaction: SubAction, left: ArmAction, right: ArmAction) -> &[u32] {
        self.cell(Category::new(action, subaction, left, right))
    }

    /// A random kit of the query's type; with a speed, one of the kits nearest to it.
    pub fn choose<R: Rng + ?Sized>(&self, query: KitQuery, rng: &mut R) -> Option<&MotionKit> {
        let ids = self.lookup(query.action, query.subaction, query.left, query.right);
        if ids.is_empty() {
            return None;
        }
        let pick = match query.speed.filter(|v| v.is_finite()) {
            None => ids[rng.random_range(0..ids.len())],
            Some(v) => {
                let gap = |id: u32| (self.kits[id as usize].speed - v).abs();
                let best = ids.iter().map(|&id| gap(id)).min_by(f32::total_cmp)?;
                let nearest: Vec<u32> = ids.iter().copied().filter(|&id| gap(id) == best).collect();
                nearest[rng.random_range(0..nearest.len())]
            }
        };
        self.kits.get(pick as usize)
    }

    /// Any kit at all, uniformly (a varied crowd); `None` only for an empty table.
    pub fn choose_any<R: Rng + ?Sized>(&self, rng: &mut R) -> Option<&MotionKit> {
        if self.kits.is_empty() {
            return None;
        }
        self.kits.get(rng.random_range(0..self.kits.len()))
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand::rngs::ChaCha8Rng;

    use super::*;

    fn catalogue() -> Catalogue {
        Catalogue::default_set(|_, v| if v > 0.0 { 1.0 + 1.0 / v } else { 4.0 })
    }

    fn table() -> MotionKitTable {
        MotionKitTable::build(&catalogue()).unwrap()
    }

    const WALK: Category = Category::new(Action::Walk, SubAction::None, ArmAction::None, ArmAction::None);

    #[test]
    fn names_are_exact_and_unique() {
        assert_eq!(clip_name(WALK, 150), "walk_1.5ms");
        assert_eq!(clip_name(WALK, 200), "walk_2.0ms");
        assert_eq!(clip_name(Category { action: Action::Run, ..WALK }, 275), "run_2.75ms");
        let phone = Category { left: ArmAction::Phone, right: ArmAction::Pocket, ..WALK };
        assert_eq!(clip_name(phone, 50), "walk_0.5ms_phone_pocket");
        assert_eq!(clip_name(STILL[0], 0), "stand_idle");
        let c = catalogue();
        for list in [&c.skeletal, &c.rigid, &c.impostor] {
            let names: std::collections::BTreeSet<_> = list.iter().map(|a| &a.name).collect();
            assert_eq!(names.len(), list.len());
        }
        // Walks every 0.1 m/s per arm variant, runs every 0.25, stills.
        assert_eq!(c.skeletal.len(), 16 * WALK_ARMS.len() + 7 + STILL.len());
        assert!(c.rigid.len() < c.skeletal.len() && c.impostor.len() < c.rigid.len());
    }

    #[test]
    fn one_skeletal_per_kit_and_nearest_links() {
        let c = catalogue();
        let t = table();
        assert_eq!(t.kits().len(), c.skeletal.len());
        let mut seen = std::collections::BTreeSet::new();
        for k in t.kits() {
            assert!(seen.insert(k.skeletal), "skeletal {} linked twice", k.skeletal);
            assert_eq!(c.skeletal[k.skeletal as usize].name, k.name);
            // Brute force: no animation of the same type is strictly nearer in speed.
            for (list, index) in [(&c.rigid, k.rigid), (&c.impostor, k.impostor)] {
                let linked = &list[index as usize];
                assert_eq!(linked.category, k.category(), "{}", k.name);
                for other in list.iter().filter(|a| a.category == k.category()) {
                    assert!(
                        (linked.speed - k.speed).abs() <= (other.speed - k.speed).abs(),
                        "{} → {}",
                        k.name,
                        linked.name
                    );
                }
            }
        }
        // The book's example: a walk at 1.7 m/s plays the 1.5 m/s rigid animation.
        let k = t.kits().iter().find(|k| k.name == "walk_1.7ms").unwrap();
        assert_eq!(c.rigid[k.rigid as usize].name, "walk_1.5ms");
        assert_eq!(c.impostor[k.impostor as usize].name, "walk_1.5ms");
        let k = t.kits().iter().find(|k| k.name == "run_3.5ms").unwrap();
        assert_eq!(c.rigid[k.rigid as usize].name, "run_3.5ms");
        assert_eq!(c.impostor[k.impostor as usize].name, "run_3.0ms", "tie 3.0/4.0 impostor → the first");
        // Every rigid and impostor animation is some kit's exact clip (rule 2).
        for a in c.rigid.iter().chain(&c.impostor) {
            assert_eq!(t.source_kit(a).unwrap().name, a.name);
        }
    }

    #[test]
    fn broken_links_are_caught() {
        let c = catalogue();
        let t = table();
        // A far rigid link.
        let mut kits = t.kits().to_vec();
        let i = kits.iter().position(|k| k.name == "walk_1.7ms").unwrap();
        kits[i].rigid = c.rigid.iter().position(|a| a.name == "walk_0.5ms").unwrap() as u32;
        let err = MotionKitTable::from_kits(kits).unwrap().validate(&c).unwrap_err();
        assert!(matches!(err, MotionKitError::BadLink { list: "rigid", .. }), "{err}");
        // A link to another type.
        let mut kits = t.kits().to_vec();
        kits[i].impostor = c.impostor.iter().position(|a| a.name == "run_3.0ms").unwrap() as u32;
        let err = MotionKitTable::from_kits(kits).unwrap().validate(&c).unwrap_err();
        assert!(matches!(err, MotionKitError::BadLink { list: "impostor", .. }), "{err}");
        // Two kits on one skeletal clip.
        let mut kits = t.kits().to_vec();
        kits[1].skeletal = 0;
        assert!(MotionKitTable::from_kits(kits).unwrap().validate(&c).is_err());
        // A type with no rigid animation at all.
        let mut c2 = c.clone();
        c2.rigid.retain(|a| a.category.action != Action::Run);
        assert!(matches!(MotionKitTable::build(&c2), Err(MotionKitError::NoLink { list: "rigid", .. })));
        // A rigid animation with no exact skeletal clip.
        let mut c3 = c.clone();
        c3.rigid[0].speed = 0.55;
        assert!(matches!(MotionKitTable::build(&c3), Err(MotionKitError::Orphan { .. })));
    }

    #[test]
    fn kits_are_valid_for_every_template() {
        let c = catalogue();
        let t = table();
        let names = |l: &[AnimSpec]| l.iter().map(|a| a.name.clone()).collect::<Vec<_>>();
        let (s, r, i) = (names(&c.skeletal), names(&c.rigid), names(&c.impostor));
        fn refs(v: &[String]) -> Vec<&str> {
            v.iter().map(String::as_str).collect()
        }
        let ok: Vec<TemplateAnimations> = ["man", "woman", "child"]
            .iter()
            .map(|n| TemplateAnimations { template: n, skeletal: refs(&s), rigid: refs(&r), impostor: refs(&i) })
            .collect();
        t.validate_templates(&c, &ok).unwrap();
        let mut missing = ok.clone();
        missing[2].impostor.pop();
        let err = t.validate_templates(&c, &missing).unwrap_err();
        assert!(err.to_string().contains("child"), "{err}");
        let mut swapped = ok.clone();
        swapped[1].rigid.swap(0, 1);
        assert!(matches!(t.validate_templates(&c, &swapped), Err(MotionKitError::Template { .. })));
    }

    #[test]
    fn choose_honours_constraints_and_nearest_speed() {
        let t = table();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let q = KitQuery {
            action: Action::Walk,
            subaction: SubAction::None,
            left: ArmAction::None,
            right: ArmAction::Phone,
            speed: Some(1.33),
        };
        for _ in 0..20 {
            let k = t.choose(q, &mut rng).unwrap();
            assert_eq!((k.action, k.left, k.right), (Action::Walk, ArmAction::None, ArmAction::Phone));
            assert_eq!(k.name, "walk_1.3ms_none_phone");
        }
        // Out of range: the nearest end.
        let k = t.choose(KitQuery { speed: Some(9.0), action: Action::Run, right: ArmAction::None, ..q }, &mut rng);
        assert_eq!(k.unwrap().name, "run_4.0ms");
        // No speed: every kit of the cell, and only those, comes out.
        let mut seen = std::collections::BTreeSet::new();
        for _ in 0..2000 {
            let k = t.choose(KitQuery { speed: None, ..q }, &mut rng).unwrap();
            assert_eq!(k.category(), Category::new(Action::Walk, SubAction::None, ArmAction::None, ArmAction::Phone));
            seen.insert(k.id);
        }
        assert_eq!(seen.len(), 16);
        // An empty cell.
        let none = KitQuery { action: Action::Sit, subaction: SubAction::Dance, speed: None, ..q };
        assert!(t.choose(none, &mut rng).is_none());
        // NaN speed is treated as no speed, never a panic.
        assert!(t.choose(KitQuery { speed: Some(f32::NAN), ..q }, &mut rng).is_some());
        assert!(t.choose_any(&mut rng).is_some());
        // Deterministic for a seed.
        let draw = |seed| {
            let mut r = ChaCha8Rng::seed_from_u64(seed);
            (0..10).map(|_| t.choose_any(&mut r).unwrap().id).collect::<Vec<_>>()
        };
        assert_eq!(draw(5), draw(5));
    }

    #[test]
    fn table_cells_partition_the_kits() {
        let t = table();
        let mut total = 0;
        for &a in Action::ALL {
            for &s in SubAction::ALL {
                for &l in ArmAction::ALL {
                    for &r in ArmAction::ALL {
                        for &id in t.lookup(a, s, l, r) {
                            assert_eq!(t.get(id).unwrap().category(), Category::new(a, s, l, r));
                            total += 1;
                        }
                    }
                }
            }
        }
        assert_eq!(total, t.kits().len());
        assert!(t.lookup(Action::Sit, SubAction::Dance, ArmAction::None, ArmAction::None).is_empty());
        for &a in Action::ALL {
            assert_eq!(Action::from_id(i64::from(a.id())), Some(a));
        }
        assert_eq!(ArmAction::from_id(3), None);
        assert_eq!(SubAction::from_id(-1), None);
    }
}
