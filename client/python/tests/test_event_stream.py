"""GET /v1/jobs/{id}/events?stream=1 on the real chuted: ids, resumption, live progress, shutdown."""

import http.client
import json
import re
import signal
import time
import urllib.parse

from chute_client import Client
from daemon import Daemon, checkpointed_spec, endless_spec, tiny_spec


def open_stream(url, path, headers=None):
    u = urllib.parse.urlparse(url)
    conn = http.client.HTTPConnection(u.hostname, u.port, timeout=30)
    conn.request("GET", path, headers=headers or {})
    r = conn.getresponse()
    assert r.status == 200 and r.getheader("Content-Type").startswith("text/event-stream")
    return conn, r


def messages(r):
    """The fields of each message that has data, as a dict, until the connection ends."""
    fields = {}
    for raw in r:
        line = raw.decode().rstrip("\r\n")
        if not line:
            if "data" in fields:
                yield fields
            fields = {}
        elif not line.startswith(":"):
            name, _, value = line.partition(": ")
            fields[name] = value


def test_a_stream_cut_mid_run_resumes_from_last_event_id_with_exactly_the_rest(daemon):
    c = Client(daemon.url)
    job = c.submit(checkpointed_spec(301, 4000, 0.25))["id"]
    conn, r = open_stream(daemon.url, f"/v1/jobs/{job}/events?stream=1")
    first = []
    for m in messages(r):
        first.append(m)
        if len(first) == 4:
            break
    conn.close()  # cut, as a dropped connection would
    last = int(first[-1]["id"])
    conn, r = open_stream(daemon.url, f"/v1/jobs/{job}/events?stream=1&after=0", {"Last-Event-ID": str(last)})
    rest = list(messages(r))
    conn.close()
    assert rest[-1]["event"] == "end" and "id" not in rest[-1]
    events = [json.loads(m["data"]) for m in first + rest[:-1]]
    assert [int(m["id"]) for m in first + rest[:-1]] == list(range(1, len(events) + 1))
    assert events == c.events(job)  # nothing lost, nothing twice, same content as stored
    assert [m["event"] for m in first + rest[:-1]] == [e["type"] for e in events]


def test_live_messages_carry_the_running_workers_progress_and_no_id(daemon):
    c = Client(daemon.url)
    job = c.submit(endless_spec(302))["id"]
    conn, r = open_stream(daemon.url, f"/v1/jobs/{job}/events?stream=1&live_ms=200")
    live, start = [], time.monotonic()
    try:
        for m in messages(r):
            if m.get("event") == "live":
                assert "id" not in m
                live.append(json.loads(m["data"]))
            if len(live) == 4:
                break
            assert time.monotonic() - start < 30
    finally:
        conn.close()
        c.cancel(job)
    assert all(j["id"] == job and j["status"] == "running" and j["progress"]["live"] for j in live)
    steps = [j["progress"]["step"] for j in live]
    assert steps == sorted(steps) and steps[-1] > steps[0]  # fresh numbers, not one stored event
    assert time.monotonic() - start > 0.4                    # about 200 ms apart
    assert c.wait(job, timeout=60)["status"] == "cancelled"


def test_the_daemon_stops_promptly_with_a_stream_open(tmp_path):
    d = Daemon(tmp_path / "data", "--workers", "0").start()
    job = Client(d.url).submit(tiny_spec(303))["id"]
    conn, r = open_stream(d.url, f"/v1/jobs/{job}/events?stream=1")
    assert next(messages(r))["event"] == "submitted"
    start = time.monotonic()
    code = d.stop(signal.SIGTERM, timeout=20)
    assert code == 0
    assert time.monotonic() - start < 5  # the stream does not hold the shutdown
    conn.close()


def test_bad_stream_parameters_are_refused_before_the_stream_starts(daemon):
    c = Client(daemon.url)
    job = c.submit(tiny_spec(304))["id"]
    u = urllib.parse.urlparse(daemon.url)
    for query, headers, field in [("stream=2", {}, "stream"), ("stream=1&heartbeat=0", {}, "heartbeat"),
                                  ("stream=1&live_ms=-5", {}, "live_ms"),
                                  ("stream=1", {"Last-Event-ID": "12x"}, "Last-Event-ID")]:
        conn = http.client.HTTPConnection(u.hostname, u.port, timeout=10)
        conn.request("GET", f"/v1/jobs/{job}/events?{query}", headers=headers)
        r = conn.getresponse()
        body = json.loads(r.read())
        conn.close()
        assert r.status == 400 and body["error"]["code"] == "invalid_parameter"
        assert body["error"]["field"] == field
    assert re.fullmatch(r"[0-9a-f]{16}", job)
