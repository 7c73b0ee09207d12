#!/usr/bin/env bash
# The test command: does all set-up on a fresh machine, then runs every check.
# Usage: scripts/test.sh            (what CI runs through .ci/run)
set -euo pipefail
cd "$(dirname "$0")/.."

log() { printf '\n==> %s\n' "$*"; }

# --- set-up -----------------------------------------------------------------------------
# The core needs a C compiler (rusqlite builds SQLite from source). Install what is missing.
need=()
command -v cc >/dev/null 2>&1 || need+=(build-essential)
command -v pkg-config >/dev/null 2>&1 || need+=(pkg-config)
# The glTF export's tests run the Khronos glTF validator (npm) with Node.js.
command -v node >/dev/null 2>&1 || need+=(nodejs)
command -v npm >/dev/null 2>&1 || need+=(npm)
# The renderer's GPU tests run on Mesa's software Vulkan driver (lavapipe), the window's under
# Xvfb; their libraries are loaded at run time, so list them explicitly.
for pkg in mesa-vulkan-drivers libvulkan1 libegl1 libegl-mesa0 libgl1-mesa-dri \
  xvfb xauth libx11-6 libx11-xcb1 libxcursor1 libxrandr2 libxi6 libxkbcommon-x11-0; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
  log "installing ${need[*]}"
  if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi
  $SUDO apt-get update
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends "${need[@]}"
fi
command -v cargo >/dev/null 2>&1 || { echo "cargo is not installed: install Rust 1.95 (rustup) first" >&2; exit 1; }
export CARGO_TERM_COLOR=never
# A clean build gains nothing from incremental compilation (it only writes its caches).
export CARGO_INCREMENTAL="${CARGO_INCREMENTAL:-0}"
# Mesa warns without a runtime dir.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-/tmp/xdg-crowdpatch}"
mkdir -p -m700 "$XDG_RUNTIME_DIR"

# The Khronos glTF validator for tests/gltf.rs (which fails, never skips, without it).
log "npm install gltf-validator (into target/gltf-validator)"
npm install --prefix target/gltf-validator --no-audit --no-fund --silent gltf-validator@2.0.0-dev.3.10

# --- style ------------------------------------------------------------------------------
if cargo fmt --version >/dev/null 2>&1; then
  log "cargo fmt --check"
  cargo fmt --check
else
  echo "warning: rustfmt is not installed; formatting not checked" >&2
fi
if cargo clippy --version >/dev/null 2>&1; then
  log "cargo clippy (core, all targets)"
  cargo clippy --no-default-features --all-targets -- -D warnings
else
  echo "warning: clippy is not installed; lints not checked" >&2
fi

# The API documentation builds without a broken or private link (its doc tests run with the
# tests below).
log "cargo doc (core, warnings denied)"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --no-default-features
log "cargo doc (render and window, warnings denied)"
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps

# --- tests ------------------------------------------------------------------------------
# Unit, integration and property tests of the core (1,000 property cases by default).
log "cargo test --no-default-features"
cargo test --no-default-features
# The default features (render, window): clippy, unit tests, the GPU tests on lavapipe and the
# window under Xvfb (they fail, never skip, without an adapter or xvfb-run).
if cargo clippy --version >/dev/null 2>&1; then
  log "cargo clippy (render, all targets)"
  cargo clippy --all-targets -- -D warnings
fi
log "cargo test (default features: renderer and window, GPU tests)"
cargo test --lib --bins --test render --test window --example render_headless --bench warm_start
# Benchmarks compile and run once each.
log "cargo test --benches"
cargo test --no-default-features --bench generation --bench world --bench peer
log "all checks passed"
