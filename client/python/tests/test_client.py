"""chute_client against the real chuted: jobs, events, profiles, checkpoints, refusals."""

import math
import subprocess
import sys
import time

import pytest

from chute_client import ChuteError, Client, FINAL_STATUSES, read_checkpoint
from daemon import REPO, checkpointed_spec, endless_spec, steady_spec

numpy = pytest.importorskip("numpy")


def versions(events):
    return [e["version"] for e in events]


def test_a_submitted_steady_job_completes_with_final_profiles_as_arrays(client):
    job = client.submit(steady_spec(101))
    assert job["created"] is True
    assert job["spec"]["geometry"]["N"] == 150
    done = client.wait(job["id"], timeout=120)
    assert done["status"] == "completed"
    assert done["progress"]["fraction"] == 1.0

    again = client.submit(steady_spec(101))
    assert again["created"] is False and again["id"] == job["id"]

    result = client.profiles(job["id"])
    assert result["job"] == job["id"]
    assert result["provisional"] is False
    p = result["profiles"]
    assert isinstance(p["z"], numpy.ndarray) and isinstance(p["vx"], numpy.ndarray)
    assert p["vx"].shape == p["z"].shape and p["z"].size > 5
    assert numpy.all(numpy.diff(p["z"]) > 0)  # slabs bottom to top
    assert numpy.nanmax(p["nu"]) > 0.3        # a packed bed somewhere
    plain = client.profiles(job["id"], arrays=False)
    assert plain["profiles"]["z"] == pytest.approx(list(p["z"]))


def test_status_and_list_show_the_job(client):
    job = client.submit(steady_spec(102))
    client.wait(job["id"], timeout=120)
    assert client.status(job["id"])["id"] == job["id"]
    page = client.list(status="completed", limit=1000)
    assert job["id"] in [j["id"] for j in page["jobs"]]
    assert all(j["status"] == "completed" for j in page["jobs"])
    assert job["id"] in [j["id"] for j in client.jobs()]


def test_events_are_numbered_from_one_without_gaps_and_end_with_the_outcome(client):
    job = client.submit(steady_spec(103))
    client.wait(job["id"], timeout=120)
    events = client.events(job["id"])
    assert versions(events) == list(range(1, len(events) + 1))
    assert events[0]["type"] == "submitted"
    assert events[-1]["type"] == "completed"
    assert versions(client.events(job["id"], after=3)) == list(range(4, len(events) + 1))


def test_the_stream_of_a_finished_job_gives_every_event_then_ends(client):
    job = client.submit(steady_spec(104))
    client.wait(job["id"], timeout=120)
    stored = client.events(job["id"])
    streamed = list(client.stream_events(job["id"]))
    assert streamed == stored
    k = len(stored) // 2
    assert list(client.stream_events(job["id"], after=k)) == stored[k:]


def test_wait_passes_every_live_event_of_a_running_job_once_in_order(client):
    job = client.submit(checkpointed_spec(105, 3000, 0.5))
    seen = []
    done = client.wait(job["id"], timeout=120, on_event=seen.append)
    assert done["status"] == "capped"
    assert versions(seen) == list(range(1, done["version"] + 1))
    types = [e["type"] for e in seen]
    assert "checkpoint_written" in types and "progress" in types
    assert seen == client.events(job["id"])


def test_cancel_stops_a_running_job_and_resume_queues_it_again(client):
    job = client.submit(endless_spec(106))
    deadline = time.monotonic() + 60
    while client.status(job["id"])["progress"]["step"] == 0:
        assert time.monotonic() < deadline, "the job did not start"
        time.sleep(0.05)
    cancelling = client.cancel(job["id"])
    assert cancelling["status"] in ("cancelling", "cancelled")
    assert client.wait(job["id"], timeout=60)["status"] == "cancelled"
    with pytest.raises(ChuteError) as e:
        client.cancel(job["id"])
    assert (e.value.status, e.value.code) == (409, "invalid_transition")
    resumed = client.resume(job["id"])
    assert resumed["status"] in ("queued", "running")
    # a job cancelled while still queued never resumes: wait until a worker has taken it again
    deadline = time.monotonic() + 60
    while client.status(job["id"])["resumes"] < 1:
        assert time.monotonic() < deadline, "the resumed job was not taken up again"
        time.sleep(0.05)
    client.cancel(job["id"])
    assert client.wait(job["id"], timeout=60)["status"] == "cancelled"
    assert client.status(job["id"])["resumes"] >= 1


def test_a_refused_spec_raises_with_the_field_and_the_reason(client):
    with pytest.raises(ChuteError) as e:
        client.submit({"material": {"kn": -1}})
    assert e.value.status == 400
    assert e.value.code == "invalid_spec"
    assert e.value.field == "material.kn"
    assert "> 0" in e.value.message
    with pytest.raises(ChuteError) as e:
        client.status("0123456789abcdef")
    assert (e.value.status, e.value.code) == (404, "not_found")


def test_an_unreachable_server_raises_with_status_zero():
    with pytest.raises(ChuteError) as e:
        Client("http://127.0.0.1:1", timeout=2).health()
    assert e.value.status == 0 and e.value.code == "unreachable"


def test_the_downloaded_checkpoint_reads_back_with_h5py(client, tmp_path):
    pytest.importorskip("h5py")
    job = client.submit(checkpointed_spec(107, 2000, 0.5))
    done = client.wait(job["id"], timeout=120)
    assert done["checkpoints"], done
    path = client.checkpoint(job["id"], tmp_path / "job.h5")
    ck = read_checkpoint(path)
    newest = max(done["checkpoints"], key=lambda c: c["step"])
    assert ck["step"] == newest["step"]
    assert ck["spec"]["geometry"]["N"] == 150
    g = ck["grains"]
    n = g["position"].shape[0]
    assert g["position"].shape == (n, 3) and g["velocity"].shape == (n, 3)
    assert n - int(g["frozen"].sum()) == 150        # the mobile grains; the base is frozen
    assert numpy.all(g["radius"] > 0)
    assert numpy.all((g["position"][:, 0] >= 0) & (g["position"][:, 0] < ck["box_edges"][0]))
    assert math.isclose(ck["time"], newest["t"], rel_tol=1e-12)
    assert len(ck["series"]["t"]) == len(ck["series"]["ke_per_grain"]) > 0
    assert ck["attrs"]["chute_schema_version"] == 2


def test_a_schema_one_checkpoint_reads_back_with_its_series_and_steady_time():
    pytest.importorskip("h5py")
    data = REPO / "tests/core/data/schema1"
    sampling = read_checkpoint(data / "ckpt-00000000000000003773.h5")
    assert sampling["attrs"]["chute_schema_version"] == 1 and sampling["phase"] == "sampling"
    assert sampling["steady_time"] is not None and sampling["steady_time"] > 0
    assert len(sampling["series"]["t"]) == len(sampling["series"]["z0"]) > 0
    transient = read_checkpoint(data / "ckpt-00000000000000002514.h5")
    assert transient["phase"] == "transient" and transient["steady_time"] is None


def test_the_example_script_plots_the_profiles_of_a_job(client, tmp_path):
    pytest.importorskip("matplotlib")
    job = client.submit(steady_spec(108))
    client.wait(job["id"], timeout=120)
    out = tmp_path / "profile.png"
    run = subprocess.run([sys.executable, str(REPO / "client/python/examples/plot_profile.py"), job["id"],
                          "--server", client.url, "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    assert len(data) > 20000  # five panels with data, not an empty figure


def test_final_statuses_match_the_servers_list(client):
    doc = client.openapi()
    enum = set(doc["components"]["schemas"]["Job"]["properties"]["status"]["enum"])
    assert FINAL_STATUSES < enum
    assert enum - FINAL_STATUSES == {"queued", "running", "cancelling"}
