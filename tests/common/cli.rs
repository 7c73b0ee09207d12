//! Running the `crowdpatch` binary from an integration test.

use std::path::Path;
use std::process::{Command, Output};

/// Runs the binary with `args`, to its end, with a user cache folder of its own (empty), so
/// that no run reads what another left there.
pub fn crowdpatch(args: &[&str]) -> Output {
    let cache = tempfile::tempdir().expect("a temporary folder");
    crowdpatch_with_cache(args, cache.path())
}

/// Runs the binary with `args`, to its end, with `cache` as the user's cache folder
/// (`XDG_CACHE_HOME`).
pub fn crowdpatch_with_cache(args: &[&str], cache: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_crowdpatch"))
        .args(args)
        .env("XDG_CACHE_HOME", cache)
        .output()
        .expect("the binary runs")
}

/// Everything the run printed, stdout then stderr.
pub fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

/// A path as a command-line argument.
pub fn s(p: &Path) -> &str {
    p.to_str().expect("test paths are UTF-8")
}

/// Copies the shipped `patterns/*.ron` and `templates/*.ron` into `dir` (for `--data dir`).
pub fn copy_data(dir: &Path) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    for sub in ["patterns", "templates"] {
        std::fs::create_dir(dir.join(sub)).unwrap();
        for e in std::fs::read_dir(root.join(sub)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "ron") {
                std::fs::copy(&p, dir.join(sub).join(p.file_name().unwrap())).unwrap();
            }
        }
    }
}
