#!/usr/bin/env bash
# Sets everything up, then runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# the slurm executor's tests start a one-machine Slurm (tests/slurm/start-cluster.sh); as root,
# where the daemons can start, a cluster that does not come up fails them instead of skipping
if [ "$(id -u)" -eq 0 ]; then export CHUTE_REQUIRE_SLURM="${CHUTE_REQUIRE_SLURM:-1}"; fi
trap 'if [ -x build/tests/slurm/cluster/stop-cluster.sh ]; then build/tests/slurm/cluster/stop-cluster.sh; fi' EXIT
ctest --test-dir build --output-on-failure -j "$(nproc)"
