#!/usr/bin/env bash
# Fuzzes the spec parser (fuzz/spec_fuzz.cpp) with clang's libFuzzer under AddressSanitizer
# and UndefinedBehaviorSanitizer for a bounded time; the corpus grows in build-fuzz/spec-corpus
# (seeded from examples/), crashes land in build-fuzz/spec-crashes.
# usage: scripts/fuzz-spec.sh [SECONDS=120] [extra libFuzzer flags...]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-120}"
shift || true
out=build-fuzz
mkdir -p "$out/spec-corpus" "$out/spec-crashes"
cp -n examples/*.json "$out/spec-corpus/" 2>/dev/null || true
echo '{}' > "$out/spec-corpus/empty.json"
flags="-std=c++20 -O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined"
# nlohmann_json and OpenMP (omp_get_num_procs) are the spec parser's only dependencies
srcs="fuzz/spec_fuzz.cpp core/src/spec/spec.cpp"
stale=0
for f in $srcs core/include/chute/spec/spec.hpp core/include/chute/spec/spec_json.hpp core/include/chute/engine/material.hpp; do
  [ "$out/spec_fuzz" -nt "$f" ] || stale=1
done
if [ "$stale" = 1 ]; then
  clang++ $flags -fopenmp -Icore/include $srcs -o "$out/spec_fuzz"
fi
UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  "$out/spec_fuzz" "$out/spec-corpus" -dict=fuzz/spec.dict -max_total_time="$seconds" -max_len=4096 \
  -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$out/spec-crashes/" "$@"
