"""Paper-style figures of rdv solutions (needs matplotlib: ``pip install "rdv[plot]"``)."""

from __future__ import annotations

from typing import Any, Callable, Optional, Sequence

import numpy as np

from . import Simulation, Solution


def _plt() -> Any:
    # the backend is the caller's: a notebook's, a desktop's, or Agg chosen by the script
    import matplotlib.pyplot as plt

    return plt


def _limits(sol: Solution) -> dict[str, float]:
    """The solution's scenario limits; a solution without a scenario cannot be plotted truthfully."""
    if sol.scenario is None:
        raise ValueError(
            "this solution has no scenario, so its bounds are unknown: solve it with rdv.solve "
            "or read it with rdv.read_mcap (which restores the log's scenario)"
        )
    return sol.scenario.limits


def _bounds(sol: Solution) -> dict[str, tuple[float, float]]:
    lim = _limits(sol)
    return {
        "gamma": (lim["flight_path_min_deg"], lim["flight_path_max_deg"]),
        "u1": (0.0, lim["thrust_max_n"]),
        "u3": (-lim["lift_coefficient_max"], lim["lift_coefficient_max"]),
        "n": (lim["load_factor_min"], lim["load_factor_max"]),
    }


def plot_sweep(sols: Sequence[Solution], title: str = "") -> Any:
    """The paper's six panels (-e_z, e_v, e_gamma, u1, u3, load factor; bounds dashed), one line per solution."""
    plt = _plt()
    fig, axes = plt.subplots(3, 2, figsize=(11, 9), sharex=True)
    b = _bounds(sols[0])
    panels: list[tuple[str, Callable[[Solution], Any], Optional[tuple[float, float]]]] = [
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


def plot_lateral(sols: Sequence[Solution], a_max: Optional[float] = None, title: str = "") -> Any:
    """Lateral panels for a turn: e_y, roll, and the UGV's acceleration against its friction circle
    (radius ``a_max`` [m/s^2], by default the scenario's ``limits.ugv_accel_max_m_s2``)."""
    plt = _plt()
    lim = _limits(sols[0])
    if a_max is None:
        a_max = float(lim["ugv_accel_max_m_s2"])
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
    roll_max = lim["roll_max_deg"]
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


def plot_simulation(sim: Simulation, title: str = "") -> Any:
    """A closed-loop flight in six panels: flown vs planned height, cross-track
    error (flown vs planned), airspeed, inputs, wind components (true and
    estimated), replan solve times; the touchdown (or the go-around) marked."""
    plt = _plt()
    fig, axes = plt.subplots(3, 2, figsize=(12, 9), sharex=True)
    st, wi, t = sim.state, sim.wind, sim.t
    ax = axes[0][0]
    ax.plot(t, st["height"], label="flown")
    ax.plot(t, st["plan_height"], "--", label="plan")
    ax.set_title("height [m]", fontsize=10)
    ax = axes[0][1]
    ax.plot(t, st["e_y"], label="flown")
    ax.plot(t, st["plan_e_y"], "--", label="plan")
    ax.set_title("cross-track error e_y [m]", fontsize=10)
    ax = axes[1][0]
    ax.plot(t, st["airspeed"])
    ax.set_title("airspeed [m/s]", fontsize=10)
    ax = axes[1][1]
    for name, label in (("u1", "thrust u1 [N]"), ("u3", "lift coefficient u3 [-]"), ("u4", "UGV accel. u4 [m/s^2]")):
        ax.plot(t, st[name], label=label)
    ax.plot(t, np.degrees(st["u2"]), label="roll rate u2 [deg/s]")
    ax.set_title("inputs", fontsize=10)
    ax = axes[2][0]
    for axis in ("north", "east", "down"):
        (line,) = ax.plot(t, wi[axis], lw=0.8, label=f"{axis} (true)")
        ax.plot(t, wi[f"estimate_{axis}"], "--", color=line.get_color(), lw=1.0, label=f"{axis} (estimate)")
    ax.set_title("wind at the UAV [m/s, NED]", fontsize=10)
    ax = axes[2][1]
    times = [(r["t"], r.get("solve_time_s")) for r in sim.replans]
    times = [(tt, 1e3 * s) for tt, s in times if s is not None]
    if times:
        ax.plot(*zip(*times), ".", ms=3)
    ax.set_title("replan solve time [ms]", fontsize=10)
    touchdown = sim.touchdown
    tm = sim.scenario.t_m if sim.scenario is not None else 0.0
    for a in axes.flat:
        a.grid(alpha=0.3)
        if touchdown is not None:
            a.axvline(tm + touchdown["time_s"], color="k", lw=0.8, ls=":")
        elif sim.summary().get("go_around_time_s") is not None:
            a.axvline(sim.summary()["go_around_time_s"], color="r", lw=0.8, ls=":")
    for a in (axes[0][0], axes[0][1], axes[1][1], axes[2][0]):
        a.legend(fontsize=7)
    for a in axes[-1]:
        a.set_xlabel("t [s]")
    fig.suptitle(title or f"{sim.outcome}: {sim.reason}", fontsize=11)
    fig.tight_layout()
    return fig


__all__ = ["plot_solution", "plot_sweep", "plot_path_3d", "plot_lateral", "plot_simulation"]


def plot_campaign(
    df: Any,
    by: Optional[str] = None,
    box: "tuple[float, float]" = (0.5, 0.5),
    bins: int = 5,
    title: str = "",
) -> Any:
    """A campaign's figure (``df`` from :func:`rdv.campaign` or
    :func:`rdv.read_table`): the touchdowns in the UGV's frame (``e_x``
    along its course, ``e_y`` across) with the touchdown box ``box`` =
    (``e_x``, ``e_y``) tolerances in m drawn (the default ``[touchdown]``
    ones); histograms of the position and speed errors; and, with ``by`` a
    column (for example ``w20_m_s``), the landing rate against it with 95 %
    Wilson intervals (``bins`` bins of equal count, or one per value when it
    takes at most ``bins`` values)."""
    from . import _rdv

    plt = _plt()
    panels = 4 if by else 3
    fig, ax = plt.subplots(1, panels, figsize=(4.2 * panels, 4.0))
    colours = {"landed": "tab:green", "aborted": "tab:orange", "missed": "tab:red"}
    touched = df[df["e_x_m"].notna()]
    for outcome, colour in colours.items():
        t = touched[touched["outcome"] == outcome]
        # an abort (or a miss with no touchdown) has no point: say how many
        total = int((df["outcome"] == outcome).sum())
        label = f"{outcome}: {total}" + ("" if len(t) == total else f" ({len(t)} touched down)")
        ax[0].scatter(t["e_y_m"], t["e_x_m"], s=8, color=colour, label=label)
    bx, by_ = box
    ax[0].plot([-by_, by_, by_, -by_, -by_], [-bx, -bx, bx, bx, -bx], "k--", lw=1, label="touchdown box")
    ax[0].set_xlabel("e_y: across the UGV's course [m]")
    ax[0].set_ylabel("e_x: along the UGV's course [m]")
    ax[0].set_aspect("equal", adjustable="datalim")
    ax[0].legend(fontsize=7)
    ax[1].hist(touched["position_error_m"], bins=30, color="tab:blue")
    ax[1].set_xlabel("touchdown position error [m]")
    ax[1].set_ylabel("episodes")
    ax[2].hist(touched["e_v_m_s"], bins=30, color="tab:purple")
    ax[2].set_xlabel("touchdown speed error e_v [m/s]")
    if by:
        values = df[by].to_numpy(dtype=float)
        distinct = np.unique(values)
        if len(distinct) <= bins:
            groups = [values == v for v in distinct]
            centres = list(distinct)
        else:
            edges = np.quantile(values, np.linspace(0.0, 1.0, bins + 1))
            index = np.clip(np.searchsorted(edges, values, side="right") - 1, 0, bins - 1)
            groups = [index == i for i in range(bins)]
            centres = [float(np.median(values[g])) if g.any() else np.nan for g in groups]
        landed = (df["outcome"] == "landed").to_numpy()
        rate, lo, hi = [], [], []
        for g in groups:
            n, k = int(g.sum()), int((landed & g).sum())
            w_lo, w_hi = _rdv.wilson(k, n)
            rate.append(k / n if n else np.nan)
            lo.append(w_lo)
            hi.append(w_hi)
        r = np.array(rate)
        ax[3].errorbar(centres, 100 * r, yerr=[100 * (r - np.array(lo)), 100 * (np.array(hi) - r)], fmt="o-", capsize=3)
        ax[3].set_xlabel(by)
        ax[3].set_ylabel("landed [%] (95 % Wilson interval)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig
