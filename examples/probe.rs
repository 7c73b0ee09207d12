use crowdpatch::library::random_input;
use crowdpatch::patch::{GenerationConfig, generate, verify};
use crowdpatch::template::DataSet;
fn main() {
    let data = DataSet::embedded().unwrap();
    let mut config = GenerationConfig::default();
    if let Ok(v) = std::env::var("ITER") {
        config.max_iterations = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("SMOOTH") {
        config.smoothing = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("AMAX") {
        config.limits.a_max = v.parse().unwrap();
    }
    if let Ok(v) = std::env::var("ATT") {
        config.attempts = v.parse().unwrap();
    }
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map(String::as_str).unwrap_or("street");
    let n: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(50);
    let t = data.template(name).unwrap();
    let mut ok = 0;
    let mut times = vec![];
    let mut present = 0.0;
    let mut speeds = vec![];
    let mut vt: Vec<f64> = vec![];
    let mut errs = std::collections::BTreeMap::<String, usize>::new();
    for s in 0..n {
        let input = random_input(t, &data, 1, s, 10.0, &config).unwrap();
        let t0 = std::time::Instant::now();
        let r = generate(&input, t, &data, &config);
        times.push(t0.elapsed().as_secs_f64() * 1e3);
        match r {
            Ok(p) => {
                ok += 1;
                present += p.mean_walkers_present();
                let rep = verify(&p);
                assert!(rep.is_ok());
                for tr in &p.trajectories {
                    speeds.push(tr.length() as f64 / tr.duration());
                }
            }
            Err(e) => {
                let k = e.to_string();
                let k: String = k.chars().take(200).collect();
                *errs.entry(k).or_default() += 1;
            }
        }
    }
    times.sort_by(f64::total_cmp);
    speeds.sort_by(f64::total_cmp);
    println!(
        "{name}: ok {ok}/{n}, median {:.2} ms p99 {:.2} ms, present {:.1}, speed median {:.2}",
        times[times.len() / 2],
        times[(times.len() * 99 / 100).min(times.len() - 1)],
        present / ok.max(1) as f64,
        speeds.get(speeds.len() / 2).copied().unwrap_or(0.0)
    );
    vt.sort_by(f64::total_cmp);
    println!("verify median {:.3} ms", vt.get(vt.len() / 2).copied().unwrap_or(0.0));
    for (k, v) in errs {
        println!("  {v} × {k}");
    }
}
#[allow(dead_code)]
fn dump(p: &crowdpatch::patch::Patch, a: usize, b: usize, t: f64) {
    for i in [a, b] {
        let tr = &p.trajectories[i];
        for lap in -1..=1 {
            let s = t + lap as f64 * 10.0;
            if s >= tr.t_start && s <= tr.t_end {
                println!("traj {i} at {s}: {:?}", tr.sample(s, &p.grid));
            }
        }
    }
}
