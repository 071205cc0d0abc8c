#!/usr/bin/env bash
# Remakes docs/viewer.png: `proof view` in its window, title bar included, under Xvfb with
# the twm window manager (for the title bar), grabbed with ImageMagick's `import -frame`.
#
# Needs: apt-get install xvfb twm imagemagick xdotool; a built `proof` (default:
# target/release/proof; set PROOF=... to use another).
# Usage: scripts/viewer-screenshot.sh [OUTPUT.png] [proof view options...]
set -euo pipefail
cd "$(dirname "$0")/.."

out="${1:-docs/viewer.png}"
shift || true
proof="${PROOF:-target/release/proof}"
display=":${VIEWER_DISPLAY:-93}"
work="$(mktemp -d)"

cat > "$work/twmrc" <<'EOF'
RandomPlacement
NoGrabServer
TitleFont "-*-helvetica-bold-r-normal--*-120-*-*-*-*-*-*"
Color { TitleBackground "gray85" TitleForeground "black" BorderColor "gray40" }
BorderWidth 1
NoTitleHighlight
EOF

pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT

Xvfb "$display" -screen 0 1000x700x24 -nolisten tcp >/dev/null 2>&1 &
pids+=($!)
sleep 1
export DISPLAY="$display"
twm -f "$work/twmrc" >/dev/null 2>&1 &
pids+=($!)
sleep 1
"$proof" view --size 640x480 "$@" >/dev/null 2>&1 &
viewer=$!
pids=("$viewer" "${pids[@]}")

# Let the frames-per-second figure in the title settle.
sleep 8
window="$(xdotool search --pid "$viewer" --name '^proof view' | head -n 1)"
import -frame -window "$window" "$out"
echo "viewer screenshot -> $out"
