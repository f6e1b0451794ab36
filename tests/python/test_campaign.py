"""Campaigns from Python (issue 25): `rdv.campaign` gives the CLI's table to
the last bit, here and on a Dask LocalCluster of two workers; bad dispersions
name the key; the campaign figure is drawn."""

import csv
import os
import pathlib
import subprocess

import numpy as np
import pytest

rdv = pytest.importorskip("rdv")
pd = pytest.importorskip("pandas")

ROOT = pathlib.Path(__file__).resolve().parents[2]
RDV = os.environ.get("RDV_BIN", str(ROOT / "target" / "release" / "rdv"))
EPISODES = 20
SEED = 5


def without_timing(df):
    return df.drop(columns=list(rdv.campaigns.TIMING_COLUMNS)).reset_index(drop=True)


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    """The straight scenario with a 10 s cruise before the manoeuvre."""
    d = tmp_path_factory.mktemp("campaign")
    text = rdv.Scenario.default().to_toml().replace("start_time_s = 50.0 ", "start_time_s = 10.0 ")
    assert "start_time_s = 10.0" in text
    path = d / "short.toml"
    path.write_text(text)
    return d, path


@pytest.fixture(scope="module")
def cli_table(short):
    d, path = short
    subprocess.run(
        [RDV, "campaign", "--scenario", str(path), "--episodes", str(EPISODES), "--seed", str(SEED),
         "--out-dir", str(d / "cli"), "--keep-logs", "none", "--quiet"],
        check=True, capture_output=True,
    )
    return rdv.read_table(d / "cli" / "episodes.csv")


@pytest.fixture(scope="module")
def local(short):
    return rdv.campaign(rdv.Scenario.load(short[1]), episodes=EPISODES, seed=SEED)


def test_the_python_campaign_is_the_cli_campaign(cli_table, local, short):
    cli_csv = short[0] / "cli" / "episodes.csv"
    assert list(local.columns) == list(cli_table.columns)
    assert len(local) == EPISODES
    assert list(local["episode"]) == list(range(EPISODES))
    assert local["seed"].dtype == np.uint64
    pd.testing.assert_frame_equal(without_timing(local), without_timing(cli_table), check_exact=True)
    # every float to the last bit of the CLI's text (Python's float() is exact)
    with open(cli_csv, newline="") as f:
        text_rows = list(csv.DictReader(f))
    for column in ("wind_bias_north_m_s", "uav_course_error_deg", "e_x_m", "sink_rate_m_s"):
        for row, value in zip(text_rows, local[column]):
            assert (row[column] == "" and np.isnan(value)) or float(row[column]) == value, column
    assert set(local["outcome"]) <= {"landed", "aborted", "missed"}
    landed = local[local["outcome"] == "landed"]
    assert (landed["position_error_m"] <= np.hypot(0.5, 0.5)).all()


def test_a_dask_cluster_gives_the_same_rows(short, local):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        df = rdv.campaign(rdv.Scenario.load(short[1]), episodes=EPISODES, seed=SEED, client=client,
                          batch_size=3)
    pd.testing.assert_frame_equal(without_timing(df), without_timing(local), check_exact=True)


def test_bad_dispersions_name_the_key():
    with pytest.raises(rdv.ScenarioError, match=r"dispersions\.k_aggr: uniform lo = 1 > hi = 0"):
        rdv.campaign(dispersions="[dispersions]\nk_aggr = { uniform = { lo = 1.0, hi = 0.0 } }\n", episodes=1)
    with pytest.raises(rdv.ScenarioError, match=r"unknown key dispersions\.gusty"):
        rdv.campaign(dispersions="[dispersions]\ngusty = { fixed = 1 }\n", episodes=1)
    with pytest.raises(rdv.ScenarioError, match=r"jobs=-1 is outside the allowed range"):
        rdv.campaign(episodes=1, jobs=-1)
    with pytest.raises(rdv.ScenarioError, match="episodes=0"):
        rdv.campaign(episodes=0)
    assert "[dispersions]" in rdv.default_dispersions()


def test_the_campaign_figure_is_drawn(local, tmp_path):
    pytest.importorskip("matplotlib")
    import matplotlib

    matplotlib.use("Agg")
    from rdv.plot import plot_campaign

    fig = plot_campaign(local, by="uav_north_error_m", bins=3, title="campaign")
    assert len(fig.axes) == 4
    # the legend counts every episode, also those with no touchdown
    labels = fig.axes[0].get_legend_handles_labels()[1]
    for outcome in ("landed", "aborted", "missed"):
        total = int((local["outcome"] == outcome).sum())
        assert any(l.startswith(f"{outcome}: {total}") for l in labels), labels
    fig.savefig(tmp_path / "campaign.png")
    assert (tmp_path / "campaign.png").stat().st_size > 10_000
