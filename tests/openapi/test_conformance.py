"""server/openapi.json against the real chuted: every route, status and body the daemon
answers is in the document and matches its schema, and property-style bad inputs drawn
from the document's parameter schemas get the documented refusal."""

import http.client
import json
import re
import string
import time
import urllib.parse

import jsonschema
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from chute_client import Client
from daemon import REPO, Daemon, checkpointed_spec, endless_spec, spec_json, steady_spec, tiny_spec

DOC = json.loads((REPO / "server" / "openapi.json").read_text())
METHODS = ("get", "post", "put", "patch", "delete", "options")
# (operation, status) pairs no test here can bring about, and why
UNREACHABLE = {
    ("resumeJob", "503"): "shutting_down: only while the daemon stops, between two requests",
    ("submitJob", "409"): "id_collision: two specs whose SHA-256 share the first 16 hex digits",
}


def node_ref(ref):
    return ref.lstrip("#/").split("/")


def deref(node):
    while isinstance(node, dict) and "$ref" in node:
        target = DOC
        for part in node_ref(node["$ref"]):
            target = target[part]
        node = target
    return node


def validator(schema):
    return jsonschema.Draft202012Validator(
        schema, resolver=jsonschema.RefResolver.from_schema(DOC), format_checker=jsonschema.FormatChecker())


def template_of(path):
    """The document's path template that a concrete path matches."""
    for template in DOC["paths"]:
        if re.fullmatch(re.sub(r"\{[^/]+\}", "[^/]+", template), path):
            return template
    raise AssertionError(f"{path} matches no path of the document")


class Api:
    """Raw HTTP to the daemon; every answer is checked against the document and recorded."""

    def __init__(self, url, token=None):
        u = urllib.parse.urlparse(url)
        self.host, self.port = u.hostname, u.port
        self.token = token
        self.seen = set()  # (operationId or "METHOD template", status)

    def call(self, method, path, body=None, headers=None, query=None, check=True):
        target = path + ("?" + urllib.parse.urlencode(query) if query else "")
        hdrs = dict(headers or {})
        if self.token:
            hdrs.setdefault("Authorization", "Bearer " + self.token)
        if body is not None and "Content-Type" not in hdrs:
            hdrs["Content-Type"] = "application/json"
        conn = http.client.HTTPConnection(self.host, self.port, timeout=30)
        try:
            conn.request(method, target, body=body, headers=hdrs)
            r = conn.getresponse()
            data = r.read()
            status, rh = r.status, {k.lower(): v for k, v in r.getheaders()}
        finally:
            conn.close()
        if check:
            self.check(method, path, status, rh, data)
        return status, rh, data

    def check(self, method, path, status, headers, data):
        template = template_of(path)
        op = DOC["paths"][template].get(method.lower())
        assert op is not None, f"{method} {template} is not in the document"
        name = op.get("operationId", f"{method} {template}")
        responses = op["responses"]
        assert str(status) in responses, (
            f"{method} {path} answered {status}, documented: {sorted(responses)}; body {data[:300]!r}")
        self.seen.add((name, str(status)))
        resp = deref(responses[str(status)])
        for h in resp.get("headers", {}):
            assert h.lower() in headers, f"{method} {path} {status}: no {h} header"
        content = resp.get("content")
        if not content:
            assert data == b"", f"{method} {path} {status}: a body where none is documented"
            return
        ctype = headers.get("content-type", "").split(";")[0].strip()
        assert ctype in content, f"{method} {path} {status}: content type {ctype!r}, documented {sorted(content)}"
        schema = content[ctype].get("schema")
        if ctype == "application/json":
            validator(schema).validate(json.loads(data))
        return


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    """A daemon with one worker and jobs in every state that matters: completed (with and
    without a checkpoint), running, queued behind it, cancelled."""
    d = Daemon(tmp_path_factory.mktemp("conformance") / "data").start()
    c = Client(d.url)
    jobs = {}
    jobs["done"] = c.submit(steady_spec(201))["id"]
    c.wait(jobs["done"], timeout=120)
    jobs["checkpointed"] = c.submit(checkpointed_spec(202, 1500, 0.5))["id"]
    c.wait(jobs["checkpointed"], timeout=120)
    jobs["running"] = c.submit(endless_spec(203))["id"]
    deadline = time.monotonic() + 60
    while c.status(jobs["running"])["progress"]["step"] == 0:
        assert time.monotonic() < deadline
        time.sleep(0.05)
    jobs["queued"] = c.submit(tiny_spec(204))["id"]
    jobs["cancelled"] = c.submit(tiny_spec(205))["id"]
    c.cancel(jobs["cancelled"])
    yield d, Api(d.url), jobs
    for j in (jobs["running"], jobs["queued"]):
        try:
            c.cancel(j)
        except Exception:
            pass
    d.stop()


def test_the_served_document_is_the_committed_one(env):
    d, api, _ = env
    status, headers, body = api.call("GET", "/v1/openapi.json")
    assert status == 200
    assert json.loads(body) == DOC


def test_every_documented_operation_answers_as_documented(env, tmp_path_factory):
    d, api, jobs = env
    done, ckpt, running, queued, cancelled = (
        jobs[k] for k in ("done", "checkpointed", "running", "queued", "cancelled"))
    unknown = "0123456789abcdef"
    j = lambda i, tail="": f"/v1/jobs/{i}{tail}"  # noqa: E731

    api.call("GET", "/v1/health")
    api.call("GET", "/v1/metrics")
    # submissions
    assert api.call("POST", "/v1/jobs", spec_json(tiny_spec(206)))[0] == 201
    assert api.call("POST", "/v1/jobs", spec_json(tiny_spec(206)))[0] == 200
    assert api.call("POST", "/v1/jobs", b"{not json")[0] == 400
    assert api.call("POST", "/v1/jobs", b"[" * 40 + b"]" * 40)[0] == 400
    assert api.call("POST", "/v1/jobs", b'{"material":{"kn":-1}}')[0] == 400
    assert api.call("POST", "/v1/jobs", b'{"geometry":{"N":100000000}}')[0] == 400
    assert api.call("POST", "/v1/jobs", b"{}", headers={"Content-Type": "text/plain"})[0] == 415
    assert api.call("POST", "/v1/jobs", b'{"x":"' + b"a" * 300000 + b'"}')[0] == 413
    # reading
    assert api.call("GET", "/v1/jobs")[0] == 200
    assert api.call("GET", "/v1/jobs", query={"status": "bogus"})[0] == 400
    assert api.call("GET", j(done))[0] == 200
    assert api.call("GET", j(unknown))[0] == 404
    assert api.call("GET", j("not-an-id"))[0] == 404
    assert api.call("GET", j(done, "/events"))[0] == 200
    assert api.call("GET", j(done, "/events"), query={"after": -1})[0] == 400
    assert api.call("GET", j(unknown, "/events"))[0] == 404
    status, headers, body = api.call("GET", j(done, "/events"), query={"stream": 1})
    assert status == 200 and headers["content-type"].startswith("text/event-stream")
    assert b"event: end" in body
    assert api.call("GET", j(done, "/events"), query={"stream": 1},
                    headers={"Last-Event-ID": "x"})[0] == 400
    assert api.call("GET", j(done, "/profiles"))[0] == 200
    assert api.call("GET", j(queued, "/profiles"))[0] == 409
    assert api.call("GET", j(unknown, "/profiles"))[0] == 404
    assert api.call("GET", j(ckpt, "/checkpoint"))[0] == 200
    assert api.call("GET", j(queued, "/checkpoint"))[0] == 404
    # transitions
    assert api.call("POST", j(done, "/cancel"))[0] == 409
    assert api.call("POST", j(unknown, "/cancel"))[0] == 404
    assert api.call("POST", j(done, "/resume"))[0] == 409
    assert api.call("POST", j(unknown, "/resume"))[0] == 404
    assert api.call("POST", j(cancelled, "/resume"))[0] == 202
    assert api.call("POST", j(cancelled, "/cancel"))[0] == 200   # queued again: cancelled at once
    assert api.call("POST", j(running, "/cancel"))[0] == 202     # running: cancelling
    # every other method of every route, and OPTIONS
    for template, item in DOC["paths"].items():
        path = template.replace("{id}", done).replace("{name}", "phase_diagram")
        for m in METHODS:
            if m in item and "operationId" not in item[m]:
                assert api.call(m.upper(), path, b"" if m != "get" else None)[0] in (204, 405)

    # campaigns: a daemon of their own, whose worker is free to finish a tiny campaign
    walk_campaigns(tmp_path_factory, api)

    # a full queue and a token: separate daemons
    full = Daemon(tmp_path_factory.mktemp("full") / "data", "--workers", "0", "--max-queued", "1").start()
    try:
        fapi = Api(full.url)
        assert fapi.call("POST", "/v1/jobs", spec_json(tiny_spec(207)))[0] == 201
        assert fapi.call("POST", "/v1/jobs", spec_json(tiny_spec(208)))[0] == 503
        api.seen |= fapi.seen
    finally:
        full.stop()
    token_file = tmp_path_factory.mktemp("token") / "token"
    token_file.write_text("a-token-of-at-least-16-characters\n")
    locked = Daemon(tmp_path_factory.mktemp("locked") / "data", "--token-file", token_file).start()
    try:
        lapi = Api(locked.url)
        for template, item in DOC["paths"].items():
            for m in METHODS:
                if m in item:
                    body = b"" if m == "post" else None
                    status, headers, _ = lapi.call(
                        m.upper(), template.replace("{id}", unknown).replace("{name}", "theta_1"), body)
                    assert status == 401 and "www-authenticate" in headers
        api.seen |= lapi.seen
    finally:
        locked.stop()

    documented = {(op.get("operationId", f"{m.upper()} {t}"), s)
                  for t, item in DOC["paths"].items() for m, op in item.items() if m in METHODS
                  for s in op["responses"]}
    missing = documented - api.seen - set(UNREACHABLE)
    assert not missing, f"documented but never seen: {sorted(missing)}"


def tiny_campaign(name, seeds=(1, 2)):
    return {"name": name, "base": tiny_spec(1), "axes": {"seed": list(seeds)}}


def check_campaign_events(capi, cid):
    """A completed campaign's events: the JSON page, and the stream from the first and resumed
    with Last-Event-ID, each event once, in order, ending with the campaign's state."""
    status, _, body = capi.call("GET", f"/v1/campaigns/{cid}/events")
    assert status == 200
    page = json.loads(body)
    stored = page["events"]
    types = [e["type"] for e in stored]
    assert types[0] == "campaign_created" and types.count("member_added") == 2
    assert types.count("member_finished") == 2 and "fit_published" in types and types[-1] == "campaign_completed"
    assert [e["version"] for e in stored] == list(range(1, len(stored) + 1)) and page["last_version"] == len(stored)
    status, headers, body = capi.call("GET", f"/v1/campaigns/{cid}/events", query={"stream": 1})
    assert status == 200 and headers["content-type"].startswith("text/event-stream")
    assert [int(x) for x in re.findall(rb"^id: (\d+)$", body, re.M)] == list(range(1, len(stored) + 1))
    assert [x.decode() for x in re.findall(rb"^event: (\w+)$", body, re.M)] == types + ["end"]
    _, _, rest = capi.call("GET", f"/v1/campaigns/{cid}/events", query={"stream": 1, "after": 0},
                           headers={"Last-Event-ID": "3"})
    datas = [json.loads(x) for x in re.findall(rb"^data: (.*)$", rest, re.M)]
    assert datas[:-1] == stored[3:]
    assert datas[-1] == {"campaign": cid, "state": "completed", "last_version": len(stored)}


def walk_campaigns(tmp_path_factory, api):
    """Every campaign operation and status, on a daemon that runs a two-member campaign to its end."""
    d = Daemon(tmp_path_factory.mktemp("campaigns") / "data").start()
    try:
        capi = Api(d.url)
        unknown = "0123456789abcdef"
        k = lambda i, tail="": f"/v1/campaigns/{i}{tail}"  # noqa: E731
        status, headers, body = capi.call("POST", "/v1/campaigns", json.dumps(tiny_campaign("walk")).encode())
        assert status == 201
        cid = json.loads(body)["id"]
        assert headers["location"] == k(cid)
        assert capi.call("POST", "/v1/campaigns", json.dumps(tiny_campaign("walk")).encode())[0] == 200
        assert capi.call("POST", "/v1/campaigns", b"{not json")[0] == 400
        status, _, body = capi.call("POST", "/v1/campaigns", json.dumps(
            {"name": "bad", "base": tiny_spec(1), "axes": {"geometry.Width": [3]}}).encode())
        assert status == 400 and json.loads(body)["error"]["field"] == "axes.geometry.Width"
        status, _, body = capi.call("GET", "/v1/campaigns")
        assert status == 200 and [c["id"] for c in json.loads(body)["campaigns"]] == [cid]
        for i, code in ((cid, 200), (unknown, 404), ("not-an-id", 404)):
            assert capi.call("GET", k(i))[0] == code
            assert capi.call("GET", k(i, "/table"))[0] == code
            assert capi.call("GET", k(i, "/fits"))[0] == code
            assert capi.call("GET", k(i, "/figures/phase_diagram.svg"))[0] == code
        assert capi.call("GET", k(cid, "/figures/no_such_figure.svg"))[0] == 404
        assert capi.call("GET", k(cid, "/table"), query={"format": "xml"})[0] == 400
        assert capi.call("POST", k(unknown, "/cancel"))[0] == 404
        assert capi.call("POST", k(unknown, "/resume"))[0] == 404
        deadline = time.monotonic() + 120
        while json.loads(capi.call("GET", k(cid))[2])["state"] != "completed":
            assert time.monotonic() < deadline, "the tiny campaign did not complete in 120 s"
            time.sleep(0.2)
        status, headers, body = capi.call("GET", k(cid, "/table"), query={"format": "csv"})
        assert status == 200 and headers["content-type"].startswith("text/csv")
        assert len(body.decode().strip().splitlines()) == 3  # the header and one row per member
        for name in ("phase_diagram", "l_over_W", "h_over_W", "q_star_collapse", "theta_1", "q_star_vs_h_over_W",
                     "kappa", "lambda_vs_h"):
            status, _, body = capi.call("GET", k(cid, f"/figures/{name}.svg"))
            assert status == 200 and body.lstrip().startswith(b"<")
        assert capi.call("GET", k(cid, "/fits"))[0] == 200
        check_campaign_events(capi, cid)
        assert capi.call("GET", k(unknown, "/events"))[0] == 404
        assert capi.call("GET", k(unknown, "/events"), query={"stream": 1})[0] == 404
        assert capi.call("GET", k(cid, "/events"), query={"after": -1})[0] == 400
        assert capi.call("GET", k(cid, "/events"), query={"stream": 1}, headers={"Last-Event-ID": "x"})[0] == 400
        rerun = {"where": {"seed": 1}, "set": {"material.kn": 1.5e4}}
        assert capi.call("POST", k(cid, "/rerun"), json.dumps(rerun).encode())[0] == 201
        assert capi.call("POST", k(cid, "/rerun"), b"{}")[0] == 400
        assert capi.call("POST", k(unknown, "/rerun"), json.dumps(rerun).encode())[0] == 404
        deadline = time.monotonic() + 120
        while json.loads(capi.call("GET", k(cid))[2])["state"] != "completed":  # the re-run ends
            assert time.monotonic() < deadline, "the re-run did not complete in 120 s"
            time.sleep(0.2)
        status, _, body = capi.call("GET", k(cid, "/fits"))
        assert status == 200 and len(json.loads(body)["reruns"]) == 1
        assert capi.call("POST", k(cid, "/cancel"))[0] == 409
        assert capi.call("POST", k(cid, "/resume"))[0] == 202
        # a second campaign, cancelled while its members wait or run
        status, _, body = capi.call("POST", "/v1/campaigns", json.dumps(
            {"name": "endless", "base": endless_spec(1), "axes": {"seed": [1, 2]}}).encode())
        assert status == 201
        endless = json.loads(body)["id"]
        assert capi.call("POST", k(endless, "/cancel"))[0] == 202
        assert capi.call("POST", k(endless, "/rerun"), json.dumps(rerun).encode())[0] == 409  # cancelled
        api.seen |= capi.seen
    finally:
        d.stop()


def test_the_event_stream_is_contiguous_and_resumes_with_exactly_the_rest(env):
    d, api, jobs = env
    c = Client(d.url)
    stored = c.events(jobs["done"])
    _, _, body = api.call("GET", f"/v1/jobs/{jobs['done']}/events", query={"stream": 1})
    ids = [int(x) for x in re.findall(rb"^id: (\d+)$", body, re.M)]
    assert ids == [e["version"] for e in stored] == list(range(1, len(stored) + 1))
    k = len(stored) // 3
    # Last-Event-ID wins over ?after=, as a reconnecting EventSource sends both
    _, _, rest = api.call("GET", f"/v1/jobs/{jobs['done']}/events", query={"stream": 1, "after": 0},
                          headers={"Last-Event-ID": str(k)})
    assert [int(x) for x in re.findall(rb"^id: (\d+)$", rest, re.M)] == list(range(k + 1, len(stored) + 1))
    datas = [json.loads(x) for x in re.findall(rb"^data: (.*)$", rest, re.M)]
    assert datas[:-1] == stored[k:]
    assert datas[-1] == {"job": jobs["done"], "status": "completed", "last_version": len(stored)}


def test_an_idle_stream_sends_heartbeats_and_ends_when_the_job_is_cancelled(tmp_path):
    d = Daemon(tmp_path / "data", "--workers", "0").start()  # queue only: the job waits
    try:
        api = Api(d.url)
        job = Client(d.url).submit(tiny_spec(209))["id"]
        conn = http.client.HTTPConnection(api.host, api.port, timeout=30)
        conn.request("GET", f"/v1/jobs/{job}/events?stream=1&heartbeat=1")
        r = conn.getresponse()
        assert r.status == 200
        lines, start = [], time.monotonic()
        while sum(1 for x in lines if x.startswith(b": heartbeat")) < 2:
            lines.append(r.readline().rstrip(b"\r\n"))
            assert time.monotonic() - start < 10, lines
        assert time.monotonic() - start > 1.5  # about one second apart, not a burst
        assert b"event: submitted" in lines and b"id: 1" in lines
        Client(d.url).cancel(job)  # queued: cancelled at once
        rest = r.read()
        conn.close()
        assert b"event: cancelled" in rest and b"event: end" in rest
    finally:
        d.stop()


# -- property-style bad inputs, drawn from the parameter schemas ------------------------------

def query_parameters():
    for template, item in DOC["paths"].items():
        for m, op in item.items():
            if m in METHODS and "operationId" in op:
                for p in op.get("parameters", []):
                    p = deref(p)
                    if p["in"] in ("query", "header"):
                        yield template, m, p


# parameters that only count together with another
COMPANION = {"heartbeat": {"stream": 1}, "live_ms": {"stream": 1}, "Last-Event-ID": {"stream": 1}}


def bad_values(schema):
    """Values outside the schema: below its minimum, above its maximum, outside its enum, not an integer."""
    if schema.get("type") == "integer":
        strategies = [st.text(alphabet=string.ascii_letters + " .,-+e", min_size=1, max_size=8).filter(
            lambda s: not re.fullmatch(r"-?\d+", s)), st.floats(allow_nan=False, allow_infinity=False).filter(
            lambda f: f != int(f)).map(repr)]
        if "minimum" in schema:
            strategies.append(st.integers(max_value=schema["minimum"] - 1).map(str))
        if "maximum" in schema:
            strategies.append(st.integers(min_value=schema["maximum"] + 1).map(str))
        if "enum" in schema:
            strategies.append(st.integers().filter(lambda i: i not in schema["enum"]).map(str))
        return st.one_of(strategies)
    if "enum" in schema:
        return st.text(alphabet=string.ascii_letters + "_", min_size=1, max_size=12).filter(
            lambda s: s not in schema["enum"])
    raise AssertionError(f"no bad values for {schema}")


PARAMS = list(query_parameters())


@pytest.mark.parametrize("template,method,param", PARAMS, ids=[f"{m} {t} {p['name']}" for t, m, p in PARAMS])
def test_bad_parameter_values_are_refused_naming_the_parameter(env, template, method, param):
    d, api, jobs = env
    path = template.replace("{id}", jobs["done"])

    @settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True, database=None)
    @given(value=bad_values(param["schema"]))
    def refused(value):
        query = dict(COMPANION.get(param["name"], {}))
        headers = {}
        if param["in"] == "query":
            query[param["name"]] = value
        else:
            headers[param["name"]] = value
        status, _, body = api.call(method.upper(), path, query=query, headers=headers)
        assert status == 400, (param["name"], value, body)
        err = json.loads(body)["error"]
        assert err["code"] == "invalid_parameter" and err["field"] == param["name"], err

    refused()


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True, database=None)
@given(job_id=st.text(alphabet=string.ascii_letters + string.digits + "-_.~", min_size=1, max_size=24).filter(
    lambda s: not re.fullmatch(r"[0-9a-f]{16}", s) and s not in (".", "..")))
def test_anything_but_sixteen_hex_digits_names_no_job_or_campaign(env, job_id):
    d, api, _ = env
    for base, tail in [("jobs", t) for t in ("", "/events", "/profiles", "/checkpoint")] + [
            ("campaigns", t) for t in ("", "/table", "/fits", "/figures/theta_1.svg")]:
        status, _, body = api.call("GET", f"/v1/{base}/{urllib.parse.quote(job_id, safe='')}{tail}")
        assert status == 404 and json.loads(body)["error"]["code"] == "not_found", (job_id, base, tail, body)


PRIORITY = deref(DOC["components"]["schemas"]["SubmitBody"])["properties"]["priority"]


@settings(max_examples=40, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True, database=None)
@given(priority=st.one_of(
    st.integers(max_value=PRIORITY["minimum"] - 1), st.integers(min_value=PRIORITY["maximum"] + 1),
    st.floats(allow_nan=False, allow_infinity=False).filter(lambda f: f != int(f)),
    st.text(max_size=5), st.booleans(), st.none(), st.lists(st.integers(), max_size=2)))
def test_a_priority_outside_the_schema_is_refused_and_creates_nothing(env, priority):
    d, api, _ = env
    before = Client(d.url).list(limit=1)["total"]
    body = dict(tiny_spec(210), priority=priority)
    status, _, data = api.call("POST", "/v1/jobs", json.dumps(body).encode())
    assert status == 400, (priority, data)
    err = json.loads(data)["error"]
    assert err["code"] == "invalid_spec" and err["field"] == "priority"
    assert Client(d.url).list(limit=1)["total"] == before


def test_the_routes_of_docs_api_md_are_the_documents():
    text = (REPO / "docs" / "api.md").read_text()
    in_docs = set(re.findall(r"^### (GET|POST) (/v1/\S+)", text, re.M))
    in_doc = {(m.upper(), t) for t, item in DOC["paths"].items() for m, op in item.items()
              if m in METHODS and "operationId" in op}
    assert in_docs == in_doc


def test_the_document_covers_the_v1_api_and_leaves_the_dashboard_out():
    # Deliberate: the dashboard's static files (GET / and GET /dashboard/{file}, served
    # without the token) are not API and not in the document; tests/dashboard checks them.
    assert DOC["paths"] and all(t.startswith("/v1/") for t in DOC["paths"])
    assert not any(t == "/" or t.startswith("/dashboard") for t in DOC["paths"])
