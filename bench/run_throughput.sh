#!/usr/bin/env bash
# Throughput benchmark: our engine against LAMMPS on the same two chute states.
#
#   bench/run_throughput.sh [--steps S] [--repeat R] [--build DIR] [--cache DIR]
#
# Builds chute_throughput (if needed), prepares or reuses the cached states, times
# S steps of each engine on each state, 1 and 2 threads (ours) and 1 and 2 MPI
# ranks (LAMMPS), R times each, taking turns, and prints the best and the median
# of the R runs as a table (the best is the least disturbed by other load). Each ratio
# is given twice: of the best figures, and "(paired)", the median over the R rounds
# of the ratio within one round, whose runs follow each other within seconds and so
# mostly share the machine's phase (its cores change speed over minutes).
# The row "independent 2" is the machine's own ceiling for two threads: two
# one-thread simulations of the state run at once, one per core, and never meet;
# their summed rate is what the two cores give to work without any synchronisation.
# Its "paced" figure (twice the slower copy's rate) is the ceiling for threads that
# meet every step, which go at the pace of the slower core.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
steps=2000
repeat=3
build="$root/build-bench"
cache=""
. "$root/bench/lib.sh"
parse_options "[--steps S] [--repeat R] [--build DIR] [--cache DIR]" steps repeat build cache -- "$@"
cache="${cache:-$build/bench/throughput-cache}"

# tools: LAMMPS with GRANULAR, Open MPI for two ranks
missing=()
command -v lmp >/dev/null || missing+=(lammps)
command -v mpirun >/dev/null || missing+=(openmpi-bin)
command -v cmake >/dev/null || missing+=(cmake)
command -v ninja >/dev/null || missing+=(ninja-build)
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" -ne 0 ]; then echo "missing: ${missing[*]} (install them as root)" >&2; exit 1; fi
  apt-get update -qq && apt-get install -y -qq "${missing[@]}" >/dev/null
fi

# build
build_target "$build" chute_throughput
exe="$build/bench/chute_throughput"

mpi=(mpirun -np 2 --bind-to none)
if [ "$(id -u)" -eq 0 ]; then mpi=(mpirun --allow-run-as-root -np 2 --bind-to none); fi
lmp_version="$(lmp -h 2>/dev/null | sed -n 's/^Large-scale Atomic\/Molecular Massively Parallel Simulator - //p' | head -1)"

echo "# chute throughput benchmark, $(date -u '+%Y-%m-%d %H:%M UTC')"
echo "# machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), nproc $(nproc), $(uname -r)"
echo "# load average before the runs: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "# chute $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo '?')$(git -C "$root" diff --quiet HEAD -- core 2>/dev/null || echo ' (core modified)'), $(c++ --version | head -1)"
echo "# LAMMPS ${lmp_version:-?}, $(mpirun --version 2>/dev/null | head -1)"
echo "# $steps steps per run, $repeat runs of each"

# states (prepared once, then read from the cache)
states="$("$exe" --cache "$cache" --prepare-only)"
echo "$states" | sed 's/^/# /'

results="$(mktemp)"
trap 'rm -f "$results"' EXIT

# LAMMPS: particle-steps/s from its "Loop time of T on P procs for S steps with N atoms"
lammps_run() {  # state ranks repetition
  local out
  if [ "$2" -eq 1 ]; then
    out="$(OMP_NUM_THREADS=1 lmp -log none -echo none -in "$root/bench/lammps/in.chute" \
      -var params "$cache/$1.lmp" -var steps "$steps")"
  else
    out="$(OMP_NUM_THREADS=1 "${mpi[@]}" lmp -log none -echo none -in "$root/bench/lammps/in.chute" \
      -var params "$cache/$1.lmp" -var steps "$steps")"
  fi
  echo "$out" | awk -v state="$1" -v ranks="$2" -v rep="$3" '
    /^Loop time of/ { t = $4; s = $9; n = $12 }
    /^Neighbor list builds/ { b = $NF }
    END {
      if (t == "") { print "LAMMPS run failed for " state > "/dev/stderr"; exit 1 }
      printf "run state=%s engine=lammps threads=%d rep=%d particles=%d steps=%d seconds=%s psps=%.4e rebuilds=%s\n",
             state, ranks, rep, n, s, t, n * s / t, b
    }'
}
# the engines take turns, so that a burst of load from elsewhere hits both
for ((r = 1; r <= repeat; r++)); do
  for state in dilute dense; do
    "$exe" --cache "$cache" --states "$state" --steps "$steps" --repeat 1 --threads 1,2 --independent \
      | grep '^run ' | sed "s/ rep=1 / rep=$r /" >>"$results"
    for ranks in 1 2; do lammps_run "$state" "$ranks" "$r" >>"$results"; done
  done
done

# table: best and median of the repeats; ratios (of the best) to LAMMPS on one
# process and to the same engine on one thread
echo
awk '
  function val(line, key,   i, n, kv) {
    n = split(line, kv, " ")
    for (i = 1; i <= n; i++) if (index(kv[i], key "=") == 1) return substr(kv[i], length(key) + 2)
    return ""
  }
  function median_of(v, m,   i, j, x) {  # sorts v[1..m] in place
    if (m == 0) return 0
    for (i = 2; i <= m; i++) { x = v[i]; for (j = i - 1; j >= 1 && v[j] > x; j--) v[j + 1] = v[j]; v[j + 1] = x }
    return m % 2 ? v[(m + 1) / 2] : 0.5 * (v[m / 2] + v[m / 2 + 1])
  }
  function median(k,   m, v) {
    for (m = 1; m <= count[k]; m++) v[m] = runs[k, m]
    return median_of(v, count[k])
  }
  # median over the repetitions of rate(k) / rate(ref) within the same repetition
  function paired(k, ref,   r, m, v) {
    m = 0
    for (r = 1; r <= reps; r++) if ((k, r) in rate && (ref, r) in rate && rate[ref, r] > 0) v[++m] = rate[k, r] / rate[ref, r]
    return m ? sprintf("%.2f", median_of(v, m)) : "-"
  }
  /^run / {
    k = val($0, "state") SUBSEP val($0, "engine") SUBSEP val($0, "threads")
    r = val($0, "rep") + 0
    if (r > reps) reps = r
    p = val($0, "psps") + 0
    runs[k, ++count[k]] = p
    rate[k, r] = p
    if (!(k in best) || p > best[k]) best[k] = p
    q = val($0, "paced") + 0
    if (q > paced[k]) paced[k] = q
  }
  END {
    printf "%-7s %-11s %-7s %16s %16s %8s %8s %8s %8s\n", "state", "engine", "threads",
           "particle-steps/s", "(median)", "vs LMP1", "(paired)", "vs own1", "(paired)"
    ns = split("dilute dense", st, " ")
    ne = split("chute independent lammps", en, " ")
    for (a = 1; a <= ns; a++) for (b = 1; b <= ne; b++) for (t = 1; t <= 2; t++) {
      k = st[a] SUBSEP en[b] SUBSEP t
      if (!(k in best)) continue
      ref = st[a] SUBSEP "lammps" SUBSEP 1
      own = st[a] SUBSEP (en[b] == "independent" ? "chute" : en[b]) SUBSEP 1
      r1 = (best[ref] > 0) ? sprintf("%.2f", best[k] / best[ref]) : "-"
      r2 = (best[own] > 0) ? sprintf("%.2f", best[k] / best[own]) : "-"
      printf "%-7s %-11s %-7d %16.3e %16.3e %8s %8s %8s %8s\n", st[a], en[b], t, best[k], median(k),
             r1, paired(k, ref), r2, paired(k, own)
    }
    print ""
    for (a = 1; a <= ns; a++) {
      c2 = best[st[a] SUBSEP "chute" SUBSEP 2]; i2 = best[st[a] SUBSEP "independent" SUBSEP 2]
      p2 = paced[st[a] SUBSEP "independent" SUBSEP 2]
      if (c2 > 0 && i2 > 0 && p2 > 0)
        printf "# %s: chute on 2 threads runs at %.2f of the two-copy ceiling, %.2f of its paced figure (both copies at the slower one'"'"'s pace, %.3e)\n", st[a], c2 / i2, c2 / p2, p2
    }
  }' "$results"
echo
echo "# all runs:"
sed 's/^run /# /' "$results"
