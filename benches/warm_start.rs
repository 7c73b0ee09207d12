//! The window's warm start (criterion): the GPU upload of the humans with the impostor atlases
//! baked (a cold start, the baseline) against read from the atlas cache file an earlier run
//! wrote (a warm start). The street's first view of patches, cold and warm, is the `world`
//! bench's `first_view` group; the whole start, to the first frame, is printed by the window
//! (`first frame … s after start`).
//!
//! `cargo bench --bench warm_start` (needs a GPU adapter; lavapipe will do). The kits: the
//! plain walks (every speed), in the street's impostor layout — a slice of the street's 1,328
//! keyframes, so one bake takes seconds, not a minute.

use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};

use crowdpatch::crowd::assets::{Action, ArmAction, AssetDb, SubAction};
use crowdpatch::render::{AtlasCache, AtlasCacheUse, BakeOptions, CrowdAssetsGpu, RenderContext};

fn atlases(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench-assets.db");
    let assets = AssetDb::open_or_build(&path).expect("asset database").assets;
    let ctx = RenderContext::headless().expect("a GPU adapter (lavapipe will do)");
    let kits = assets.kits.lookup(Action::Walk, SubAction::None, ArmAction::None, ArmAction::None);
    let layout = crowdpatch::app::street_impostor_layout();
    let dir = std::env::temp_dir().join(format!("crowdpatch-bench-atlases-{}", std::process::id()));
    let cache = AtlasCache { folder: dir.clone(), build: "bench".into() };
    let upload = |cache: Option<&AtlasCache>| {
        let bake = BakeOptions { layout: Some(&layout), cache, ..BakeOptions::default() };
        let gpu = CrowdAssetsGpu::new(&ctx, &assets.templates, &assets.accessories, &assets.kits, kits, &bake);
        ctx.wait().expect("the upload finishes");
        gpu.stats
    };
    // The earlier run: writes the file.
    let first = upload(Some(&cache));
    assert!(matches!(first.atlas_cache, AtlasCacheUse::Written { .. }), "{:?}", first.atlas_cache);
    let mut group = c.benchmark_group("impostor_atlases");
    group.sample_size(10);
    group.throughput(Throughput::Elements(u64::from(first.impostor_keyframes)));
    group.bench_function(format!("baked_{}_keyframes", first.impostor_keyframes), |b| b.iter(|| upload(None)));
    group.bench_function(format!("read_cached_{}_keyframes", first.impostor_keyframes), |b| {
        b.iter(|| {
            let stats = upload(Some(&cache));
            assert!(matches!(stats.atlas_cache, AtlasCacheUse::Read(_)), "{:?}", stats.atlas_cache);
            stats
        })
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(10)).warm_up_time(Duration::from_secs(1));
    targets = atlases
}
criterion_main!(benches);
