#!/usr/bin/env bash
# How far a scalar's quoted uncertainty (the standard error of its 10 block values within
# one run) covers the scatter between realisations: runs one spec with seeds 1..S (one
# thread each, two runs at a time) and prints, for every fitted scalar, the mean over the
# seeds, their standard deviation, the mean quoted uncertainty and the ratio of the two.
# A ratio near 1 means that one run's error bar describes another seed's run; above 1, runs
# with other seeds differ by more than their error bars say.
#
#   bench/seed_scatter.sh [SPEC] [SEEDS] [BUILD_DIR] [OUT_DIR]
#   (defaults: examples/small.json, 8, build, seed-scatter)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
spec="${1:-$root/examples/small.json}"
seeds="${2:-8}"
build="${3:-$root/build}"
out="${4:-seed-scatter}"
command -v python3 >/dev/null || { echo "seed_scatter.sh needs python3" >&2; exit 1; }
if [ ! -x "$build/client/chute" ]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  ninja -C "$build" chute >/dev/null
fi
mkdir -p "$out"
export OMP_WAIT_POLICY=PASSIVE
for ((s = 1; s <= seeds; s++)); do
  python3 - "$spec" "$s" "$out/seed$s.spec.json" <<'EOF'
import json, sys
spec = json.load(open(sys.argv[1]))
spec["seed"] = int(sys.argv[2])
spec.setdefault("numerics", {})["threads"] = 1
json.dump(spec, open(sys.argv[3], "w"))
EOF
  "$build/client/chute" run "$out/seed$s.spec.json" -o "$out/seed$s.result.json" >"$out/seed$s.log" 2>&1 &
  if (( s % 2 == 0 )); then wait; fi
done
wait
python3 - "$out" "$seeds" "$spec" <<'EOF'
import json, math, sys
out, seeds, spec = sys.argv[1], int(sys.argv[2]), sys.argv[3]
runs = [json.load(open(f"{out}/seed{s}.result.json")) for s in range(1, seeds + 1)]
print(f"# {spec}, seeds 1..{seeds}, statuses: {', '.join(r['status'] for r in runs)}")
print(f"{'scalar':24s} {'mean':>11s} {'sd (seeds)':>11s} {'mean unc':>11s} {'sd/unc':>7s}")
for name in sorted(runs[0]["scalars"]):
    vals, uncs = [], []
    for r in runs:
        v = r["scalars"].get(name, {})
        if isinstance(v, dict) and isinstance(v.get("value"), (int, float)):
            vals.append(v["value"])
            if isinstance(v.get("uncertainty"), (int, float)):
                uncs.append(v["uncertainty"])
    if len(vals) < 3:
        continue
    mean = sum(vals) / len(vals)
    sd = math.sqrt(sum((x - mean) ** 2 for x in vals) / (len(vals) - 1))
    if uncs:
        unc = sum(uncs) / len(uncs)
        ratio = f"{sd / unc:7.2f}" if unc > 0 else "      -"
        print(f"{name:24s} {mean:11.4g} {sd:11.3g} {unc:11.3g} {ratio}")
    else:
        print(f"{name:24s} {mean:11.4g} {sd:11.3g} {'-':>11s} {'-':>7s}")
EOF
