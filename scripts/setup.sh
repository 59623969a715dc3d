#!/usr/bin/env bash
# Installs the Debian 12 packages chute needs and builds it into build/ (Release).
set -euo pipefail
cd "$(dirname "$0")/.."
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
PACKAGES="cmake ninja-build g++ pkgconf libhdf5-dev hdf5-tools libeigen3-dev libcpp-httplib-dev
  nlohmann-json3-dev libgtest-dev libsqlite3-dev curl python3-h5py
  paraview python3-paraview xvfb"  # pvbatch (+ X for its render) for the ParaView test: large, ~5 min
missing=""
for p in $PACKAGES; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  echo "setup: installing$missing"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq $missing >/dev/null
fi
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)"
