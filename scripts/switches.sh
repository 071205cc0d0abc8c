#!/usr/bin/env bash
# What each switch of the renderer costs: the frame time of one scene under every shading
# algorithm, filter, classifier and option, as a markdown table, against the default.
#
#   scripts/switches.sh [SCENE] [ROUNDS] [THREADS]       (defaults: the peer's fine teapot,
#                                                          3 rounds, 1 thread)
#   BEFORE=old/proof scripts/switches.sh ...               also an older build, alternated
#
# Each round times every configuration once, one right after the other (and with BEFORE,
# each configuration on both builds back to back), so that the machine's drift falls on
# all of them alike; a figure is the median over the rounds of `proof bench`'s median
# frame (20 frames after 3 warm-up frames). `vs default` is the median of the rounds'
# ratios to the default configuration, `after / before` that of the ratios between the
# builds. Builds target/release/proof unless BIN names another binary.
set -euo pipefail
cd "$(dirname "$0")/.."
SCENE=${1:-../shared/peers/llvmpipe/scenes/teapot.toml}
ROUNDS=${2:-3}
THREADS=${3:-1}
if [ -z "${BIN:-}" ]; then
  cargo build --release -q
  BIN=target/release/proof
fi
CONFIGS=(
  "--filter tent"
  "--filter box"
  "--filter center"
  "--filter tent --classifier grown"
  "--filter tent --classifier exact"
  "--filter tent --shading gouraud"
  "--filter tent --shading flat"
  "--filter tent --shading fast-phong"
  "--filter tent --shading unlit"
  "--filter tent --normalize false"
  "--filter tent --power-lut 1024"
  "--filter tent --viewer-at-infinity"
  "--filter tent --shade-at centroid"
  "--filter tent --intersection-aa"
  "--filter tent --shade-at centroid --intersection-aa"
)
ms() { # binary, configuration: the median ms column of `proof bench`
  # shellcheck disable=SC2086
  "$1" bench "$SCENE" $2 --threads "$THREADS" --frames 20 --warmup 3 | tail -1 | awk '{print $5}'
}

LOG=$(mktemp)
trap 'rm -f "$LOG"' EXIT
echo "$(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) CPUs, $THREADS thread(s), $SCENE" >&2
for r in $(seq "$ROUNDS"); do
  for c in "${!CONFIGS[@]}"; do
    after=$(ms "$BIN" "${CONFIGS[$c]}")
    before=${BEFORE:+$(ms "$BEFORE" "${CONFIGS[$c]}")}
    echo "round $r: ${CONFIGS[$c]}: $after ms${BEFORE:+ (before: $before ms)}" >&2
    echo "$r $c $after ${before:-0}" >>"$LOG"
  done
done

if [ -n "${BEFORE:-}" ]; then
  echo "| switches | ms | vs default | before, ms | after / before |"
  echo "|---|---|---|---|---|"
else
  echo "| switches | ms | vs default |"
  echo "|---|---|---|"
fi
names=$(IFS='|'; echo "${CONFIGS[*]}")
awk -f scripts/median.awk -f /dev/stdin -v names="$names" -v before="${BEFORE:+1}" "$LOG" <<'AWK'
  { t[$2] = t[$2] " " $3; b[$2] = b[$2] " " $4; at[$1, $2] = $3; bt[$1, $2] = $4; r[$1] = 1; n = $2 > n ? $2 : n }
  END {
    split(names, name, "|")
    for (c = 0; c <= n; c++) {
      vs = ""; ab = ""
      for (k in r) { vs = vs " " at[k, c] / at[k, 0]; if (before) ab = ab " " at[k, c] / bt[k, c] }
      line = sprintf("| `%s` | %.2f | %.2f×", name[c + 1], median(t[c]), median(vs))
      if (before) line = line sprintf(" | %.2f | %.2f×", median(b[c]), median(ab))
      print line " |"
    }
  }
AWK
