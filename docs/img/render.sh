#!/usr/bin/env bash
# Remakes the pictures of docs/variants.md: one or two per switch, rendered by the release
# `proof` from the built-in teapot (scenes/teapot.toml) and the scenes in docs/scenes/.
#
# Needs: a built `proof` (default target/release/proof; PROOF=... for another) and
# ImageMagick's `convert` (crops and enlargements, with point sampling so pixels stay
# visible). Usage: docs/img/render.sh
set -euo pipefail
cd "$(dirname "$0")/../.."

proof="${PROOF:-target/release/proof}"
out=docs/img
scenes=docs/scenes
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

render() { "$proof" render "$@" 2>/dev/null; }
# enlarge IN OUT [CROP]: point-sampled ×4 (of the crop WxH+X+Y, if given).
enlarge() {
    if [ -n "${3:-}" ]; then
        convert "$1" -crop "$3" +repage -filter point -resize 400% "$2"
    else
        convert "$1" -filter point -resize 400% "$2"
    fi
}
small="--size 256x256"

# Shading algorithms (§5.1) on the built-in teapot.
for m in unlit flat gouraud phong fast-phong; do
    render $small --shading "$m" -o "$out/shading-$m.png"
done

# Normalised or not (the appendix experiment, §5.2.2), on the coarse pot.
render "$scenes/coarse-teapot.toml" -o "$out/normalize-true.png"
render "$scenes/coarse-teapot.toml" --normalize false -o "$out/normalize-false.png"

# x^m from a look-up table (§5.2.2): a 4-entry table bends the highlight visibly.
render $small --power-lut 4 -o "$out/power-lut-4.png"
render $small --power-lut 64 -o "$work/lut64.png"
"$proof" compare "$out/shading-phong.png" "$work/lut64.png" --diff "$out/power-lut-64-diff.png" >/dev/null

# The viewer at infinity (§5.2.2): V and H constant; the difference from a near viewer.
render $small --viewer-at-infinity -o "$out/viewer-at-infinity.png"
"$proof" compare "$out/shading-phong.png" "$out/viewer-at-infinity.png" --diff "$out/viewer-at-infinity-diff.png" >/dev/null

# Two-sided shading.
render "$scenes/two-sided.toml" -o "$out/two-sided-false.png"
sed 's/^two_sided = false/two_sided = true/' "$scenes/two-sided.toml" > "$work/two-sided.toml"
render "$work/two-sided.toml" -o "$out/two-sided-true.png"

# Shading position of partial entries: a 64×64 corner of a 128×128 teapot, enlarged.
render --size 128x128 --filter box -o "$work/centre.png"
render --size 128x128 --filter box --shade-at centroid -o "$work/centroid.png"
enlarge "$work/centre.png" "$out/shade-at-centre.png" 64x64+64+40
enlarge "$work/centroid.png" "$out/shade-at-centroid.png" 64x64+64+40
"$proof" compare "$work/centre.png" "$work/centroid.png" --diff "$work/shade-diff.png" >/dev/null
enlarge "$work/shade-diff.png" "$out/shade-at-diff.png" 64x64+64+40

# Intersection anti-aliasing: a 64×64 close-up of a sphere sunk into a square, enlarged.
render "$scenes/intersection.toml" -o "$work/int-off.png"
render "$scenes/intersection.toml" --intersection-aa -o "$work/int-on.png"
enlarge "$work/int-off.png" "$out/intersection-aa-off.png"
enlarge "$work/int-on.png" "$out/intersection-aa-on.png"

# Filters (§6): the spout of a 256×256 teapot, enlarged.
for f in box tent center; do
    render $small --filter "$f" -o "$work/filter-$f.png"
    enlarge "$work/filter-$f.png" "$out/filter-$f.png" 64x64+164+96
done

# Coverage classifiers (§4.5): list lengths over the fine pot, from `proof figures`.
"$proof" figures "$work/figures" --size 256x168 2>/dev/null
for c in grown refined exact; do
    cp "$work/figures/fine-lists-$c.png" "$out/classifier-$c.png"
done
cp "$work/figures/index.md" "$work/figures.md"

# Vectors, transparency, sRGB output.
render "$scenes/vectors.toml" -o "$out/vectors.png"
render "$scenes/transparency.toml" -o "$out/transparency.png"
sed 's/^\[image\]/[image]\nencoding = "srgb"/' scenes/teapot.toml > "$work/srgb.toml"
render "$work/srgb.toml" $small -o "$out/encoding-srgb.png"

# The classifier table for docs/variants.md (the figures' fine and coarse pots).
sed -n '/^| pot | classifier/,/^$/p' "$work/figures.md"
