#!/usr/bin/env bash
# Builds chute with sanitizers, each into its own build directory, and runs the tests:
#   asan  AddressSanitizer + UndefinedBehaviorSanitizer, GCC (build-asan/): the whole suite
#   tsan  ThreadSanitizer (build-tsan/): the daemon's tests and the engine's multi-threaded ones.
#         With clang and LLVM's OpenMP runtime and its Archer tool (Debian clang-14 and
#         libomp-14-dev) TSan also sees OpenMP's fork, join and barriers; without them GCC
#         and libgomp, whose synchronisation TSan cannot see (scripts/tsan.supp).
# usage: scripts/sanitize.sh [asan|tsan|all] [extra ctest arguments...]
# environment:
#   TARGETS="a b"  build only these targets (default: everything); name the test executables
#                  and what they start (chuted, chute), e.g. TARGETS="server_tests chuted chute e2e_tests"
#   TESTS=REGEX    the ctest -R filter (asan: all tests; tsan: the daemon's and the threaded ones)
#   TSAN_GCC=1     ThreadSanitizer with GCC and libgomp even where clang and Archer are there
#   JOBS=N         build and test jobs (default: nproc)
# Any sanitizer report fails the test that triggered it: the sanitizers make the process
# exit non-zero, and the end-to-end harness (tests/e2e/daemon.cpp) fails a test whose chuted
# or chute printed a report, whatever their exit.
set -euo pipefail
cd "$(dirname "$0")/.."
mode="${1:-all}"
shift || true
jobs="${JOBS:-$(nproc)}"
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache -DCMAKE_C_COMPILER_LAUNCHER=ccache)
fi
read -r -a targets <<< "${TARGETS:-}"

configure() {  # DIR FLAGS [cmake arguments...]
  local dir="$1" flags="$2"
  shift 2
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Debug "${launcher[@]}" \
    -DCHUTE_BUILD_BENCH=OFF -DCHUTE_TEST_TIMEOUT=3000 \
    -DCMAKE_CXX_FLAGS="-O1 -g -fno-omit-frame-pointer $flags" -DCMAKE_C_FLAGS="-O1 -g -fno-omit-frame-pointer $flags" \
    -DCMAKE_EXE_LINKER_FLAGS="$flags" -DCMAKE_SHARED_LINKER_FLAGS="$flags" "$@" >/dev/null
  if [ "${#targets[@]}" -gt 0 ]; then
    cmake --build "$dir" -j "$jobs" --target "${targets[@]}"
  else
    cmake --build "$dir" -j "$jobs"
  fi
}

status=0
if [ "$mode" = asan ] || [ "$mode" = all ]; then
  configure build-asan "-fsanitize=address,undefined -fno-sanitize-recover=undefined"
  # leaks are reported too; a report makes the process exit non-zero
  ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:strict_string_checks=1:detect_stack_use_after_return=1" \
  UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1" \
  OMP_WAIT_POLICY=PASSIVE \
    ctest --test-dir build-asan --output-on-failure -j "$jobs" ${TESTS:+-R "$TESTS"} "$@" || status=1
fi
if [ "$mode" = tsan ] || [ "$mode" = all ]; then
  # the daemon's (server_tests, campaign_server_tests, e2e_tests, campaign_e2e_tests) and
  # the engine's tests on two threads
  tsan_tests="${TESTS:-Daemon|Client|JobService|JobFaults|JobFold|EventStore|HttpHead|HttpLimits|Watch\.|CampaignService|Sha256|Determinism|Thread|Team|Partitions}"
  archer=/usr/lib/llvm-14/lib/libarcher.so
  if [ -z "${TSAN_GCC:-}" ] && command -v clang++-14 >/dev/null && [ -f "$archer" ]; then
    # clang's -fopenmp links LLVM's libomp, which calls Archer (OMP_TOOL_LIBRARIES) at each
    # fork, join, barrier and lock; Archer tells TSan. clang leaves sized deallocation off by
    # default and the core's aligned allocator uses it.
    configure build-tsan "-fsanitize=thread -fsized-deallocation" \
      -DCMAKE_CXX_COMPILER=clang++-14 -DCMAKE_C_COMPILER=clang-14
    # ignore_noninstrumented_modules: calls from libraries built without TSan (libomp,
    # HDF5, SQLite) are not reported, as Archer asks
    TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:ignore_noninstrumented_modules=1:external_symbolizer_path=/usr/lib/llvm-14/bin/llvm-symbolizer" \
    OMP_TOOL_LIBRARIES="$archer" \
    OMP_WAIT_POLICY=PASSIVE \
      ctest --test-dir build-tsan --output-on-failure -j "$jobs" -R "$tsan_tests" "$@" || status=1
  else
    configure build-tsan "-fsanitize=thread"
    # libgomp is not instrumented: reports whose interceptor call comes from it are
    # suppressed (scripts/tsan.supp), and a report of our code at the start or end of a
    # parallel region (whose fork and join TSan does not see) may be a false positive.
    TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/scripts/tsan.supp" \
    OMP_WAIT_POLICY=PASSIVE \
      ctest --test-dir build-tsan --output-on-failure -j "$jobs" -R "$tsan_tests" "$@" || status=1
  fi
fi
exit $status
