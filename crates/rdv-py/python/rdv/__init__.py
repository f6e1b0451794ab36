"""rdv: optimal rendezvous trajectories of a fixed-wing UAV landing on a moving
ground vehicle in wind, from Python (the same Rust code as the ``rdv`` CLI).

>>> import rdv
>>> sol = rdv.solve(rdv.Scenario.default(), kaggr=0.5)
>>> sol.summary()["status"]
'converged'
"""

from __future__ import annotations

import json
import os
from typing import Any, Dict, List, Optional, Sequence

import numpy as np
import numpy.typing as npt

from . import _rdv
from ._rdv import ScenarioError
from .simulation import Simulation, simulate
from .campaigns import campaign, default_dispersions, read_table

#: A float64 numpy array.
Array = npt.NDArray[np.float64]

__all__ = [
    "Scenario",
    "Solution",
    "ScenarioError",
    "Summary",
    "Simulation",
    "solve",
    "simulate",
    "campaign",
    "default_dispersions",
    "read_table",
    "sweep",
    "read_mcap",
    "certify",
    "STATE_NAMES",
    "INPUT_NAMES",
    "CONSTRAINT_NAMES",
]

#: State names, in the order of docs/model.md §4 (the columns of ``Solution.x``).
STATE_NAMES: "tuple[str, ...]" = tuple(_rdv.STATE_NAMES)
#: Input names, in the order of docs/model.md §4 (the columns of ``Solution.u``).
INPUT_NAMES: "tuple[str, ...]" = tuple(_rdv.INPUT_NAMES)
#: Constraint names (the keys of ``Solution.constraint_margins``).
CONSTRAINT_NAMES: "tuple[str, ...]" = tuple(_rdv.CONSTRAINT_NAMES)


class Scenario:
    """A scenario file (TOML), validated on construction."""

    def __init__(self, text: str, origin: str = "scenario") -> None:
        self._text = text
        self._params: Dict[str, Any] = _rdv.parse_scenario(text, origin)

    @classmethod
    def load(cls, path: "os.PathLike[str] | str") -> "Scenario":
        """Reads a scenario file: :class:`FileNotFoundError` if there is none,
        :class:`ScenarioError` (a ``ValueError``) if it is not a valid scenario."""
        return cls(_rdv.read_scenario_text(os.fspath(path)), str(path))

    @classmethod
    def default(cls) -> "Scenario":
        """The built-in straight-line scenario (the CLI's default)."""
        return cls.builtin("straight")

    @classmethod
    def builtin(cls, name: str) -> "Scenario":
        """A built-in scenario: ``straight`` or ``turn90``."""
        return cls(_rdv.builtin_scenario(name), f"built-in {name}")

    @classmethod
    def from_toml(cls, text: str) -> "Scenario":
        """A scenario from TOML text."""
        return cls(text)

    def to_toml(self) -> str:
        """The scenario's TOML text (as given)."""
        return self._text

    def params(self) -> Dict[str, Any]:
        """Every parameter, as nested dictionaries keyed like the file."""
        return dict(json.loads(json.dumps(self._params)))

    @property
    def name(self) -> str:
        """Short name."""
        return str(self._params["name"])

    @property
    def dt(self) -> float:
        """Time step [s]."""
        return float(self._params["grid"]["dt_s"])

    @property
    def t_m(self) -> float:
        """Manoeuvre start [s]."""
        return float(self._params["manoeuvre"]["start_time_s"])

    @property
    def s_f(self) -> float:
        """Longest descent distance [m]."""
        return float(self._params["manoeuvre"]["descent_distance_max_m"])

    @property
    def v0(self) -> float:
        """Cruise speed [m/s]."""
        return float(self._params["manoeuvre"]["cruise_speed_m_s"])

    @property
    def v_f(self) -> float:
        """Touch-down speed [m/s]."""
        return float(self._params["manoeuvre"]["final_speed_m_s"])

    @property
    def glide_airspeed(self) -> float:
        """Airspeed of k_aggr = 1's zero-thrust glide [m/s] (default v_max, model.md §7)."""
        m = self._params["manoeuvre"]
        return float(m.get("glide_airspeed_m_s", self._params["limits"]["airspeed_max_m_s"]))

    @property
    def desired_speed(self) -> str:
        """The desired speed's rule: "descent" (model.md §7, the default),
        "road_limited" (never above the road's speed limit) or
        "vehicle_limited" (that, and the UAV leading or trailing the UGV
        where the UGV's speed is not flyable; docs/model.md §7)."""
        return str(self._params["manoeuvre"].get("desired_speed", "descent"))

    @property
    def wind(self) -> "tuple[float, float, float]":
        """Wind (north, east, down) [m/s]."""
        w = self._params["wind"]
        return (float(w["north_m_s"]), float(w["east_m_s"]), float(w["down_m_s"]))

    @property
    def initial_height(self) -> float:
        """Initial UAV height above ground [m]."""
        return -float(self._params["uav_initial"]["down_m"])

    @property
    def limits(self) -> Dict[str, float]:
        """The ``[limits]`` section."""
        return dict(self._params["limits"])

    def __repr__(self) -> str:
        return f"Scenario({self.name!r})"


class Summary(Dict[str, Any]):
    """A solve's summary: the CLI's summary JSON as a dictionary, printed
    (``str``/``print``) as ``rdv solve`` prints it, in words."""

    def __str__(self) -> str:
        return str(_rdv.summary_text(json.dumps(dict(self)))).rstrip("\n")


class Solution:
    """A trajectory: arrays over the knots (numpy, float64) and the run summary."""

    def __init__(self, data: Dict[str, Any], native: Any = None, scenario: Optional[Scenario] = None) -> None:
        self._native = native
        self.scenario = scenario
        self.t: Array = _vector(data["t"])
        self.x: Array = _matrix(data["x"], len(STATE_NAMES))
        self.u: Array = _matrix(data["u"], len(INPUT_NAMES))
        self.uav_position: Array = _matrix(data["uav_position"], 3)
        self.ugv_position: Array = _matrix(data["ugv_position"], 3)
        self.airspeed: Array = _vector(data["airspeed"])
        self.load_factor: Array = _vector(data["load_factor"])
        self.crab_angle: Array = _vector(data["crab_angle"])
        self.constraint_margins: Dict[str, Array] = {k: _vector(v) for k, v in data["margins"].items()}
        self.iterations: List[Dict[str, Any]] = list(data["iterations"])
        self._summary: Dict[str, Any] = dict(data["summary"])

    def state(self, name: str) -> Array:
        """A state column by its model.md §4 name (``e_x`` ... ``s_G``)."""
        if name not in STATE_NAMES:
            raise KeyError(f"unknown state {name!r}: allowed {', '.join(STATE_NAMES)}")
        return self.x[:, STATE_NAMES.index(name)]

    def input(self, name: str) -> Array:
        """An input column by its model.md §4 name (``u1`` ... ``u4``)."""
        if name not in INPUT_NAMES:
            raise KeyError(f"unknown input {name!r}: allowed {', '.join(INPUT_NAMES)}")
        return self.u[:, INPUT_NAMES.index(name)]

    @property
    def status(self) -> str:
        """Solver status (``converged``, ``iteration_limit``, ...)."""
        return str(self._summary["status"])

    @property
    def converged(self) -> bool:
        """Whether the solver converged."""
        return bool(self._summary["converged"])

    @property
    def cost(self) -> float:
        """The model.md §6 objective (barrier excluded)."""
        return float(self._summary["cost"])

    @property
    def kaggr(self) -> float:
        """Aggressiveness index."""
        return float(self._summary["kaggr"])

    @property
    def rendezvous_time(self) -> Optional[float]:
        """Time from ``t_m`` to rendezvous [s], or None."""
        v = self._summary["rendezvous_time_s"]
        return None if v is None else float(v)

    @property
    def predicted_rendezvous_time(self) -> float:
        """``T_r,d`` of model.md §7 [s]."""
        return float(self._summary["predicted_rendezvous_time_s"])

    @property
    def certificate(self) -> Optional[Dict[str, Any]]:
        """The optimality certificate made with the solve (``solve(..., certify=True)``
        or ``polish=True``), or None; :func:`certify` makes one for any solution."""
        c = self._summary.get("certificate")
        return None if c is None else dict(c)

    @property
    def polish(self) -> Optional[Dict[str, Any]]:
        """The SQP polish report (``solve(..., polish=True)``), or None."""
        p = self._summary.get("polish")
        return None if p is None else dict(p)

    def summary(self) -> Summary:
        """The CLI's summary JSON, as a dictionary (a copy) that prints as
        ``rdv solve``'s summary: ``print(sol.summary())``."""
        return Summary(json.loads(json.dumps(self._summary)))

    def to_mcap(self, path: "os.PathLike[str] | str") -> None:
        """Writes the MCAP log (as ``rdv solve --out`` does)."""
        if self._native is None:
            raise ScenarioError("this solution was read from a log; copy that file instead")
        self._native.to_mcap(os.fspath(path))

    def __repr__(self) -> str:
        return f"Solution(kaggr={self.kaggr}, status={self.status!r}, cost={self.cost:.6g}, knots={len(self.t)})"


def _vector(v: Any) -> Array:
    return np.asarray(v, dtype=np.float64)


def _matrix(rows: Any, cols: int) -> Array:
    a = np.asarray(rows, dtype=np.float64)
    return a.reshape(len(a), cols)


def solve(
    scenario: Scenario,
    kaggr: float = 0.5,
    dt: Optional[float] = None,
    max_iter: Optional[int] = None,
    max_time: Optional[float] = None,
    polish: bool = False,
    certify: bool = False,
    threads: int = 0,
) -> Solution:
    """Solves ``scenario`` at aggressiveness index ``kaggr`` (the GIL is released while solving).

    ``threads``: threads for the solver's per-knot work, 0 for one per core
    (the solution is the same to the last bit on any number).

    With ``polish``, the solution is polished by SQP on the hard-constrained
    problem and certified (``Solution.polish``, ``Solution.certificate``);
    with ``certify`` only certified. Raises :class:`ScenarioError` (a
    ``ValueError``) on bad input, with the CLI's message.
    """
    native = _rdv.solve(
        scenario.to_toml(), float(kaggr), dt, max_iter, max_time, bool(polish), bool(certify), int(threads)
    )
    return Solution(native.data(), native, scenario)


def sweep(scenario: Scenario, kaggrs: Sequence[float]) -> List[Solution]:
    """One solution per aggressiveness index."""
    return [solve(scenario, k) for k in kaggrs]


def read_mcap(path: "os.PathLike[str] | str") -> Solution:
    """Reads an MCAP log written by ``rdv solve`` (or ``Solution.to_mcap``),
    with its scenario restored from the log's ``scenario.toml`` attachment:
    :class:`FileNotFoundError` if there is no such file, :class:`ScenarioError`
    if it is not an rdv log."""
    data = _rdv.read_mcap(os.fspath(path))
    scenario = Scenario(data["scenario_text"], f"{path} (its scenario.toml)")
    return Solution(data, None, scenario)


def certify(source: "Solution | os.PathLike[str] | str") -> Dict[str, Any]:
    """The optimality certificate (as ``rdv certify``) of a solution, or of the
    trajectory in an MCAP log written by rdv: ``verdict`` (``certified_local_optimum``,
    ``feasible_not_certified``, ``infeasible``), ``reasons``, ``violations``,
    ``stationarity``, ``second_order``."""
    if isinstance(source, Solution):
        if source._native is None:
            raise ScenarioError("this solution was read from a log: certify the log's path instead")
        return dict(source._native.certify())
    return dict(_rdv.certify_mcap(os.fspath(source)))

