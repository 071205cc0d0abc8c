#!/usr/bin/env bash
# Frame identity of a proof binary: for 20 configurations, the frame hash and the whole
# statistics JSON (`proof render --stats`, without the times, the thread count and the peak
# memory), one line each. Two builds that print the same lines draw the same frames, bit
# for bit, and report the same statistics:
#
#   scripts/identity.sh BEFORE > before.txt; scripts/identity.sh AFTER > after.txt
#   diff before.txt after.txt
#
# The configurations: every filter, classifier and shading algorithm, the power LUT, the
# viewer at infinity, intersection anti-aliasing, centroid shading, the stress scenes,
# odd sizes and a memory budget that caps lists, on the llvmpipe peer's teapot and bunny
# and the built-in teapot. Needs python3 (for the JSON) and ../shared (the peer's scenes).
set -euo pipefail
[ $# -eq 1 ] || { sed -n '2,13p' "$0"; exit 2; }
BIN=$1
HERE=$(cd "$(dirname "$0")/.." && pwd)
S=${PEER:-$HERE/../shared/peers/llvmpipe}/scenes
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
run() {
  "$BIN" render "$@" -o "$OUT/frame.png" --stats "$OUT/stats.json" --threads 2 >/dev/null 2>&1 ||
    { echo "FAILED: $*"; return; }
  local label="$*"
  python3 - "$OUT/stats.json" "${label//$S\//peer:}" <<'PY'
import json, sys
stats = json.load(open(sys.argv[1]))
for key in ("time_ms", "peak_memory_mib", "threads"):
    stats.pop(key, None)
print(sys.argv[2] or "(built-in teapot)", json.dumps(stats, sort_keys=True))
PY
}
run
run "$S/teapot.toml" --filter tent
run "$S/teapot.toml" --filter box
run "$S/teapot.toml" --filter center
run "$S/bunny.toml" --filter tent
run "$S/bunny.toml" --filter box --classifier grown
run "$S/teapot.toml" --classifier exact
run "$S/teapot.toml" --classifier grown --shading gouraud
run "$S/teapot.toml" --shading fast-phong
run "$S/teapot.toml" --normalize false --power-lut 256
run "$S/teapot.toml" --viewer-at-infinity
run "$S/teapot.toml" --intersection-aa
run "$S/teapot.toml" --shade-at centroid
run "$S/bunny.toml" --intersection-aa --filter box
run stress:layers:20
run stress:slivers:20000
run "$S/teapot.toml" --size 700x300
run "$S/bunny.toml" --size 1024x1024 --memory-budget 80
run "$S/teapot.toml" --shading flat --filter tent
run "$S/teapot.toml" --shading unlit --size 97x61
