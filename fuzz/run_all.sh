#!/usr/bin/env bash
# Runs every fuzz target in turn, one job each, for SECONDS seconds (default 420); logs in
# fuzz/logs/. Usage: bash fuzz/run_all.sh [SECONDS] [TARGET...]
set -u
cd "$(dirname "$0")"
secs=${1:-420}
shift || true
targets=${*:-"ply gltf obj scene_toml pipeline"}
mkdir -p logs
for t in $targets; do
  mkdir -p corpus/$t
  dict=""
  case $t in
    gltf) dict="-dict=gltf.dict" ;;
    scene_toml) dict="-dict=toml.dict" ;;
  esac
  echo "== $t $(date -u +%H:%M:%S)"
  cargo fuzz run --sanitizer none $t corpus/$t seeds/$t -- \
    -max_total_time=$secs -rss_limit_mb=2048 -timeout=20 -print_final_stats=1 $dict \
    > logs/$t.log 2>&1
  echo "   exit $? $(date -u +%H:%M:%S)"
done
