#!/usr/bin/env bash
# Macroscopic speed–accuracy sweep of issue 6: builds chute_macro_sweep, prepares the
# steady states, runs every measured point (two worker processes, one thread each) into
# DIR, then writes the CSV and the charts into docs/speed-accuracy/. Finished points and
# existing states are skipped, so a stopped sweep continues where it stopped when the
# command is run again.
#
#   bench/macro_sweep.sh [DIR] [BUILD_DIR]   (defaults: sweep-data, build)
#
# About 2.2 CPU-hours in all on the machine of docs/speed-accuracy.md (about 100 min on
# two cores); every point's CPU time is measured.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
dir="${1:-sweep-data}"
build="${2:-build}"
cd "$root"
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
ninja -C "$build" chute_macro_sweep
bin="$build/bench/chute_macro_sweep"
export OMP_WAIT_POLICY=PASSIVE OMP_NUM_THREADS=1
mkdir -p "$dir"
# two workers, each a list of points in order; a point's starting state is made earlier
# in its own list or in the preparation stage
workers() {
  "$bin" run "$dir" $1 >> "$dir/worker1.log" 2>&1 &
  local w1=$!
  "$bin" run "$dir" $2 >> "$dir/worker2.log" 2>&1 &
  local w2=$!
  wait "$w1" || true
  wait "$w2" || true
}
# preparation: the scenes from scratch, to steady flow
workers "prep55 prepLx6 prepDepth20 prepDepth60 prep45" "prepLx25.3"
# measured points, the two lists about equally long
workers "ref55 kn5.6e6 kn1e6 dt0.02 kn1e5 kn1e4 dt0.1 dt0.2 cheap55 skin0.4 skin0.8 ref55b" \
        "paper55 Lx25.3 base55 repeat55 Lx6 depth20 depth60 base45 paper45 cheap45"
"$bin" report "$dir" docs/speed-accuracy
