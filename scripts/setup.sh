#!/usr/bin/env bash
# Installs the Debian 12 packages chute needs and builds it into build/ (Release).
set -euo pipefail
cd "$(dirname "$0")/.."
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
PACKAGES="cmake ninja-build g++ pkgconf libhdf5-dev hdf5-tools libeigen3-dev libcpp-httplib-dev
  nlohmann-json3-dev libgtest-dev libsqlite3-dev curl python3-h5py
  python3-numpy python3-matplotlib python3-pytest python3-jsonschema python3-hypothesis"
# node and npm: the OpenAPI validator (tests/openapi); a node from elsewhere (with its npm) will do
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
# the npm packages the tests use, as locked in tests/openapi/package-lock.json (project-local)
if [ ! -d tests/openapi/node_modules/@seriousme/openapi-schema-validator ]; then
  npm ci --prefix tests/openapi --no-audit --no-fund --loglevel=error
fi
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j "$(nproc)"
