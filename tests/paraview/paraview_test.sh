#!/usr/bin/env bash
# ctest paraview_opens_snapshots: a short chute run with a trajectory and checkpoints,
# `chute snapshot` over its directory, then pvbatch opens the sidecars with both XDMF
# readers of ParaView (open_snapshots.py). Exit 77 (skipped) only where ParaView's pvbatch
# or its Python modules are absent.
#   paraview_test.sh CHUTE_BINARY
set -euo pipefail
CHUTE="$1"
HERE="$(cd "$(dirname "$0")" && pwd)"
PVBATCH="$(command -v pvbatch || true)"
if [ -z "$PVBATCH" ]; then
  echo "SKIPPED: pvbatch not found; install Debian's paraview and python3-paraview (scripts/setup.sh does)" >&2
  exit 77
fi
if ! "$PVBATCH" --version >/dev/null 2>&1 || ! (cd /tmp && echo 'import paraview.simple' > /tmp/chute_pv_probe.py && "$PVBATCH" /tmp/chute_pv_probe.py >/dev/null 2>&1); then
  echo "SKIPPED: pvbatch cannot import paraview.simple; install Debian's python3-paraview (scripts/setup.sh does)" >&2
  exit 77
fi
command -v h5dump >/dev/null || { echo "FAILED: h5dump (hdf5-tools) is needed to read the expected values" >&2; exit 1; }
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
cat > "$WORK/spec.json" <<'JSON'
{"name": "pv", "seed": 3, "geometry": {"W": 4, "Lx": 6, "N": 200, "polydispersity": 0.2},
 "material": {"kn": 1e4}, "protocol": {"t_start": 1, "t_transient_max": 3, "t_sample": 1,
 "steady_window": 0.5, "steady_tol": 0.9}, "numerics": {"threads": 1, "max_steps": 600},
 "sampling": {"every": 10, "snapshot_every": 100}}
JSON
"$CHUTE" run "$WORK/spec.json" --quiet --checkpoint-dir "$WORK/ck" -o "$WORK/result.json"
"$CHUTE" snapshot "$WORK/ck" -o "$WORK/view"
CKPT="$(ls "$WORK"/ck/ckpt-*.h5 | tail -1)"
NAME="$(basename "$CKPT" .h5)"
cd "$WORK"
"$PVBATCH" "$HERE/open_snapshots.py" "view/$NAME.xmf" "$CKPT" "view/trajectory.xmf" 7
# an offscreen render of the last frame (Debian's ParaView renders through X: a virtual one)
if command -v xvfb-run >/dev/null; then
  # xvfb-run -a can lose the race for a display number to another X server starting: once more
  for try in 1 2; do
    xvfb-run -a -s "-screen 0 1600x900x24" "$PVBATCH" "$HERE/render_snapshot.py" view/trajectory.xmf render.png \
      > render.log 2>&1 && break
    echo "render attempt $try failed: $(grep -m1 -iE 'error|cannot' render.log || tail -1 render.log)" >&2
  done
  size=$(stat -c %s render.png 2>/dev/null || echo 0)
  if [ "$size" -lt 10000 ]; then echo "FAILED: the render gave no image (render.png: $size bytes)" >&2; exit 1; fi
  echo "ok    offscreen render: render.png, $size bytes"
else
  echo "render not tried: xvfb-run is absent (scripts/setup.sh installs xvfb)"
fi
