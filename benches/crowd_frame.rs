//! The CPU side of a rendered frame (criterion): LOD selection (frustum culling, scores,
//! hysteresis, counting sort), animation (palettes for the deformable humans, keyframes for the
//! rigid ones and impostors) and the upload copy, for 100,000 humans — the renderer issue's
//! target is under 5 ms per frame in release on one core.
//!
//! `cargo bench --bench crowd_frame --no-default-features`. The crowd: 100,000 walkers on a
//! 200 m × 500 m plaza seen from eye height, default LOD distances. "Upload" is the copy of the
//! instance and joint arrays into staging memory (what `Queue::write_buffer` does on the CPU).

use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use glam::camera::rh::{proj::directx::perspective, view::look_at_mat4};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};

use crowdpatch::crowd::assets::{Action, ArmAction, SubAction};
use crowdpatch::crowd::assets::{AssetDb, Assets};
use crowdpatch::crowd::frame::{AnimationTable, Animator, Instance};
use crowdpatch::crowd::frame::{Body, LodConfig, LodSelector, Slots, View, bin_cells};

fn assets() -> Assets {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench-assets.db");
    AssetDb::open_or_build(&path).expect("asset database").assets
}

/// Every animation "uploaded" (as a renderer would lay them out).
fn table(a: &Assets) -> AnimationTable {
    let mut t = AnimationTable::default();
    let (mut vertex, mut layer, mut appearance) = (0u32, 0u32, 0u32);
    for tp in &a.templates {
        t.appearance_base.push(appearance);
        appearance += tp.template.appearances.len() as u32;
        let verts = tp.rigid.first().and_then(|r| r.frames.first()).map_or(0, |f| f.0.len() as u32);
        t.rigid_vertices.push(verts);
        t.rigid_base.push(
            tp.rigid
                .iter()
                .map(|r| {
                    let b = vertex;
                    vertex += verts * r.frames.len() as u32;
                    Some(b)
                })
                .collect(),
        );
        t.rigid_source.push(
            tp.rigid.iter().map(|r| tp.skeletal.iter().position(|c| c.name == r.clip_name).map(|i| i as u32)).collect(),
        );
        t.accessory_mounts.push(tp.template.accessories.len() as u8);
        t.impostor_base.push(
            tp.impostor
                .iter()
                .map(|i| {
                    let b = layer;
                    layer += i.keyframes.len() as u32;
                    Some(b)
                })
                .collect(),
        );
    }
    t
}

/// The stages' reused buffers.
#[derive(Default)]
struct State {
    selector: LodSelector,
    slots: Slots,
    animator: Animator,
    instances: Vec<Instance>,
    joints: Vec<[f32; 8]>,
}

fn crowd_frame(c: &mut Criterion) {
    let a = assets();
    let table = table(&a);
    let walks = a.kits.lookup(Action::Walk, SubAction::None, ArmAction::None, ArmAction::None).to_vec();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let n = 100_000;
    let bodies: Vec<Body> = (0..n)
        .map(|_| Body {
            position: Vec3::new(rng.random_range(-100.0..100.0), 0.0, rng.random_range(-500.0..0.0)),
            heading: rng.random_range(0.0..std::f32::consts::TAU),
            template: rng.random_range(0..a.templates.len() as u16),
            appearance: rng.random_range(0..10),
            kit: walks[rng.random_range(0..walks.len())],
            time: rng.random_range(0.0..10.0),
            accessories: if rng.random::<f32>() < 0.3 { 0b001 } else { 0 },
        })
        .collect();
    let (bodies, cells) = bin_cells(bodies, 8.0);
    let eye = Vec3::new(0.0, 1.7, 5.0);
    let target = Vec3::new(0.0, 1.0, -50.0);
    let view_proj = perspective(55f32.to_radians(), 16.0 / 9.0, 0.1, 600.0) * look_at_mat4(eye, target, Vec3::Y);
    let view = View { eye, view_proj };
    let config = LodConfig::default();
    let mut st = State::default();
    let frame = |st: &mut State| {
        st.selector.select(&config, &view, &cells, &bodies, a.templates.len(), 10, &mut st.slots);
        st.animator.animate(&st.slots, &bodies, &a.templates, &a.kits, &table);
        st.instances.clear();
        st.instances.extend_from_slice(&st.animator.instances);
        st.joints.clear();
        st.joints.extend_from_slice(&st.animator.joints);
    };
    frame(&mut st);
    eprintln!(
        "100k humans: {} drawn — deformable {:?}, rigid {}, impostor {}; {} groups, {} palettes + {} rigid-keyframe palettes",
        st.slots.order.len(),
        &st.slots.per_level[..4],
        st.slots.per_level[4],
        st.slots.per_level[5],
        st.slots.groups.len(),
        st.animator.palettes,
        st.animator.accessory_palettes
    );
    let mut g = c.benchmark_group("crowd_frame");
    g.throughput(Throughput::Elements(n as u64));
    g.bench_function("select_animate_upload_100k", |b| b.iter(|| frame(&mut st)));
    g.bench_function("select_100k", |b| {
        b.iter(|| st.selector.select(&config, &view, &cells, &bodies, a.templates.len(), 10, &mut st.slots))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(4)).warm_up_time(Duration::from_secs(1)).sample_size(20);
    targets = crowd_frame
}
criterion_main!(benches);
