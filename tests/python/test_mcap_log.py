"""The rdv MCAP log read by an independent reader (the official Python `mcap`
package): channels, schemas and message counts as documented, every Foxglove
message valid against Foxglove's JSON schema, and agreement with `rdv inspect`
and the summary JSON (issue 4, acceptance 2)."""

import json
import os
import pathlib
import subprocess

import jsonschema
import pytest
from mcap.reader import make_reader

ROOT = pathlib.Path(__file__).resolve().parents[2]
RDV = os.environ.get("RDV_BIN", str(ROOT / "target" / "release" / "rdv"))
SCHEMAS = ROOT / "crates" / "rdv-cli" / "schemas"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    d = tmp_path_factory.mktemp("run")
    log = d / "run.mcap"
    summary = d / "summary.json"
    subprocess.run(
        [RDV, "solve", "--kaggr", "0.5", "--quiet", "--out", str(log), "--summary-json", str(summary)],
        check=True,
        capture_output=True,
    )
    return log, json.loads(summary.read_text())


def test_channels_schemas_and_counts(run):
    log, summary = run
    counts, schemas, encodings = {}, {}, {}
    with open(log, "rb") as f:
        reader = make_reader(f)
        for schema, channel, message in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            schemas[channel.topic] = schema.name
            encodings[channel.topic] = (channel.message_encoding, schema.encoding)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        attachments = {a.name: a.data for a in reader.iter_attachments()}
    knots = summary["knots"]
    assert counts == {
        "/tf/uav": knots,
        "/tf/ugv": knots,
        "/scene": 1,
        "/rdv/state": knots,
        "/rdv/solver": summary["iterations"],
    }
    assert schemas["/tf/uav"] == "foxglove.FrameTransform"
    assert schemas["/scene"] == "foxglove.SceneUpdate"
    assert schemas["/rdv/state"] == "rdv.State"
    assert all(e == ("json", "jsonschema") for e in encodings.values())
    run_meta = json.loads(meta["rdv.run"]["summary"])
    assert run_meta["cost"] == summary["cost"]
    assert attachments["scenario.toml"].decode().startswith("# rdv scenario")


def test_foxglove_messages_validate_against_the_official_schemas(run):
    log, _ = run
    validators = {
        name: jsonschema.Draft202012Validator(json.loads((SCHEMAS / f"{name}.json").read_text()))
        for name in ["foxglove.FrameTransform", "foxglove.SceneUpdate"]
    }
    checked = 0
    with open(log, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if schema.name in validators:
                validators[schema.name].validate(json.loads(message.data))
                # the schema stored in the file is Foxglove's, byte for byte
                assert schema.data == (SCHEMAS / f"{schema.name}.json").read_bytes()
                checked += 1
    assert checked > 1000


def test_state_messages_carry_every_signal(run):
    log, summary = run
    with open(log, "rb") as f:
        msgs = [json.loads(m.data) for _, c, m in make_reader(f).iter_messages(topics=["/rdv/state"])]
    names = ["e_x", "e_y", "e_z", "e_v", "e_gamma", "e_chi", "e_phi", "v_G", "s_G", "u1", "u2", "u3", "u4"]
    for key in names + ["t", "airspeed", "load_factor", "crab_angle", "uav_north", "ugv_east", "margins"]:
        assert key in msgs[0], key
    assert len(msgs[0]["margins"]) == 17
    assert abs(msgs[1]["t"] - summary["dt_s"]) < 1e-12


def test_solver_messages_validate_and_say_what_they_worked_on(run):
    log, summary = run
    with open(log, "rb") as f:
        pairs = [(s, json.loads(m.data)) for s, _, m in make_reader(f).iter_messages(topics=["/rdv/solver"])]
    validator = jsonschema.Draft202012Validator(json.loads(pairs[0][0].data))
    for _, msg in pairs:
        validator.validate(msg)
        # the straight scenario needs no feasibility phase: every iteration on the whole horizon
        assert (msg["phase"], msg["knots"]) == (2, summary["knots"]), msg
    assert [m["iteration"] for _, m in pairs] == list(range(summary["iterations"]))


def test_inspect_agrees(run):
    log, summary = run
    out = subprocess.run([RDV, "inspect", str(log)], check=True, capture_output=True, text=True).stdout
    assert f"/rdv/state     rdv.State                {summary['knots']} messages" in out
    assert f"/rdv/solver    rdv.SolverIteration      {summary['iterations']} messages" in out


def _has_path(message, path):
    """Whether a Foxglove message path's fields (`a.b.c`) lead to a number in `message`."""
    value = message
    for field in path.split("."):
        if not isinstance(value, dict) or field not in value:
            return False
        value = value[field]
    return value is None or isinstance(value, (int, float))


def test_foxglove_solve_layout_reads_what_the_log_has(run):
    log, _ = run
    first = {}
    with open(log, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages():
            first.setdefault(channel.topic, json.loads(message.data))
    layout = json.loads((ROOT / "docs" / "foxglove" / "rdv-solve.json").read_text())
    configs = layout["configById"]
    paths = [p["value"] for c in configs.values() for p in c.get("paths", [])]
    assert len(paths) >= 14
    for path in paths:
        topic = next((t for t in first if path.startswith(t + ".")), None)
        assert topic is not None, path
        assert _has_path(first[topic], path[len(topic) + 1 :]), path
    titles = " ".join(c.get("title", "") for c in configs.values())
    for what in ["height", "airspeed", "load factor", "thrust", "constraint margins"]:
        assert what in titles, what
    # the 3D panel shows the scene (both paths, the rendezvous point) and both vehicles
    three_d = next(c for k, c in configs.items() if k.startswith("3D!"))
    assert set(three_d["topics"]) == {"/scene"}
    assert set(three_d["transforms"]) == {"frame:uav", "frame:ugv"}
    assert three_d["followTf"] == "uav"

    def panels(node):
        return [node] if isinstance(node, str) else panels(node["first"]) + panels(node["second"])

    assert sorted(panels(layout["layout"])) == sorted(configs)
