use crowdpatch::library::random_input;
use crowdpatch::patch::{GenerationConfig, generate_unchecked};
use crowdpatch::template::DataSet;
fn main() {
    let data = DataSet::embedded().unwrap();
    let config = GenerationConfig::default();
    let args: Vec<String> = std::env::args().collect();
    let t = data.template(&args[1]).unwrap();
    let seed: u64 = args[2].parse().unwrap();
    let input = random_input(t, &data, 1, seed, 10.0, &config).unwrap();
    match generate_unchecked(&input, t, &data, &config) {
        Ok((p, rep)) => {
            for v in rep.violations.iter().take(12) {
                println!("{v}");
            }
            std::fs::write("/tmp/probe.svg", crowdpatch::export::patch_svg(&p, "probe")).unwrap();
        }
        Err(e) => println!("error {e}"),
    }
}
