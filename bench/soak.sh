#!/usr/bin/env bash
# The daemon's soak test: random kill -9 of chuted while 8 clients submit and poll and
# jobs run, then the checks of bench/soak.cpp (every acknowledged job present, every event
# stream contiguous, every finished result identical to an uninterrupted run).
#   bench/soak.sh [BUILD_DIR] [chute_soak options...]   e.g. bench/soak.sh build --kills 100
# Not part of CI (about 10 minutes for 100 kills on two loaded cores).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
. "$root/bench/lib.sh"
build="${1:-$root/build}"
shift || true
build_target "$build" chute_soak
build_target "$build" chuted
exec "$build/bench/chute_soak" "$@"
