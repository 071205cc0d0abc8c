#!/usr/bin/env bash
# Instructions per frame of a proof binary, as callgrind counts them: the figure every
# round of docs/performance.md quotes ("M"), which a shared machine's noise does not move.
#
#   scripts/instructions.sh BIN [SCENE] [TOP]
#
# SCENE defaults to the llvmpipe peer's fine teapot; it is drawn on one thread with the
# `tent` filter. The count is (a run of 7 frames − a run of 2) / 5, so that loading the
# scene, the first frame's allocations and the exit fall out. With TOP, also the TOP
# functions by their own instructions a frame (the same difference per function; the
# code inlined into a function counts as its own, callees out of line do not; rows go by
# name, so closures run by rayon, such as the geometry processor's and binning's, share
# one `call_mut` row).
# Valgrind has no AVX-512: these are the AVX2 paths' instructions (the renderer picks its
# vector unit when it starts). Needs valgrind (`apt-get install valgrind`) and python3.
set -euo pipefail
[ $# -ge 1 ] || { sed -n '2,15p' "$0"; exit 2; }
BIN=$1
PEER=${PEER:-$(dirname "$0")/../../shared/peers/llvmpipe}
SCENE=${2:-$PEER/scenes/teapot.toml}
TOP=${3:-0}
OUT=$(mktemp -d)
trap 'rm -rf "$OUT"' EXIT
for frames in 2 7; do
  valgrind --tool=callgrind --callgrind-out-file="$OUT/cg.$frames" \
    "$BIN" bench "$SCENE" --frames "$frames" --warmup 0 --threads 1 --filter tent \
    >/dev/null 2>"$OUT/log.$frames" ||
    { echo "instructions: callgrind failed on $BIN:" >&2; tail -5 "$OUT/log.$frames" >&2; exit 1; }
  callgrind_annotate --auto=no --threshold=100 "$OUT/cg.$frames" >"$OUT/inc.$frames" ||
    { echo "instructions: callgrind_annotate failed on $OUT/cg.$frames" >&2; exit 1; }
done
python3 - "$OUT" "$TOP" <<'PY'
import re, sys
out, top = sys.argv[1], int(sys.argv[2])
def totals(frames):
    """Collected instructions, and per function its own count."""
    log = open(f"{out}/log.{frames}").read()
    collected = int(re.search(r"Collected : (\d+)", log).group(1))
    per = {}
    for line in open(f"{out}/inc.{frames}"):
        # `count (percent) file:function [object]`, once per file the function's code
        # (its own or inlined into it) comes from: summed.
        m = re.match(r"\s*([\d,]+) \(\s*[\d.]+%\)\s+(\S+?):(.+?)(?: \[\S*\])?$", line)
        if m:
            name = m.group(3)
            per[name] = per.get(name, 0) + int(m.group(1).replace(",", ""))
    return collected, per
(a, pa), (b, pb) = totals(2), totals(7)
print(f"{(b - a) / 5e6:.2f} M instructions a frame")
if top:
    rows = sorted(((pb.get(k, 0) - pa.get(k, 0)) / 5e6, k) for k in pb)
    for value, name in reversed(rows[-top:]):
        print(f"{value:9.2f}  {name[:110]}")
PY
