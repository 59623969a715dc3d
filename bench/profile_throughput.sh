#!/usr/bin/env bash
# Where the engine spends its time on a benchmark state (default: the dense bed,
# one thread): a sampling profile with perf (software clock, so it also works in
# VMs without hardware counters), or callgrind when perf cannot record.
#
#   bench/profile_throughput.sh [--state dense|dilute] [--steps S] [--threads T] [--build DIR]
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
state=dense
steps=1000
threads=1
build="$root/build-bench"
. "$root/bench/lib.sh"
parse_options "[--state dense|dilute] [--steps S] [--threads T] [--build DIR]" state steps threads build -- "$@"
build_target "$build" chute_throughput
exe="$build/bench/chute_throughput"
run=("$exe" --states "$state" --threads "$threads" --repeat 1 --steps "$steps")
"$exe" --states "$state" --prepare-only >/dev/null  # keep the preparation out of the profile

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
echo "# profile of: ${run[*]}"
if perf record -q -e cpu-clock -F 4000 -o "$work/perf.data" -- "${run[@]}" >"$work/out.txt" 2>/dev/null; then
  grep '^run ' "$work/out.txt" | sed 's/^/# /'
  echo "# perf, cpu-clock samples, self time per function (the data-file reader is the start-up cost)"
  perf report -i "$work/perf.data" --stdio --no-children --sort symbol --percent-limit 0.5 2>/dev/null \
    | grep -v '^#' | sed '/^$/d' | cut -c1-120
else
  echo "# perf cannot record here: callgrind (slow; instruction counts, not time)"
  valgrind --tool=callgrind --callgrind-out-file="$work/cg.out" "${run[@]}" >"$work/out.txt" 2>/dev/null
  callgrind_annotate "$work/cg.out" 2>/dev/null | head -40
fi
