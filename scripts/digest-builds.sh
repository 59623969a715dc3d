#!/usr/bin/env bash
# Runs the golden digest test (tests/core/golden_digest_test.cpp) on every way the contact
# law can be built. The default build runs the four-lane (AVX2, where the CPU has it) and
# the two-lane (SSE2) paths in one executable; this script adds the one-lane build
# (-DCHUTE_SCALAR_PAIRS, a compile-time choice) in its own build folder. All must give the
# committed digests.
#
#   scripts/digest-builds.sh [BUILD_DIR [SCALAR_BUILD_DIR]]   (defaults: build, build-scalar)
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
scalar=${2:-build-scalar}
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
jobs=${JOBS:-2}

cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release "${launcher[@]}" >/dev/null
cmake --build "$build" -j"$jobs" --target golden_digest_tests
echo "== default build (four and two lanes)"
"$build/tests/core/golden_digest_tests"

cmake -S . -B "$scalar" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCHUTE_BUILD_BENCH=OFF \
  -DCMAKE_CXX_FLAGS=-DCHUTE_SCALAR_PAIRS "${launcher[@]}" >/dev/null
cmake --build "$scalar" -j"$jobs" --target golden_digest_tests
echo "== scalar build (one lane)"
"$scalar/tests/core/golden_digest_tests"
