"""chute_client's campaign calls against the real chuted: a tiny two-member campaign run to
its end, its table, fits and figures, and the refusals."""

import json

import pytest

from chute_client import ChuteError
from daemon import endless_spec, tiny_spec

numpy = pytest.importorskip("numpy")


def tiny_campaign(name, seeds=(1, 2)):
    return {"name": name, "base": tiny_spec(1), "axes": {"seed": list(seeds)}}


def test_a_tiny_campaign_runs_to_its_end_with_a_row_per_member(client, tmp_path):
    path = tmp_path / "campaign.json"
    path.write_text(json.dumps(tiny_campaign("client-tiny")))
    c = client.campaign_submit(path)  # a path is read as JSON
    assert c["created"] is True and c["members"] == 2 and c["grid_members"] == 2
    assert c["estimate"]["cpu_s_total"] > 0
    again = client.campaign_submit(tiny_campaign("client-tiny"))  # the same document: nothing new
    assert again["created"] is False and again["id"] == c["id"]
    assert c["id"] in [x["id"] for x in client.campaigns()]

    done = client.campaign_wait(c["id"], timeout=120, poll_s=0.2)
    assert done["state"] == "completed" and done["finished"] == 2 and done["progress"] == 1.0
    members = [j for jobs in done["members_by_status"].values() for j in jobs]
    assert len(members) == 2
    # a member is an ordinary job, with the seed of its axis value
    assert sorted(client.status(j)["spec"]["seed"] for j in members) == [1, 2]

    table = client.campaign_table(c["id"])
    assert table["axes"] == ["seed"]
    assert sorted(r["job"] for r in table["rows"]) == sorted(members)
    cols = table["columns"]
    assert sorted(cols["seed"]) == [1, 2] and isinstance(cols["seed"], numpy.ndarray)
    for name, s in table["rows"][0]["scalars"].items():
        if s["value"] is not None:
            assert cols[name][0] == pytest.approx(s["value"])
    plain = client.campaign_table(c["id"], arrays=False)
    assert "columns" not in plain and plain["rows"] == table["rows"]
    csv = client.campaign_table_csv(c["id"]).strip().splitlines()
    assert csv[0].startswith("job,status,phase,seed") and len(csv) == 3
    assert {line.split(",")[0] for line in csv[1:]} == set(members)

    fits = client.campaign_fits(c["id"])
    assert fits["complete"] is True and fits["theta_c"] == 40
    names = {f["name"] for f in fits["fits"]}
    assert {"l_over_W_vs_tan_theta", "theta_1_of_W"} <= names
    svg = client.campaign_figure(c["id"], "phase_diagram")
    assert isinstance(svg, bytes) and b"<svg" in svg

    with pytest.raises(ChuteError) as e:  # a completed campaign cannot be cancelled
        client.campaign_cancel(c["id"])
    assert e.value.status == 409

    # seed 2 again at a stiffer contact: a re-run outside the fits, compared with its member
    r = client.campaign_rerun(c["id"], where={"seed": 2}, set={"material.kn": 1.5e4})
    assert len(r["reruns"]) == 1 and r["reruns"][0]["created"] is True
    assert r["reruns"][0]["rerun_of"] in members
    done = client.campaign_wait(c["id"], timeout=120, poll_s=0.2)
    assert done["state"] == "completed" and done["members"] == 3
    fits = client.campaign_fits(c["id"])
    assert [x["job"] for x in fits["reruns"]] == [r["reruns"][0]["job"]]
    assert all(r["reruns"][0]["job"] not in f["used"] for f in fits["fits"])
    with pytest.raises(ChuteError) as e:
        client.campaign_rerun(c["id"], where={"seed": 7})
    assert e.value.status == 400 and e.value.field == "where"


def test_a_cancelled_campaign_resumes_its_members(client):
    c = client.campaign_submit({"name": "client-endless", "base": endless_spec(1), "axes": {"seed": [7, 8]}})
    cancelled = client.campaign_cancel(c["id"])
    assert cancelled["id"] == c["id"]
    assert client.campaign_wait(c["id"], timeout=30, poll_s=0.1)["state"] == "cancelled"
    resumed = client.campaign_resume(c["id"])
    assert resumed["state"] == "running"
    client.campaign_cancel(c["id"])  # leave the worker free


def test_campaign_refusals_name_the_field_and_the_missing_campaign(client):
    with pytest.raises(ChuteError) as e:
        client.campaign_submit({"name": "bad", "base": tiny_spec(1), "axes": {"protocol.theta": [95]}})
    assert e.value.status == 400 and e.value.code == "invalid_campaign" and e.value.field == "axes.protocol.theta"
    for call in (client.campaign, client.campaign_fits, client.campaign_cancel, client.campaign_resume):
        with pytest.raises(ChuteError) as e:
            call("0123456789abcdef")
        assert e.value.status == 404 and e.value.code == "not_found"
    with pytest.raises(ChuteError) as e:
        client.campaign_figure("0123456789abcdef", "theta_1")
    assert e.value.status == 404
