//! Generating the assets (book 7.2, 7.4): every template's skeletal clips, their rigid and
//! impostor bakes, the motion kits and the accessories. Deterministic.

use rayon::prelude::*;

use super::contents::{Assets, TemplateAssets};
use crate::crowd::assets::accessory;
use crate::crowd::assets::animation::{BodySide, Clip, Detail, Keyframe, layer_clip, sample};
use crate::crowd::assets::body::{HumanTemplate, build_template};
use crate::crowd::assets::impostor::{IMPOSTOR_FREQUENCY, ImpostorAnimation, ViewLayout};
use crate::crowd::assets::locomotion::{self, PhoneHold};
use crate::crowd::assets::motion_kit::{Action, AnimSpec, ArmAction, Catalogue, MotionKitTable, SubAction};
use crate::crowd::assets::skeleton::HumanKind;
use crate::crowd::assets::skinning::{RigidAnimation, SkinnedMesh, rigid_keyframes};

/// Which LOD rigid animations pre-deform: the last (coarsest) one. Rigid meshes are shown
/// farther than deformable ones (book 7.2.3).
#[must_use]
pub fn rigid_lod(template: &HumanTemplate) -> usize {
    template.lods.len().saturating_sub(1)
}

/// Keyframes per second of the rigid animations (book Table 7.1: 20 Hz).
pub const RIGID_FREQUENCY: f32 = 20.0;

/// The skeletal clip of `spec` for one template, named as the catalogue names it. Arm
/// actions are layered over the base clip: a pocket is [`locomotion::pocket`], a phone in the
/// right hand is held at the ear (a call), in the left hand in front of the chest (reading).
#[must_use]
pub fn skeletal_clip(template: &HumanTemplate, spec: &AnimSpec) -> Clip {
    let (s, p) = (&template.skeleton, &template.proportions);
    let c = spec.category;
    let mut clip = match (c.action, c.subaction) {
        (Action::Walk, _) => locomotion::walk(s, p, spec.speed),
        (Action::Run, _) => locomotion::run(s, p, spec.speed),
        (Action::Sit, _) => locomotion::sit(s, p),
        (Action::Stand, SubAction::Talk) => locomotion::talk(s, p),
        (Action::Stand, _) => locomotion::idle(s, p),
    };
    for (side, arm) in [(BodySide::Left, c.left), (BodySide::Right, c.right)] {
        let layer = match arm {
            ArmAction::None => continue,
            ArmAction::Pocket => locomotion::pocket(s, side),
            ArmAction::Phone if side == BodySide::Right => locomotion::phone(s, side, PhoneHold::Ear),
            ArmAction::Phone => locomotion::phone(s, side, PhoneHold::Chest),
        };
        clip = layer_clip(&clip, &layer, &locomotion::arm_mask(s, side), &spec.name);
    }
    clip.name.clone_from(&spec.name);
    clip
}

/// `clip` resampled at about `frequency` keyframes per second over the same span (the times
/// of the new keyframes are evenly spread; a looping clip keeps its closing keyframe).
#[must_use]
pub fn resample(clip: &Clip, frequency: f32) -> Clip {
    let span = clip.span();
    if !(span > 0.0 && frequency.is_finite() && frequency > 0.0) {
        return clip.clone();
    }
    let intervals = ((span * frequency).round() as usize).max(1);
    let mut keyframes = Vec::with_capacity(intervals + 1);
    for k in 0..=intervals {
        let mut kf = Keyframe::default();
        // The last keyframe at exactly the span (a looping clip's closing posture, not a wrap).
        let t = if k == intervals { span } else { k as f32 * span / intervals as f32 };
        if k == intervals && clip.looping {
            kf.clone_from(&keyframes[0]);
        } else {
            sample(clip, t, &mut kf);
        }
        keyframes.push(kf);
    }
    Clip { keyframes, frequency: intervals as f32 / span, duration: span, ..clip.clone() }
}

/// The rigid animation of a skeletal clip for one template: resampled at
/// [`RIGID_FREQUENCY`], each keyframe pre-deformed on the [`rigid_lod`] mesh.
#[must_use]
pub fn rigid_animation(template: &HumanTemplate, clip: &Clip) -> RigidAnimation {
    let lod = &template.lods[rigid_lod(template)];
    let mesh =
        SkinnedMesh { positions: &lod.positions, normals: &lod.normals, joints: &lod.joints, weights: &lod.weights };
    rigid_keyframes(&template.skeleton, &resample(clip, RIGID_FREQUENCY), mesh, Detail::Body)
}

/// The impostor animation of a skeletal clip: about [`IMPOSTOR_FREQUENCY`] of its distinct
/// keyframes (a looping clip's closing keyframe repeats its first).
#[must_use]
pub fn impostor_animation(clip: &Clip, layout: &ViewLayout) -> ImpostorAnimation {
    let distinct = if clip.looping { clip.keyframes.len().saturating_sub(1) } else { clip.keyframes.len() };
    ImpostorAnimation::from_clip(&clip.name, distinct as u32, clip.span(), IMPOSTOR_FREQUENCY, layout.clone())
}

/// Generates the default assets: the three templates, the default catalogue's clips, their
/// rigid and impostor bakes, the kits and the accessories. Deterministic.
///
/// # Panics
/// If the generated kits break the book's rules (a generator bug; tests catch it).
#[must_use]
pub fn build_default_assets() -> Assets {
    build_default_assets_with(Vec::new())
}

/// [`build_default_assets`] with `imported` templates after the built-in ones.
///
/// # Panics
/// As [`build_default_assets`].
#[must_use]
pub fn build_default_assets_with(imported: Vec<HumanTemplate>) -> Assets {
    let mut templates: Vec<HumanTemplate> = HumanKind::ALL.par_iter().map(|&k| build_template(k)).collect();
    templates.extend(imported);
    build_assets_from(templates, &Catalogue::default_set(|_, _| 1.0))
}

/// Generates the assets of `kinds` for `catalogue` (its durations are replaced by the first
/// template's clip spans: a kit's duration is that of the reference template; each template's
/// own clips may be shorter or longer, their gait scaled to its legs).
///
/// # Panics
/// As [`build_default_assets`].
#[must_use]
pub fn build_assets(kinds: &[HumanKind], catalogue: &Catalogue) -> Assets {
    build_assets_from(kinds.par_iter().map(|&k| build_template(k)).collect(), catalogue)
}

/// [`build_assets`] for already built templates.
///
/// # Panics
/// As [`build_default_assets`].
#[must_use]
pub fn build_assets_from(templates: Vec<HumanTemplate>, catalogue: &Catalogue) -> Assets {
    let layout = ViewLayout::default();
    let clips: Vec<Vec<Clip>> =
        templates.iter().map(|t| catalogue.skeletal.par_iter().map(|s| skeletal_clip(t, s)).collect()).collect();
    let mut catalogue = catalogue.clone();
    let span_of =
        |name: &str| clips.first().and_then(|c| c.iter().find(|c| c.name == name)).map_or(1.0, |c| c.span().max(1e-3));
    for list in [&mut catalogue.skeletal, &mut catalogue.rigid, &mut catalogue.impostor] {
        for spec in list.iter_mut() {
            spec.duration = span_of(&spec.name);
        }
    }
    let kits = MotionKitTable::build(&catalogue).expect("the default catalogue follows the motion-kit rules");
    let templates = templates
        .into_iter()
        .zip(clips)
        .map(|(template, skeletal)| {
            let source = |spec: &AnimSpec| {
                let kit = kits.source_kit(spec).expect("validated: every animation has its source kit");
                &skeletal[kit.skeletal as usize]
            };
            let rigid = catalogue.rigid.par_iter().map(|s| rigid_animation(&template, source(s))).collect();
            let impostor = catalogue.impostor.iter().map(|s| impostor_animation(source(s), &layout)).collect();
            TemplateAssets { template, skeletal, rigid, impostor }
        })
        .collect();
    Assets { kits, catalogue, templates, accessories: accessory::library(), impostor_layout: layout }
}

/// The small asset set the database's tests build once and share.
#[cfg(test)]
pub(super) mod small {
    use std::sync::OnceLock;

    use super::*;
    use crate::crowd::assets::body::test_templates;

    /// A small catalogue that keeps the rules: slow walks, three runs, two still clips.
    pub(crate) fn small_catalogue() -> Catalogue {
        let mut c = Catalogue::default_set(|_, _| 1.0);
        c.skeletal.retain(|a| {
            let free = (a.category.left, a.category.right) == (ArmAction::None, ArmAction::None);
            match a.category.action {
                Action::Walk => free && a.speed <= 1.0 || a.name == "walk_1.3ms_none_phone",
                Action::Run => a.speed <= 3.0,
                _ => a.name == "stand_idle" || a.name == "sit_idle",
            }
        });
        let names: Vec<String> = c.skeletal.iter().map(|a| a.name.clone()).collect();
        c.rigid.retain(|a| names.contains(&a.name));
        c.impostor.retain(|a| names.contains(&a.name));
        // The phone walk needs its own rigid and impostor clip: the nearest is itself.
        let phone = c.skeletal.iter().find(|a| a.name == "walk_1.3ms_none_phone").unwrap().clone();
        c.rigid.push(phone.clone());
        c.impostor.push(phone);
        c
    }

    pub(crate) fn small_assets() -> &'static Assets {
        static A: OnceLock<Assets> = OnceLock::new();
        A.get_or_init(|| build_assets_from(test_templates().to_vec(), &small_catalogue()))
    }
}

#[cfg(test)]
mod tests {
    use super::super::contents::template_names;
    use super::small::small_assets;
    use super::*;
    use crate::crowd::assets::body::test_templates;
    use crate::crowd::assets::motion_kit::TemplateAnimations;

    #[test]
    fn generated_animations_follow_the_rules() {
        let a = small_assets();
        let names: Vec<TemplateAnimations> = a.templates.iter().map(template_names).collect();
        a.kits.validate(&a.catalogue).unwrap();
        a.kits.validate_templates(&a.catalogue, &names).unwrap();
        for t in &a.templates {
            let lod = &t.template.lods[rigid_lod(&t.template)];
            for (r, spec) in t.rigid.iter().zip(&a.catalogue.rigid) {
                assert_eq!(r.clip_name, spec.name);
                assert!((r.frequency - RIGID_FREQUENCY).abs() < 2.0, "{}", r.frequency);
                assert!(r.frames.iter().all(|(p, n)| p.len() == lod.positions.len() && n.len() == p.len()));
            }
            for (i, spec) in t.impostor.iter().zip(&a.catalogue.impostor) {
                assert_eq!(i.clip_name, spec.name);
                let clip = t.skeletal.iter().find(|c| c.name == i.clip_name).unwrap();
                assert!(i.keyframes.iter().all(|&k| (k as usize) < clip.keyframes.len()));
                assert!(i.keyframes.len() < clip.keyframes.len());
            }
        }
        // The phone walk has the phone at the right ear: the right hand is higher than the left.
        let t = &a.templates[0];
        let clip = t.skeletal.iter().find(|c| c.name == "walk_1.3ms_none_phone").unwrap();
        let s = &t.template.skeleton;
        let mut cache = crate::crowd::assets::animation::AnimationCache::new(s);
        let mut out = crate::crowd::assets::animation::PoseOutput::default();
        crate::crowd::assets::animation::evaluate(s, clip, 0.3, Detail::Body, &mut cache, &mut out);
        let hand = |n: &str| out.world[usize::from(s.find(n).unwrap())].translation.y;
        assert!(hand("hand_r") > hand("hand_l") + 0.3, "{} {}", hand("hand_r"), hand("hand_l"));
    }

    #[test]
    fn default_catalogue_exists_for_every_template() {
        // Rule 1 on the full default catalogue: every template generates every kit's skeletal
        // clip (rigid and impostor bakes come from these), in the same order.
        let c = Catalogue::default_set(|_, _| 1.0);
        let kits = MotionKitTable::build(&c).unwrap();
        for t in test_templates() {
            let clips: Vec<Clip> = c.skeletal.par_iter().map(|s| skeletal_clip(t, s)).collect();
            for (clip, spec) in clips.iter().zip(&c.skeletal) {
                assert_eq!(clip.name, spec.name);
                assert!(clip.keyframes.len() >= 2 && clip.span() > 0.0, "{}: {}", t.name, spec.name);
                assert!(clip.keyframes.iter().all(|k| k.rotations.len() == t.skeleton.len()));
                assert!((clip.speed - spec.speed).abs() < 1e-6, "{}: {} vs {}", spec.name, clip.speed, spec.speed);
            }
            for list in [&c.rigid, &c.impostor] {
                for a in list.iter() {
                    let kit = kits.source_kit(a).unwrap();
                    assert_eq!(clips[kit.skeletal as usize].name, a.name);
                }
            }
        }
    }
}
