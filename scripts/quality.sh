#!/usr/bin/env bash
# Image quality of proof against llvmpipe ground truth: prints the README's table.
# Needs the llvmpipe peer (bash ../shared/peers/llvmpipe/install.sh) and a release build.
# Ground truth: render.py --supersample 8 (8x8 supersampling x 4x MSAA, per-sample shading).
set -euo pipefail
cd "$(dirname "$0")/.."
PEER=${PEER:-../shared/peers/llvmpipe}
P=${PEER_VENV:-$HOME/.cache/llvmpipe-peer/venv}/bin/python
OUT=${OUT:-$(mktemp -d)}
cargo build --release -q
PROOF=target/release/proof
for s in teapot bunny; do
  for f in box tent; do
    [ -f "$OUT/${s}_gt_$f.png" ] || $P "$PEER/render.py" --scene "$PEER/scenes/$s.toml" --supersample 8 --filter $f --out "$OUT/${s}_gt_$f.png" >/dev/null
  done
  $P "$PEER/render.py" --scene "$PEER/scenes/$s.toml" --out "$OUT/${s}_ll1.png" >/dev/null 2>&1
  $P "$PEER/render.py" --scene "$PEER/scenes/$s.toml" --samples 4 --out "$OUT/${s}_ll4.png" >/dev/null 2>&1
done
rmse() { $PROOF compare "$1" "$2" --json | sed -E 's/.*"rmse": *([0-9.]+).*/\1/' | xargs printf '%.3f'; }
row() { # label, then the four images to compare (teapot, bunny, teapot, bunny)
  echo "| $1 | $(rmse "$OUT/teapot_gt_box.png" "$2") | $(rmse "$OUT/bunny_gt_box.png" "$3") | $(rmse "$OUT/teapot_gt_tent.png" "$2") | $(rmse "$OUT/bunny_gt_tent.png" "$3") |"
}
echo "| image | teapot vs box GT | bunny vs box GT | teapot vs tent GT | bunny vs tent GT |"
echo "|---|---|---|---|---|"
for s in 1 4; do row "llvmpipe ${s}× MSAA" "$OUT/teapot_ll$s.png" "$OUT/bunny_ll$s.png"; done
for f in center box tent; do
  for at in centre centroid; do
    for iaa in "" "--intersection-aa"; do
      for s in teapot bunny; do
        $PROOF render "$PEER/scenes/$s.toml" --filter $f --shade-at $at $iaa -o "$OUT/o_$s.png" 2>/dev/null
      done
      row "proof \`--filter $f --shade-at $at${iaa:+ $iaa}\`" "$OUT/o_teapot.png" "$OUT/o_bunny.png"
    done
  done
done
