"""Paper-style figures of rdv solutions (needs matplotlib: ``pip install "rdv[plot]"``)."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from . import Solution


def _plt() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _bounds(sol: Solution) -> dict[str, tuple[float, float]]:
    lim = sol.scenario.limits if sol.scenario is not None else {}
    return {
        "gamma": (lim.get("flight_path_min_deg", -6.0), lim.get("flight_path_max_deg", 10.0)),
        "u1": (0.0, lim.get("thrust_max_n", 2.0)),
        "u3": (-lim.get("lift_coefficient_max", 0.7), lim.get("lift_coefficient_max", 0.7)),
        "n": (lim.get("load_factor_min", 0.95), lim.get("load_factor_max", 1.05)),
    }


def plot_sweep(sols: Sequence[Solution], title: str = "") -> Any:
    """The paper's six panels (-e_z, e_v, e_gamma, u1, u3, load factor; bounds dashed), one line per solution."""
    plt = _plt()
    fig, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    b = _bounds(sols[0])
    panels = [
        ("height -e_z [m]", lambda s: -s.state("e_z"), None),
        ("speed error e_v [m/s]", lambda s: s.state("e_v"), None),
        ("flight path angle [deg]", lambda s: np.degrees(s.state("e_gamma")), b["gamma"]),
        ("thrust u1 [N]", lambda s: s.input("u1"), b["u1"]),
        ("lift coefficient u3 [-]", lambda s: s.input("u3"), b["u3"]),
        ("load factor [-]", lambda s: s.load_factor, b["n"]),
    ]
    for s in sols:
        for ax, (_, f, _) in zip(axes.flat, panels):
            ax.plot(s.t, f(s), lw=1.2, label=f"k_aggr = {s.kaggr:g}")
    for ax, (name, _, bound) in zip(axes.flat, panels):
        ax.set_title(name, fontsize=10)
        ax.grid(alpha=0.3)
        for v in bound or ():
            ax.axhline(v, ls="--", color="k", lw=0.8)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    axes[0][0].legend(fontsize=8)
    fig.suptitle(title or "rdv solution")
    fig.tight_layout()
    return fig


def plot_solution(sol: Solution, title: str = "") -> Any:
    """The paper's six panels for one solution."""
    return plot_sweep([sol], title or f"k_aggr = {sol.kaggr:g}, {sol.status}")


def plot_path_3d(sols: Sequence[Solution], title: str = "") -> Any:
    """Both vehicles' paths in 3D (east, north, height)."""
    plt = _plt()
    fig = plt.figure(figsize=(9, 7))
    ax = fig.add_subplot(projection="3d")
    for s in sols:
        p = s.uav_position
        ax.plot(p[:, 1], p[:, 0], -p[:, 2], lw=1.2, label=f"UAV, k_aggr = {s.kaggr:g}")
    g = sols[0].ugv_position
    ax.plot(g[:, 1], g[:, 0], 0 * g[:, 0], "k--", lw=1.0, label="UGV")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.set_zlabel("height [m]")
    ax.legend(fontsize=8)
    ax.set_title(title or "paths")
    return fig


def plot_lateral(sols: Sequence[Solution], a_max: float = 3.0, title: str = "") -> Any:
    """Lateral panels for a turn: e_y, roll, and the UGV's acceleration against its friction circle."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(9, 9), sharex=True)
    for s in sols:
        label = f"k_aggr = {s.kaggr:g}"
        axes[0].plot(s.t, s.state("e_y"), label=label)
        axes[1].plot(s.t, np.degrees(s.state("e_phi")), label=label)
        # |a| = sqrt(u4^2 + a_lat^2) from the friction-circle margin: c = |a|^2 / a_max^2 - 1
        margin = s.constraint_margins["friction_circle"]
        axes[2].plot(s.t, a_max * np.sqrt(np.clip(1.0 - margin, 0.0, None)), label=label)
    axes[0].set_title("lateral error e_y [m]", fontsize=10)
    axes[1].set_title("roll [deg]", fontsize=10)
    roll_max = sols[0].scenario.limits.get("roll_max_deg", 24.0) if sols[0].scenario else 24.0
    for v in (-roll_max, roll_max):
        axes[1].axhline(v, ls="--", color="k", lw=0.8)
    axes[2].set_title("UGV acceleration magnitude [m/s^2] (friction circle dashed)", fontsize=10)
    axes[2].axhline(a_max, ls="--", color="k", lw=0.8)
    axes[2].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title or "lateral motion")
    fig.tight_layout()
    return fig


__all__ = ["plot_solution", "plot_sweep", "plot_path_3d", "plot_lateral"]
