#!/usr/bin/env bash
# Builds docker/Dockerfile and runs the image: chuted in the container must answer
# /v1/health with the token, refuse it without, and serve the dashboard.
# Exits 77 (ctest: skipped) with the reason when no Docker engine is reachable.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v docker >/dev/null; then
  echo "SKIPPED: no docker command on this machine; the image was NOT built or tested"
  exit 77
fi
if ! info=$(docker info 2>&1); then
  echo "SKIPPED: no Docker engine reachable, so the image was NOT built or tested:"
  echo "$info" | grep -iE "cannot connect|error|permission" | head -3
  exit 77
fi
tag="chute-test:$$"
work=$(mktemp -d)
container=""
cleanup() {
  if [ -n "$container" ]; then
    docker logs "$container" 2>&1 | tail -20 || true
    docker rm -f "$container" >/dev/null 2>&1 || true
  fi
  docker rmi "$tag" >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT
start=$(date +%s)
docker build -q -f docker/Dockerfile -t "$tag" . >/dev/null
echo "built $tag in $(( $(date +%s) - start )) s"
head -c 24 /dev/urandom | base64 > "$work/token"
chmod 644 "$work/token"
container=$(docker run -d -p 127.0.0.1::8080 -v "$work/token:/run/secrets/chute-token:ro" "$tag")
port=$(docker port "$container" 8080/tcp | head -1 | sed 's/.*://')
url="http://127.0.0.1:$port"
auth="Authorization: Bearer $(cat "$work/token")"
for _ in $(seq 1 100); do
  curl -sf -H "$auth" "$url/v1/health" -o "$work/health" && break
  sleep 0.2
done
health=$(cat "$work/health" 2>/dev/null || true)
echo "GET /v1/health: $health"
case "$health" in *'"status":"ok"'*) ;; *) echo "FAILED: /v1/health did not answer ok from the container"; exit 1;; esac
code=$(curl -s -o /dev/null -w '%{http_code}' "$url/v1/health")
[ "$code" = 401 ] || { echo "FAILED: /v1/health without the token answered $code, not 401"; exit 1; }
type=$(curl -s -o /dev/null -w '%{http_code} %{content_type}' "$url/")
case "$type" in "200 text/html"*) ;; *) echo "FAILED: the dashboard at / answered '$type'"; exit 1;; esac
code=$(curl -s -o /dev/null -w '%{http_code}' "$url/dashboard/uPlot.iife.min.js")
[ "$code" = 200 ] || { echo "FAILED: the image's dashboard has no uPlot ($code)"; exit 1; }
echo "ok: the image serves /v1/health (401 without the token) and the dashboard"
