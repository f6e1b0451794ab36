"""Type stubs of the native module (rdv._rdv)."""

from os import PathLike
from typing import Sequence, Any, Dict, List, Optional, Tuple

STATE_NAMES: List[str]
INPUT_NAMES: List[str]
CONSTRAINT_NAMES: List[str]

class ScenarioError(ValueError):
    """Bad input: the message names the key, the value and the allowed range."""

class NativeSolution:
    def data(self) -> Dict[str, Any]: ...
    def certify(self) -> Dict[str, Any]: ...
    def to_mcap(self, path: "PathLike[str] | str") -> None: ...

class NativeSimulation:
    def data(self) -> Dict[str, Any]: ...
    def to_mcap(self, path: "PathLike[str] | str", timing: bool = False) -> None: ...

class Vehicles:
    """Both true vehicles of a scenario stepped by acceleration commands."""
    def __init__(self, text: str, turbulence: str | None = None, seed: int = 1) -> None: ...
    def advance(self, accel: Sequence[float], ugv_accel: float, duration: float) -> None: ...
    def state(self) -> Dict[str, Any]: ...

def simulate(
    text: str,
    kaggr: float,
    turbulence: Optional[str] = None,
    w20: Optional[float] = None,
    shear: Optional[str] = None,
    seed: Optional[int] = None,
    replan: Optional[str] = None,
    replan_steps: Optional[int] = None,
    replan_period: Optional[float] = None,
    replan_deadline: Optional[float] = None,
    threads: int = 1,
) -> NativeSimulation: ...
def campaign_csv(
    text: str,
    dispersions: Optional[str],
    seed: int,
    episodes: List[int],
    jobs: int = 0,
) -> str: ...
def default_dispersions(text: str) -> str: ...
def wilson(k: int, n: int) -> Tuple[float, float]: ...
def parse_scenario(text: str, origin: str) -> Dict[str, Any]: ...
def builtin_scenario(name: str) -> str: ...
def read_scenario_text(path: "PathLike[str] | str") -> str: ...
def solve(
    text: str,
    kaggr: float,
    dt: Optional[float] = None,
    max_iter: Optional[int] = None,
    max_time: Optional[float] = None,
    polish: bool = False,
    certify: bool = False,
    threads: int = 0,
) -> NativeSolution: ...
def read_mcap(path: "PathLike[str] | str") -> Dict[str, Any]: ...
def certify_mcap(path: "PathLike[str] | str") -> Dict[str, Any]: ...
def summary_text(json: str) -> str: ...
