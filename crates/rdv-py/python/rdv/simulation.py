"""Closed-loop flights: the plan flown by rdv's onboard loop through turbulence,
shear and gusts against the truth simulator (the same Rust code as ``rdv simulate``).
"""

from __future__ import annotations

import json
import os
from typing import TYPE_CHECKING, Any, Dict, List, Optional

import numpy as np
import numpy.typing as npt

from . import _rdv

if TYPE_CHECKING:  # pragma: no cover
    from . import Scenario

#: A float64 numpy array.
Array = npt.NDArray[np.float64]


class Simulation:
    """A simulated flight: numpy arrays of the flown and planned signals at the
    control rate, the replans, the plans flown, and the summary (``rdv simulate``'s).

    ``state`` and ``wind`` hold one array per field of the ``/sim/state`` and
    ``/sim/wind`` log messages (``t``, ``height``, ``plan_height``, ``e_y``,
    ``airspeed``, ``u1`` ... ; ``north`` ... ``estimate_down``), so a column has
    the same name here, in the MCAP log and in Foxglove.
    """

    def __init__(self, native: Any, scenario: "Optional[Scenario]" = None) -> None:
        data = native.data()
        self._native = native
        self.scenario = scenario
        self.state: Dict[str, Array] = dict(data["state"])
        self.wind: Dict[str, Array] = dict(data["wind"])
        #: Time of each sample [s].
        self.t: Array = self.state["t"]
        #: True UAV position (north, east, down) [m], one row per sample.
        self.uav_position: Array = np.asarray(data["uav_position"], dtype=np.float64)
        #: True UGV position (north, east, 0) [m], one row per sample.
        self.ugv_position: Array = np.asarray(data["ugv_position"], dtype=np.float64)
        #: One record per replan (``t``, ``status``, ``iterations``, ``decrement``,
        #: ``cost``, ``used``, ``deadline_missed``, ``solve_time_s``).
        self.replans: List[Dict[str, Any]] = list(data["replans"])
        #: The plans flown, in order: ``{"t": when it took over [s], "path": (n, 3) NED [m]}``.
        self.plans: List[Dict[str, Any]] = list(data["plans"])
        self._summary: Dict[str, Any] = dict(data["summary"])

    @property
    def outcome(self) -> str:
        """``landed``, ``missed`` or ``aborted`` (a go-around: safe)."""
        return str(self._summary["outcome"])

    @property
    def reason(self) -> str:
        """Why the flight ended as it did, in words."""
        return str(self._summary["reason"])

    @property
    def touchdown(self) -> Optional[Dict[str, float]]:
        """Touchdown time from ``t_m`` [s] and errors (``e_x_m``, ``e_y_m``, ``e_chi_deg``,
        ``e_v_mps``, ``sink_rate_mps``, ``relative_speed_mps``), or None (aborted)."""
        t = self._summary.get("touchdown")
        return None if t is None else dict(t)

    def summary(self) -> Dict[str, Any]:
        """The summary of ``rdv simulate --summary-json``, as a dictionary."""
        return dict(json.loads(json.dumps(self._summary)))

    def to_mcap(self, path: "os.PathLike[str] | str", timing: bool = False) -> None:
        """Writes the MCAP log (as ``rdv simulate --out``; ``timing`` as ``--log-timing``)."""
        self._native.to_mcap(os.fspath(path), bool(timing))

    def __repr__(self) -> str:
        return f"Simulation(outcome={self.outcome!r}, samples={len(self.t)}, replans={len(self.replans)})"


def simulate(
    scenario: "Scenario",
    kaggr: float = 0.5,
    turbulence: Optional[str] = None,
    w20: Optional[float] = None,
    shear: Optional[str] = None,
    seed: Optional[int] = None,
    replan: Optional[str] = None,
    replan_steps: Optional[int] = None,
    replan_period: Optional[float] = None,
    replan_deadline: Optional[float] = None,
    threads: int = 1,
) -> Simulation:
    """Flies ``scenario`` at aggressiveness index ``kaggr`` in closed loop (GIL released).

    Each argument left at None keeps the scenario's ``[simulation]`` / ``[onboard]``
    value: ``turbulence`` (``none``, ``light``, ``moderate``, ``severe``), ``w20``
    (wind at 20 ft [m/s], instead of a level), ``shear`` (``log``, ``none``),
    ``seed``, ``replan`` (``real_time``, ``full``, ``off``), ``replan_steps``
    (Newton steps of a real-time replan), ``replan_period`` [s],
    ``replan_deadline`` [s] (wall clock: makes the run depend on the machine).
    The same inputs and seed give the same flight, on any ``threads``.
    Raises :class:`rdv.ScenarioError` naming the parameter on bad input.
    """
    native = _rdv.simulate(
        scenario.to_toml(),
        float(kaggr),
        turbulence,
        w20,
        shear,
        seed,
        replan,
        replan_steps,
        replan_period,
        replan_deadline,
        int(threads),
    )
    return Simulation(native, scenario)
