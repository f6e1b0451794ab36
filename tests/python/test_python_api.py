"""The Python module `rdv` (issue 5): solves equal the CLI's, logs read back
array for array, bad input raises the CLI's message, plots and figures are
written, arrays have the documented shapes and dtypes, stubs pass mypy --strict."""

import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

rdv = pytest.importorskip("rdv")

ROOT = pathlib.Path(__file__).resolve().parents[2]
RDV = os.environ.get("RDV_BIN", str(ROOT / "target" / "release" / "rdv"))
SCENARIOS = ROOT / "scenarios"


@pytest.fixture(scope="module")
def solved():
    return rdv.solve(rdv.Scenario.default(), kaggr=0.5)


def test_solve_equals_the_cli(solved, tmp_path):
    out = subprocess.run(
        [RDV, "solve", "--kaggr", "0.5", "--quiet", "--summary-json", "-", "--out", str(tmp_path / "a.mcap")],
        check=True, capture_output=True, text=True,
    ).stdout
    cli = json.loads(out)
    py = solved.summary()
    for key in ["status", "iterations", "cost", "rendezvous_time_s", "knots", "max_violation", "active_fraction"]:
        assert py[key] == cli[key], key
    assert solved.converged and solved.status == "converged"


def test_read_mcap_equals_the_solution(solved, tmp_path):
    log = tmp_path / "b.mcap"
    subprocess.run([RDV, "solve", "--kaggr", "0.5", "--quiet", "--out", str(log)], check=True, capture_output=True)
    back = rdv.read_mcap(log)
    for name in ["t", "x", "u", "uav_position", "ugv_position", "airspeed", "load_factor", "crab_angle"]:
        a, b = getattr(solved, name), getattr(back, name)
        assert a.shape == b.shape, name
        assert np.array_equal(a, b), name
    for k, v in solved.constraint_margins.items():
        assert np.array_equal(v, back.constraint_margins[k], equal_nan=True), k
    assert back.cost == solved.cost
    # the iteration log, field for field (the MCAP messages and the module's own)
    assert back.iterations == solved.iterations
    # and the in-memory solution writes the same log as the CLI
    mine = tmp_path / "c.mcap"
    solved.to_mcap(mine)
    assert mine.read_bytes() == log.read_bytes()


def test_shapes_and_dtypes(solved):
    n = len(solved.t)
    assert solved.t.shape == (n,) and solved.t.dtype == np.float64
    assert solved.x.shape == (n, 9) and solved.u.shape == (n, 4)
    assert solved.uav_position.shape == (n, 3) and solved.ugv_position.shape == (n, 3)
    for a in [solved.airspeed, solved.load_factor, solved.crab_angle, solved.state("e_z"), solved.input("u3")]:
        assert a.shape == (n,) and a.dtype == np.float64
    assert set(solved.constraint_margins) >= {"airspeed_max", "ground", "docking_alignment"}
    assert np.array_equal(solved.state("s_G"), solved.x[:, 8])
    assert solved.predicted_rendezvous_time == pytest.approx(61.138, abs=5e-4)


def straight_with(old, new):
    text = (SCENARIOS / "straight.toml").read_text()
    assert old in text
    return text.replace(old, new, 1)


TURN90 = (SCENARIOS / "turn90.toml").read_text()
EMPTY_PATH = straight_with(
    '[[ugv.path]]                  # longer than the UGV drives within any horizon\ntype = "straight"\nlength_m = 5000.0\n', ""
).replace("curvature_transition_m = 10.0", "curvature_transition_m = 10.0\npath = []", 1)

BAD = [
    ("mass_kg = 1.56", "mass_kg = -1.0"),
    ("mass_kg = 1.56", "mass_kg = = 1.56"),
    ("mass_kg = 1.56", "mass_kg = 1.56\nmas_kg = 2.0"),
    ("wing_area_m2 = 0.2589\n", ""),
    ("mass_kg = 1.56", 'mass_kg = "heavy"'),
    ("north_m_s = -4.33", "north_m_s = nan"),
    ("dt_s = 0.1", "dt_s = 0.0"),
    ("airspeed_max_m_s = 20.0", "airspeed_max_m_s = 12.0"),
]


@pytest.mark.parametrize("old,new", BAD + [("FULL", EMPTY_PATH), ("FULL", TURN90.replace("radius_m = 35.0", "radius_m = 0.0", 1))])
def test_bad_input_raises_the_cli_message(tmp_path, old, new):
    text = new if old == "FULL" else straight_with(old, new)
    path = tmp_path / "bad.toml"
    path.write_text(text)
    cli = subprocess.run([RDV, "check", str(path)], capture_output=True, text=True)
    assert cli.returncode == 2
    message = cli.stderr.strip().removeprefix("rdv: error: ")
    with pytest.raises(rdv.ScenarioError) as e:
        rdv.Scenario.load(path)
    assert isinstance(e.value, ValueError)
    assert str(e.value) == message


def test_missing_file_and_unwritable_output(solved, tmp_path):
    missing = tmp_path / "no" / "such.toml"
    cli = subprocess.run([RDV, "check", str(missing)], capture_output=True, text=True)
    assert cli.returncode == 2 and str(missing) in cli.stderr
    with pytest.raises(FileNotFoundError) as e:
        rdv.Scenario.load(missing)
    assert e.value.errno == 2 and e.value.filename == str(missing)
    with pytest.raises(FileNotFoundError):
        rdv.read_mcap(tmp_path / "no.mcap")
    with pytest.raises(FileNotFoundError):
        rdv.certify(tmp_path / "no.mcap")
    with pytest.raises(rdv.ScenarioError, match="nonexistent-dir"):
        solved.to_mcap("/nonexistent-dir/x.mcap")
    assert not pathlib.Path("/nonexistent-dir").exists()


def test_bad_kaggr_and_options():
    sc = rdv.Scenario.default()
    # the parameter as Python calls it, never the command line's flag
    for kwargs, name in [({"kaggr": 1.5}, "kaggr"), ({"dt": 0.0}, "dt"), ({"max_time": -1.0}, "max_time"),
                         ({"max_iter": 0}, "max_iter")]:
        with pytest.raises(rdv.ScenarioError, match=rf"^{name}=\S+ is outside the allowed range: ") as e:
            rdv.solve(sc, **{"kaggr": 0.5, **kwargs})
        assert "--" not in str(e.value), str(e.value)
    with pytest.raises(ValueError) as e:
        rdv.solve(sc, kaggr=2)
    assert str(e.value) == "kaggr=2 is outside the allowed range: 0 <= k_aggr <= 1"
    with pytest.raises(rdv.ScenarioError, match="unknown scenario"):
        rdv.Scenario.builtin("loop")
    short = rdv.solve(sc, kaggr=0.5, max_iter=1)
    with pytest.raises(KeyError, match="unknown state"):
        short.state("e_q")
    with pytest.raises(KeyError, match="unknown input"):
        short.input("u9")


def test_any_thread_count_gives_the_same_solution(solved):
    sc = rdv.Scenario.default()
    for threads in [1, 2]:
        other = rdv.solve(sc, kaggr=0.5, threads=threads)
        assert other.summary()["threads"] == threads
        assert np.array_equal(other.x, solved.x) and np.array_equal(other.u, solved.u)
        assert other.cost == solved.cost
        assert other.summary()["iterations"] == solved.summary()["iterations"]
    for bad in [-1, 257]:
        with pytest.raises(rdv.ScenarioError, match=r"^threads=-?\d+ is outside"):
            rdv.solve(sc, kaggr=0.5, threads=bad)


def test_scenario_api():
    sc = rdv.Scenario.default()
    assert sc.name == "straight" and sc.dt == 0.1 and sc.t_m == 50.0 and sc.initial_height == 50.0
    assert sc.wind == (-4.33, 2.5, 0.0)
    assert sc.glide_airspeed == 20.0
    text = sc.to_toml().replace("final_speed_m_s = 13.8", "final_speed_m_s = 13.8\nglide_airspeed_m_s = 13.8")
    assert rdv.Scenario.from_toml(text).glide_airspeed == 13.8
    with pytest.raises(rdv.ScenarioError, match="manoeuvre.glide_airspeed_m_s"):
        rdv.solve(rdv.Scenario.from_toml(text.replace("glide_airspeed_m_s = 13.8", "glide_airspeed_m_s = 30")), kaggr=1.0)
    assert sc.desired_speed == "descent"
    limited = text.replace("final_speed_m_s = 13.8", 'final_speed_m_s = 13.8\ndesired_speed = "road_limited"')
    assert rdv.Scenario.from_toml(limited).desired_speed == "road_limited"
    led = limited.replace("road_limited", "vehicle_limited")
    assert rdv.Scenario.from_toml(led).desired_speed == "vehicle_limited"
    with pytest.raises(rdv.ScenarioError, match="desired_speed"):
        rdv.Scenario.from_toml(limited.replace("road_limited", "fast"))
    again = rdv.Scenario.from_toml(sc.to_toml())
    assert again.params() == sc.params()
    assert rdv.Scenario.load(SCENARIOS / "turn90.toml").name == "turn90"


def test_plots_and_figures(solved, tmp_path):
    plot = pytest.importorskip("rdv.plot")
    fig = plot.plot_solution(solved)
    png = tmp_path / "solution.png"
    fig.savefig(png)
    assert png.stat().st_size > 10_000
    out = tmp_path / "figs"
    said = subprocess.run(
        [sys.executable, "-m", "rdv.figures", "--out", str(out), "--scenarios", "straight", "--kaggr", "0,1"],
        check=True, capture_output=True, text=True,
    ).stdout.splitlines()
    # progress: a line per solve as it finishes, then each file
    assert said[0].startswith("[1/2] solving straight at k_aggr = 0 ... converged in "), said
    assert said[1].startswith("[2/2] solving straight at k_aggr = 1 ... converged in "), said
    assert said[2:] == [f"wrote {out / 'straight_sweep.png'}", f"wrote {out / 'straight_paths.png'}"]
    for name in ["straight_sweep.png", "straight_paths.png"]:
        assert (out / name).stat().st_size > 10_000, name


def test_stubs_pass_mypy_strict(tmp_path):
    mypy = pytest.importorskip("mypy.api")
    example = tmp_path / "example.py"
    example.write_text(
        "import rdv\n"
        "import numpy as np\n"
        "sc: rdv.Scenario = rdv.Scenario.default()\n"
        "sol: rdv.Solution = rdv.solve(sc, kaggr=0.5, max_iter=2)\n"
        "ez: np.ndarray = sol.state('e_z')\n"
        "t: float | None = sol.rendezvous_time\n"
        "summary: dict[str, object] = sol.summary()\n"
        "sols: list[rdv.Solution] = rdv.sweep(sc, [0.0])\n"
        "back: rdv.Solution = rdv.read_mcap('x.mcap') if False else sol\n"
        "def fly() -> None:\n"
        "    sim: rdv.Simulation = rdv.simulate(sc, kaggr=0.5, turbulence='light', seed=1)\n"
        "    h: np.ndarray = sim.state['height']\n"
        "    outcome: str = sim.outcome\n"
        "    td: dict[str, float] | None = sim.touchdown\n"
    )
    stdout, stderr, status = mypy.run(["--strict", str(example)])
    assert status == 0, stdout + stderr
    # and the package's own sources, against its stubs
    stdout, stderr, status = mypy.run(["--strict", str(ROOT / "crates" / "rdv-py" / "python" / "rdv")])
    assert status == 0, stdout + stderr


def test_polish_and_certify(solved, tmp_path):
    # the PRONTO solution is interior: feasible, not the hard-constrained optimum
    raw = rdv.certify(solved)
    assert raw["verdict"] == "feasible_not_certified"
    assert any(r.startswith("not stationary") for r in raw["reasons"])
    polished = rdv.solve(rdv.Scenario.default(), kaggr=0.5, polish=True)
    assert polished.polish is not None and polished.polish["status"] == "converged"
    assert polished.cost <= solved.cost and polished.cost >= 0.995 * solved.cost
    cert = polished.certificate
    assert cert is not None and cert["verdict"] == "certified_local_optimum", cert["reasons"]
    assert cert["stationarity"]["relative"] < 1e-6
    assert cert["second_order"]["passed"]
    # the same certificate from the log the polished solution writes, and as the CLI gives it
    log = tmp_path / "polished.mcap"
    polished.to_mcap(log)
    again = rdv.certify(log)
    assert again["verdict"] == "certified_local_optimum"
    # the log's metadata carries the certificate it was written with
    from mcap.reader import make_reader
    with open(log, "rb") as f:
        meta = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    logged = json.loads(meta["rdv.run"]["certificate"])
    assert logged["verdict"] == "certified_local_optimum"
    assert logged["cost"] == cert["cost"]
    assert again["cost"] == pytest.approx(cert["cost"], rel=1e-12)
    out = subprocess.run([RDV, "certify", str(log), "--json", "-"], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    cli = json.loads(out.stdout[out.stdout.index("{"):])["certificate"]
    assert cli["verdict"] == "certified_local_optimum"
    assert cli["stationarity"]["residual"] == pytest.approx(again["stationarity"]["residual"], rel=1e-9, abs=1e-15)


def test_arrays_are_numpy_from_rust(solved, tmp_path):
    # the native module hands numpy arrays over, for a solution and a log alike
    native = solved._native.data()
    for key in ["t", "x", "u", "uav_position", "ugv_position", "airspeed", "load_factor", "crab_angle"]:
        assert isinstance(native[key], np.ndarray) and native[key].dtype == np.float64, key
    assert all(isinstance(v, np.ndarray) for v in native["margins"].values())
    log = tmp_path / "d.mcap"
    solved.to_mcap(log)
    back = rdv._rdv.read_mcap(str(log))
    for key in ["t", "x", "u", "uav_position"]:
        assert isinstance(back[key], np.ndarray) and np.array_equal(back[key], native[key]), key
    assert back["scenario_text"] == rdv.Scenario.default().to_toml()
    # the names come from Rust, in the order of the columns
    assert rdv.STATE_NAMES == ("e_x", "e_y", "e_z", "e_v", "e_gamma", "e_chi", "e_phi", "v_G", "s_G")
    assert rdv.INPUT_NAMES == ("u1", "u2", "u3", "u4")
    assert set(rdv.CONSTRAINT_NAMES) == set(solved.constraint_margins) and len(rdv.CONSTRAINT_NAMES) == 17
    # non-finite margins (constraints that do not apply) are NaN, never None
    assert np.isnan(solved.constraint_margins["airspeed_max"][0])
