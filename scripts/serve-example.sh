#!/usr/bin/env bash
# Sets everything up, starts the chuted daemon on loopback with a data directory under out/,
# submits the small example job, watches it to the end and prints its profile summary.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
mkdir -p out/chuted-data
port="${CHUTE_PORT:-8080}"
./build/server/chuted --data out/chuted-data --listen "127.0.0.1:$port" --workers 1 > out/chuted.log 2>&1 &
daemon=$!
trap 'kill -TERM $daemon 2>/dev/null; wait $daemon 2>/dev/null || true' EXIT
for _ in $(seq 1 100); do
  if curl -sf "http://127.0.0.1:$port/v1/health" > /dev/null 2>&1; then break; fi
  if ! kill -0 $daemon 2>/dev/null; then cat out/chuted.log; exit 1; fi
  sleep 0.1
done
echo "chuted listening on 127.0.0.1:$port (data in out/chuted-data, log in out/chuted.log)"
./build/client/chute submit examples/small.json --wait --server "http://127.0.0.1:$port"
