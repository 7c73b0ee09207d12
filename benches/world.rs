//! World costs (criterion): walker evaluation throughput, streaming cost per metre walked and
//! flown, city build time against the number of buildings, and the street's first view from a
//! cold start against a warm one (the patch cache file filled by an earlier run).
//!
//! `cargo bench --bench world --no-default-features`. One core for the measured loop; the
//! library is filled beforehand, so streaming figures are the cost of the band (plans,
//! lookups, loads, evictions, hand-offs), not of generation (measured by `generation` and
//! reported by `crowdpatch street --headless`).

use std::sync::Arc;
use std::time::{Duration, Instant};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use crowdpatch::patch::WalkerState;
use crowdpatch::template::DataSet;
use crowdpatch::world::{StreetConfig, StreetWorld};

mod common;
use common::{layout, warm_library};

fn walkers(c: &mut Criterion) {
    let layout = layout();
    let library = warm_library(&layout);
    let config = StreetConfig { view_ahead: 4000.0, view_behind: 0.0, threads: 1, ..StreetConfig::default() };
    let mut w = StreetWorld::new(Arc::clone(&layout), library, config, 0.0).expect("world");
    w.update(0.0, 0.0, 123.4).expect("update");
    let n = w.population().walkers().len();
    let mut group = c.benchmark_group("walkers");
    group.throughput(Throughput::Elements(n as u64));
    let mut out = Vec::with_capacity(n);
    group.bench_function(format!("population_evaluate_{n}"), |b| b.iter(|| w.evaluate(&mut out)));
    // Baseline: each patch's own evaluation (`Patch::walkers_at`), no ids, no world offsets.
    let patches: Vec<_> = w.ready_cells().map(|(_, _, p)| Arc::clone(p)).collect();
    let mut states: Vec<WalkerState> = Vec::new();
    group.bench_function(format!("patch_walkers_at_{n}"), |b| {
        b.iter(|| {
            let mut total = 0;
            for p in &patches {
                p.walkers_at(123.4, &mut states);
                total += states.len();
            }
            total
        })
    });
    group.finish();
}

fn streaming(c: &mut Criterion) {
    let layout = layout();
    let library = warm_library(&layout);
    let mut group = c.benchmark_group("stream_per_metre");
    group.sample_size(20);
    for speed in [1.5, 30.0] {
        let config = StreetConfig { threads: 1, ..StreetConfig::default() };
        let mut w = StreetWorld::new(Arc::clone(&layout), Arc::clone(&library), config, 0.0).expect("world");
        let dt = 1.0 / 60.0;
        let (mut x, mut t) = (0.0, 0.0);
        w.update(x, speed, t).expect("update");
        let steps_per_metre = (1.0 / (speed * dt)).round().max(1.0) as u32;
        group.bench_function(format!("camera_{speed}_mps"), |b| {
            b.iter_custom(|iters| {
                let start = Instant::now();
                for _ in 0..iters {
                    for _ in 0..steps_per_metre {
                        x += speed * dt;
                        t += dt;
                        w.update(x, speed, t).expect("update");
                    }
                }
                start.elapsed()
            })
        });
    }
    group.finish();
}

/// A synthetic city: `n × n` blocks of 20 m × 14 m with 10 m streets, in metres.
fn grid_map(n: usize) -> String {
    let mut features = Vec::new();
    for i in 0..n {
        for j in 0..n {
            let (x, y) = (i as f64 * 30.0, j as f64 * 24.0);
            features.push(format!(
                r#"{{"type":"Feature","properties":{{}},"geometry":{{"type":"Polygon","coordinates":[[[{x},{y}],[{},{y}],[{},{}],[{x},{}],[{x},{y}]]]}}}}"#,
                x + 20.0,
                x + 20.0,
                y + 14.0,
                y + 14.0
            ));
        }
    }
    format!(r#"{{"type":"FeatureCollection","features":[{}]}}"#, features.join(","))
}

fn city(c: &mut Criterion) {
    use crowdpatch::world::city::{MapOptions, parse_map, partition};
    use crowdpatch::world::{CityOptions, build_city};
    let data = DataSet::embedded().expect("embedded data");
    let opts = MapOptions { metres: true, ..MapOptions::default() };
    let mut group = c.benchmark_group("city_build");
    group.sample_size(10);
    for n in [2, 4, 8] {
        let text = grid_map(n);
        group.throughput(Throughput::Elements((n * n) as u64));
        group.bench_function(format!("map_and_cells_{}_buildings", n * n), |b| {
            b.iter(|| partition(&parse_map(&text, "grid", None, &opts).expect("map")).expect("cells"))
        });
        let cells = partition(&parse_map(&text, "grid", None, &opts).expect("map")).expect("cells");
        group.bench_function(format!("patches_{}_buildings_{}_cells", n * n, cells.cells.len()), |b| {
            b.iter(|| build_city(&cells, &data, &CityOptions::default()).expect("city"))
        });
    }
    group.finish();
}

/// The window's first view of the street (160 m ahead, every worker): generated from nothing
/// (a cold start, the baseline) against read from a patch cache file an earlier run filled (a
/// warm start: the file opened and checked, its patches decoded).
fn first_view(c: &mut Criterion) {
    use crowdpatch::world::{PatchCache, PatchLibrary, cache_identity};
    let layout = layout();
    let config = StreetConfig { view_ahead: 160.0, wait_for_view: false, ..StreetConfig::default() };
    let identity = cache_identity(&layout, "bench");
    let dir = std::env::temp_dir().join(format!("crowdpatch-bench-first-view-{}", std::process::id()));
    let path = dir.join("street.db");
    let _ = std::fs::remove_dir_all(&dir);
    let view = |library: Arc<PatchLibrary>| {
        let mut w = StreetWorld::new(Arc::clone(&layout), library, config.clone(), 0.0).expect("world");
        w.update(0.0, 0.0, 0.0).expect("update");
        w.population().walkers().len()
    };
    // The earlier run: fills the file.
    view(Arc::new(PatchLibrary::with_cache(PatchCache::open(&path, &identity).expect("cache").0)));
    let mut group = c.benchmark_group("first_view");
    group.sample_size(10);
    group.bench_function("cold_generated", |b| b.iter(|| view(Arc::new(PatchLibrary::new()))));
    group.bench_function("warm_from_cache_file", |b| {
        b.iter(|| view(Arc::new(PatchLibrary::with_cache(PatchCache::open(&path, &identity).expect("cache").0))))
    });
    group.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group! {
    name = benches;
    config = Criterion::default().measurement_time(Duration::from_secs(4)).warm_up_time(Duration::from_secs(1));
    targets = walkers, streaming, city, first_view
}
criterion_main!(benches);
