//! Generation time per patch, by template and density (criterion).
//!
//! `cargo bench --bench generation --no-default-features`. Each benchmark cycles through
//! the same eight seeded inputs that generate a valid patch, so the figure is the cost of a
//! successful generation (attempts included), one core.

use criterion::{Criterion, criterion_group, criterion_main};
use crowdpatch::library::random_input;
use crowdpatch::patch::{GenerationConfig, PatchInput, generate};
use crowdpatch::template::DataSet;

fn inputs(data: &DataSet, template: &str, config: &GenerationConfig) -> Vec<PatchInput> {
    let t = data.template(template).expect("shipped template");
    (0..200u64)
        .filter_map(|seed| random_input(t, data, 1, seed, 10.0, config).ok())
        .filter(|input| generate(input, t, data, config).is_ok())
        .take(8)
        .collect()
}

fn generation(c: &mut Criterion) {
    let data = DataSet::embedded().expect("embedded data");
    let config = GenerationConfig::default();
    let mut group = c.benchmark_group("generate");
    group.sample_size(20);
    for template in ["street", "street_dense", "crossing", "building", "plaza"] {
        let list = inputs(&data, template, &config);
        let t = data.template(template).expect("shipped template");
        let mut i = 0;
        group.bench_function(template, |b| {
            b.iter(|| {
                i = (i + 1) % list.len();
                generate(&list[i], t, &data, &config).expect("generated before")
            })
        });
    }
    group.finish();
    // Accuracy costs time: the phase-grid step on street patches.
    let mut group = c.benchmark_group("street_step");
    group.sample_size(10);
    for step in [0.4, 0.2, 0.1, 0.05] {
        let cfg = GenerationConfig { step, ..config.clone() };
        let list = inputs(&data, "street", &cfg);
        let t = data.template("street").expect("shipped template");
        let mut i = 0;
        group.bench_function(format!("h={step}"), |b| {
            b.iter(|| {
                i = (i + 1) % list.len();
                generate(&list[i], t, &data, &cfg).expect("generated before")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, generation);
criterion_main!(benches);
