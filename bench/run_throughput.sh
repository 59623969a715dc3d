#!/usr/bin/env bash
# Throughput benchmark: our engine against LAMMPS on the same chute states.
#
#   bench/run_throughput.sh [--steps S] [--repeat R] [--build DIR] [--cache DIR]
#                           [--lammps LMP] [--debian-lammps yes|no]
#                           [--checkpoint "CKPT.h5 ..."] [--flow-kn "K ..."]
#
# States: "dilute" and "dense" (chute_throughput's own), plus one "flowing" state per
# checkpoint of a real run (--checkpoint, a space-separated list), at the run's own
# stiffness and, for each K of --flow-kn, also at k_n = K (named flowing-NAME-knK).
#
# Engines, each timed for S steps per state, R rounds, taking turns within a round:
#   chute          1 and 2 threads, and "independent 2" (two one-thread copies at once:
#                  the machine's ceiling for two threads that never meet)
#   lammps         the reference: a current upstream LAMMPS built for this CPU
#                  (../shared/anchors/lammps/build.sh, or --lammps LMP), run as
#                  1 process, 2 MPI ranks, and 1 rank with 2 OpenMP threads (-sf omp)
#   lammps-debian  Debian's package (--debian-lammps yes; installed if missing):
#                  1 process and 2 MPI ranks, as a second row
#
# Table: best and median over the rounds, and ratios "paired": the median over rounds of
# the ratio within one round (runs seconds apart share the machine's phase, which on a
# shared machine changes over minutes). Ratios are to the reference on one process
# ("vs LMP1") and to the better of its two two-way runs in the same round ("vs LMP2").
# Each line also gives rebuilds per 1000 steps (both engines) and, for chute, the share
# of its time spent in the neighbour build. The closing lines check the targets of the
# throughput issue: chute 1 thread >= 2x LAMMPS 1 process, chute 2 threads >= 2x
# LAMMPS' better two-way run, on every state.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
steps=2000
repeat=3
build="$root/build-bench"
cache=""
lammps=""
debian_lammps=no
checkpoint=""
flow_kn=""
. "$root/bench/lib.sh"
parse_options "[--steps S] [--repeat R] [--build DIR] [--cache DIR] [--lammps LMP] [--debian-lammps yes|no] [--checkpoint \"CKPT ...\"] [--flow-kn \"K ...\"]" \
  steps repeat build cache lammps debian_lammps checkpoint flow_kn -- "$@"
cache="${cache:-$build/bench/throughput-cache}"

# tools: Open MPI for two ranks, the build tools, Debian's LAMMPS only when asked for
missing=()
command -v mpirun >/dev/null || missing+=(openmpi-bin)
command -v cmake >/dev/null || missing+=(cmake)
command -v ninja >/dev/null || missing+=(ninja-build)
if [ "$debian_lammps" = yes ] && [ ! -x /usr/bin/lmp ]; then missing+=(lammps); fi
if [ -z "$lammps" ] && ! command -v mpicxx >/dev/null; then missing+=(libopenmpi-dev); fi
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" -ne 0 ]; then echo "missing: ${missing[*]} (install them as root)" >&2; exit 1; fi
  apt-get update -qq && apt-get install -y -qq "${missing[@]}" >/dev/null
fi

lammps="$(reference_lammps "$lammps" GRANULAR OPENMP)"

build_target "$build" chute_throughput
exe="$build/bench/chute_throughput"

mpi_launch mpi 2
version_of() { "$1" -h 2>/dev/null | sed -n 's/^Large-scale Atomic\/Molecular Massively Parallel Simulator - //p' | head -1; }

echo "# chute throughput benchmark, $(date -u '+%Y-%m-%d %H:%M UTC')"
echo "# machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), nproc $(nproc), $(uname -r)"
echo "# load average before the runs: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "# chute $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo '?')$(git -C "$root" diff --quiet HEAD -- core 2>/dev/null || echo ' (core modified)'), $(c++ --version | head -1)"
echo "# reference LAMMPS $(version_of "$lammps") at $lammps, $(mpirun --version 2>/dev/null | head -1)"
[ "$debian_lammps" = yes ] && echo "# Debian LAMMPS $(version_of /usr/bin/lmp)"
echo "# $steps steps per run, $repeat rounds"

# states (dilute and dense prepared once, then read from the cache); one chute_throughput
# argument list per state, so that each round can time one state at a time
state_args=("--states dilute" "--states dense")
for ck in $checkpoint; do
  state_args+=("--checkpoint $ck")
  for kn in $flow_kn; do state_args+=("--checkpoint $ck --flow-kn $kn"); done
done
names=()
for a in "${state_args[@]}"; do
  # shellcheck disable=SC2086
  line="$("$exe" --cache "$cache" $a --prepare-only)"
  echo "$line" | sed 's/^/# /'
  names+=("$(echo "$line" | sed -n 's/^state name=\([^ ]*\) .*/\1/p')")
done

results="$(mktemp)"
trap 'rm -f "$results"' EXIT

# LAMMPS: particle-steps/s from "Loop time of T on P procs for S steps with N atoms"
lammps_run() {  # binary engine-label config state round
  local exe_l="$1" label="$2" config="$3" state="$4" round="$5" out
  local deck=(-log none -echo none -in "$root/bench/lammps/in.chute" -var params "$cache/$state.lmp" -var steps "$steps")
  case "$config" in
    p1) out="$(OMP_NUM_THREADS=1 "$exe_l" "${deck[@]}")" ;;
    mpi2) out="$(OMP_NUM_THREADS=1 "${mpi[@]}" "$exe_l" "${deck[@]}")" ;;
    omp2) out="$(OMP_NUM_THREADS=2 "$exe_l" -sf omp -pk omp 2 "${deck[@]}")" ;;
  esac
  echo "$out" | awk -v state="$state" -v label="$label" -v config="$config" -v rep="$round" '
    /^Loop time of/ { t = $4; s = $9; n = $12 }
    /^Neighbor list builds/ { b = $NF }
    END {
      if (t == "") { print "LAMMPS run failed for " state > "/dev/stderr"; exit 1 }
      printf "run state=%s engine=%s config=%s rep=%d particles=%d steps=%d seconds=%s psps=%.4e rebuilds_per_1000=%.1f\n",
             state, label, config, rep, n, s, t, n * s / t, 1000 * b / s
    }'
}
# the engines take turns, so that a burst of load from elsewhere hits all of them
for ((r = 1; r <= repeat; r++)); do
  for i in "${!state_args[@]}"; do
    state="${names[$i]}"
    # shellcheck disable=SC2086
    "$exe" --cache "$cache" ${state_args[$i]} --steps "$steps" --repeat 1 --threads 1,2 --independent \
      | grep '^run ' | sed -e "s/ rep=1 / rep=$r /" -e 's/ threads=\([0-9]\) / config=t\1 /' >>"$results"
    for config in p1 mpi2 omp2; do lammps_run "$lammps" lammps "$config" "$state" "$r" >>"$results"; done
    if [ "$debian_lammps" = yes ]; then
      for config in p1 mpi2; do lammps_run /usr/bin/lmp lammps-debian "$config" "$state" "$r" >>"$results"; done
    fi
  done
done

echo
awk -v states="${names[*]}" '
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
  # the better of the reference'"'"'s two two-way runs in round r
  function two_way(s, r,   a, b) {
    a = rate[s, "lammps", "mpi2", r] + 0; b = rate[s, "lammps", "omp2", r] + 0
    return a > b ? a : b
  }
  # median over rounds of rate(k) / reference(r); which = 1: one process, 2: better two-way
  function paired(k, s, which,   r, m, v, ref) {
    m = 0
    for (r = 1; r <= reps; r++) {
      if (!((k, r) in rate)) continue
      ref = which == 1 ? rate[s, "lammps", "p1", r] + 0 : two_way(s, r)
      if (ref > 0) v[++m] = rate[k, r] / ref
    }
    return m ? sprintf("%.2f", median_of(v, m)) : "-"
  }
  function mean(k, key) { return n_of[k, key] ? sum_of[k, key] / n_of[k, key] : -1 }
  /^run / {
    s = val($0, "state"); e = val($0, "engine"); c = val($0, "config")
    k = s SUBSEP e SUBSEP c
    r = val($0, "rep") + 0
    if (r > reps) reps = r
    p = val($0, "psps") + 0
    runs[k, ++count[k]] = p
    rate[k, r] = p
    if (!(k in best) || p > best[k]) best[k] = p
    q = val($0, "paced") + 0
    if (q > paced[k]) paced[k] = q
    split("rebuilds_per_1000 rebuild_share", keys, " ")
    for (i in keys) { x = val($0, keys[i]); if (x != "") { sum_of[k, keys[i]] += x; n_of[k, keys[i]]++ } }
  }
  END {
    printf "%-32s %-13s %-6s %16s %16s %8s %8s %10s %8s\n", "state", "engine", "config",
           "particles-steps/s", "(median)", "vs LMP1", "vs LMP2", "reb/1000", "reb share"
    ns = split(states, st, " ")
    ne = split("chute independent lammps lammps-debian", en, " ")
    nc = split("t1 t2 p1 mpi2 omp2", cf, " ")
    for (a = 1; a <= ns; a++) {
      for (b = 1; b <= ne; b++) for (c = 1; c <= nc; c++) {
        k = st[a] SUBSEP en[b] SUBSEP cf[c]
        if (!(k in best)) continue
        rb = mean(k, "rebuilds_per_1000"); sh = mean(k, "rebuild_share")
        printf "%-32s %-13s %-6s %16.3e %16.3e %8s %8s %10s %8s\n", st[a], en[b], cf[c], best[k], median(k),
               paired(k, st[a], 1), paired(k, st[a], 2), rb < 0 ? "-" : sprintf("%.1f", rb),
               sh < 0 ? "-" : sprintf("%.2f", sh)
      }
      print ""
    }
    print "# configs: t1/t2 chute threads; p1 one process; mpi2 two MPI ranks; omp2 one rank, two OpenMP threads"
    print "# ratios are paired (median over rounds of the ratio within a round); LMP2 = better of mpi2 and omp2"
    for (a = 1; a <= ns; a++) {
      r1 = paired(st[a] SUBSEP "chute" SUBSEP "t1", st[a], 1)
      r2 = paired(st[a] SUBSEP "chute" SUBSEP "t2", st[a], 2)
      printf "# target %s: chute t1 / LMP p1 = %s (%s 2), chute t2 / LMP2 = %s (%s 2)\n", st[a],
             r1, (r1 != "-" && r1 + 0 >= 2) ? "meets" : "below", r2, (r2 != "-" && r2 + 0 >= 2) ? "meets" : "below"
      c2 = best[st[a] SUBSEP "chute" SUBSEP "t2"]; i2 = best[st[a] SUBSEP "independent" SUBSEP "t2"]
      p2 = paced[st[a] SUBSEP "independent" SUBSEP "t2"]
      if (c2 > 0 && i2 > 0 && p2 > 0)
        printf "# %s: chute on 2 threads runs at %.2f of the two-copy ceiling, %.2f of its paced figure (both copies at the slower one'"'"'s pace, %.3e)\n", st[a], c2 / i2, c2 / p2, p2
    }
  }' "$results"
echo
echo "# all runs:"
sed 's/^run /# /' "$results"
