#!/usr/bin/env bash
# Builds chute with sanitizers, each into its own build directory, and runs the tests:
#   asan  AddressSanitizer + UndefinedBehaviorSanitizer (build-asan/): the whole suite
#   tsan  ThreadSanitizer (build-tsan/): the daemon's tests and the engine's multi-threaded ones
# usage: scripts/sanitize.sh [asan|tsan|all] [extra ctest arguments...]
# Any sanitizer report fails the test that triggered it (halt_on_error / exitcode).
set -euo pipefail
cd "$(dirname "$0")/.."
mode="${1:-all}"
shift || true
jobs="${JOBS:-$(nproc)}"
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi

configure() {  # DIR FLAGS
  cmake -S . -B "$1" -G Ninja -DCMAKE_BUILD_TYPE=Debug "${launcher[@]}" \
    -DCHUTE_BUILD_BENCH=OFF -DCHUTE_TEST_TIMEOUT=3000 \
    -DCMAKE_CXX_FLAGS="-O1 -g -fno-omit-frame-pointer $2" -DCMAKE_C_FLAGS="-O1 -g -fno-omit-frame-pointer $2" \
    -DCMAKE_EXE_LINKER_FLAGS="$2" -DCMAKE_SHARED_LINKER_FLAGS="$2" >/dev/null
  cmake --build "$1" -j "$jobs"
}

status=0
if [ "$mode" = asan ] || [ "$mode" = all ]; then
  configure build-asan "-fsanitize=address,undefined -fno-sanitize-recover=undefined"
  # leaks are reported too; a report makes the process exit non-zero
  ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1" \
  UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
  OMP_WAIT_POLICY=PASSIVE \
    ctest --test-dir build-asan --output-on-failure -j "$jobs" "$@" || status=1
fi
if [ "$mode" = tsan ] || [ "$mode" = all ]; then
  configure build-tsan "-fsanitize=thread"
  # libgomp is not instrumented: reports whose interceptor call comes from it are
  # suppressed (scripts/tsan.supp). The engine's two-thread step loop is one OpenMP
  # parallel region per Simulation::run, synchronised inside by its own SpinBarrier
  # (atomics TSan sees); the fork and join of that region happen inside libgomp, which TSan
  # does not see, so a report at a region's start or end can be a false positive. Clang's
  # libomp with Archer (OMP_TOOL_LIBRARIES=libarcher.so) would make them visible.
  TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/scripts/tsan.supp" \
  OMP_WAIT_POLICY=PASSIVE \
    ctest --test-dir build-tsan --output-on-failure -j "$jobs" \
      -R "${TSAN_TESTS:-Daemon|Client|JobService|EventStore|Thread|Team|2thread|Partitions}" "$@" || status=1
fi
exit $status
