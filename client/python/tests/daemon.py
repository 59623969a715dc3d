"""The real chuted for tests: started on a free loopback port with its own data directory.

The binary is $CHUTED (ctest passes the build's), else build/server/chuted of this checkout.
The specs are the small ones of tests/e2e/daemon.cpp: each runs in about a second.
"""

import json
import os
import pathlib
import re
import signal
import subprocess
import time

REPO = pathlib.Path(__file__).resolve().parents[3]


def chuted_binary():
    path = pathlib.Path(os.environ.get("CHUTED") or REPO / "build" / "server" / "chuted")
    if not path.is_file():
        raise FileNotFoundError(f"no chuted at {path}: build it (cmake --build build) or set $CHUTED")
    return path


class Daemon:
    def __init__(self, data_dir, *extra):
        self.data_dir = pathlib.Path(data_dir)
        self.extra = [str(a) for a in extra]
        self.log_path = self.data_dir.with_suffix(".log")
        self.proc = None
        self.url = None

    def start(self, timeout=20):
        env = dict(os.environ, OMP_WAIT_POLICY="passive")  # two shared cores: idle threads sleep
        self.log = open(self.log_path, "ab")
        offset = self.log.tell()
        self.proc = subprocess.Popen(
            [str(chuted_binary()), "--data", str(self.data_dir), "--listen", "127.0.0.1:0",
             "--progress-every", "0.1", *self.extra],
            stdout=self.log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, env=env)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            text = self.log_path.read_bytes()[offset:].decode(errors="replace")
            m = re.search(r"listening on (http://127\.0\.0\.1:\d+)", text)
            if m:
                self.url = m.group(1)
                return self
            if self.proc.poll() is not None:
                raise RuntimeError(f"chuted exited at start:\n{text}")
            time.sleep(0.01)
        raise RuntimeError("chuted did not start listening:\n" + self.log_path.read_text(errors="replace"))

    def stop(self, sig=signal.SIGTERM, timeout=30):
        if self.proc and self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.proc:
            self.log.close()
        code = self.proc.returncode if self.proc else None
        self.proc = None
        return code


def tiny_spec(seed, max_steps=1500):
    return {"seed": seed, "geometry": {"W": 3, "Lx": 6, "N": 150}, "material": {"kn": 1e4},
            "protocol": {"t_start": 1, "t_transient_max": 2, "t_sample": 1, "steady_window": 0.5},
            "numerics": {"threads": 1, "max_steps": max_steps}}


def steady_spec(seed):
    """Steady at t = 2, completed at t = 3, with profiles."""
    s = tiny_spec(seed, 8000)
    s["protocol"]["t_transient_max"] = 3
    s["protocol"]["steady_tol"] = 0.9
    s["protocol"]["bed_z0_tol"] = 100  # the bed watched, as loosely as the rest
    s["protocol"]["bed_nu_tol"] = 0.99
    return s


def checkpointed_spec(seed, max_steps, every_t):
    s = tiny_spec(seed, max_steps)
    s["protocol"]["t_transient_max"] = 40  # max_steps ends it
    s["protocol"]["t_sample"] = 40
    s["checkpoint"] = {"every_t": every_t}
    return s


def endless_spec(seed):
    """Runs until cancelled."""
    s = tiny_spec(seed, 50000000)
    s["protocol"]["t_transient_max"] = 40000
    s["protocol"]["t_sample"] = 40000
    return s


def spec_json(spec):
    return json.dumps(spec).encode()
