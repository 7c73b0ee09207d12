//! GPU tests of the renderer on the real wgpu stack (lavapipe in CI). They fail — never skip —
//! when no adapter exists: `scripts/test.sh` installs Mesa's Vulkan driver.
#![cfg(feature = "render")]

use std::f32::consts::FRAC_PI_4;
use std::path::Path;
use std::sync::OnceLock;

use glam::Vec3;

use crowdpatch::crowd::assets::ViewLayout;
use crowdpatch::crowd::assets::skin_linear;
use crowdpatch::crowd::assets::{Action, ArmAction, SubAction};
use crowdpatch::crowd::assets::{AnimationCache, Detail, PoseOutput, evaluate};
use crowdpatch::crowd::assets::{AssetDb, Assets};
use crowdpatch::crowd::frame::{Body, LodConfig};
use crowdpatch::render::bin_cells;
use crowdpatch::render::{AtlasCache, AtlasCacheUse, BakeOptions};
use crowdpatch::render::{Camera, FrameSettings, RenderContext, SceneDesc, Skinning};
use crowdpatch::render::{Headless, PreparedScene};
use crowdpatch::render::{Material, Statics};
use crowdpatch::render::{iou, mask_not, psnr};

fn assets() -> &'static Assets {
    static ASSETS: OnceLock<Assets> = OnceLock::new();
    ASSETS.get_or_init(|| {
        let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("render-tests-assets.db");
        AssetDb::open_or_build(&path).expect("asset database").assets
    })
}

/// A plain walk whose rigid and impostor animations are of its own speed (the kits link the
/// nearest ones, which for most speeds are another clip), so all representations share a pose.
fn walk_kit(a: &Assets) -> u32 {
    let t = &a.templates[0];
    let kits = a.kits.lookup(Action::Walk, SubAction::None, ArmAction::None, ArmAction::None);
    *kits
        .iter()
        .find(|&&k| {
            let kit = a.kits.get(k).unwrap();
            let name = &t.skeletal[kit.skeletal as usize].name;
            &t.rigid[kit.rigid as usize].clip_name == name && &t.impostor[kit.impostor as usize].clip_name == name
        })
        .expect("a walk with all three representations")
}

/// A scene with no statics and no shadows, one human per body given.
fn bare(bodies: Vec<Body>, eye: Vec3, target: Vec3, lod: LodConfig) -> PreparedScene {
    let (bodies, cells) = bin_cells(bodies);
    let settings = FrameSettings {
        camera: Camera { eye, target, fov_y: 55f32.to_radians(), near: 0.1, far: 500.0 },
        lighting: Default::default(),
        shadows: crowdpatch::render::ShadowDesc { enabled: false, size: 512, samples: 4, radius: 1.5 },
        lod,
        lod_debug: false,
        impostor_shadows: true,
        statics: false,
        accessories: true,
        ground_detail: true,
        clear: [0.0, 0.0, 0.0],
        gpu_timing: false,
    };
    PreparedScene { bodies, cells, statics: Statics::default(), overlay: Default::default(), settings }
}

fn all_deformable() -> LodConfig {
    LodConfig {
        deformable: vec![f32::INFINITY],
        rigid: f32::INFINITY,
        impostor: f32::INFINITY,
        hysteresis: 0.0,
        ..LodConfig::default()
    }
}
fn all_rigid() -> LodConfig {
    LodConfig {
        deformable: vec![],
        rigid: f32::INFINITY,
        impostor: f32::INFINITY,
        hysteresis: 0.0,
        ..LodConfig::default()
    }
}
fn all_impostor() -> LodConfig {
    LodConfig { deformable: vec![], rigid: 0.0, impostor: f32::INFINITY, hysteresis: 0.0, ..LodConfig::default() }
}

/// The default impostor layout at half resolution: same views, smaller cells (fast bakes).
fn small_layout() -> ViewLayout {
    ViewLayout { cell_width: 32, cell_height: 64, ..ViewLayout::default() }
}

/// Bakes in [`small_layout`], no cache.
fn small_bake() -> BakeOptions<'static> {
    static LAYOUT: OnceLock<ViewLayout> = OnceLock::new();
    BakeOptions { layout: Some(LAYOUT.get_or_init(small_layout)), ..BakeOptions::default() }
}

#[test]
fn an_adapter_exists() {
    let ctx =
        RenderContext::headless().expect("a GPU adapter (lavapipe in CI) must exist: install mesa-vulkan-drivers");
    eprintln!("adapter: {}", ctx.adapter_summary());
}

/// Headings on baked impostor views (multiples of 22.5°), each with an impostor keyframe
/// index: at those phases the rigid and impostor keyframes hold the skeletal pose exactly, so
/// all three representations show the same pose from the same view.
const HEADINGS: [(f32, usize); 4] = [(0.0, 0), (FRAC_PI_4, 3), (3.0 * FRAC_PI_4, 5), (5.0 * FRAC_PI_4, 1)];

/// The rigid → impostor switch distance of the shipped three-LOD scene.
const SWITCH_DISTANCE: f32 = 25.0;

#[test]
fn representations_cover_the_same_silhouette() {
    let a = assets();
    let kit = walk_kit(a);
    // The resolution the report measures at (640 × 360).
    let mut h = Headless::new(a, &[kit], &BakeOptions::default(), Skinning::VertexShader, (640, 360)).unwrap();
    let mut worst = (1.0f64, 1.0f64);
    for template in 0..a.templates.len() as u16 {
        for (heading, slot) in HEADINGS {
            let t = &a.templates[usize::from(template)];
            let k = a.kits.get(kit).unwrap();
            let span = t.skeletal[k.skeletal as usize].span();
            let slots = t.impostor[k.impostor as usize].keyframes.len();
            let time = span * (slot % slots) as f32 / slots as f32;
            let body = Body { position: Vec3::ZERO, heading, template, appearance: 1, kit, time, accessories: 0 };
            let mask = |dist: f32, lod: LodConfig, h: &mut Headless| {
                let eye = Vec3::new(0.0, 1.6, dist);
                let scene = bare(vec![body], eye, Vec3::new(0.0, 0.9, 0.0), lod.clone());
                let (img, _) = h.shot(a, &scene, &scene.settings).unwrap();
                if std::env::var_os("DUMP").is_some() {
                    img.save(format!(
                        "/tmp/sil_{template}_{heading}_{dist}_{}_{}.png",
                        lod.deformable.len(),
                        lod.rigid
                    ))
                    .unwrap();
                }
                mask_not(&img, [0, 0, 0], 0)
            };
            // Close: deformable (finest LOD) against rigid.
            let (d, r) = (mask(4.0, all_deformable(), &mut h), mask(4.0, all_rigid(), &mut h));
            let i = iou(&d, &r);
            assert!(i >= 0.9, "template {template} heading {heading}: deformable vs rigid IoU {i:.3}");
            // At the shipped scene's rigid → impostor switch distance.
            let far = std::env::var("FAR").ok().and_then(|s| s.parse().ok()).unwrap_or(SWITCH_DISTANCE);
            let (r, m) = (mask(far, all_rigid(), &mut h), mask(far, all_impostor(), &mut h));
            assert!(r.iter().filter(|&&x| x).count() > 20, "the human is visible at {far} m");
            let j = iou(&r, &m);
            worst = (worst.0.min(i), worst.1.min(j));
            let i = j;
            assert!(i >= 0.8, "template {template} heading {heading}: impostor vs rigid IoU {i:.3} at {far} m");
        }
    }
    eprintln!("worst IoU: deformable/rigid {:.3}, impostor/rigid {:.3}", worst.0, worst.1);
}

#[test]
fn gpu_skinning_matches_the_cpu_reference() {
    let a = assets();
    let kit = walk_kit(a);
    let mut h = Headless::new(a, &[kit], &small_bake(), Skinning::ComputePrepass, (64, 64)).unwrap();
    for (template, time) in [(0u16, 0.37f32), (1, 0.81), (2, 0.05)] {
        let body = Body { position: Vec3::ZERO, heading: 0.0, template, appearance: 0, kit, time, accessories: 0 };
        let scene = bare(vec![body], Vec3::new(0.0, 1.6, 3.0), Vec3::new(0.0, 0.9, 0.0), all_deformable());
        h.frame(a, &scene, &scene.settings).unwrap();
        let t = &a.templates[usize::from(template)];
        let mesh = &t.template.lods[0];
        let gpu = h.renderer.read_skinned(&h.ctx, mesh.positions.len() as u32).unwrap();
        let clip = &t.skeletal[a.kits.get(kit).unwrap().skeletal as usize];
        let (mut cache, mut pose) = (AnimationCache::new(&t.template.skeleton), PoseOutput::default());
        evaluate(&t.template.skeleton, clip, time, Detail::Full, &mut cache, &mut pose);
        let (mut p, mut n) = (Vec::new(), Vec::new());
        skin_linear(&mesh.positions, &mesh.normals, &mesh.joints, &mesh.weights, &pose.palette, &mut p, &mut n);
        let mut worst = 0.0f32;
        for (i, g) in gpu.iter().enumerate() {
            let gp = Vec3::new(g[0], g[1], g[2]);
            let gn = Vec3::new(g[4], g[5], g[6]);
            assert!(gp.is_finite() && gn.is_finite(), "vertex {i} is not finite");
            worst = worst.max((gp - p[i]).abs().max_element()).max((gn - n[i]).abs().max_element());
        }
        assert!(worst <= 1e-4, "template {template}: GPU skinning differs from the CPU by {worst:e}");
    }
}

#[test]
fn compute_and_vertex_shader_skinning_draw_the_same_image() {
    let a = assets();
    let kit = walk_kit(a);
    let bodies: Vec<Body> = (0..12)
        .map(|i| Body {
            position: Vec3::new((i % 4) as f32 - 1.5, 0.0, -((i / 4) as f32) * 1.5),
            heading: i as f32,
            template: (i % 3) as u16,
            appearance: i as u16 % 5,
            kit,
            time: 0.1 * i as f32,
            accessories: (i % 8) as u8,
        })
        .collect();
    let scene = bare(bodies, Vec3::new(0.0, 1.7, 5.0), Vec3::new(0.0, 0.9, -1.0), all_deformable());
    let shot = |s| {
        let mut h = Headless::new(a, &[kit], &small_bake(), s, (200, 150)).unwrap();
        h.shot(a, &scene, &scene.settings).unwrap().0
    };
    let p = psnr(&shot(Skinning::VertexShader), &shot(Skinning::ComputePrepass));
    assert!(p >= 40.0, "PSNR between the two skinning paths: {p:.1} dB");
}

#[test]
fn shadows_darken_the_ground_under_a_human_and_nowhere_far_from_one() {
    let a = assets();
    let kit = walk_kit(a);
    let mut h = Headless::new(a, &[kit], &small_bake(), Skinning::VertexShader, (200, 200)).unwrap();
    let human = Vec3::new(2.0, 0.0, -1.0);
    let body = Body { position: human, heading: 0.5, template: 0, appearance: 0, kit, time: 0.3, accessories: 0 };
    let mut scene = bare(vec![body], Vec3::new(0.0, 12.0, 0.01), Vec3::ZERO, LodConfig::default());
    scene.statics.ground([-20.0, -20.0], [20.0, 20.0], [0.6, 0.6, 0.6], Material::Plain);
    scene.settings.statics = true;
    scene.settings.lighting.to_sun = [0.5, 0.8, 0.3];
    let (lit, _) = h.shot(a, &scene, &scene.settings).unwrap();
    scene.settings.shadows.enabled = true;
    let (shadowed, stats) = h.shot(a, &scene, &scene.settings).unwrap();
    assert!(stats.shadow_draw_calls > 0);
    // Project the human and a point 3 m away to measure distances on screen.
    let vp = scene.settings.camera.view_proj(1.0);
    let px = |p: Vec3| {
        let c = vp * p.extend(1.0);
        Vec3::new((c.x / c.w * 0.5 + 0.5) * 200.0, (0.5 - c.y / c.w * 0.5) * 200.0, 0.0)
    };
    let centre = px(human);
    let reach = (px(human + Vec3::new(3.0, 0.0, 0.0)) - centre).length();
    let (mut darker, mut far_darker) = (0, 0);
    for (x, y, p) in shadowed.enumerate_pixels() {
        let q = lit.get_pixel(x, y);
        if i32::from(q[1]) - i32::from(p[1]) > 20 {
            darker += 1;
            if (Vec3::new(x as f32, y as f32, 0.0) - centre).length() > reach {
                far_darker += 1;
            }
        }
    }
    assert!(darker > 30, "the human's shadow darkens {darker} pixels");
    assert_eq!(far_darker, 0, "{far_darker} pixels darkened more than 3 m from the only human");
}

#[test]
fn the_fitted_light_box_contains_every_drawn_human_and_draws_grow_with_groups() {
    let a = assets();
    let desc =
        SceneDesc::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/scenes/three_lods.ron"))).unwrap();
    let scene = PreparedScene::new(&desc, a, None).unwrap();
    let mut h = Headless::new(a, &scene.kits_in_use(), &small_bake(), Skinning::VertexShader, (160, 90)).unwrap();
    let stats = h.frame(a, &scene, &scene.settings).unwrap();
    let lb = stats.light_box.expect("shadows are on");
    let drawn: u32 = stats.per_level.iter().sum();
    assert!(drawn > 100);
    for &i in &h.renderer.conductor.slots.order {
        let b = scene.bodies[i as usize].position;
        for p in [b, b + Vec3::Y * 1.9] {
            let c = lb.view_proj * p.extend(1.0);
            let n = c.truncate() / c.w;
            assert!(
                n.x.abs() <= 1.0 && n.y.abs() <= 1.0 && (0.0..=1.0).contains(&n.z),
                "human at {b} outside the light box"
            );
        }
    }
    // Every level is in use in the shipped scene: deformable, rigid and impostor.
    assert!(
        stats.per_level[..4].iter().sum::<u32>() > 0 && stats.per_level[4] > 0 && stats.per_level[5] > 0,
        "{:?}",
        stats.per_level
    );
    // One draw per slot group, per static shape and per accessory group.
    assert!(stats.accessory_groups > 0, "the scene's walkers wear accessories");
    assert_eq!(stats.draw_calls, stats.groups + 3 + stats.accessory_groups);

    // Ten times the humans in the same groups: the same number of draws.
    let kit = walk_kit(a);
    let crowd = |n: usize| {
        let bodies = (0..n)
            .map(|i| Body {
                position: Vec3::new((i % 20) as f32 - 10.0, 0.0, -5.0 - (i / 20) as f32),
                kit,
                ..Body::default()
            })
            .collect();
        bare(bodies, Vec3::new(0.0, 1.7, 5.0), Vec3::new(0.0, 1.0, -10.0), all_rigid())
    };
    let (small, big) = (crowd(40), crowd(400));
    let s = h.frame(a, &small, &small.settings).unwrap();
    let b = h.frame(a, &big, &big.settings).unwrap();
    assert_eq!((s.draw_calls, b.draw_calls), (1, 1), "one template × rigid × one appearance");
    assert!(b.per_level[4] > 5 * s.per_level[4]);
}

/// The shipped scene against its reference image (lavapipe renders are deterministic; the
/// tolerance absorbs driver-version differences). `UPDATE_REFERENCE=1` rewrites it.
#[test]
fn the_three_lod_scene_matches_its_reference_image() {
    let a = assets();
    let desc =
        SceneDesc::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/scenes/three_lods.ron"))).unwrap();
    let scene = PreparedScene::new(&desc, a, None).unwrap();
    let mut h =
        Headless::new(a, &scene.kits_in_use(), &BakeOptions::default(), Skinning::VertexShader, (320, 180)).unwrap();
    let (img, _) = h.shot(a, &scene, &scene.settings).unwrap();
    let path = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/reference/three_lods_320x180.png"));
    if std::env::var_os("UPDATE_REFERENCE").is_some() {
        img.save(path).unwrap();
    }
    let reference = image::open(path).expect("reference image (UPDATE_REFERENCE=1 writes it)").to_rgba8();
    let p = psnr(&img, &reference);
    assert!(p >= 30.0, "PSNR against the reference: {p:.1} dB");
}

/// The book's Fig. 7.5 debug colouring: each representation tints its humans (deformable blue,
/// rigid red, impostor green); off, the same humans keep their own colours.
#[test]
fn lod_debug_colouring_tints_each_representation() {
    let a = assets();
    let kit = walk_kit(a);
    let mut h = Headless::new(a, &[kit], &small_bake(), Skinning::VertexShader, (160, 160)).unwrap();
    let body = Body { position: Vec3::ZERO, heading: 0.3, template: 0, appearance: 2, kit, time: 0.0, accessories: 0 };
    let mean = |lod: LodConfig, debug: bool, h: &mut Headless| {
        let mut scene = bare(vec![body], Vec3::new(0.0, 1.2, 3.0), Vec3::new(0.0, 0.9, 0.0), lod);
        scene.settings.lod_debug = debug;
        let (img, _) = h.shot(a, &scene, &scene.settings).unwrap();
        let px: Vec<_> = img.pixels().filter(|p| p[0] > 0 || p[1] > 0 || p[2] > 0).collect();
        assert!(px.len() > 100, "the human is drawn");
        let m = |c: usize| px.iter().map(|p| f64::from(p[c])).sum::<f64>() / px.len() as f64;
        [m(0), m(1), m(2)]
    };
    let dominant = |c: [f64; 3]| (0..3).max_by(|&i, &j| c[i].total_cmp(&c[j])).unwrap();
    assert_eq!(dominant(mean(all_deformable(), true, &mut h)), 2, "deformable: blue");
    assert_eq!(dominant(mean(all_rigid(), true, &mut h)), 0, "rigid: red");
    assert_eq!(dominant(mean(all_impostor(), true, &mut h)), 1, "impostor: green");
    let plain = mean(all_rigid(), false, &mut h);
    let tinted = mean(all_rigid(), true, &mut h);
    assert!((plain[0] - tinted[0]).abs() + (plain[1] - tinted[1]).abs() > 10.0, "the tint changes the colours");
}

fn crowdpatch(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_crowdpatch")).args(args).output().expect("the binary runs")
}

#[test]
fn the_render_command_writes_a_png_and_refuses_bad_scenes_clearly() {
    let dir = tempfile::tempdir().unwrap();
    let db = Path::new(env!("CARGO_TARGET_TMPDIR")).join("render-tests-assets.db");
    assets(); // built once, shared with the other tests
    let out = dir.path().join("shot.png");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/templates/scenes/three_lods.ron");
    let args = [
        "render",
        "--scene",
        scene,
        "--out",
        out.to_str().unwrap(),
        "--width",
        "96",
        "--height",
        "54",
        "--db",
        db.to_str().unwrap(),
    ];
    let o = crowdpatch(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("draw calls"), "{stdout}");
    let img = image::open(&out).unwrap().to_rgba8();
    assert_eq!(img.dimensions(), (96, 54));
    let first = *img.get_pixel(0, 0);
    assert!(img.pixels().filter(|p| **p != first).count() > 1000, "not a blank image");

    let bad = dir.path().join("bad.ron");
    std::fs::write(&bad, "(\n  camera: (eye: (0, 1, 5), target: (0, 1, 0)),\n  lod: (rigid: \"far\"),\n)").unwrap();
    let bad_out = dir.path().join("bad.png");
    let o = crowdpatch(&[
        "render",
        "--scene",
        bad.to_str().unwrap(),
        "--out",
        bad_out.to_str().unwrap(),
        "--db",
        db.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("bad.ron:3:"), "names the file, line and column: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(!bad_out.exists(), "nothing written");
    let o = crowdpatch(&["render", "--scene", "/nonexistent/scene.ron", "--out", bad_out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/nonexistent/scene.ron"));
}

/// Accessories (hat, glasses, backpack) follow their wearer's head and chest on deformable and
/// rigid meshes: one draw per template × mount worn, and they change the image only near the
/// wearer's head and back.
#[test]
fn accessories_are_drawn_on_their_wearers() {
    let a = assets();
    let kit = walk_kit(a);
    let mut h = Headless::new(a, &[kit], &small_bake(), Skinning::VertexShader, (200, 200)).unwrap();
    for lod in [all_deformable(), all_rigid()] {
        let shot = |mask: u8, h: &mut Headless| {
            let body = Body {
                position: Vec3::ZERO,
                heading: 2.5,
                template: 0,
                appearance: 3,
                kit,
                time: 0.2,
                accessories: mask,
            };
            let scene = bare(vec![body], Vec3::new(0.0, 1.5, 3.0), Vec3::new(0.0, 1.0, 0.0), lod.clone());
            h.shot(a, &scene, &scene.settings).unwrap()
        };
        let (plain, s0) = shot(0, &mut h);
        let (dressed, s1) = shot(0b111, &mut h);
        assert_eq!((s0.accessories, s1.accessories), (0, 3));
        assert_eq!(s1.draw_calls, s0.draw_calls + 3, "one draw per mount worn");
        let changed = plain.pixels().zip(dressed.pixels()).filter(|(p, q)| p != q).count();
        assert!(changed > 50, "accessories change {changed} pixels");
        // Nothing changes below the hips (the hat, glasses and backpack sit above them).
        let vp = bare(vec![], Vec3::new(0.0, 1.5, 3.0), Vec3::new(0.0, 1.0, 0.0), all_rigid())
            .settings
            .camera
            .view_proj(1.0);
        let hip = vp * Vec3::new(0.0, 0.7, 0.0).extend(1.0);
        let hip_row = ((0.5 - hip.y / hip.w * 0.5) * 200.0) as u32;
        let below = (hip_row..200)
            .flat_map(|y| (0..200).map(move |x| (x, y)))
            .filter(|&(x, y)| plain.get_pixel(x, y) != dressed.get_pixel(x, y))
            .count();
        assert_eq!(below, 0, "{below} pixels changed below the hips");
    }
}

/// Counts this thread's heap allocations (tests run on several threads; each counts its own).
struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

// SAFETY: forwards to the system allocator; the counter is a const-initialised thread local
// without a destructor, so touching it never allocates or re-enters the allocator.
unsafe impl std::alloc::GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { std::alloc::System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: std::alloc::Layout, new_size: usize) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { std::alloc::System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn allocations() -> u64 {
    ALLOCATIONS.with(std::cell::Cell::get)
}

/// The LOD selector and the animator (palettes, keyframes, the impostor and accessory sorts)
/// reuse their buffers: once warm, a frame of the same crowd allocates nothing.
#[test]
fn the_cpu_stages_do_not_allocate_once_warm() {
    use crowdpatch::crowd::frame::Animator;
    use crowdpatch::crowd::frame::{LodSelector, Slots, View};
    let a = assets();
    let desc =
        SceneDesc::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/templates/scenes/three_lods.ron"))).unwrap();
    let scene = PreparedScene::new(&desc, a, None).unwrap();
    let h = Headless::new(a, &scene.kits_in_use(), &small_bake(), Skinning::VertexShader, (16, 16)).unwrap();
    let table = &h.renderer.assets.table;
    let view = View { eye: scene.settings.camera.eye, view_proj: scene.settings.camera.view_proj(16.0 / 9.0) };
    let frames: Vec<Vec<Body>> =
        (0..20).map(|k| scene.bodies.iter().map(|b| Body { time: b.time + 0.1 * k as f32, ..*b }).collect()).collect();
    let (mut sel, mut slots, mut anim) = (LodSelector::new(), Slots::default(), Animator::new());
    let mut warm_up = 0;
    for (k, bodies) in frames.iter().enumerate() {
        let before = allocations();
        sel.select(&scene.settings.lod, &view, &scene.cells, bodies, a.templates.len(), 10, &mut slots);
        anim.animate(&slots, bodies, &a.templates, &a.kits, table);
        let n = allocations() - before;
        if k < 3 {
            warm_up += n;
        } else {
            assert_eq!(n, 0, "frame {k} allocated {n} times");
        }
    }
    assert!(warm_up > 0, "the counter counts (the first frames fill the buffers)");
    assert!(
        !anim.accessory_instances.is_empty() && (anim.palettes + anim.accessory_palettes) > 0 && anim.impostors > 0
    );
}

/// Pixels that are not the (black) clear colour.
fn coverage(img: &image::RgbaImage) -> Vec<bool> {
    img.pixels().map(|p| p.0[..3] != [0, 0, 0]).collect()
}

/// The street frame of the effects test: its bodies, cells, statics and overlay for `effects`.
struct StreetFrame {
    scene: PreparedScene,
    endogenous_kits: Vec<u32>,
}

fn street_frame(
    street: &mut crowdpatch::app::WorldScene,
    effects: &crowdpatch::render::Effects,
    eye: glam::DVec3,
    target: glam::DVec3,
) -> StreetFrame {
    use crowdpatch::app::StepOptions;
    let a = assets();
    street.step(eye, 0.0, 37.0, effects, StepOptions { density: 1.0, view: None }, a).expect("street step");
    let settings = FrameSettings {
        camera: Camera {
            eye: street.to_frame(eye),
            target: street.to_frame(target),
            fov_y: 60f32.to_radians(),
            near: 0.1,
            far: 200.0,
        },
        lighting: Default::default(),
        shadows: effects.shadows.clone(),
        lod: effects.tiers.apply(&LodConfig { hysteresis: 0.0, ..LodConfig::default() }),
        lod_debug: false,
        impostor_shadows: true,
        statics: true,
        accessories: effects.accessories > 0.0,
        ground_detail: effects.ground_detail,
        clear: [0.0, 0.0, 0.0],
        gpu_timing: true,
    };
    let mut kits = street.crowd.kits_in_use();
    kits.retain(|&k| a.kits.get(k).is_some_and(|k| k.action != Action::Walk));
    StreetFrame {
        scene: PreparedScene {
            bodies: street.crowd.bodies.clone(),
            cells: street.crowd.cells.clone(),
            statics: street.statics.clone(),
            overlay: street.overlay.clone(),
            settings,
        },
        endogenous_kits: kits,
    }
}

/// Every effect a street scene may call for, turned off one at a time against a frame with
/// all of them on: its stage does no work (no pass, no draw, no buffer filled — the counters
/// say so) and no pixel changes outside what that effect draws (the coverage of its own
/// things rendered alone, or, for shadows, pixels only brighten when they go).
#[test]
fn each_effect_off_skips_its_stage_and_leaves_the_rest_of_the_image_unchanged() {
    use crowdpatch::app::WorldScene;
    use crowdpatch::patch::GenerationConfig;
    use crowdpatch::render::ShadowDesc;
    use crowdpatch::render::{Effects, Overlays, Tiers};
    use crowdpatch::template::DataSet;
    use crowdpatch::world::{PatchLibrary, StreetConfig, StreetLayout, StreetRecipe};
    use std::sync::Arc;

    let a = assets();
    let data = Arc::new(DataSet::embedded().unwrap());
    let recipe = StreetRecipe::endless_street(&data).unwrap();
    let layout = Arc::new(StreetLayout::new(recipe, data, 7, GenerationConfig::default()).unwrap());
    let config = StreetConfig { view_ahead: 90.0, view_behind: 4.0, threads: 2, ..StreetConfig::default() };
    let mut street = WorldScene::street(layout, Arc::new(PatchLibrary::new()), config, 37.0, a).unwrap();
    let kits = street.crowd.kits_in_use();
    let mut gpu = Headless::new(a, &kits, &small_bake(), Skinning::VertexShader, (400, 225)).unwrap();
    let (eye, target) = (glam::DVec3::new(2.0, 4.0, -15.0), glam::DVec3::new(30.0, 0.0, -13.0));

    let all = Effects {
        shadows: ShadowDesc { enabled: true, size: 512, samples: 4, radius: 1.5 },
        tiers: Tiers::default(),
        endogenous: true,
        accessories: 0.5,
        objects: true,
        overlays: Overlays { patch_borders: true, trajectories: true },
        ground_detail: true,
        lod_debug: false,
    };
    let render = |gpu: &mut Headless, f: &PreparedScene| {
        gpu.renderer.reset_lod();
        gpu.shot(a, f, &f.settings).unwrap()
    };
    let alone = |gpu: &mut Headless, base: &PreparedScene, bodies: Vec<Body>, statics: Statics, lines: bool| {
        let (bodies, cells) = bin_cells(bodies);
        let overlay = if lines { base.overlay.clone() } else { Default::default() };
        let mut settings = base.settings.clone();
        settings.shadows.enabled = false;
        let f = PreparedScene { bodies, cells, statics, overlay, settings };
        gpu.renderer.reset_lod();
        coverage(&gpu.shot(a, &f, &f.settings).unwrap().0)
    };
    let changed = |x: &image::RgbaImage, y: &image::RgbaImage| -> Vec<bool> {
        x.pixels().zip(y.pixels()).map(|(p, q)| p != q).collect()
    };
    let outside = |diff: &[bool], mask: &[bool]| diff.iter().zip(mask).filter(|(d, m)| **d && !**m).count();
    let count = |v: &[bool]| v.iter().filter(|b| **b).count();
    let split_statics = |s: &Statics| {
        // Grounds are the 2 cm boxes sunk under y = 0; everything else is an object.
        let ground = |i: &&crowdpatch::render::StaticInstance| i.model[13] < 0.0;
        let grounds = Statics { boxes: s.boxes.iter().filter(ground).copied().collect(), ..Statics::default() };
        let objects = Statics {
            boxes: s.boxes.iter().filter(|i| !ground(i)).copied().collect(),
            spheres: s.spheres.clone(),
            cylinders: s.cylinders.clone(),
            meshes: s.meshes.clone(),
        };
        (grounds, objects)
    };

    // Shadows (with everything else on).
    let full = street_frame(&mut street, &all, eye, target);
    let (full_img, full_stats) = render(&mut gpu, &full.scene);
    assert!(full_stats.shadow_draw_calls > 0 && full_stats.gpu.and_then(|g| g.shadow).is_some());
    let off = street_frame(
        &mut street,
        &Effects { shadows: ShadowDesc { enabled: false, ..all.shadows.clone() }, ..all.clone() },
        eye,
        target,
    );
    let (off_img, off_stats) = render(&mut gpu, &off.scene);
    assert_eq!(off_stats.shadow_draw_calls, 0);
    assert!(off_stats.light_box.is_none());
    assert_eq!(off_stats.gpu.map(|g| g.shadow), Some(None), "no shadow pass recorded");
    let darker = full_img.pixels().zip(off_img.pixels()).filter(|(f, o)| (0..3).any(|c| f.0[c] < o.0[c])).count();
    let brighter = full_img.pixels().zip(off_img.pixels()).filter(|(f, o)| (0..3).any(|c| f.0[c] > o.0[c])).count();
    eprintln!("shadows off: {darker} pixels brighter, none darker; shadow draws {} → 0", full_stats.shadow_draw_calls);
    assert!(darker > 500, "shadows darken {darker} pixels");
    assert_eq!(brighter, 0, "turning shadows off only brightens");

    // The other effects, compared without shadows so each one's own pixels stay put.
    let base = Effects { shadows: ShadowDesc { enabled: false, ..all.shadows.clone() }, ..all.clone() };
    let full = street_frame(&mut street, &base, eye, target);
    let (full_img, full_stats) = render(&mut gpu, &full.scene);
    let levels = full_stats.per_level;
    assert!(levels[..4].iter().sum::<u32>() > 0 && levels[4] > 0 && levels[5] > 0, "all tiers in view: {levels:?}");
    assert!(full_stats.accessories > 0 && full_stats.overlay_lines > 0 && full_stats.procedural_grounds > 0);
    let (grounds, objects) = split_statics(&full.scene.statics);
    assert!(!objects.is_empty());
    let level_of = |gpu: &Headless| {
        let mut level = vec![u8::MAX; full.scene.bodies.len()];
        for g in &gpu.renderer.conductor.slots.groups {
            for &i in &gpu.renderer.conductor.slots.order[g.start as usize..(g.start + g.len) as usize] {
                level[i as usize] = g.representation.level();
            }
        }
        level
    };
    gpu.renderer.reset_lod();
    let _ = gpu.frame(a, &full.scene, &full.scene.settings).unwrap();
    let level = level_of(&gpu);

    let cases: [(&str, Effects); 8] = [
        ("deformable tier", Effects { tiers: Tiers { deformable: false, ..Tiers::default() }, ..base.clone() }),
        ("rigid tier", Effects { tiers: Tiers { rigid: false, ..Tiers::default() }, ..base.clone() }),
        ("impostor tier", Effects { tiers: Tiers { impostor: false, ..Tiers::default() }, ..base.clone() }),
        ("endogenous people", Effects { endogenous: false, ..base.clone() }),
        ("accessories", Effects { accessories: 0.0, ..base.clone() }),
        ("static objects", Effects { objects: false, ..base.clone() }),
        ("overlays", Effects { overlays: Overlays::default(), ..base.clone() }),
        ("ground detail", Effects { ground_detail: false, ..base.clone() }),
    ];
    for (name, effects) in cases {
        let off = street_frame(&mut street, &effects, eye, target);
        let (off_img, s) = render(&mut gpu, &off.scene);
        let pick = |keep: &dyn Fn(usize, &Body) -> bool| -> Vec<Body> {
            full.scene.bodies.iter().enumerate().filter(|(i, b)| keep(*i, b)).map(|(_, b)| *b).collect()
        };
        // The stage's counters, then the mask of what the effect draws.
        let mask: Vec<bool> = match name {
            "deformable tier" | "rigid tier" | "impostor tier" => {
                let tier: &[u8] = match name {
                    "deformable tier" => &[0, 1, 2, 3],
                    "rigid tier" => &[4],
                    _ => &[5],
                };
                let levels = &s.per_level;
                assert_eq!(tier.iter().map(|&l| levels[usize::from(l)]).sum::<u32>(), 0, "{name}: {levels:?}");
                if name == "deformable tier" {
                    assert_eq!(s.palettes, 0, "no deformable palette evaluated");
                }
                let humans = pick(&|i, _| tier.contains(&level[i]));
                let m1 = alone(&mut gpu, &full.scene, humans.clone(), Statics::default(), false);
                // The same humans as the frame without the tier draws them (coarser, or not).
                let m2 = alone(&mut gpu, &off.scene, humans, Statics::default(), false);
                m1.iter().zip(&m2).map(|(a, b)| *a || *b).collect()
            }
            "endogenous people" => {
                assert_eq!(street.counts.endogenous, 0);
                assert!(
                    off.scene.bodies.iter().all(|b| !full.endogenous_kits.contains(&b.kit)),
                    "no endogenous body built"
                );
                let people = pick(&|_, b| full.endogenous_kits.contains(&b.kit));
                let (n_off, n_full) = (off.scene.bodies.len(), full.scene.bodies.len());
                assert!(!people.is_empty() && n_off + people.len() == n_full, "{n_off} + {} ≠ {n_full}", people.len());
                alone(&mut gpu, &full.scene, people, Statics::default(), false)
            }
            "accessories" => {
                assert_eq!(
                    (s.accessories, s.accessory_groups, s.uploads.accessories, s.accessory_palettes),
                    (0, 0, 0, 0)
                );
                assert!(off.scene.bodies.iter().all(|b| b.accessories == 0), "nobody was given one");
                let wearers = pick(&|_, b| b.accessories != 0);
                alone(&mut gpu, &full.scene, wearers, Statics::default(), false)
            }
            "static objects" => {
                let (_, off_objects) = split_statics(&off.scene.statics);
                assert!(off_objects.is_empty(), "no object built");
                assert_eq!(
                    s.uploads.statics,
                    (grounds.boxes.len() * std::mem::size_of::<crowdpatch::render::StaticInstance>()) as u64
                );
                alone(&mut gpu, &full.scene, Vec::new(), objects.clone(), false)
            }
            "overlays" => {
                assert_eq!((s.overlay_lines, s.uploads.overlay), (0, 0));
                assert_eq!(street.timings.overlay, 0.0);
                alone(&mut gpu, &full.scene, Vec::new(), Statics::default(), true)
            }
            _ => {
                assert_eq!(s.procedural_grounds, 0);
                alone(&mut gpu, &full.scene, Vec::new(), grounds.clone(), false)
            }
        };
        let diff = changed(&full_img, &off_img);
        eprintln!(
            "{name} off: {} pixels changed, all inside its own coverage of {} pixels; draws {} → {}, uploads {:?}",
            count(&diff),
            count(&mask),
            full_stats.draw_calls,
            s.draw_calls,
            s.uploads
        );
        assert!(count(&diff) > 20, "{name}: turning it off changes {} pixels", count(&diff));
        assert_eq!(outside(&diff, &mask), 0, "{name}: pixels changed outside what it draws");
        // What is left is the same frame: same draws but the effect's own.
        assert!(s.draw_calls <= full_stats.draw_calls, "{name}");
    }
}

/// The impostor atlas cache: the first upload bakes and writes the file, the second reads it,
/// and both draw the image of a bake with no cache, bit for bit (the oracle: the bake itself —
/// an upload that dropped or shuffled layers would draw another image); a damaged file, or
/// another build's, is baked again, never drawn from.
#[test]
fn cached_impostor_atlases_draw_what_the_bake_draws_and_a_damaged_cache_is_baked_again() {
    let a = assets();
    let kit = walk_kit(a);
    let dir = tempfile::tempdir().unwrap();
    let cache = AtlasCache { folder: dir.path().join("impostors"), build: "test".into() };
    let layout = small_layout();
    let cached = BakeOptions { layout: Some(&layout), cache: Some(&cache), ..BakeOptions::default() };
    // A small crowd at many headings and phases: many views and keyframes are sampled.
    let bodies = (0..12u16)
        .map(|i| Body {
            position: Vec3::new(f32::from(i % 4) * 1.5 - 2.25, 0.0, -f32::from(i / 4) * 1.5),
            heading: f32::from(i) * 0.55,
            template: i % a.templates.len() as u16,
            appearance: 1,
            kit,
            time: f32::from(i) * 0.1,
            accessories: 0,
        })
        .collect();
    let scene = bare(bodies, Vec3::new(0.0, 3.0, 12.0), Vec3::new(0.0, 0.8, -1.5), all_impostor());
    let shot = |bake: &BakeOptions<'_>| {
        let mut h = Headless::new(a, &[kit], bake, Skinning::VertexShader, (160, 120)).unwrap();
        let how = h.renderer.assets.stats.atlas_cache.clone();
        (h.shot(a, &scene, &scene.settings).unwrap().0, how)
    };
    let (baked, how) = shot(&small_bake());
    assert_eq!(how, AtlasCacheUse::Off);
    let drawn = mask_not(&baked, [0, 0, 0], 0).iter().filter(|&&x| x).count();
    assert!(drawn > 200, "the impostors are drawn ({drawn} pixels)");

    let (first, how) = shot(&cached);
    let AtlasCacheUse::Written { path, why } = how else { panic!("the first upload bakes and writes: {how:?}") };
    assert_eq!(why, "not baked yet");
    assert!(first == baked, "a bake that is cached draws as one that is not");
    let (second, how) = shot(&cached);
    assert_eq!(how, AtlasCacheUse::Read(path.clone()));
    assert!(second == baked, "the cached atlases draw the baked image bit for bit");

    // One flipped byte in the middle: baked again, and the file rewritten.
    let mut bytes = std::fs::read(&path).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0xff;
    std::fs::write(&path, &bytes).unwrap();
    let (third, how) = shot(&cached);
    assert!(matches!(&how, AtlasCacheUse::Written { why, .. } if why.contains("damaged")), "{how:?}");
    assert!(third == baked);
    assert_eq!(shot(&cached).1, AtlasCacheUse::Read(path));
    // Another build's cache folder holds no bake of this one.
    let other = AtlasCache { build: "another build".into(), ..cache.clone() };
    let (_, how) = shot(&BakeOptions { cache: Some(&other), ..cached });
    assert!(matches!(&how, AtlasCacheUse::Written { why, .. } if why == "not baked yet"), "{how:?}");
}

/// `import-human` end to end: the built-in woman exported (`export-gltf --template`) and
/// imported back as a new template walks like her — the same silhouette (IoU ≥ 0.97) at the
/// same time of the same walk, in her colours — through the clips, kits and renderer the
/// database builds for the import; a scene draws it by its index after the built-ins or by
/// its name, and an unknown name is refused.
#[test]
fn an_imported_character_walks_like_the_template_it_came_from() {
    let dir = tempfile::tempdir().unwrap();
    let shared = Path::new(env!("CARGO_TARGET_TMPDIR")).join("render-tests-assets.db");
    let a = assets();
    let woman = a.templates.iter().position(|t| t.template.name == "woman").expect("a woman template");
    let glb = dir.path().join("woman.glb");
    let db = dir.path().join("assets.db");
    let s = |p: &Path| p.to_str().unwrap().to_owned();
    let o = crowdpatch(&["export-gltf", "--template", "woman", "--db", &s(&shared), "--out", &s(&glb)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = crowdpatch(&["import-human", &s(&glb), "--name", "walker", "--kind", "woman", "--db", &s(&db)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let imported = a.templates.len();
    assert!(String::from_utf8_lossy(&o.stdout).contains(&format!("holds {} templates", imported + 1)));
    let shot = |template: &str| {
        let scene = dir.path().join(format!("one{}.ron", template.replace('"', "")));
        std::fs::write(
            &scene,
            format!(
                "(camera: (eye: (0.0, 1.2, 3.5), target: (0.0, 0.9, 0.0), fov_y_deg: 50.0), time: 0.4, \
                 shadows: (enabled: false, size: 512, samples: 4, radius: 1.5), \
                 lod: (deformable: [20.0, 30.0, 40.0, 50.0], rigid: 60.0, impostor: 300.0, hysteresis: 0.5, eccentricity: 0.3, los: [20.0, 60.0]), \
                 humans: [(at: (0.0, 0.0, 0.0), template: {template}, appearance: 0)])"
            ),
        )
        .unwrap();
        let out = dir.path().join(format!("one{}.png", template.replace('"', "")));
        let o = crowdpatch(&[
            "render",
            "--scene",
            &s(&scene),
            "--out",
            &s(&out),
            "--width",
            "160",
            "--height",
            "120",
            "--db",
            &s(&db),
        ]);
        (
            o.status.success().then(|| image::open(&out).unwrap().to_rgba8()),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let drawn = |template: &str| {
        let (image, err) = shot(template);
        image.unwrap_or_else(|| panic!("template {template}: {err}"))
    };
    let (original, copy) = (drawn(&woman.to_string()), drawn(&imported.to_string()));
    // A scene names it by its name as well as by its index; an unknown name is refused.
    assert!(drawn("\"walker\"") == copy, "template: \"walker\" is template {imported}");
    let (none, err) = shot("\"nobody\"");
    assert!(none.is_none() && err.contains("names template \"nobody\"") && err.contains("walker"), "{err}");
    let sky = *original.get_pixel(0, 0);
    let (m0, m1) = (mask_not(&original, [sky[0], sky[1], sky[2]], 8), mask_not(&copy, [sky[0], sky[1], sky[2]], 8));
    assert!(m0.iter().filter(|&&x| x).count() > 500, "the woman is drawn");
    let i = iou(&m0, &m1);
    assert!(i >= 0.97, "the imported character's silhouette: IoU {i:.3} with the original's");
    let p = psnr(&original, &copy);
    eprintln!("imported vs original: IoU {i:.3}, PSNR {p:.1} dB");
    assert!(p > 25.0, "drawn in her colours: PSNR {p:.1} dB");
}
