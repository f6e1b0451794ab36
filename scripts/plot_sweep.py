#!/usr/bin/env python3
"""Paper-style six-panel figure (-e_z, e_v, e_gamma, u1, u3, load factor;
bounds dashed) from the MCAP logs of an `rdv sweep --out-dir DIR`.

    python3 scripts/plot_sweep.py DIR OUT.png      (needs: pip install mcap matplotlib)
"""

import json
import math
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from mcap.reader import make_reader  # noqa: E402


def load(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        rows = [json.loads(m.data) for _, _, m in reader.iter_messages(topics=["/rdv/state"])]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    return rows, json.loads(meta["rdv.run"]["summary"])


def main(directory, out):
    runs = sorted(pathlib.Path(directory).glob("*.mcap"))
    fig, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    panels = [
        ("height -e_z [m]", lambda r: -r["e_z"], None),
        ("speed error e_v [m/s]", lambda r: r["e_v"], None),
        ("flight path angle [deg]", lambda r: math.degrees(r["e_gamma"]), (-6.0, 10.0)),
        ("thrust u1 [N]", lambda r: r["u1"], (0.0, 2.0)),
        ("lift coefficient u3 [-]", lambda r: r["u3"], (-0.7, 0.7)),
        ("load factor [-]", lambda r: r["load_factor"], (0.95, 1.05)),
    ]
    for path in runs:
        rows, summary = load(path)
        t = [r["t"] for r in rows]
        label = f"k_aggr = {summary['kaggr']}"
        for ax, (_, f, _) in zip(axes.flat, panels):
            ax.plot(t, [f(r) for r in rows], label=label, lw=1.2)
    for ax, (title, _, bounds) in zip(axes.flat, panels):
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        if bounds:
            for b in bounds:
                ax.axhline(b, ls="--", color="k", lw=0.8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(f"rdv: {summary['scenario']} scenario, one trajectory per k_aggr")
    fig.tight_layout()
    fig.savefig(out, dpi=90)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
