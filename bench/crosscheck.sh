#!/usr/bin/env bash
# Engine cross-check: one chute run repeated in LAMMPS on the same grains, base, walls and
# protocol, both measured by our sampler, compared profile by profile and scalar by scalar.
#
#   bench/crosscheck.sh [--spec SPEC.json] [--out DIR] [--build DIR] [--lammps LMP] [--ranks N]
#
# 1. `chute run SPEC` (default bench/crosscheck.json) -> DIR/chute.result.json
# 2. `chute_crosscheck prepare`: the run's initial scene and protocol for LAMMPS, with the
#    transient as long as the run's (it ends when the run was declared steady)
# 3. LAMMPS (bench/lammps/in.crosscheck; the reference build of run_throughput.sh, or
#    --lammps), N ranks, dumping a frame every sampling.every steps of the sampling period
# 4. `chute_crosscheck measure`: the frames through the ProfileSampler -> DIR/lammps.result.json
# 5. bench/crosscheck_compare.py: DIR/crosscheck.md (the table) and DIR/crosscheck.svg
#    and DIR/crosscheck.png (nu(z), v_x(z) and N_c(z) of both engines with their block errors)
# A finished step is not redone: delete its output to redo it.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
spec="$root/bench/crosscheck.json"
out="$root/build-bench/crosscheck"
build="$root/build-bench"
lammps=""
ranks=1
. "$root/bench/lib.sh"
parse_options "[--spec SPEC.json] [--out DIR] [--build DIR] [--lammps LMP] [--ranks N]" \
  spec out build lammps ranks -- "$@"
mkdir -p "$out"

lammps="$(reference_lammps "$lammps" GRANULAR)"
build_target "$build" chute
build_target "$build" chute_crosscheck
chute="$build/client/chute"
tool="$build/bench/chute_crosscheck"

echo "# engine cross-check, $(date -u '+%Y-%m-%d %H:%M UTC'), $(lscpu | sed -n 's/^Model name: *//p' | head -1)"
echo "# chute $(git -C "$root" rev-parse --short HEAD 2>/dev/null || echo '?'), spec $spec"
if [ ! -f "$out/chute.result.json" ]; then
  /usr/bin/time -f "# chute run: %e s wall, %U s user" "$chute" run "$spec" -o "$out/chute.result.json" --quiet
fi
"$tool" prepare "$out/chute.result.json" "$out/lammps"
if [ ! -f "$out/lammps.result.json" ]; then
  launch=()
  if [ "$ranks" -gt 1 ]; then mpi_launch launch "$ranks"; fi
  rm -f "$out/lammps/frames.dump"
  /usr/bin/time -f "# LAMMPS run: %e s wall, %U s user" env OMP_NUM_THREADS=1 "${launch[@]}" "$lammps" \
    -log "$out/lammps/log.lammps" -echo none -screen none -in "$root/bench/lammps/in.crosscheck" \
    -var params "$out/lammps/params.lmp"
  "$tool" measure "$out/chute.result.json" "$out/lammps/frames.dump" -o "$out/lammps.result.json"
  rm -f "$out/lammps/frames.dump"
fi
for e in chute lammps; do "$chute" profiles "$out/$e.result.json" --csv "$out/$e" >/dev/null; done
/usr/bin/python3 "$root/bench/crosscheck_compare.py" "$out/chute" "$out/lammps" -o "$out"
