#!/usr/bin/env bash
# Fuzzes chuted's HTTP request path (fuzz/http_request_fuzz.cpp) for a bounded time: builds the
# harness with clang's libFuzzer, AddressSanitizer and UndefinedBehaviorSanitizer in build-fuzz/,
# starts from the seed requests in fuzz/http_corpus/ and runs for SECONDS (default 120).
# Needs Debian's clang, libclang-rt-dev and libomp-dev. A finding is written to
# build-fuzz/http-artifacts/ and the script exits non-zero.
#   scripts/fuzz-http.sh [SECONDS]      JOBS=N sets the build's parallelism (default 2)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-120}
command -v clang++ >/dev/null || { echo "fuzz-http: needs clang (apt-get install clang libclang-rt-dev libomp-dev)" >&2; exit 2; }
launcher=()
if command -v ccache >/dev/null; then
  launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ "${launcher[@]}" \
  -DCHUTE_FUZZ=ON -DCHUTE_BUILD_TESTS=OFF -DCHUTE_BUILD_BENCH=OFF >/dev/null
cmake --build build-fuzz -j"${JOBS:-2}" --target http_request_fuzz
corpus=build-fuzz/http-corpus
artifacts=build-fuzz/http-artifacts
mkdir -p "$corpus" "$artifacts"
cp fuzz/http_corpus/* "$corpus"/
# halt_on_error: a sanitizer report ends the run as a finding; detect_leaks=0: the harness's
# daemon lives until exit on purpose
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=0:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-halt_on_error=1:print_stacktrace=1}
build-fuzz/fuzz/http_request_fuzz -max_total_time="$seconds" -max_len=4096 -timeout=30 \
  -dict=fuzz/http.dict -artifact_prefix="$artifacts"/ -print_final_stats=1 "$corpus"
