#!/usr/bin/env bash
# The paper's campaign on this machine (docs/paper-reproduction.md): runs across sessions and
# machines through a daemon whose store is committed under docs/paper-reproduction/store.
#
#   bench/paper_campaign.sh run      start (or continue) the campaign in the background
#   bench/paper_campaign.sh status   where it stands
#   bench/paper_campaign.sh save     write the report into docs/paper-reproduction/report, stop the
#                                    daemon (running members checkpoint) and snapshot its store into
#                                    docs/paper-reproduction/store; `run` continues from there
#   bench/paper_campaign.sh redraw   the report again from the committed table.json, no daemon
#
# Environment: CAMPAIGN (default campaigns/paper-part1-2core.json), WORK (the daemon's working
# copy, default ~/.cache/chute-paper), PORT (default 8091), BUILD (default build), OUT (default
# docs/paper-reproduction).
set -euo pipefail
cd "$(dirname "$0")/.."
CAMPAIGN=${CAMPAIGN:-campaigns/paper-part1-2core.json}
WORK=${WORK:-$HOME/.cache/chute-paper}
PORT=${PORT:-8091}
BUILD=${BUILD:-build}
OUT=${OUT:-docs/paper-reproduction}
URL=http://127.0.0.1:$PORT
CHUTE=$BUILD/client/chute
CHUTED=$BUILD/server/chuted

die() { echo "paper_campaign: $*" >&2; exit 1; }
[ -x "$CHUTE" ] && [ -x "$CHUTED" ] || die "build first: cmake --build $BUILD (no $CHUTE or $CHUTED)"

running() { [ -f "$WORK/chuted.pid" ] && kill -0 "$(cat "$WORK/chuted.pid")" 2>/dev/null; }
campaign_id() { "$CHUTE" campaign submit "$CAMPAIGN" --server "$URL" 2>/dev/null | head -1; }

start_daemon() {
  mkdir -p "$WORK"
  if [ ! -d "$WORK/data" ] && [ -d "$OUT/store" ]; then
    echo "paper_campaign: continuing from the committed store $OUT/store"
    cp -r "$OUT/store" "$WORK/data"
  fi
  # its own copy of the daemon, so that a rebuild cannot change a running campaign
  cp "$CHUTED" "$WORK/chuted"
  nohup nice -n 10 "$WORK/chuted" --data "$WORK/data" --listen "127.0.0.1:$PORT" --workers "$(nproc)" \
    --cores "$(nproc)" >>"$WORK/chuted.log" 2>&1 &
  echo $! >"$WORK/chuted.pid"
  for _ in $(seq 1 100); do
    "$CHUTE" list --server "$URL" --limit 1 >/dev/null 2>&1 && return 0
    sleep 0.1
  done
  die "chuted did not answer on $URL (see $WORK/chuted.log)"
}

stop_daemon() {
  running || return 0
  kill -TERM "$(cat "$WORK/chuted.pid")"
  for _ in $(seq 1 600); do
    running || { rm -f "$WORK/chuted.pid"; return 0; }
    sleep 0.1
  done
  die "chuted did not stop within 60 s"
}

case "${1:-}" in
  run)
    running || start_daemon
    id=$(campaign_id)
    [ -n "$id" ] || die "the campaign was not accepted"
    echo "campaign $id on $URL; data in $WORK/data; follow with: $0 status"
    ;;
  status)
    running || die "no daemon runs (start it with: $0 run)"
    "$CHUTE" campaign status "$(campaign_id)" --server "$URL"
    "$CHUTE" list --status running --server "$URL"
    ;;
  save)
    running || start_daemon
    id=$(campaign_id)
    "$CHUTE" campaign report "$id" -o "$OUT/report" --server "$URL"
    unfinished=$("$CHUTE" list --json --limit 1000 --server "$URL" |
                 /usr/bin/env python3 -c 'import json,sys
print(" ".join(j["id"] for j in json.load(sys.stdin)["jobs"]
               if j["status"] in ("queued", "running", "cancelling", "cancelled")))')
    stop_daemon
    rm -rf "$OUT/store.new"
    mkdir -p "$OUT/store.new/jobs"
    cp "$WORK/data/events.sqlite" "$OUT/store.new/"
    for d in "$WORK"/data/jobs/*/; do
      job=$(basename "$d")
      mkdir -p "$OUT/store.new/jobs/$job"
      for f in spec.json result.json; do [ -f "$d/$f" ] && cp "$d/$f" "$OUT/store.new/jobs/$job/"; done
      # an unfinished member keeps its newest checkpoint; the daemon drops the others from
      # the job's list when it resumes (the list follows the directory)
      case " $unfinished " in
        *" $job "*) newest=$(ls "$d" | grep -E '^ckpt-[0-9]+\.h5$' | sort | tail -1 || true)
                    [ -n "$newest" ] && cp "$d/$newest" "$OUT/store.new/jobs/$job/" ;;
      esac
    done
    rm -rf "$OUT/store" && mv "$OUT/store.new" "$OUT/store"
    du -sh "$OUT/store" "$OUT/report"
    echo "saved; the daemon is stopped ($0 run continues)"
    ;;
  redraw)
    "$CHUTE" campaign report --table "$OUT/report/table.json" -o "$OUT/report"
    ;;
  *)
    sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'
    exit 2
    ;;
esac
