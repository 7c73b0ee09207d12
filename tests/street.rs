//! The endless street: streaming, links, hand-offs, determinism and numerics at scale.

use std::sync::Arc;

use crowdpatch::patch::GenerationConfig;
use crowdpatch::template::DataSet;
use crowdpatch::world::{
    CellId, PatchLibrary, Placed, Population, StreetConfig, StreetLayout, StreetRecipe, StreetWorld, check_links,
};

fn layout(seed: u64) -> Arc<StreetLayout> {
    let data = Arc::new(DataSet::embedded().expect("embedded data"));
    let recipe = StreetRecipe::endless_street(&data).expect("shipped recipe");
    Arc::new(StreetLayout::new(recipe, data, seed, GenerationConfig::default()).expect("layout"))
}

fn world(layout: &Arc<StreetLayout>, threads: usize, view: f64) -> StreetWorld {
    let config = StreetConfig { view_ahead: view, view_behind: 8.0, threads, ..StreetConfig::default() };
    StreetWorld::new(Arc::clone(layout), Arc::new(PatchLibrary::new()), config, 0.0).expect("world")
}

/// The placed patches of the population (in cell order).
fn placed(w: &StreetWorld) -> Vec<Placed> {
    w.ready_cells()
        .filter(|(c, _, _)| w.population().contains(c.key()))
        .map(|(c, plan, patch)| Placed {
            id: c.key(),
            patch: Arc::clone(patch),
            origin: plan.origin,
            neighbours: plan.neighbours.iter().map(|n| n.map(|(c, f)| (c.key(), f))).collect(),
        })
        .collect()
}

#[test]
fn links_of_a_streamed_stretch_are_continuous() {
    let l = layout(11);
    let mut w = world(&l, 2, 72.0);
    w.update(0.0, 1.5, 0.0).unwrap();
    let p = placed(&w);
    assert!(p.len() >= 40, "{} patches", p.len());
    let c = check_links(&p);
    assert!(c.links > 100, "{c:?}");
    assert_eq!(c.unlinked, 0, "{c:?}");
    assert!(c.position <= 1e-4, "{c:?}");
    assert!(c.time <= 1e-9, "{c:?}");
    assert!(c.velocity <= 0.05, "{c:?}");
}

#[test]
fn walkers_keep_their_ids_through_hand_offs() {
    let l = layout(5);
    let mut w = world(&l, 2, 80.0);
    let dt = 1.0 / 60.0;
    let mut ids_seen = std::collections::HashMap::new();
    for step in 0..(60 * 40) {
        let t = f64::from(step) * dt;
        w.update(1.5 * t, 1.5, t).unwrap();
        let a = w.population().audit();
        assert_eq!((a.lost, a.duplicated), (0, 0), "step {step}: {a:?}");
        // A walker's id always names the same person: it never jumps across the world.
        let mut views = Vec::new();
        w.evaluate(&mut views);
        for v in &views {
            if let Some(prev) = ids_seen.insert(v.id, v.world()) {
                assert!(prev.distance(v.world()) < 2.0 * 2.0 * dt + 1e-3, "walker {} jumped", v.id);
            }
        }
        ids_seen.retain(|id, _| views.iter().any(|v| v.id == *id));
    }
    let s = w.population().stats();
    assert!(s.handoffs > 100, "{s:?}");
    assert_eq!(s.broken_links, 0);
}

/// Every step's population — (id, patch, trajectory, lap) of every walker — for a camera
/// path, streamed with `threads` workers.
fn population_trace(threads: usize, speed: f64, steps: u32) -> Vec<Vec<(u64, u64, u32, i64)>> {
    let l = layout(8);
    let mut w = world(&l, threads, 64.0);
    let dt = 1.0 / 60.0;
    let mut trace = Vec::new();
    let mut views = Vec::new();
    for step in 0..steps {
        let t = f64::from(step) * dt;
        w.update(speed * t, speed, t).unwrap();
        w.evaluate(&mut views);
        let mut now: Vec<_> = views.iter().map(|v| (v.id, v.patch, v.trajectory, v.lap)).collect();
        now.sort_unstable();
        trace.push(now);
    }
    trace
}

#[test]
fn walker_ids_do_not_depend_on_threads() {
    // Flying, so that patches arrive from the workers while the camera moves.
    let one = population_trace(1, 30.0, 600);
    let two = population_trace(2, 30.0, 600);
    assert_eq!(one.len(), two.len());
    for (k, (a, b)) in one.iter().zip(&two).enumerate() {
        assert!(a == b, "step {k}: the population differs between 1 and 2 worker threads");
    }
    assert!(one.last().is_some_and(|p| p.len() > 100));
}

#[test]
fn a_period_that_is_not_a_round_number_loses_no_walker() {
    use crowdpatch::world::{HeadlessOptions, run_headless};
    // π = 7.3 s: hand-over instants are not exact decimals, and both sides of a link must
    // still agree on them to the bit.
    let data = Arc::new(DataSet::embedded().unwrap());
    let text = crowdpatch::world::ENDLESS_STREET.1.replace("period: 10.0,", "period: 7.3,");
    let recipe = StreetRecipe::parse(std::path::Path::new("seven.ron"), &text, &data).unwrap();
    let l = Arc::new(StreetLayout::new(recipe, data, 6, GenerationConfig::default()).unwrap());
    // 1/64 s steps hit many of the instants exactly.
    let opts = HeadlessOptions {
        duration: 300.0,
        camera_speed: 1.5,
        steps_per_second: 64,
        audit_every: 1,
        real_time: false,
        street: StreetConfig { view_ahead: 48.0, view_behind: 8.0, threads: 2, ..StreetConfig::default() },
        ..HeadlessOptions::default()
    };
    let r = run_headless(l, &opts).unwrap();
    assert_eq!((r.walkers_lost, r.walkers_duplicated, r.broken_links), (0, 0, 0), "{r:?}");
    assert!(r.handoffs > 1000, "{r:?}");
}

#[test]
fn far_away_and_late_plays_exactly_the_local_motion() {
    // The same patch (same key) at the origin at T = 0 and 10⁷ m away at T = 10⁹ s.
    let l = layout(2);
    let near = CellId { col: 0, row: 1 };
    let plan = l.plan(near).unwrap();
    let far_col =
        (1..200_000).map(|k| 1_250_000 + k).find(|&c| l.plan(CellId { col: c, row: 1 }).unwrap().key == plan.key);
    let far = CellId { col: far_col.expect("a far cell with the same key"), row: 1 };
    let far_plan = l.plan(far).unwrap();
    assert!(far_plan.origin.x >= 1e7);
    let patch = Arc::new(
        crowdpatch::world::generate_key(&plan.key, &plan.input, &plan.template, &l.data, &l.config).unwrap().0,
    );
    let place = |plan: &crowdpatch::world::CellPlan, t0: f64| {
        let mut pop = Population::new(patch.period(), t0);
        pop.load(Placed {
            id: plan.cell.key(),
            patch: Arc::clone(&patch),
            origin: plan.origin,
            neighbours: vec![None; 4],
        });
        pop
    };
    let (mut a, mut b) = (place(&plan, 0.0), place(&far_plan, 1e9));
    let (mut va, mut vb) = (Vec::new(), Vec::new());
    for k in 0..600 {
        // Times that are exact both near 0 and near 10⁹ (multiples of 2⁻⁶ s).
        let dt = f64::from(k) / 64.0;
        a.advance(dt);
        b.advance(1e9 + dt);
        a.evaluate(&mut va);
        b.evaluate(&mut vb);
        assert_eq!(va.len(), vb.len(), "t = {dt}");
        let mut la: Vec<_> = va.iter().map(|v| (v.trajectory, v.local.to_array(), v.velocity.to_array())).collect();
        let mut lb: Vec<_> = vb.iter().map(|v| (v.trajectory, v.local.to_array(), v.velocity.to_array())).collect();
        la.sort_by(|x, y| x.partial_cmp(y).unwrap());
        lb.sort_by(|x, y| x.partial_cmp(y).unwrap());
        assert_eq!(la, lb, "t = {dt}: local motion differs");
        // World positions (f64) 10⁷ m out resolve 2 nm: relative to a camera standing in the
        // patch they are the local motion to within 10 nm (f32 alone would be off by 1 m).
        let camera = far_plan.origin + glam::DVec2::new(4.0, 4.0);
        for v in &vb {
            let relative = v.world() - camera;
            let expected = v.local.as_dvec2() - glam::DVec2::new(4.0, 4.0);
            assert!(relative.distance(expected) < 1e-8, "{relative} vs {expected}");
        }
    }
}

#[test]
fn a_stretch_exports_the_same_bytes_whatever_threads_and_camera_path() {
    use crowdpatch::world::{CameraPath, export_placed, street_stretch};
    let export = |seed, threads, path| {
        let p = street_stretch(layout(seed), 0.0, 80.0, threads, path).unwrap();
        assert_eq!(p.len(), 40, "10 columns × 4 rows");
        serde_json::to_string(&export_placed(&p, 0.1)).unwrap()
    };
    let a = export(9, 1, CameraPath::Forward);
    let b = export(9, 2, CameraPath::Backward);
    assert!(a == b, "same seed, other threads and camera path: the export differs");
    assert_ne!(a, export(10, 2, CameraPath::Forward), "another seed is another street");
    let doc: serde_json::Value = serde_json::from_str(&a).unwrap();
    assert!(doc["links"].as_array().unwrap().len() > 100);
    assert!(doc["patches"][39]["origin"][0].as_f64().unwrap() > 70.0);
}

#[test]
fn a_street_walked_for_a_hundred_thousand_seconds_stays_bounded_and_loses_no_walker() {
    use crowdpatch::world::{HeadlessOptions, run_headless};
    let opts = |duration| HeadlessOptions {
        duration,
        camera_speed: 1.5,
        // Coarse steps (the population splits them at a quarter period) and no pacing: the
        // test is about bookkeeping, not frame timing.
        steps_per_second: 1,
        audit_every: 50,
        real_time: false,
        ..HeadlessOptions::default()
    };
    let short = run_headless(layout(4), &opts(2.0e4)).unwrap();
    let long = run_headless(layout(4), &opts(1.0e5)).unwrap();
    for r in [&short, &long] {
        assert_eq!((r.walkers_lost, r.walkers_duplicated, r.broken_links), (0, 0, 0), "{r:?}");
    }
    eprintln!("1e5 s walk: {long:?}");
    // 150 km of street: memory is the band around the camera plus a finite library.
    assert!(long.patches_loaded > 70_000, "{long:?}");
    assert_eq!(long.patches_in_memory_max, short.patches_in_memory_max, "the band does not grow");
    assert!(long.patches_in_view_max <= 200, "{long:?}");
    assert!(long.library_patches <= 300, "2 variants per edge: a finite key set ({})", long.library_patches);
    assert!(long.walkers_alive_max < short.walkers_alive_max + short.walkers_alive_max / 5, "{long:?} {short:?}");
    assert!(long.hit_rate > 0.99, "{}", long.hit_rate);
}

#[test]
fn walkers_of_neighbouring_patches_never_overlap_across_their_edge() {
    use crowdpatch::world::cross_border_clearance;
    let p =
        crowdpatch::world::street_stretch(layout(12), 0.0, 80.0, 2, crowdpatch::world::CameraPath::Forward).unwrap();
    let r = f64::from(crowdpatch::limits::WalkerLimits::default().radius);
    let (d, a, b, t) = cross_border_clearance(&p, 2.0 * r).expect("neighbours share time");
    eprintln!("closest cross-border pair: {d:.3} m (patches {a}, {b}, t = {t:.2} s)");
    assert!(d >= 2.0 * r - 0.01, "walkers of patches {a} and {b} come {d:.3} m close at t = {t:.2} s");
}

#[test]
fn loading_a_neighbour_at_a_hand_over_instant_loses_no_walker() {
    use crowdpatch::world::{CameraPath, links, street_stretch};
    let data = Arc::new(DataSet::embedded().unwrap());
    let text = crowdpatch::world::ENDLESS_STREET.1.replace("period: 10.0,", "period: 7.3,");
    let recipe = StreetRecipe::parse(std::path::Path::new("seven.ron"), &text, &data).unwrap();
    let l = Arc::new(StreetLayout::new(recipe, data, 6, GenerationConfig::default()).unwrap());
    let placed = street_stretch(l, 0.0, 48.0, 2, CameraPath::Forward).unwrap();
    let period = placed[0].patch.period();
    let mut checked = 0;
    for link in links(&placed).iter().take(300) {
        let (a, b) = (&placed[link.from.0], &placed[link.to.0]);
        let ta = &a.patch.trajectories[link.from.1 as usize];
        let tb = &b.patch.trajectories[link.to.1 as usize];
        for lap in [17_i64, 123_457] {
            // Both ways of writing the hand-over instant: A's end and B's start.
            let laps = ((ta.t_end - tb.t_start) / period).round() as i64;
            for t in [lap as f64 * period + ta.t_end, (lap + laps) as f64 * period + tb.t_start] {
                // Loaded exactly then, or loaded before and stepped onto it.
                for (order, start) in [([a, b], t), ([b, a], t), ([a, b], t - 0.5)] {
                    let mut pop = Population::new(period, start);
                    for p in order {
                        pop.load(p.clone());
                    }
                    pop.advance(t);
                    let audit = pop.audit();
                    assert_eq!((audit.lost, audit.duplicated), (0, 0), "t = {t}: {audit:?}");
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 1000, "{checked}");
}

/// Plays the street of `layout(5)` (walking at 1.4 m/s, 0.1 s steps) for `steps` steps and
/// builds its bodies each step; `each` sees the crowd and the walkers it was built from.
fn play_bodies(
    crowd: &mut crowdpatch::crowd::frame::CrowdBodies,
    options: &crowdpatch::crowd::frame::BodyOptions,
    steps: usize,
    mut each: impl FnMut(&crowdpatch::crowd::frame::CrowdBodies, &[crowdpatch::world::WalkerView]),
) {
    use crowdpatch::crowd::frame::PatchRef;

    let l = layout(5);
    let mut w = world(&l, 2, 64.0);
    let mut views = Vec::new();
    for step in 0..steps {
        let t = step as f64 * 0.1;
        w.update(1.4 * t, 1.4, t).unwrap();
        w.evaluate(&mut views);
        let pop = w.population();
        let patches = w.ready_cells().filter(|(c, _, _)| pop.contains(c.key())).map(|(c, plan, patch)| PatchRef {
            id: c.key(),
            origin: plan.origin,
            patch,
        });
        crowd.update(&views, patches, glam::DVec2::ZERO, t, options);
        each(crowd, &views);
    }
}

/// The behaviour stage (book's last pipeline stage): a walker's behaviour (what its arms do)
/// changes only at a hand-off, with the recipe's probability; its walk clip always follows
/// its trajectory's speed.
#[test]
fn behaviour_changes_only_at_hand_offs_with_the_recipes_probability() {
    use std::collections::HashMap;

    use crowdpatch::crowd::assets::{Action, Catalogue, MotionKitTable};
    use crowdpatch::crowd::frame::{BodyOptions, CrowdBodies, TemplateMix};
    use crowdpatch::world::{BehaviourRecipe, WalkerView};

    let kits = MotionKitTable::build(&Catalogue::default_set(|_, _| 1.0)).unwrap();
    let run = |change: f32| {
        let recipe = BehaviourRecipe { change, ..BehaviourRecipe::default() };
        let mut crowd = CrowdBodies::new(&recipe, &kits).unwrap();
        let options =
            BodyOptions { templates: TemplateMix::uniform(3), appearances: 4, accessories: 0.0, endogenous: false };
        // id → (trajectory instance, arms) last seen.
        type Seen = ((u64, u32, i64), (u8, u8));
        let mut last: HashMap<u64, Seen> = HashMap::new();
        let (mut changes, mut handoffs, mut off_handoff) = (0u32, 0u32, 0u32);
        play_bodies(&mut crowd, &options, 400, |crowd, views| {
            let by_id: HashMap<u64, &WalkerView> = views.iter().map(|v| (v.id, v)).collect();
            for (body, id) in crowd.bodies.iter().zip(&crowd.ids) {
                let v = by_id[id];
                let kit = kits.get(body.kit).unwrap();
                assert_eq!(kit.action, Action::Walk);
                // The walk clip of the nearest speed (the catalogue's walks are 0.1 m/s apart).
                let speed = v.velocity.length().clamp(0.5, 2.0);
                assert!((kit.speed - speed).abs() <= 0.05 + 1e-4, "kit {} m/s for a walker at {speed}", kit.speed);
                let arms = (kit.left as u8, kit.right as u8);
                let segment = (v.patch, v.trajectory, v.lap);
                if let Some((seg, before)) = last.insert(*id, (segment, arms)) {
                    if seg != segment {
                        handoffs += 1;
                    }
                    if before != arms {
                        changes += 1;
                        if seg == segment {
                            off_handoff += 1;
                        }
                    }
                }
            }
            last.retain(|id, _| by_id.contains_key(id));
        });
        (changes, handoffs, off_handoff, crowd.stats())
    };
    let (changes, handoffs, off, stats) = run(0.3);
    assert_eq!(off, 0, "no behaviour changes between hand-offs");
    assert!(handoffs > 300, "{handoffs} hand-offs seen");
    // A redraw with probability 0.3 changes the behaviour when it draws another one:
    // 0.3 · (1 − Σ wᵢ²) = 0.3 · 0.585 ≈ 0.18 of the hand-offs.
    let rate = f64::from(changes) / f64::from(handoffs);
    eprintln!("behaviour: {changes} changes in {handoffs} hand-offs ({rate:.3}); expected ≈ 0.176");
    assert!((0.10..=0.26).contains(&rate), "{changes} changes in {handoffs} hand-offs ({rate:.3})");
    assert!(stats.changes > 0 && stats.handoffs >= u64::from(handoffs));
    let (changes, handoffs, _, _) = run(0.0);
    assert_eq!(changes, 0, "probability 0: nobody ever changes ({handoffs} hand-offs)");
}

/// The street's template mix (`street --mix man=1,child=3`): each template's share of the
/// walkers drawn, counted over distinct walkers of a played street; a template not named gets
/// nobody, and a walker keeps its template from step to step.
#[test]
fn the_template_mix_sets_each_templates_share_of_the_street() {
    use std::collections::HashMap;

    use crowdpatch::crowd::assets::{Catalogue, MotionKitTable};
    use crowdpatch::crowd::frame::{BodyOptions, CrowdBodies, TemplateMix};
    use crowdpatch::world::BehaviourRecipe;

    let kits = MotionKitTable::build(&Catalogue::default_set(|_, _| 1.0)).unwrap();
    let mut crowd = CrowdBodies::new(&BehaviourRecipe::default(), &kits).unwrap();
    let mix = TemplateMix::parse("man=1,child=3", &["man", "woman", "child"]).unwrap();
    let options = BodyOptions { templates: mix, appearances: 4, accessories: 0.0, endogenous: false };
    let mut template_of: HashMap<u64, u16> = HashMap::new();
    play_bodies(&mut crowd, &options, 200, |crowd, _| {
        for (body, id) in crowd.bodies.iter().zip(&crowd.ids) {
            let before = template_of.insert(*id, body.template);
            assert!(before.is_none_or(|b| b == body.template), "walker {id} changed template");
        }
    });
    let n = template_of.len() as f64;
    let share = |t: u16| template_of.values().filter(|&&x| x == t).count() as f64 / n;
    assert!(n > 300.0, "{n} walkers");
    assert_eq!(share(1), 0.0, "the woman template is not in the mix");
    assert!((share(2) - 0.75).abs() < 0.06, "child share {:.3} of {n} walkers (asked 0.75)", share(2));
    assert!((share(0) - 0.25).abs() < 0.06, "man share {:.3}", share(0));
}
