#!/usr/bin/env bash
# Installs the Debian 12 packages chute needs and builds it into build/ (Release).
set -euo pipefail
cd "$(dirname "$0")/.."
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
PACKAGES="cmake ninja-build g++ pkgconf libhdf5-dev hdf5-tools libeigen3-dev libcpp-httplib-dev
  nlohmann-json3-dev libgtest-dev libsqlite3-dev curl python3-h5py
  python3-numpy python3-matplotlib python3-pytest python3-jsonschema python3-hypothesis
  chromium paraview python3-paraview xvfb slurm-wlm munge"
# chromium: the dashboard test; pvbatch (+ X for its render): the ParaView test;
# slurm-wlm, munge: the one-machine cluster of the slurm executor's tests (tests/slurm)
# node and npm: the npm packages below; a node of 18 or later from elsewhere (with its npm) will do
command -v node >/dev/null || PACKAGES="$PACKAGES nodejs"
command -v npm >/dev/null || PACKAGES="$PACKAGES npm"
missing=""
for p in $PACKAGES; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "setup: installing$missing"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq $missing >/dev/null
fi
# chromium: the dashboard's browser test (tests/dashboard) drives it headless.
# The npm packages, as locked in each folder's package-lock.json (project-local):
#   server/dashboard  uPlot, compiled into chuted for its dashboard (without it: 503 on /)
#   tests/openapi     the OpenAPI validator
#   tests/dashboard   playwright-core, which drives the system chromium
for dir in server/dashboard tests/openapi tests/dashboard; do
  # (again when the lock file is newer than the last install)
  if [ ! "$dir/node_modules/.package-lock.json" -nt "$dir/package-lock.json" ]; then
    npm ci --prefix "$dir" --no-audit --no-fund --loglevel=error
  fi
done
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)"
