#!/usr/bin/env bash
# The behaviour manifest (issue 15): sha256 of what the program makes from fixed inputs, so a
# restructuring can show that it changed no behaviour. Timings are removed from JSON outputs.
#
#   scripts/manifest.sh            print the manifest
#   scripts/manifest.sh --record   write it to scripts/manifest.sha256
#   scripts/manifest.sh --check    compare with scripts/manifest.sha256 (exit 1 on a difference)
#
# `street --headless` is left out: which patches are ready in a step depends on the machine's
# speed. The PNG is lavapipe's on this machine's LLVM; another driver draws other bits.
# Needs python3; the render line needs a GPU adapter (Mesa's lavapipe will do) and builds the
# asset database on first use (out/assets.db, about a minute). Not part of CI: it takes a
# release build with the renderer.
set -euo pipefail
cd "$(dirname "$0")/.."
mode="${1:-}"
cargo build --release --quiet
bin=$(realpath -m "${CARGO_TARGET_DIR:-target}/release/crowdpatch")
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# JSON with every timing field removed (keys naming ms, seconds, wall time or warm-up), keys sorted.
untimed() {
  python3 -c '
import json, sys
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items()
                if not any(w in k for w in ("ms", "seconds", "wall", "warm_up", "real_time"))}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
print(json.dumps(strip(json.load(sys.stdin)), sort_keys=True))'
}

"$bin" bake --template street --count 24 --seed 7 --threads 1 --out "$tmp/lib.db" --json 2>/dev/null | untimed > "$tmp/bake.json"
(cd "$tmp" && "$bin" verify lib.db > verify.txt)
"$bin" export "$tmp/lib.db" --out "$tmp/lib-export.json" 2>/dev/null
"$bin" export-world --street --from 0 --to 200 --threads 1 --out "$tmp/world-export.json" 2>/dev/null
"$bin" city --map maps/blocks.geojson --out "$tmp/city.db" --svg "$tmp/city.svg" --json 2>/dev/null | untimed > "$tmp/city.json"
"$bin" export-world --city "$tmp/city.db" --out "$tmp/city-export.json" 2>/dev/null
"$bin" render --scene templates/scenes/three_lods.ron --out "$tmp/three_lods.png" --width 320 --height 180 2>/dev/null

manifest=$(cd "$tmp" && sha256sum bake.json verify.txt lib.db lib-export.json world-export.json city.json city.svg \
  city-export.json three_lods.png)
case "$mode" in
  --record) printf '%s\n' "$manifest" > scripts/manifest.sha256; echo "recorded scripts/manifest.sha256" ;;
  --check)
    if diff <(printf '%s\n' "$manifest") scripts/manifest.sha256; then echo "manifest unchanged"; else
      echo "manifest changed (lines above: < now, > recorded)" >&2; exit 1; fi ;;
  *) printf '%s\n' "$manifest" ;;
esac
