"""A Python client of chuted's HTTP API (docs/api.md), in one module with no dependencies.

    from chute_client import Client
    c = Client("http://127.0.0.1:8080")
    job = c.submit({"seed": 1, "geometry": {"N": 500}})
    c.wait(job["id"])                       # follows the job's live events until it ends
    result = c.profiles(job["id"])          # the result document, profiles as numpy arrays
    result["profiles"]["vx"]
    camp = c.campaign_submit("campaigns/paper-part1.json")  # a family of jobs (docs/campaigns.md)
    c.campaign_wait(camp["id"]); c.campaign_fits(camp["id"])

Only the standard library is needed (urllib). numpy, when it can be imported, turns the
profile columns into float arrays (missing slabs become NaN); h5py, when it can be imported,
reads checkpoint files (read_checkpoint, read_h5md).
"""

import http.client
import json
import os
import time
import urllib.error
import urllib.parse
import urllib.request

try:
    import numpy as _np
except ImportError:  # the module works without numpy: profile columns stay lists
    _np = None

__all__ = ["Client", "ChuteError", "FINAL_STATUSES", "as_arrays", "read_checkpoint", "read_h5md"]

#: Statuses after which a job changes no more (a cancelled one can still be resumed).
FINAL_STATUSES = frozenset({"completed", "jammed", "not_steady", "capped", "failed", "cancelled"})


class ChuteError(Exception):
    """The server refused a request, or could not be reached (status 0).

    status: the HTTP status; code, message, field: the error document's fields
    (docs/api.md, "Errors"); field is None when the refusal concerns no one field.
    """

    def __init__(self, status, code, message, field=None, headers=None):
        super().__init__(f"{status} {code}" + (f" ({field})" if field else "") + f": {message}")
        self.status = status
        self.code = code
        self.message = message
        self.field = field
        self.headers = headers or {}


def _error_from(status, body, headers=None):
    try:
        e = json.loads(body)["error"]
        return ChuteError(status, e.get("code", "error"), e.get("message", ""), e.get("field"), headers)
    except (ValueError, KeyError, TypeError):
        return ChuteError(status, "unexpected", body[:200].decode("utf-8", "replace") if body else "", None, headers)


class Client:
    """One chuted server. url defaults to $CHUTE_SERVER, else http://127.0.0.1:8080; token
    (sent as a bearer token) to $CHUTE_TOKEN. timeout: seconds per request."""

    def __init__(self, url=None, token=None, timeout=30.0):
        self.url = (url or os.environ.get("CHUTE_SERVER") or "http://127.0.0.1:8080").rstrip("/")
        self.token = token if token is not None else os.environ.get("CHUTE_TOKEN") or None
        self.timeout = timeout

    # -- plumbing ---------------------------------------------------------------------------

    def _request(self, method, path, body=None, query=None, headers=None, timeout=None):
        """Sends one request; returns the response (open). Raises ChuteError for a refusal."""
        url = self.url + path
        if query:
            url += "?" + urllib.parse.urlencode({k: v for k, v in query.items() if v is not None})
        hdrs = dict(headers or {})
        data = None
        if body is not None:
            data = body if isinstance(body, bytes) else json.dumps(body).encode()
            hdrs.setdefault("Content-Type", "application/json")
        if self.token:
            hdrs["Authorization"] = "Bearer " + self.token
        req = urllib.request.Request(url, data=data, method=method, headers=hdrs)
        try:
            return urllib.request.urlopen(req, timeout=timeout or self.timeout)
        except urllib.error.HTTPError as e:
            raise _error_from(e.code, e.read(), dict(e.headers)) from None
        except (urllib.error.URLError, ConnectionError, http.client.HTTPException) as e:
            raise ChuteError(0, "unreachable", f"cannot reach {self.url}: {e}") from None

    def _json(self, method, path, body=None, query=None):
        with self._request(method, path, body, query) as r:
            return json.loads(r.read())

    @staticmethod
    def _job_path(job_id):
        return "/v1/jobs/" + urllib.parse.quote(str(job_id), safe="")

    # -- jobs -------------------------------------------------------------------------------

    def health(self):
        return self._json("GET", "/v1/health")

    def openapi(self):
        """The server's OpenAPI 3 document."""
        return self._json("GET", "/v1/openapi.json")

    def submit(self, spec, priority=None):
        """Queues a spec (a dict, or the path of a JSON file). Returns the job with its
        canonical spec; job["created"] is False when the same spec and seed existed already."""
        if isinstance(spec, (str, os.PathLike)):
            with open(spec, encoding="utf-8") as f:
                spec = json.load(f)
        body = dict(spec)
        if priority is not None:
            body["priority"] = priority
        with self._request("POST", "/v1/jobs", body) as r:
            job = json.loads(r.read())
            job["created"] = r.status == 201
            return job

    def status(self, job_id):
        """The job (docs/api.md, GET /v1/jobs/{id})."""
        return self._json("GET", self._job_path(job_id))

    def list(self, status=None, limit=50, offset=0):
        """One page of jobs, newest first: {"jobs", "total", "offset", "limit", "next_offset"}."""
        return self._json("GET", "/v1/jobs", query={"status": status, "limit": limit, "offset": offset})

    def jobs(self, status=None):
        """Every job (newest first), page by page."""
        offset = 0
        while offset is not None:
            page = self.list(status=status, limit=1000, offset=offset)
            yield from page["jobs"]
            offset = page["next_offset"]

    def events(self, job_id, after=0, limit=1000):
        """The job's stored events after version `after`, oldest first (one page)."""
        page = self._json("GET", self._job_path(job_id) + "/events", query={"after": after, "limit": limit})
        return page["events"]

    def stream_events(self, job_id, after=0, heartbeat=None, timeout=None, reconnect=True, deadline=None):
        """Yields the job's events after version `after` as they happen (server-sent events),
        and returns once the job is final. A dropped connection is resumed from the last
        event received (Last-Event-ID), so every event comes exactly once, in order.
        timeout: seconds without any byte (heartbeats count) before giving up;
        deadline: a time.monotonic() after which TimeoutError is raised (checked at every
        message, heartbeats included)."""
        last = after
        idle = timeout or max(self.timeout, 3 * (heartbeat or 15))
        failures = 0
        while True:
            try:
                with self._request("GET", self._job_path(job_id) + "/events",
                                   query={"stream": 1, "heartbeat": heartbeat},
                                   headers={"Accept": "text/event-stream", "Last-Event-ID": str(last)},
                                   timeout=idle) as r:
                    for kind, ev_id, data in _sse_messages(r):
                        failures = 0
                        if deadline is not None and time.monotonic() > deadline:
                            raise TimeoutError(f"the events of job {job_id} did not end in time")
                        if kind in ("heartbeat", "live"):  # live: progress messages, only if asked for
                            continue
                        if kind == "end":
                            return
                        event = json.loads(data)
                        last = int(ev_id)
                        yield event
            except ChuteError as e:
                if e.status != 0 or not reconnect:
                    raise
                failures += 1
            except (OSError, http.client.HTTPException):
                if not reconnect:
                    raise
                failures += 1
            if failures > 20:
                raise ChuteError(0, "unreachable", f"the event stream of {job_id} kept failing")
            time.sleep(min(0.1 * 2 ** failures, 2.0))  # the stream ended without "end": reconnect

    def wait(self, job_id, timeout=None, on_event=None):
        """Follows the job's events until its status is final; returns the final job.
        on_event(event) is called for each event, from the first. timeout: seconds in all
        (None: no limit), then TimeoutError."""
        deadline = None if timeout is None else time.monotonic() + timeout
        job = self.status(job_id)
        if job["status"] in FINAL_STATUSES and on_event is None:
            return job
        heartbeat = 1 if timeout is not None and timeout < 15 else 5
        for event in self.stream_events(job_id, after=0 if on_event else job["version"], heartbeat=heartbeat,
                                        deadline=deadline):
            if on_event:
                on_event(event)
        return self.status(job_id)

    def profiles(self, job_id, arrays=True):
        """The result document with "job" added. With numpy (and arrays=True), every list of
        numbers under "profiles" becomes a float array (null: NaN), and those under
        "transverse" a 2-D array where they are lists of rows."""
        doc = self._json("GET", self._job_path(job_id) + "/profiles")
        return as_arrays(doc) if arrays else doc

    def checkpoint(self, job_id, path):
        """Downloads the job's newest verified checkpoint (HDF5) to `path`; returns path."""
        tmp = f"{path}.part"
        with self._request("GET", self._job_path(job_id) + "/checkpoint") as r, open(tmp, "wb") as f:
            while chunk := r.read(1 << 16):
                f.write(chunk)
        os.replace(tmp, path)
        return path

    def cancel(self, job_id):
        """Cancels a queued job at once, or a running one at its next step; returns the job."""
        return self._json("POST", self._job_path(job_id) + "/cancel", body=b"")

    def resume(self, job_id):
        """Queues a cancelled job again, to continue from its newest checkpoint; returns the job."""
        return self._json("POST", self._job_path(job_id) + "/resume", body=b"")

    # -- campaigns (docs/campaigns.md) ------------------------------------------------------

    @staticmethod
    def _campaign_path(campaign_id):
        return "/v1/campaigns/" + urllib.parse.quote(str(campaign_id), safe="")

    def campaign_submit(self, doc):
        """Creates a campaign from its document (a dict, or the path of a JSON file) and its
        members. Returns the campaign; campaign["created"] is False when it existed already."""
        if isinstance(doc, (str, os.PathLike)):
            with open(doc, encoding="utf-8") as f:
                doc = json.load(f)
        with self._request("POST", "/v1/campaigns", body=doc) as r:
            campaign = json.loads(r.read())
            campaign["created"] = r.status == 201
            return campaign

    def campaigns(self):
        """Every campaign, without its document and member lists."""
        return self._json("GET", "/v1/campaigns")["campaigns"]

    def campaign(self, campaign_id):
        """The campaign: state, members by status, progress, ETA, the cost estimate, its document."""
        return self._json("GET", self._campaign_path(campaign_id))

    def campaign_table(self, campaign_id, arrays=True):
        """One row per member. With numpy (and arrays=True), "columns" is added: "job",
        "status", "phase" and each axis as lists, each scalar NAME and NAME_uncertainty as a
        float array over the rows (missing: NaN)."""
        doc = self._json("GET", self._campaign_path(campaign_id) + "/table")
        if arrays and _np is not None:
            rows = doc["rows"]
            cols = {k: [r[k] for r in rows] for k in ("job", "status", "phase")}
            for axis in doc["axes"]:
                cols[axis] = _column([r["axes"].get(axis) for r in rows])
            names = sorted({n for r in rows for n in r["scalars"]})
            for n in names:
                for key, suffix in (("value", ""), ("uncertainty", "_uncertainty")):
                    values = [r["scalars"].get(n, {}).get(key) for r in rows]
                    cols[n + suffix] = _np.array([_np.nan if v is None else v for v in values], dtype=float)
            doc["columns"] = cols
        return doc

    def campaign_table_csv(self, campaign_id):
        """The table as CSV text (one row per member, NAME,NAME_uncertainty per scalar)."""
        with self._request("GET", self._campaign_path(campaign_id) + "/table", query={"format": "csv"}) as r:
            return r.read().decode("utf-8")

    def campaign_fits(self, campaign_id):
        """The cross-run fits over the members that have ended (docs/campaigns.md)."""
        return self._json("GET", self._campaign_path(campaign_id) + "/fits")

    def campaign_figure(self, campaign_id, name):
        """A figure as SVG bytes: phase_diagram, l_over_W, h_over_W, q_star_collapse, theta_1,
        q_star_vs_h_over_W."""
        path = self._campaign_path(campaign_id) + "/figures/" + urllib.parse.quote(str(name), safe="") + ".svg"
        with self._request("GET", path) as r:
            return r.read()

    def campaign_rerun(self, campaign_id, where=None, members=None, set=None, priority=None):
        """Re-runs chosen members at other numerics: where (dotted path -> value of the members'
        axes), members (job ids), set (dotted path -> value on each spec; the server's default
        is {"numerics.model": "explicit"}, the paper's numerics), priority (default the
        campaign's). Returns {"reruns": [{job,
        rerun_of, created}], "estimate", "campaign"}; the comparisons are in campaign_fits()."""
        body = {}
        if where:
            body["where"] = where
        if members:
            body["members"] = list(members)
        if set:
            body["set"] = set
        if priority is not None:
            body["priority"] = priority
        return self._json("POST", self._campaign_path(campaign_id) + "/rerun",
                          body=json.dumps(body).encode())

    def campaign_cancel(self, campaign_id):
        """Cancels every queued or running member; returns the campaign."""
        return self._json("POST", self._campaign_path(campaign_id) + "/cancel", body=b"")

    def campaign_resume(self, campaign_id):
        """Resumes every cancelled member; returns the campaign."""
        return self._json("POST", self._campaign_path(campaign_id) + "/resume", body=b"")

    def campaign_wait(self, campaign_id, timeout=None, poll_s=0.5):
        """Polls the campaign until it is completed (every member ended and the fits are
        published) or cancelled; returns it. timeout: seconds in all, then TimeoutError."""
        deadline = None if timeout is None else time.monotonic() + timeout
        while True:
            campaign = self.campaign(campaign_id)
            if campaign["state"] in ("completed", "cancelled"):
                return campaign
            if deadline is not None and time.monotonic() > deadline:
                raise TimeoutError(f"campaign {campaign_id} is still {campaign['state']} "
                                   f"({campaign['finished']} of {campaign['members']} members ended)")
            time.sleep(poll_s)


def _sse_messages(response):
    """(event type, id, data) for each message of a text/event-stream response, fields
    joined as the SSE standard says; each comment line comes as ("heartbeat", None, text)."""
    kind, ev_id, data = "message", None, []
    for raw in response:
        line = raw.decode("utf-8").rstrip("\r\n")
        if not line:
            if data:
                yield kind, ev_id, "\n".join(data)
            kind, ev_id, data = "message", None, []
            continue
        if line.startswith(":"):
            yield "heartbeat", None, line[1:].strip()
            continue
        name, _, value = line.partition(":")
        value = value[1:] if value.startswith(" ") else value
        if name == "event":
            kind = value
        elif name == "id":
            ev_id = value
        elif name == "data":
            data.append(value)


def _column(values):
    if _np is None or not isinstance(values, list) or not values:
        return values
    flat = values
    if isinstance(values[0], list):
        flat = [v for row in values if isinstance(row, list) for v in row]
    if not all(v is None or isinstance(v, (int, float)) and not isinstance(v, bool) for v in flat):
        return values
    try:
        return _np.array([[_np.nan if v is None else v for v in row] for row in values] if flat is not values
                         else [_np.nan if v is None else v for v in values], dtype=float)
    except ValueError:  # ragged rows stay lists
        return values


def as_arrays(doc):
    for section in ("profiles", "transverse"):
        part = doc.get(section)
        if isinstance(part, dict):
            doc[section] = {k: _column(v) for k, v in part.items()}
    return doc


# -- checkpoint and trajectory files (h5py) --------------------------------------------------

def read_h5md(path, group="grains"):
    """The H5MD particle group of a checkpoint or trajectory file (docs/checkpoint.md):
    {element: {"step": array (F,), "time": array (F,), "value": array (F, N[, 3])}} plus
    "box": {"edges": array (3,), "boundary": [...]}. F is 1 for a checkpoint."""
    import h5py  # only this reader needs it

    out = {}
    with h5py.File(path, "r") as f:
        g = f["particles"][group]
        for name, item in g.items():
            if name == "box":
                out["box"] = {"edges": item["edges"][()],
                              "boundary": [b.decode() if isinstance(b, bytes) else str(b)
                                           for b in item.attrs.get("boundary", [])]}
            elif isinstance(item, h5py.Group) and "value" in item:
                out[name] = {k: item[k][()] for k in ("step", "time", "value") if k in item}
    return out


def read_checkpoint(path):
    """A checkpoint file as a dict: "grains" (each element's frame, e.g. position (N, 3),
    radius (N,), frozen (N,) as bool), "box_edges", "step", "time", "phase", "status",
    "steady_time" (None if not steady yet), "threads", "series" ({t, ke_per_grain, ...}),
    "spec" (the canonical spec) and the root attributes under "attrs"."""
    import h5py

    frames = read_h5md(path)
    grains = {k: v["value"][0] for k, v in frames.items() if k != "box"}
    if "frozen" in grains:
        grains["frozen"] = grains["frozen"].astype(bool)
    with h5py.File(path, "r") as f:
        def scalar(p):
            v = f[p][()]
            return v.decode() if isinstance(v, bytes) else v.item() if hasattr(v, "item") else v

        # schema 2 keeps the series and the steady time under /sampler, schema 1 under /state
        if "sampler/steady" in f:
            steady = float(f["sampler/steady/steady_time"][0])
            series = f["sampler/series"]
        else:
            steady = scalar("state/steady_time")
            series = f["state/series"]
        return {
            "grains": grains,
            "box_edges": frames["box"]["edges"] if "box" in frames else None,
            "step": scalar("state/step"),
            "time": scalar("state/time"),
            "phase": scalar("state/phase"),
            "status": scalar("state/status"),
            "steady_time": None if steady < 0 else steady,
            "threads": scalar("state/threads"),
            "series": {k: v[()] for k, v in series.items()},
            "spec": json.loads(scalar("spec/json")),
            "attrs": {k: (v.decode() if isinstance(v, bytes) else v) for k, v in f.attrs.items()},
        }
