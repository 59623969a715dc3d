#!/usr/bin/env bash
# Microscopic accuracy chart of issue 6: builds chute_speed_accuracy and writes
# docs/speed-accuracy/microscopic.csv and microscopic.svg.
#
#   bench/speed_accuracy.sh [BUILD_DIR]   (default build)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${1:-build}"
cd "$root"
cmake -S . -B "$build" -G Ninja
ninja -C "$build" chute_speed_accuracy
"$build/bench/chute_speed_accuracy" docs/speed-accuracy
