#!/usr/bin/env python3
"""The slurm executor's overhead per job on a running cluster (docs/slurm.md, "Measured").

    SLURM_CONF=.../slurm.conf python3 tests/slurm/measure_overhead.py BUILD_DIR [JOBS] [POLL_S]

Runs the same tiny jobs (about 0.3 s of simulation each) one after another through chuted
with the local executor and with the slurm executor, and prints, per job, the wall time from
the POST to the final event and, for Slurm, the gaps between the job's events (submitted ->
slurm_submitted -> started -> the final event); then the cost of one poll: wall and CPU time of
`scontrol show job -o`, the call chuted makes per followed job every --slurm-poll seconds.
"""
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from datetime import datetime


def start_chuted(build, data, extra):
    proc = subprocess.Popen([os.path.join(build, "server", "chuted"), "--data", data, "--listen", "127.0.0.1:0",
                             "--progress-every", "1"] + extra, stderr=subprocess.PIPE, text=True)
    for line in proc.stderr:
        if "listening on" in line:
            return proc, line.strip().rsplit(" ", 1)[-1]
    raise SystemExit("chuted did not start")


def call(url, method="GET", body=None):
    req = urllib.request.Request(url, data=body.encode() if body else None, method=method,
                                 headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req) as r:
        return json.loads(r.read())


def stamp(e):
    return datetime.fromisoformat(e["time"].replace("Z", "+00:00")).timestamp()


def run_jobs(base, n):
    rows = []
    for seed in range(n):
        spec = {"seed": 1000 + seed, "geometry": {"W": 3, "Lx": 6, "N": 150}, "material": {"kn": 1e4},
                "protocol": {"t_start": 1, "t_transient_max": 2, "t_sample": 1, "steady_window": 0.5},
                "numerics": {"threads": 1, "max_steps": 6000}}
        t0 = time.time()
        job = call(base + "/v1/jobs", "POST", json.dumps(spec))
        while call(base + "/v1/jobs/" + job["id"])["status"] not in ("completed", "capped", "not_steady", "jammed",
                                                                      "failed", "cancelled"):
            time.sleep(0.02)
        total = time.time() - t0
        page = call(base + "/v1/jobs/" + job["id"] + "/events")["events"]
        evs = {e["type"]: stamp(e) for e in reversed(page)}
        evs["final"] = stamp(page[-1])
        rows.append((total, evs))
    return rows


def main():
    build = sys.argv[1]
    n = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    poll = sys.argv[3] if len(sys.argv) > 3 else "0.2"
    with tempfile.TemporaryDirectory() as tmp:
        results = {}
        for name, extra in (("local", []),
                            ("slurm", ["--executor", "slurm", "--slurm-partition", "debug", "--slurm-poll", poll])):
            proc, base = start_chuted(build, os.path.join(tmp, name), extra)
            try:
                results[name] = run_jobs(base, n)
            finally:
                proc.terminate()
                proc.wait()
        local = [t for t, _ in results["local"]]
        slurm = [t for t, _ in results["slurm"]]
        print(f"{n} jobs one after another, --slurm-poll {poll}")
        print(f"POST to final event, local executor: median {statistics.median(local):.2f} s "
              f"(min {min(local):.2f}, max {max(local):.2f})")
        print(f"POST to final event, slurm executor: median {statistics.median(slurm):.2f} s "
              f"(min {min(slurm):.2f}, max {max(slurm):.2f})")
        gaps = {"submitted -> slurm_submitted (sbatch)": ("submitted", "slurm_submitted"),
                "slurm_submitted -> started (scheduling, launch, poll)": ("slurm_submitted", "started"),
                "started -> final event (run, poll)": ("started", "final")}
        for label, (a, b) in gaps.items():
            d = [e[b] - e[a] for _, e in results["slurm"] if a in e and b in e]
            if d:
                print(f"  {label}: median {statistics.median(d):.2f} s (min {min(d):.2f}, max {max(d):.2f})")
        sid = subprocess.run(["squeue", "-h", "--states=all", "-o", "%i"], capture_output=True,
                             text=True).stdout.split()[-1]
        k = 50
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.time()
        for _ in range(k):
            subprocess.run(["scontrol", "show", "job", "-o", sid], capture_output=True, check=True)
        wall = (time.time() - t0) / k
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime) / k
        print(f"one poll (scontrol show job -o, {k} calls): {wall * 1000:.1f} ms wall, {cpu * 1000:.1f} ms CPU")


if __name__ == "__main__":
    main()
