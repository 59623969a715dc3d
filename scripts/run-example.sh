#!/usr/bin/env bash
# Sets everything up, then runs the small example chute job and prints its summary.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
mkdir -p out
./build/client/chute run examples/small.json -o out/small.result.json
