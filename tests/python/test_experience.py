"""The analyst's experience (issue 28): a log read back keeps its scenario,
plots draw a custom scenario's own bounds (and refuse to guess), plotting
leaves matplotlib's backend alone, a summary prints in words as the CLI's
does; a damaged log is refused naming its defect (issue 23)."""

import os
import pathlib
import subprocess

import numpy as np
import pytest

rdv = pytest.importorskip("rdv")
plot = pytest.importorskip("rdv.plot")
matplotlib = pytest.importorskip("matplotlib")

ROOT = pathlib.Path(__file__).resolve().parents[2]
RDV = os.environ.get("RDV_BIN", str(ROOT / "target" / "release" / "rdv"))


def _custom_text():
    text = rdv.Scenario.default().to_toml()
    assert "thrust_max_n = 2.0" in text and "ugv_accel_max_m_s2 = 3.0" in text
    text = text.replace('name = "straight"', 'name = "custom"')
    return text.replace("thrust_max_n = 2.0", "thrust_max_n = 3.0").replace(
        "ugv_accel_max_m_s2 = 3.0", "ugv_accel_max_m_s2 = 2.5"
    )


@pytest.fixture(scope="module")
def custom_log(tmp_path_factory):
    d = tmp_path_factory.mktemp("custom")
    (d / "custom.toml").write_text(_custom_text())
    log = d / "custom.mcap"
    subprocess.run(
        [RDV, "solve", "--scenario", str(d / "custom.toml"), "--quiet", "--out", str(log)],
        check=True, capture_output=True,
    )
    return log


def _dashed(ax):
    return sorted({float(y) for line in ax.lines if line.get_linestyle() == "--" for y in line.get_ydata()})


def test_read_mcap_restores_the_scenario(custom_log):
    back = rdv.read_mcap(custom_log)
    assert back.scenario is not None
    assert back.scenario.name == "custom"
    assert back.scenario.limits["thrust_max_n"] == 3.0
    assert back.scenario.to_toml() == _custom_text()


def test_plots_draw_the_logged_scenarios_bounds(custom_log):
    back = rdv.read_mcap(custom_log)
    fig = plot.plot_solution(back)
    thrust = next(ax for ax in fig.axes if ax.get_title().startswith("thrust"))
    assert _dashed(thrust) == [0.0, 3.0]
    lateral = plot.plot_lateral([back])
    assert _dashed(lateral.axes[2]) == [2.5]


def test_a_solution_without_scenario_is_not_plotted_with_guessed_bounds(custom_log):
    back = rdv.read_mcap(custom_log)
    back.scenario = None
    with pytest.raises(ValueError, match="no scenario"):
        plot.plot_solution(back)
    with pytest.raises(ValueError, match="no scenario"):
        plot.plot_lateral([back])


def test_plotting_leaves_the_backend_alone(custom_log):
    back = rdv.read_mcap(custom_log)
    matplotlib.use("svg")
    try:
        plot.plot_solution(back)
        plot.plot_path_3d([back])
        assert matplotlib.get_backend() == "svg"
    finally:
        matplotlib.use("agg")


def test_a_summary_prints_in_words_as_the_cli_does(custom_log):
    back = rdv.read_mcap(custom_log)
    text = str(back.summary())
    inspected = subprocess.run([RDV, "inspect", str(custom_log)], check=True, capture_output=True, text=True).stdout
    # the stored summary (no timing) reads the same in Python and in `rdv inspect`
    assert text + "\n" in inspected
    assert text.startswith("result     custom scenario, k_aggr = 0.5 (0 gentle, 1 aggressive): converged in ")
    assert "\nmeeting    the UAV lands on the UGV " in text
    # a fresh solve's summary carries its timing, and is still a dict
    sol = rdv.solve(rdv.Scenario.default(), kaggr=0.5, threads=1)
    s = sol.summary()
    assert isinstance(s, dict) and s["status"] == "converged"
    assert " on 1 thread)" in str(s).splitlines()[0]
    assert repr(sol).startswith("Solution(kaggr=0.5, status='converged'")
    assert np.isfinite(s["cost"])


def test_a_damaged_log_is_refused_with_its_defect(custom_log, tmp_path):
    data = bytearray(custom_log.read_bytes())
    data[len(data) // 3] ^= 0x10
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="not a valid rdv MCAP log: "):
        rdv.read_mcap(damaged)
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(custom_log.read_bytes()[:1000])
    with pytest.raises(ValueError, match="not a valid rdv MCAP log"):
        rdv.read_mcap(cut)
