//! Procedural skeletal animations for the human templates (book 7.4: the motion kits' clips):
//! walk and run cycles at any speed with planted feet, idle, talk, sit, and arm variants
//! (hand in the pocket, holding a phone) layered over them with
//! [`crate::crowd::assets::animation::layer_clip`].
//!
//! Gait model (per gait cycle = two steps):
//! * walk: cycle frequency `f = 0.80 · v^0.5 · √(L₀/L)` Hz (cadence grows as the square root
//!   of speed, scaled for leg length `L` at equal Froude number, L₀ = 0.926 m), stride
//!   `S = v / f`, stance fraction `β = 0.67 − 0.06 v̂` (double support shrinks with speed);
//! * run: `f = 1.25 · v^0.15 · √(L₀/L)`, `S = v / f`, `β = 0.44 − 0.06 (v̂ − 2.5)` (< 0.5: a
//!   flight phase).
//!
//! `v̂ = v·√(L₀/L)` is the speed at the reference leg's Froude number; the foot rolls further
//! (stronger heel strike, earlier heel-off, higher toe-off) as it grows.
//!
//! Feet: each stance rolls heel → flat → toes. The ground contact point (heel, then toes) is
//! fixed in the world: in the clip's in-place frame it moves backwards at exactly `v`. The legs
//! are solved with analytic two-bone IK from the hip to the planned ankle; the pelvis is
//! lowered where a leg could not reach (smoothly), which produces the walk's bob.
//!
//! Files: `gait` (the parameters above) → `rig` (skeleton rig, IK, foot roll) → `cycle`
//! (walks and runs) and `poses` (idle, talk, sit, arm layers).

mod cycle;
mod gait;
mod poses;
mod rig;

pub use self::cycle::{cycle, run, walk};
pub use self::gait::{Gait, KEYFRAME_RATE, RUN_RANGE, WALK_RANGE, run_gait, run_speeds, walk_gait, walk_speeds};
pub use self::poses::{BENCH_HEIGHT, PhoneHold, arm_mask, idle, phone, pocket, sit, talk};
use crate::crowd::assets::animation::Clip;
use crate::crowd::assets::skeleton::{Proportions, Skeleton};

/// The clip library of a template: walks every 0.1 m/s from 0.5 to 2.0, runs every 0.25 m/s
/// from 2.5 to 4.0, then idle, talk and sit.
#[must_use]
pub fn library(skeleton: &Skeleton, proportions: &Proportions) -> Vec<Clip> {
    let mut clips: Vec<Clip> = walk_speeds().into_iter().map(|v| walk(skeleton, proportions, v)).collect();
    clips.extend(run_speeds().into_iter().map(|v| run(skeleton, proportions, v)));
    clips.push(idle(skeleton, proportions));
    clips.push(talk(skeleton, proportions));
    clips.push(sit(skeleton, proportions));
    clips
}

#[cfg(test)]
mod tests {
    use glam::{Quat, Vec3};

    use super::gait::REFERENCE_LEG;
    use super::rig::{Leg, Rig};
    use super::*;
    use crate::crowd::assets::animation::{
        AnimationCache, BodySide, Detail, PoseOutput, angle_between, evaluate, layer_clip,
    };
    use crate::crowd::assets::skeleton::HumanKind;

    /// World positions over two cycles, sampled 4× per keyframe, of a foot's heel and toes
    /// points; returns the max horizontal slide of either point while it touches the ground,
    /// and the number of contact samples.
    fn foot_slide(s: &Skeleton, clip: &Clip, leg: &Leg) -> (f32, usize) {
        let mut cache = AnimationCache::new(s);
        let mut out = PoseOutput::default();
        let steps = 4 * (clip.keyframes.len() - 1) * 2;
        let dt = clip.span() * 2.0 / steps as f32;
        let mut heel = Vec::new();
        let mut toes = Vec::new();
        for i in 0..=steps {
            let t = i as f32 * dt;
            evaluate(s, clip, t, Detail::Body, &mut cache, &mut out);
            let travel = Vec3::new(0.0, 0.0, clip.speed * t);
            heel.push(out.world[leg.foot].transform_point(leg.heel_rel) + travel);
            toes.push(out.world[leg.toes].translation + travel);
        }
        let mut worst = 0.0_f32;
        let mut contacts = 0;
        for (points, ground) in [(&heel, 0.0), (&toes, leg.ankle_y + leg.toe_rel.y)] {
            assert!(points.iter().all(|p| p.is_finite() && p.y > ground - 0.01), "{} under the ground", clip.name);
            let on = |p: &Vec3| p.y <= ground + 0.002;
            let mut i = 0;
            while i < points.len() {
                if !on(&points[i]) {
                    i += 1;
                    continue;
                }
                let start = i;
                while i < points.len() && on(&points[i]) {
                    i += 1;
                }
                // Only runs fully inside the sampled window.
                if start > 0 && i < points.len() {
                    contacts += i - start;
                    let first = points[start];
                    for p in &points[start..i] {
                        worst = worst.max(Vec3::new(p.x - first.x, 0.0, p.z - first.z).length());
                    }
                }
            }
        }
        (worst, contacts)
    }

    #[test]
    fn feet_do_not_slide_at_any_library_speed() {
        for kind in HumanKind::ALL {
            let p = Proportions::of(kind);
            let s = Skeleton::human(&p);
            let rig = Rig::new(&s).unwrap();
            let clips = walk_speeds()
                .into_iter()
                .map(|v| walk(&s, &p, v))
                .chain(run_speeds().into_iter().map(|v| run(&s, &p, v)));
            for clip in clips {
                for leg in &rig.legs {
                    let (slide, contacts) = foot_slide(&s, &clip, leg);
                    assert!(contacts > 8, "{} {kind:?}: the foot touches the ground ({contacts})", clip.name);
                    assert!(slide < 0.02, "{} {kind:?}: foot slides {slide} m", clip.name);
                }
            }
        }
    }

    #[test]
    fn pelvis_stays_natural_at_every_speed() {
        // Walking moves the pelvis ~4–5 cm up and down; running lowers it a few cm and bobs it
        // ~6–10 cm (less for a smaller body: the lower bound scales with the leg). The child
        // walking at 1.9–2.0 m/s (Froude number ~0.65, near its walk–run transition) keeps a
        // slightly deeper dip.
        for kind in HumanKind::ALL {
            let p = Proportions::of(kind);
            let s = Skeleton::human(&p);
            let (walk_low, walk_bob) = if kind == HumanKind::Child { (-0.07, 0.06) } else { (-0.06, 0.05) };
            for v in walk_speeds() {
                let (lo, bob, _) = pelvis_and_slide(&s, &walk(&s, &p, v));
                assert!(lo >= walk_low && bob <= walk_bob, "walk {v} {kind:?}: lowest {lo} bob {bob}");
            }
            let min_bob = 0.055 * p.leg_fraction * p.height / REFERENCE_LEG;
            for v in run_speeds() {
                let (lo, bob, _) = pelvis_and_slide(&s, &run(&s, &p, v));
                assert!(lo >= -0.10 && (min_bob..=0.10).contains(&bob), "run {v} {kind:?}: lowest {lo} bob {bob}");
            }
        }
    }

    #[test]
    fn stride_and_frequency_grow_with_speed() {
        for kind in HumanKind::ALL {
            let p = Proportions::of(kind);
            let s = Skeleton::human(&p);
            for (speeds, gait) in [
                (walk_speeds(), walk_gait as fn(&Proportions, f32) -> Gait),
                (run_speeds(), run_gait as fn(&Proportions, f32) -> Gait),
            ] {
                let gaits: Vec<Gait> = speeds.iter().map(|&v| gait(&p, v)).collect();
                for w in gaits.windows(2) {
                    assert!(w[1].stride > w[0].stride && w[1].frequency > w[0].frequency, "{w:?}");
                }
                for (g, &v) in gaits.iter().zip(&speeds) {
                    assert!((g.speed - v).abs() < 1e-6 && (g.stride * g.frequency - v).abs() < 1e-4);
                    let clip = cycle(&s, *g);
                    assert_eq!(clip.speed, v);
                    assert!((clip.span() - 1.0 / g.frequency).abs() < 1e-4, "{}", clip.name);
                }
            }
            assert!(run_gait(&p, 2.5).stance < 0.5, "running has a flight phase");
            assert!(walk_gait(&p, 2.0).stance > 0.5, "walking has double support");
        }
        let man = walk_gait(&Proportions::of(HumanKind::Man), 1.4);
        assert!((1.3..1.7).contains(&man.stride) && (0.8..1.1).contains(&man.frequency), "{man:?}");
    }

    fn all_clips(s: &Skeleton, p: &Proportions) -> Vec<Clip> {
        let mut clips = library(s, p);
        for side in [BodySide::Left, BodySide::Right] {
            clips.push(pocket(s, side));
            clips.push(phone(s, side, PhoneHold::Ear));
            clips.push(phone(s, side, PhoneHold::Chest));
        }
        clips
    }

    #[test]
    fn clips_are_unit_finite_and_loop_seamlessly() {
        for kind in HumanKind::ALL {
            let p = Proportions::of(kind);
            let s = Skeleton::human(&p);
            for clip in all_clips(&s, &p) {
                assert!(clip.looping && clip.keyframes.len() >= 2, "{}", clip.name);
                assert!((clip.frequency - KEYFRAME_RATE).abs() < 3.0 || clip.keyframes.len() < 40);
                for k in &clip.keyframes {
                    assert_eq!(k.rotations.len(), s.len());
                    assert!(k.root.is_finite());
                    for q in &k.rotations {
                        assert!(q.is_finite() && (q.length() - 1.0).abs() < 1e-4, "{} {q}", clip.name);
                    }
                }
                let (first, last) = (&clip.keyframes[0], clip.keyframes.last().unwrap());
                assert!(first.root.distance(last.root) < 1e-4, "{}", clip.name);
                let mut seam = 0.0_f32;
                let mut step = 0.0_f32;
                let n = clip.keyframes.len();
                for j in 0..s.len() {
                    seam = seam.max(angle_between(first.rotations[j], last.rotations[j]));
                    // The step across the seam is like any other step (no kink in the loop).
                    let across = angle_between(clip.keyframes[n - 2].rotations[j], first.rotations[j]);
                    let inside = (1..n)
                        .map(|i| angle_between(clip.keyframes[i - 1].rotations[j], clip.keyframes[i].rotations[j]))
                        .fold(0.0, f32::max);
                    step = step.max(across - 2.0 * inside - 1e-3);
                }
                assert!(seam < 1e-3, "{}: first != last ({seam})", clip.name);
                assert!(step <= 0.0, "{}: kink at the seam ({step})", clip.name);
            }
        }
    }

    #[test]
    fn talk_moves_the_jaw_only_in_full_detail() {
        let p = Proportions::of(HumanKind::Woman);
        let s = Skeleton::human(&p);
        let clip = talk(&s, &p);
        let jaw = usize::from(s.find("jaw").unwrap());
        let head = usize::from(s.find("head").unwrap());
        let fingers: Vec<usize> =
            s.joints.iter().enumerate().filter(|(_, j)| j.name.starts_with("index_")).map(|(i, _)| i).collect();
        let mut cache = AnimationCache::new(&s);
        let mut out = PoseOutput::default();
        let (mut full_jaw, mut full_finger) = (0.0_f32, 0.0_f32);
        for k in 0..40 {
            let t = k as f32 * 0.1;
            evaluate(&s, &clip, t, Detail::Body, &mut cache, &mut out);
            let rel =
                |out: &PoseOutput, j: usize, parent: usize| out.world[parent].inverse().mul(&out.world[j]).rotation;
            assert!(angle_between(rel(&out, jaw, head), Quat::IDENTITY) < 1e-4);
            for &f in &fingers {
                let parent = usize::from(s.joints[f].parent.unwrap());
                assert!(angle_between(rel(&out, f, parent), Quat::IDENTITY) < 1e-4);
            }
            evaluate(&s, &clip, t, Detail::Full, &mut cache, &mut out);
            full_jaw = full_jaw.max(angle_between(rel(&out, jaw, head), Quat::IDENTITY));
            let f = fingers[1];
            full_finger =
                full_finger.max(angle_between(rel(&out, f, usize::from(s.joints[f].parent.unwrap())), Quat::IDENTITY));
        }
        assert!(full_jaw > 0.1, "jaw opens: {full_jaw}");
        assert!(full_finger > 0.2, "fingers move: {full_finger}");
    }

    #[test]
    fn postures_put_hands_and_hips_where_they_belong() {
        let p = Proportions::of(HumanKind::Man);
        let s = Skeleton::human(&p);
        let rig = Rig::new(&s).unwrap();
        let mut cache = AnimationCache::new(&s);
        let mut out = PoseOutput::default();
        let hand_l = rig.arms[0].hand;
        // Sitting: hips at the bench, knees bent, feet on the ground.
        evaluate(&s, &sit(&s, &p), 0.0, Detail::Full, &mut cache, &mut out);
        let hip = out.world[rig.legs[0].thigh].translation;
        let knee = out.world[rig.legs[0].calf].translation;
        let ankle = out.world[rig.legs[0].foot].translation;
        assert!((hip.y - BENCH_HEIGHT - 0.05 * p.height).abs() < 0.03, "{hip}");
        assert!(knee.z > hip.z + 0.3 && (ankle.y - rig.legs[0].ankle_y).abs() < 0.02, "{knee} {ankle}");
        // Phone at the ear, pocket at the hip, phone before the chest.
        let walk_clip = walk(&s, &p, 1.3);
        let head = usize::from(s.find("head").unwrap());
        for (layer, check) in [
            (phone(&s, BodySide::Left, PhoneHold::Ear), 0),
            (pocket(&s, BodySide::Left), 1),
            (phone(&s, BodySide::Left, PhoneHold::Chest), 2),
        ] {
            let clip = layer_clip(&walk_clip, &layer, &arm_mask(&s, BodySide::Left), "layered");
            evaluate(&s, &clip, 0.3, Detail::Full, &mut cache, &mut out);
            let hand = out.world[hand_l].translation;
            match check {
                0 => assert!(hand.distance(out.world[head].translation) < 0.2, "{hand}"),
                1 => {
                    let hip = out.world[rig.legs[0].thigh].translation;
                    assert!((hand.y - hip.y).abs() < 0.15 && hand.x > hip.x, "{hand} {hip}");
                }
                _ => assert!(hand.z > 0.15 && hand.y > 0.6 * p.height, "{hand}"),
            }
        }
    }

    #[test]
    fn any_speed_gives_a_valid_clip() {
        let p = Proportions::of(HumanKind::Child);
        let s = Skeleton::human(&p);
        for v in [f32::NAN, -1.0, 0.0, 0.05, 9.0, f32::INFINITY] {
            for clip in [walk(&s, &p, v), run(&s, &p, v)] {
                assert!(clip.speed.is_finite() && clip.speed > 0.0);
                assert!(clip.keyframes.iter().all(|k| k.root.is_finite() && k.rotations.iter().all(|q| q.is_finite())));
            }
        }
        let empty = Skeleton { joints: vec![] };
        assert!(walk(&empty, &p, 1.0).keyframes.len() >= 2);
    }

    /// Lowest root offset, bob (max − min root height) and worst foot slide of a clip.
    fn pelvis_and_slide(s: &Skeleton, clip: &Clip) -> (f32, f32, f32) {
        let rig = Rig::new(s).unwrap();
        let ys: Vec<f32> = clip.keyframes.iter().map(|k| k.root.y).collect();
        let (lo, hi) = (ys.iter().copied().fold(f32::MAX, f32::min), ys.iter().copied().fold(f32::MIN, f32::max));
        let slide = rig.legs.iter().map(|leg| foot_slide(s, clip, leg).0).fold(0.0, f32::max);
        (lo, hi - lo, slide)
    }

    #[test]
    fn print_gait_table() {
        // Documentation aid (run with --nocapture): stride, frequency, stance and keyframes of
        // the man's gait, then the lowest root offset, the pelvis bob and the worst foot slide
        // of each template (man, woman, child).
        let speeds = walk_speeds().into_iter().map(|v| (v, false)).chain(run_speeds().into_iter().map(|v| (v, true)));
        for (v, running) in speeds {
            let p = Proportions::of(HumanKind::Man);
            let g = if running { run_gait(&p, v) } else { walk_gait(&p, v) };
            let mut line = format!(
                "{v:5.2} m/s stride {:.3} m freq {:.3} Hz stance {:.3} keys {}",
                g.stride,
                g.frequency,
                g.stance,
                cycle(&Skeleton::human(&p), g).keyframes.len()
            );
            for kind in HumanKind::ALL {
                let p = Proportions::of(kind);
                let s = Skeleton::human(&p);
                let clip = if running { run(&s, &p, v) } else { walk(&s, &p, v) };
                let (lo, bob, slide) = pelvis_and_slide(&s, &clip);
                line += &format!(" | {kind:?} lowest {lo:.3} bob {bob:.3} slide {slide:.4}");
            }
            println!("{line}");
        }
    }
}
