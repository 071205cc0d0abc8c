#!/usr/bin/env bash
# Builds the fuzz targets once, then runs each in turn, one job each, for SECONDS seconds
# (default 420) with a 2 GiB memory limit; logs in fuzz/logs/, new inputs in fuzz/corpus/,
# crashes in fuzz/artifacts/. Usage: bash fuzz/run_all.sh [SECONDS] [TARGET...]
# (Running the built binaries directly means that editing the library while a run goes on
# does not rebuild it under the next target.)
set -u
cd "$(dirname "$0")"
secs=${1:-420}
shift || true
targets=${*:-"ply gltf obj scene_toml pipeline"}
cargo fuzz build --sanitizer none || exit 1
bin=${CARGO_TARGET_DIR:-target}/x86_64-unknown-linux-gnu/release
mkdir -p logs
for t in $targets; do
  mkdir -p corpus/$t artifacts/$t
  dict=""
  case $t in
    gltf) dict="-dict=gltf.dict" ;;
    scene_toml) dict="-dict=toml.dict" ;;
  esac
  echo "== $t $(date -u +%H:%M:%S)"
  "$bin/$t" -artifact_prefix=artifacts/$t/ -max_total_time=$secs -rss_limit_mb=2048 \
    -timeout=20 -print_final_stats=1 $dict corpus/$t seeds/$t > logs/$t.log 2>&1
  echo "   exit $? $(date -u +%H:%M:%S)"
done
