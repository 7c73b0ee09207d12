//! Property tests over random and adversarial patches: random convex polygons of 3–8 sides
//! and 4–40 m, random patterns of every kind and obstacles. Every case either verifies or
//! gives a typed error; never a panic, never NaN. `PROPTEST_CASES` scales the case count
//! (CI runs the defaults below: 1,000 cases in all).

mod common;

use common::*;
use crowdpatch::geom::ConvexPolygon;
use crowdpatch::patch::{GenerationConfig, PatchInput, corner_margin, generate, verify};
use crowdpatch::pattern::{IoPoint, Pattern, PatternKind, PatternSpec, Side, Span, Timing};
use crowdpatch::template::{PatchTemplate, Pick};
use glam::Vec2;
use proptest::prelude::*;

fn cases(default: u32) -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// Points on an ellipse are in convex position: a random convex polygon of `n` sides.
fn polygon(n: usize, size: f32, aspect: f32, angles: &[f32]) -> Option<ConvexPolygon> {
    let mut a: Vec<f32> = angles[..n].to_vec();
    a.sort_by(f32::total_cmp);
    let v: Vec<Vec2> = a.iter().map(|t| Vec2::new(t.cos() * size * 0.5, t.sin() * size * 0.5 * aspect)).collect();
    ConvexPolygon::new(v).ok()
}

fn spec(kind_pick: u8, count: u32) -> PatternSpec {
    let kind = match kind_pick % 5 {
        0 => PatternKind::Empty,
        1 => PatternKind::Random { per_side: count },
        2 => PatternKind::Time { windows: vec![Span { from: 0.1, to: 0.45 }], per_side: count },
        3 => PatternKind::Space {
            lanes: vec![
                crowdpatch::pattern::Lane { span: Span { from: 0.0, to: 0.5 }, toward: Side::Left, count },
                crowdpatch::pattern::Lane { span: Span { from: 0.5, to: 1.0 }, toward: Side::Right, count },
            ],
        },
        _ => PatternKind::Random { per_side: count.min(1) },
    };
    // Steady headways on half the kinds that allow them.
    let timing = if count.is_multiple_of(2) && kind_pick % 5 != 2 { Timing::Steady } else { Timing::Random };
    PatternSpec {
        name: "street_random".into(),
        description: String::new(),
        kind,
        speed: (1.0, 1.5),
        end_margin: 0.8,
        timing,
    }
}

fn template_with_objects(statics: u32, endogenous: u32) -> PatchTemplate {
    let mut t = open_template();
    t.statics = vec![
        Pick { object: "lamp".into(), count: (0, statics) },
        Pick { object: "bench".into(), count: (0, statics.min(1)) },
        Pick { object: "tree".into(), count: (0, statics.min(1)) },
    ];
    t.endogenous = vec![
        Pick { object: "idle_person".into(), count: (0, endogenous) },
        Pick { object: "dog".into(), count: (0, endogenous.min(1)) },
    ];
    t
}

/// Runs one case: Ok must verify and hold no NaN, Err must be a typed error (any variant).
/// Returns whether a patch with walkers came out.
fn check(input: &PatchInput, template: &PatchTemplate) -> Result<bool, TestCaseError> {
    let data = data();
    match generate(input, template, &data, &GenerationConfig::default()) {
        Ok(patch) => {
            let report = verify(&patch);
            prop_assert!(report.is_ok(), "generated patch fails verify: {:?}", report.violations.first());
            // No NaN anywhere: verify's structure check covers every number of the patch.
            let broken = report.violations.iter().any(|v| matches!(v, crowdpatch::patch::Violation::Structure { .. }));
            prop_assert!(!broken, "broken structure");
            Ok(!patch.trajectories.is_empty())
        }
        Err(e) => {
            // Typed and printable: the message names the reason.
            prop_assert!(!e.to_string().is_empty());
            Ok(false)
        }
    }
}

/// Runs `cases` cases of `strategy` with a fixed seed (so the outcome counts are the same on
/// every run and machine): each case `make`s an input (None: a draw that is not a patch,
/// counted) and [`check`]s it. At least `min_tenths` tenths of the cases must produce
/// walkers: a property test where every case ends in an early error would test nothing.
fn run_counted<S: Strategy>(
    what: &str,
    cases: u32,
    min_tenths: usize,
    strategy: S,
    make: impl Fn(S::Value) -> Option<(PatchInput, PatchTemplate)>,
) {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let with_walkers = AtomicUsize::new(0);
    let total = AtomicUsize::new(0);
    let config = ProptestConfig { cases, max_shrink_iters: 64, ..ProptestConfig::default() };
    let rng = proptest::test_runner::TestRng::deterministic_rng(proptest::test_runner::RngAlgorithm::ChaCha);
    let mut runner = proptest::test_runner::TestRunner::new_with_rng(config, rng);
    let result = runner.run(&strategy, |value| {
        total.fetch_add(1, Ordering::Relaxed);
        if let Some((input, template)) = make(value)
            && check(&input, &template)?
        {
            with_walkers.fetch_add(1, Ordering::Relaxed);
        }
        Ok(())
    });
    if let Err(e) = result {
        panic!("{e}");
    }
    let (w, t) = (with_walkers.load(Ordering::Relaxed), total.load(Ordering::Relaxed));
    eprintln!("{w} of {t} {what} cases generated patches with walkers");
    assert!(w * 10 >= t * min_tenths, "only {w} of {t} {what} cases generated walkers: the property would test little");
}

/// How far beyond the spec's 0.3 m end margin face `i`'s crossings keep from its start and
/// end: the library's `corner_margin` at each, as the city keeps them.
fn corner_insets(poly: &ConvexPolygon, i: usize) -> [f32; 2] {
    let v = poly.vertices();
    let n = v.len();
    let need = |k: usize| {
        let m = corner_margin((v[(k + n - 1) % n] - v[k]).as_dvec2(), (v[(k + 1) % n] - v[k]).as_dvec2(), 0.3);
        (m - 0.3).clamp(0.0, 1e4) as f32
    };
    [need(i), need((i + 1) % n)]
}

/// Random convex patches, run with an explicit runner so the outcomes can be counted: a
/// property test where every case ends in an early error would test nothing.
#[test]
fn random_convex_patches_verify_or_fail_typed() {
    let strategy = (
        3usize..=8,
        4.0f32..40.0,
        0.3f32..1.0,
        proptest::collection::vec(0.0f32..std::f32::consts::TAU, 8),
        proptest::collection::vec(0u8..5, 8),
        1u32..4,
        (0u32..4, 0u32..3),
        any::<u64>(),
        proptest::collection::vec(any::<bool>(), 8),
    );
    run_counted(
        "random",
        cases(600),
        3,
        strategy,
        |(n, size, aspect, angles, kinds, count, (statics, endogenous), seed, flips)| {
            let poly = polygon(n, size, aspect, &angles)?;
            let mut faces = Vec::new();
            for i in 0..poly.len() {
                let (a, b) = poly.face(i);
                let len = a.distance(b);
                // Crossings kept clear of the corners the way the city keeps them (a held
                // walker a body radius from the other faces' lines), so that most cases get
                // past the crossing check; the adversarial cases below sit at corners.
                // A reversed face's pattern runs from the face's end: the insets swap.
                let [start, end] = corner_insets(&poly, i);
                let [start, end] = if flips[i] { [end, start] } else { [start, end] };
                let p = spec(kinds[i], count)
                    .generate(len - start - end, PERIOD, seed ^ i as u64, 0, 0.3)
                    .map(|p| p.inset(start, end))
                    .unwrap_or_else(|_| Pattern::empty(len, PERIOD));
                faces.push((p, flips[i]));
            }
            Some((
                PatchInput { polygon: poly, faces, portals: vec![], seed },
                template_with_objects(statics, endogenous),
            ))
        },
    );
}

/// Hand-placed crossings: at corners, at equal times on different faces, many on one face,
/// with obstacles next to them. Outcomes are counted like the random cases'.
#[test]
fn adversarial_crossings_verify_or_fail_typed() {
    let strategy = (4.0f32..20.0, 0.0f32..0.6, 0.0f64..10.0, 0usize..8, any::<bool>(), 0u32..6, any::<u64>());
    run_counted("adversarial", cases(400), 2, strategy, |(size, corner_u, t, extra, same_time, statics, seed)| {
        let sq = ConvexPolygon::rectangle(size, size);
        let mut pts: Vec<Vec<IoPoint>> = vec![Vec::new(); 4];
        let io = |u: f32, t: f64, toward| IoPoint { u, t, toward, speed: 1.3 };
        // A crossing right at a corner on face 0 and one at the same corner on face 1.
        pts[0].push(io(size - corner_u, t, Side::Left));
        pts[1].push(io(corner_u, if same_time { t } else { (t + 5.0) % 10.0 }, Side::Right));
        // Many crossings on face 2, balanced by face 3.
        for k in 0..extra {
            let u = size * (k as f32 + 0.5) / extra as f32;
            let tk = if same_time { t } else { (t + k as f64 * 1.3) % 10.0 };
            pts[2].push(io(u, tk, Side::Left));
            pts[3].push(io(u, tk, Side::Right));
        }
        let faces = pts
            .into_iter()
            .map(|points| {
                (Pattern { name: "street_random".into(), variant: 0, length: size, period: PERIOD, points }, false)
            })
            .collect();
        Some((PatchInput { polygon: sq, faces, portals: vec![], seed }, template_with_objects(statics, 1)))
    });
}

/// How many random inputs of the `street` template (the endless street's patch, default
/// settings) generate a patch: a solver that gave up on most inputs would leave the property
/// tests above (which only ask for a typed error) and the worlds with little to show. 200
/// seeds; every generated patch must verify. Measured: 200 of 200 with the solver passes
/// (197 before them); the floor is 90 % so that a better solver passes and a clearly worse
/// one does not.
#[test]
fn most_random_street_inputs_generate() {
    let data = data();
    let template = data.template("street").unwrap();
    let config = GenerationConfig::default();
    let (mut drawn, mut made) = (0usize, 0usize);
    let mut errors: std::collections::BTreeMap<String, usize> = std::collections::BTreeMap::new();
    for seed in 0..200 {
        let Ok(input) = crowdpatch::library::random_input(template, &data, 1, seed, PERIOD, &config) else { continue };
        drawn += 1;
        match generate(&input, template, &data, &config) {
            Ok(patch) => {
                let report = verify(&patch);
                assert!(report.is_ok(), "seed {seed}: {:?}", report.violations.first());
                made += 1;
            }
            Err(e) => {
                let kind = format!("{e:?}");
                *errors.entry(kind.split([' ', '{', '(']).next().unwrap_or_default().to_owned()).or_default() += 1;
            }
        }
    }
    eprintln!("street: {made} of {drawn} random inputs generate; errors {errors:?}");
    assert!(drawn >= 190, "only {drawn} of 200 seeds drew an input");
    assert!(made * 100 >= drawn * 90, "only {made} of {drawn} random street inputs generate");
}
