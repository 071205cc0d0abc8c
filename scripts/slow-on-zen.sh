#!/usr/bin/env bash
# Lists the renderer's functions in a `proof` binary that hold instructions AMD's first Zen
# generations run microcoded: masked stores (`vmaskmov`/`vpmaskmov` with a memory
# destination, `maskmovdqu`) and gathers (`vgather`/`vpgather`). LLVM makes a masked store
# of a select written back where its value came from; in the shading batch that cost 13 %
# of the shading stage on a Zen 1 machine, and only a profile there showed it
# (docs/performance.md, the ninth round). Functions compiled for AVX-512 alone are left
# out: no Zen 1 or 2 runs them.
# "The renderer's" is every function whose name mentions `proof::`: its own, its trait
# impls, and the rayon and core generics its closures are inlined into.
#
#   scripts/slow-on-zen.sh [BIN]      (default target/release/proof)
#
# Prints `count instruction function` per finding and exits 1 if there is any; exits 0 if
# there is none, 2 if the binary cannot be read. `scripts/ab.sh` runs it on AFTER.
set -euo pipefail
BIN=${1:-$(dirname "$0")/../target/release/proof}
if ! listing=$(objdump -d --no-show-raw-insn -C "$BIN" 2>&1); then
  echo "slow-on-zen: cannot disassemble $BIN: ${listing##*$'\n'}" >&2
  exit 2
fi
awk '
  /^[0-9a-f]+ <.*>:$/ { fn = substr($0, index($0, "<") + 1); sub(/>:$/, "", fn); next }
  fn !~ /proof::/ || fn ~ /_avx512/ { next }
  {
    # objdump appends "# address <symbol>" to RIP-relative operands.
    sub(/[ \t]*#.*$/, "")
    op = $2
    masked_store = (op ~ /^v(p)?maskmov/ && $NF ~ /\)$/) || op ~ /^v?maskmovdqu/
    gather = op ~ /^v(p)?gather/
    if (masked_store || gather) n[op " " fn]++
  }
  END {
    for (k in n) { print n[k], k; found = 1 }
    exit found ? 1 : 0
  }' <<<"$listing"
