"""Regenerates the figure set: ``python -m rdv.figures --out DIR``.

For each scenario: the six panels over the five ``k_aggr`` (``<name>_sweep.png``),
the 3D paths (``<name>_paths.png``) and, for the turn, the lateral panels.
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time
from typing import List, Optional

import matplotlib

from . import Scenario, solve
from .plot import plot_lateral, plot_path_3d, plot_sweep


def main(argv: Optional[List[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m rdv.figures", description=__doc__)
    ap.add_argument("--out", required=True, help="output directory")
    ap.add_argument("--scenarios", default="straight,turn90", help="comma-separated built-in scenarios")
    ap.add_argument("--kaggr", default="0,0.25,0.5,0.75,1", help="comma-separated aggressiveness indices")
    args = ap.parse_args(argv)
    matplotlib.use("Agg")  # files only: this script chooses its own backend
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    ks = [float(k) for k in args.kaggr.split(",")]
    names = args.scenarios.split(",")
    for i, name in enumerate(names):
        sols = []
        for j, k in enumerate(ks):
            start = time.perf_counter()
            print(f"[{i * len(ks) + j + 1}/{len(names) * len(ks)}] solving {name} at k_aggr = {k:g} ...", end=" ", flush=True)
            sols.append(solve(Scenario.builtin(name), k))
            print(f"{sols[-1].status} in {time.perf_counter() - start:.1f} s", flush=True)
        figs = {f"{name}_sweep.png": plot_sweep(sols, f"{name}: one trajectory per k_aggr"),
                f"{name}_paths.png": plot_path_3d(sols, f"{name}: paths")}
        if name == "turn90":
            figs[f"{name}_lateral.png"] = plot_lateral(sols, title=f"{name}: lateral motion")
        for fname, fig in figs.items():
            fig.savefig(out / fname, dpi=90)
            print(f"wrote {out / fname}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
