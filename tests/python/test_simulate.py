"""Closed-loop flights from Python (issue 24): `rdv.simulate` equals `rdv simulate`
to the log byte, its arrays have the logged names and shapes, bad input names the
parameter, the plot is drawn, and the shipped Foxglove layout reads only topics and
fields that a real log has, whose Foxglove messages validate against Foxglove's schemas."""

import json
import os
import pathlib
import subprocess

import jsonschema
import numpy as np
import pytest
from mcap.reader import make_reader

rdv = pytest.importorskip("rdv")

ROOT = pathlib.Path(__file__).resolve().parents[2]
RDV = os.environ.get("RDV_BIN", str(ROOT / "target" / "release" / "rdv"))
SCHEMAS = ROOT / "crates" / "rdv-cli" / "schemas"
LAYOUT = ROOT / "docs" / "foxglove" / "rdv-simulate.json"


@pytest.fixture(scope="module")
def flown():
    return rdv.simulate(rdv.Scenario.default(), kaggr=0.5, turbulence="light", seed=3)


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("sim")
    log = d / "cli.mcap"
    out = subprocess.run(
        [RDV, "simulate", "--turbulence", "light", "--seed", "3", "--out", str(log), "--summary-json", "-"],
        check=True, capture_output=True, text=True,
    ).stdout
    timed = d / "timed.mcap"
    subprocess.run(
        [RDV, "simulate", "--turbulence", "light", "--seed", "3", "--out", str(timed), "--log-timing"],
        check=True, capture_output=True,
    )
    return log, json.loads(out), timed


def test_simulate_equals_the_cli(flown, cli_run, tmp_path):
    log, cli, _ = cli_run
    py = flown.summary()
    for key in ["outcome", "reason", "touchdown", "first_plan", "worst_violation", "simulation", "onboard"]:
        assert py[key] == cli[key], key
    for key in ["count", "used", "failures", "statuses"]:
        assert py["replans"][key] == cli["replans"][key], key
    mine = tmp_path / "py.mcap"
    flown.to_mcap(mine)
    assert mine.read_bytes() == log.read_bytes()


def test_arrays_have_the_logged_names_and_shapes(flown):
    n = len(flown.t)
    assert n > 1000 and flown.outcome == "landed", flown.reason
    np.testing.assert_allclose(np.diff(flown.t), 0.02, atol=1e-9)
    for name in ["height", "plan_height", "e_y", "plan_e_y", "airspeed", "load_factor", "u1", "u2", "u3", "u4"]:
        a = flown.state[name]
        assert a.dtype == np.float64 and a.shape == (n,), name
    for name in ["north", "east", "down", "turbulence_down", "estimate_north"]:
        assert flown.wind[name].shape == (n,), name
    assert flown.uav_position.shape == (n, 3) and flown.ugv_position.shape == (n, 3)
    np.testing.assert_array_equal(-flown.uav_position[:, 2], flown.state["height"])
    assert len(flown.replans) == flown.summary()["replans"]["count"]
    assert all(r["solve_time_s"] > 0 for r in flown.replans)
    used = [r for r in flown.replans if r["used"]]
    assert len(flown.plans) == 1 + len(used)
    assert [p["t"] for p in flown.plans] == [0.0] + [r["t"] for r in used]
    for p in flown.plans:
        assert p["path"].ndim == 2 and p["path"].shape[1] == 3
    td = flown.touchdown
    assert td is not None and abs(td["e_x_m"]) <= 0.5 and abs(td["e_y_m"]) <= 0.5


def test_the_same_seed_gives_the_same_flight_on_any_threads(flown):
    again = rdv.simulate(rdv.Scenario.default(), kaggr=0.5, turbulence="light", seed=3, threads=2)
    for name, a in flown.state.items():
        np.testing.assert_array_equal(a, again.state[name], err_msg=name)
    other = rdv.simulate(rdv.Scenario.default(), kaggr=0.5, turbulence="light", seed=4)
    assert not np.array_equal(flown.wind["turbulence_down"], other.wind["turbulence_down"])


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"turbulence": "gale"}, "turbulence"),
        ({"shear": "linear"}, "shear"),
        ({"replan": "sometimes"}, "replan"),
        ({"w20": -1.0}, "w20"),
        ({"w20": float("nan")}, "w20"),
        ({"kaggr": 1.5}, "kaggr"),
        ({"threads": -1}, "threads"),
        ({"replan_period": 0.0}, "replan_period"),
    ],
)
def test_bad_input_names_the_parameter(kwargs, name):
    kwargs = {"kaggr": 0.5, **kwargs}
    with pytest.raises(rdv.ScenarioError, match=name):
        rdv.simulate(rdv.Scenario.default(), **kwargs)


def test_a_scenario_whose_loop_plans_fail_the_precheck_is_refused():
    # a 5.5 m/s headwind: the file's 13.8 m/s touchdown passes, the loop's
    # 15.6 m/s (with its 1.8 m/s margin) asks an airspeed over the limit
    text = rdv.Scenario.default().to_toml()
    for old, new in [("north_m_s = -4.33", "north_m_s = -3.8891"), ("east_m_s = 2.5", "east_m_s = -3.8891")]:
        assert old in text, old
        text = text.replace(old, new)
    with pytest.raises(rdv.ScenarioError, match=r"fails the feasibility pre-check(.|\n)*final_speed_margin_m_s"):
        rdv.simulate(rdv.Scenario.from_toml(text), kaggr=0.5)


def test_plot_simulation_draws_every_panel(flown, tmp_path):
    pytest.importorskip("matplotlib")
    from rdv.plot import plot_simulation

    fig = plot_simulation(flown)
    assert len(fig.axes) == 6
    assert all(ax.lines for ax in fig.axes)
    fig.savefig(tmp_path / "sim.png")
    assert (tmp_path / "sim.png").stat().st_size > 10_000


def _messages(log):
    with open(log, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            yield schema, channel, json.loads(message.data)


def test_foxglove_layout_reads_what_the_log_has(cli_run):
    _, _, timed = cli_run
    fields = {}
    for _, channel, msg in _messages(timed):
        fields.setdefault(channel.topic, set()).update(msg)
    layout = json.loads(LAYOUT.read_text())
    paths = [p["value"] for c in layout["configById"].values() for p in c.get("paths", [])]
    assert len(paths) >= 10
    for path in paths:
        topic, field = path.rsplit(".", 1)
        assert topic in fields, path
        assert field in fields[topic], path
    three_d = next(c for k, c in layout["configById"].items() if k.startswith("3D!"))
    for topic in three_d["topics"]:
        assert topic in fields, topic
    assert three_d["followTf"] in {"uav", "ugv"}


def test_foxglove_messages_validate_against_foxglove_schemas(cli_run):
    log, _, _ = cli_run
    validators = {}
    counts = {}
    for schema, channel, msg in _messages(log):
        if not schema.name.startswith("foxglove."):
            continue
        if schema.name not in validators:
            official = (SCHEMAS / f"{schema.name}.json").read_bytes()
            assert schema.data == official, schema.name
            validators[schema.name] = jsonschema.Draft202012Validator(json.loads(official))
        validators[schema.name].validate(msg)
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
    assert set(counts) == {"/sim/tf/uav", "/sim/tf/ugv", "/plan"}
    assert counts["/sim/tf/uav"] == counts["/sim/tf/ugv"] > 1000


def test_a_run_is_reproduced_from_its_log(cli_run, tmp_path):
    log, cli, _ = cli_run
    scenario = tmp_path / "again.toml"
    out = subprocess.run(
        [RDV, "inspect", str(log), "--scenario-out", str(scenario)], check=True, capture_output=True, text=True
    ).stdout
    assert "/sim/state" in out and "attachment simulation.toml" in out
    text = scenario.read_text()
    assert "--kaggr 0.5" in text.splitlines()[1]
    again = json.loads(
        subprocess.run(
            [RDV, "simulate", "--scenario", str(scenario), "--kaggr", "0.5", "--out", str(tmp_path / "again.mcap"),
             "--summary-json", "-"],
            check=True, capture_output=True, text=True,
        ).stdout
    )
    for key in ["outcome", "touchdown", "first_plan", "worst_violation", "simulation", "onboard", "tolerances"]:
        assert again[key] == cli[key], key
    # the summary alone holds every setting: its sections are the file's
    tomllib = pytest.importorskip("tomllib")
    parsed = tomllib.loads(text)
    assert parsed["simulation"] == cli["simulation"]
    assert parsed["onboard"] == cli["onboard"]
    assert parsed["touchdown"] == cli["tolerances"]
