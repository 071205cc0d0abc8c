#!/usr/bin/env bash
# Two builds of proof against each other: is a change faster?
#
#   scripts/ab.sh BEFORE AFTER [ROUNDS] [THREADS] [SCENE...]
#
# BEFORE and AFTER are `proof` binaries (copy target/release/proof aside before and after
# the change); ROUNDS defaults to 6, THREADS to 2, the scenes to the llvmpipe peer's fine
# teapot and bunny (every scene is drawn with the `tent` filter). The machine is shared and
# its speed drifts within minutes, so the two binaries alternate, scene by scene, round by
# round, each a `proof bench` of 30 frames after 3 warm-up frames. It first warns if AFTER
# holds masked stores or gathers (scripts/slow-on-zen.sh). Printed per scene and
# binary: the median over the rounds of the frame medians, and the least frame time of all
# (others' work only ever adds time, so the least is the steadiest figure); then AFTER's
# times as a fraction of BEFORE's. Differences under about 5 % in the medians are noise.
# A second table gives the stages' columns of `proof bench` (geometry, object processor
# pipeline, shading, filter: ms a frame, the last three the threads' times summed, medians
# over the rounds; `bench` prints them to 0.01 ms) and AFTER's as a fraction of BEFORE's:
# a change to one stage shows there first, since the others' noise is left out.
set -euo pipefail
[ $# -ge 2 ] || { sed -n '2,18p' "$0"; exit 2; }
BEFORE=$1 AFTER=$2 ROUNDS=${3:-6} THREADS=${4:-2}
shift $(($# < 4 ? $# : 4))
PEER=${PEER:-$(dirname "$0")/../../shared/peers/llvmpipe}
SCENES=("$@")
[ ${#SCENES[@]} -gt 0 ] || SCENES=("$PEER/scenes/teapot.toml" "$PEER/scenes/bunny.toml")

# Instructions that would show on a Zen 1 machine only (see slow-on-zen.sh): said first,
# since the timings of this machine may not show them.
rc=0
found=$("$(dirname "$0")/slow-on-zen.sh" "$AFTER") || rc=$?
if [ "$rc" -eq 1 ]; then
  echo "ab: warning: $AFTER holds instructions microcoded on AMD Zen 1 and 2:" >&2
  echo "$found" >&2
elif [ "$rc" -ne 0 ]; then
  echo "ab: warning: could not check $AFTER for instructions microcoded on Zen" >&2
fi

LOG=$(mktemp)
trap 'rm -f "$LOG"' EXIT
for r in $(seq "$ROUNDS"); do
  for scene in "${SCENES[@]}"; do
    for bin in "$BEFORE" "$AFTER"; do
      # `proof bench`'s last line: ... median ms, min ms in columns 5 and 6.
      line=$("$bin" bench "$scene" --frames 30 --warmup 3 --filter tent --threads "$THREADS" | tail -1)
      # ... and the stages' ms in columns 8 to 11.
      echo "$(basename "$scene") $([ "$bin" = "$BEFORE" ] && echo before || echo after) $(echo "$line" | awk '{print $5, $6, $8, $9, $10, $11}')" >>"$LOG"
    done
  done
  echo "round $r of $ROUNDS done" >&2
done

awk -f "$(dirname "$0")/median.awk" -f /dev/stdin "$LOG" <<'AWK'
  {
    k = $1 SUBSEP $2; med[k] = med[k] " " $3
    if (!(k in least) || $4 + 0 < least[k] + 0) least[k] = $4
    for (c = 1; c <= 4; c++) stage[k, c] = stage[k, c] " " $(4 + c)
    if (!($1 in seen)) { seen[$1] = 1; scenes[++n] = $1 }
  }
  END {
    printf "%-16s %22s %22s %16s\n", "scene", "before: median, least", "after: median, least", "after / before"
    for (s = 1; s <= n; s++) {
      b = scenes[s] SUBSEP "before"; a = scenes[s] SUBSEP "after"
      mb = median(med[b]); ma = median(med[a])
      printf "%-16s %13.2f %8.2f %13.2f %8.2f %8.3f %7.3f\n", scenes[s], mb, least[b], ma, least[a], ma / mb, least[a] / least[b]
    }
    printf "\n%-16s %-6s %9s %9s %9s %9s\n", "stages, ms", "", "geometry", "opp", "shading", "filter"
    for (s = 1; s <= n; s++) {
      b = scenes[s] SUBSEP "before"; a = scenes[s] SUBSEP "after"
      line_b = sprintf("%-16s %-6s", scenes[s], "before")
      line_a = sprintf("%-16s %-6s", "", "after")
      ratio = sprintf("%-16s %-6s", "", "ratio")
      for (c = 1; c <= 4; c++) {
        sb = median(stage[b, c]); sa = median(stage[a, c])
        line_b = line_b sprintf(" %9.3f", sb)
        line_a = line_a sprintf(" %9.3f", sa)
        ratio = ratio (sb > 0 ? sprintf(" %9.3f", sa / sb) : sprintf(" %9s", "-"))
      }
      print line_b; print line_a; print ratio
    }
  }
AWK
