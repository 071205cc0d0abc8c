#!/usr/bin/env bash
# Speed of proof against llvmpipe, side by side: prints the README's Performance table.
# Needs the llvmpipe peer (bash ../shared/peers/llvmpipe/install.sh) and builds proof.
#
#   scripts/side-by-side.sh [ROUNDS]     (default 5; about 50 s a round)
#
# The machine this runs on may be shared, and its speed then drifts within minutes, so
# each round times all four renderers of a scene one right after the other: llvmpipe with
# 1 and 4 samples, proof on 1 and 2 threads (512×512, Phong, two directional lights,
# proof's `tent` filter; each a median of 40 frames after 5 warm-up frames). The ratios
# are taken within a round; the table gives each column's median over the rounds and the
# median of the rounds' ratios, with their range; a second table the same over the rounds
# of the machine's fast mode alone (see `table` below).
set -euo pipefail
cd "$(dirname "$0")/.."
ROUNDS=${1:-5}
PEER=${PEER:-../shared/peers/llvmpipe}
P=${PEER_VENV:-$HOME/.cache/llvmpipe-peer/venv}/bin/python
cargo build --release -q
PROOF=target/release/proof
FRAMES=(--frames 40 --warmup 5)

llvmpipe_ms() { # scene, samples: the median ms render.py prints
  "$P" "$PEER/render.py" --scene "$PEER/scenes/$1.toml" --samples "$2" "${FRAMES[@]}" \
    --threads 2 2>&1 | sed -nE 's/.*median ([0-9.]+) ms.*/\1/p'
}
proof_ms() { # scene, threads: the median ms column of `proof bench`
  "$PROOF" bench "$PEER/scenes/$1.toml" "${FRAMES[@]}" --filter tent --threads "$2" \
    | tail -1 | awk '{print $5}'
}

LOG=$(mktemp)
trap 'rm -f "$LOG"' EXIT
echo "$(date -u '+%Y-%m-%d %H:%M UTC'), $(nproc) CPUs: $(lscpu | sed -nE 's/^Model name: *//p')" >&2
for r in $(seq "$ROUNDS"); do
  for s in teapot bunny; do
    line="$s $(llvmpipe_ms "$s" 1) $(llvmpipe_ms "$s" 4) $(proof_ms "$s" 1) $(proof_ms "$s" 2)"
    echo "round $r: $line (ms: llvmpipe 1×, 4×, proof 1, 2 threads)" >&2
    echo "$line" >>"$LOG"
  done
done

# The table over the rounds: every round (FAST=0), or (FAST=1) only those where proof's
# two-thread frame is within 1.15× of its fastest of the run. On a shared machine two
# threads' frames may come in two modes, the slow about 1.3× the fast (the README tells
# of it): the second table shows the fast mode's rounds, and says how many they are.
table() {
  echo "| scene | llvmpipe 1× | llvmpipe 4× MSAA | proof, 1 thread | proof, 2 threads | proof / llvmpipe 4× | proof / llvmpipe 1× | 2 threads / 1 |"
  echo "|---|---|---|---|---|---|---|---|"
  awk -v fast="$1" -f scripts/median.awk -f /dev/stdin "$LOG" "$LOG" <<'AWK'
  function spread(list,   a, n, i, lo, hi) {
    n = split(list, a, " "); lo = hi = a[1]
    for (i = 2; i <= n; i++) { if (a[i] + 0 < lo + 0) lo = a[i]; if (a[i] + 0 > hi + 0) hi = a[i] }
    return sprintf("%.2f× (%.2f–%.2f)", median(list), lo, hi)
  }
  # First pass: each scene's rounds and its fastest two-thread frame.
  NR == FNR {
    if (!($1 in rounds)) name[++scenes] = $1
    rounds[$1]++; if (!($1 in best) || $5 + 0 < best[$1]) best[$1] = $5 + 0; next
  }
  fast && $5 + 0 > 1.15 * best[$1] { next }
  {
    s = $1; kept[s]++
    for (c = 2; c <= 5; c++) col[s, c] = col[s, c] " " $c
    r4[s] = r4[s] " " $3 / $5; r1[s] = r1[s] " " $2 / $5; sc[s] = sc[s] " " $4 / $5
  }
  END {
    for (k = 1; k <= scenes; k++) {
      s = name[k]; label = s == "teapot" ? "fine teapot" : s
      if (fast) label = sprintf("%s (%d of %d rounds)", label, kept[s], rounds[s])
      printf "| %s | %.2f ms | %.2f ms | %.2f ms | %.2f ms (%.0f fps) | %s | %s | %s |\n", label,
        median(col[s, 2]), median(col[s, 3]), median(col[s, 4]), median(col[s, 5]),
        1000 / median(col[s, 5]), spread(r4[s]), spread(r1[s]), spread(sc[s])
    }
  }
AWK
}

table 0
echo
echo "The rounds of the fast mode alone (proof's two-thread frame within 1.15× of its fastest):"
echo
table 1
