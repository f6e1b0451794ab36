"""Monte-Carlo campaigns from Python (docs/campaign.md): the same episodes
as ``rdv campaign``, as a pandas DataFrame, flown on this machine's cores or
mapped in batches onto a Dask cluster.

Episode ``i`` depends only on the campaign's seed and ``i``, so the table
is the same (wall-clock columns aside) however the episodes are spread.
"""

from __future__ import annotations

import io
import math
import os
from typing import TYPE_CHECKING, Any, Dict, Optional, Sequence, Union

from . import _rdv

if TYPE_CHECKING:
    import pandas

    from . import Scenario

#: The wall-clock columns: the only ones that differ between runs.
TIMING_COLUMNS = ("replan_median_s", "replan_max_s", "wall_time_s")

#: The text columns of the episode table.
_TEXT_COLUMNS = ("outcome", "reason", "first_plan_status")


def _scenario_text(scenario: "Union[Scenario, os.PathLike[str], str, None]") -> str:
    from . import Scenario

    if scenario is None:
        return Scenario.default().to_toml()
    if isinstance(scenario, Scenario):
        return scenario.to_toml()
    return Scenario.load(scenario).to_toml()


def _dispersions_text(dispersions: "Union[os.PathLike[str], str, None]") -> Optional[str]:
    """A dispersion file's text: ``None`` (the scenario's defaults), TOML
    text (anything with a ``[dispersions]`` line) or a path."""
    if dispersions is None:
        return None
    if isinstance(dispersions, str) and "[dispersions]" in dispersions:
        return dispersions
    with open(os.fspath(dispersions), encoding="utf-8") as f:
        return f.read()


def read_table(text_or_path: "Union[str, os.PathLike[str]]") -> "pandas.DataFrame":
    """An episode table (CSV text, or the path of ``rdv campaign``'s
    ``episodes.csv``) as a DataFrame: floats to the last bit, seeds as
    ``uint64``, empty cells as NaN (empty ``reason``: ``""``)."""
    import pandas as pd

    if isinstance(text_or_path, str) and "\n" in text_or_path:
        source: Any = io.StringIO(text_or_path)
    else:
        source = os.fspath(text_or_path)
    options: Dict[str, Any] = {
        "dtype": {"episode": "int64", "seed": "uint64", **{c: "string" for c in _TEXT_COLUMNS}},
        "keep_default_na": False,
        "na_values": [""],
    }
    # pandas 3 reads floats to the last bit by default (and deprecates the option)
    if int(pd.__version__.split(".")[0]) < 3:
        options["float_precision"] = "round_trip"
    df: "pandas.DataFrame" = pd.read_csv(source, **options)
    for c in _TEXT_COLUMNS:
        df[c] = df[c].fillna("").astype(object)
    return df


def campaign_batch(
    scenario_text: str,
    dispersions_text: Optional[str],
    seed: int,
    episodes: Sequence[int],
    jobs: int = 1,
) -> str:
    """The episode table (CSV text) of ``episodes`` of one campaign: the
    task a Dask worker runs (the GIL is released while it flies)."""
    return _rdv.campaign_csv(scenario_text, dispersions_text, seed, list(episodes), jobs)


def campaign(
    scenario: "Union[Scenario, os.PathLike[str], str, None]" = None,
    dispersions: "Union[os.PathLike[str], str, None]" = None,
    episodes: int = 100,
    seed: int = 1,
    client: Any = None,
    batch_size: Optional[int] = None,
    jobs: int = 0,
) -> "pandas.DataFrame":
    """Flies episodes ``0..episodes`` of the campaign of ``seed``: one row
    per episode (the columns of ``rdv campaign``'s table, docs/campaign.md).

    ``scenario``: a :class:`Scenario` or a path (default: the built-in
    straight scenario). ``dispersions``: a path or TOML text (default: the
    file ``rdv campaign --print-dispersions`` writes for the scenario).
    Without ``client`` the episodes fly on ``jobs`` threads here (0: one per
    core); with a ``dask.distributed.Client`` they are mapped in batches of
    ``batch_size`` (default: four batches per worker thread) onto its
    workers. The rows are the same bits either way, wall-clock columns aside.
    """
    import pandas as pd

    if not (isinstance(episodes, int) and 1 <= episodes <= 1_000_000_000):
        raise _rdv.ScenarioError(f"episodes={episodes!r} is invalid: allowed 1 to 1000000000")
    text = _scenario_text(scenario)
    disp = _dispersions_text(dispersions)
    if client is None:
        return read_table(campaign_batch(text, disp, seed, range(episodes), jobs))
    threads = max(1, sum(client.nthreads().values()))
    size = batch_size or max(1, math.ceil(episodes / (4 * threads)))
    batches = [list(range(i, min(i + size, episodes))) for i in range(0, episodes, size)]
    n = len(batches)
    futures = client.map(
        campaign_batch, [text] * n, [disp] * n, [seed] * n, batches, [1] * n, pure=False
    )
    frames = [read_table(t) for t in client.gather(futures)]
    return pd.concat(frames).sort_values("episode").reset_index(drop=True)


def default_dispersions(scenario: "Union[Scenario, os.PathLike[str], str, None]" = None) -> str:
    """The complete default dispersion file for ``scenario`` (the text of
    ``rdv campaign --print-dispersions``)."""
    return _rdv.default_dispersions(_scenario_text(scenario))
