"""Type stubs of the mixplat package (see the docstrings in ``__init__.py``)."""

import os
from typing import Any, Callable, Dict, List, Mapping, Optional, Protocol, Union

Table = Any  # a pandas.DataFrame, else Dict[str, numpy.ndarray], else Dict[str, list]
Scenario = Union[str, "os.PathLike[str]", Mapping[str, Any]]

class MixplatError(ValueError):
    """Input the simulator rejects; ``key`` is the dotted field path or None."""

    key: Optional[str]

class ConfigError(MixplatError):
    """A scenario rejected by the TOML loader."""

    location: str

class SetupError(MixplatError):
    """A set-up that cannot run."""

class RunError(RuntimeError):
    """A run that could not complete (a non-finite law output, an I/O error)."""

class EgoState:
    """The vehicle's own state at the start of the step."""

    position: float
    speed: float
    acceleration: float
    command: float
    length: float

class RadarTarget:
    """The radar's reading of the vehicle ahead."""

    gap: float
    speed: float

class Beacon:
    """The latest beacon received from a neighbour."""

    sender: int
    sent_at_s: float
    age_s: float
    position: float
    speed: float
    acceleration: float
    command: float
    controller: str
    length: float
    sequence: int

class ControlInputs:
    """Everything a law may read in one control tick."""

    time_s: float
    dt_s: float
    ego: EgoState
    radar: Optional[RadarTarget]
    predecessor: Optional[Beacon]
    leader: Optional[Beacon]
    follower: Optional[Beacon]

class Controller(Protocol):
    """What ``Platoon(..., laws={i: law})`` accepts (``equilibrium_gap`` and
    ``letter`` are optional)."""

    def data_needs(self) -> Union[Mapping[str, bool], List[str]]:
        """Names among ``radar``, ``predecessor_beacon``, ``leader_beacon``,
        ``follower_beacon`` (a dict of booleans or a list of names)."""
        ...
    def desired_acceleration(self, inputs: ControlInputs) -> float: ...

class Result:
    kind: str
    name: str
    report: str
    files: List[str]
    tables: Dict[str, Table]
    def __getattr__(self, name: str) -> Table: ...

def run(
    scenario: Scenario,
    out: Optional["os.PathLike[str]"] = ...,
    set: Optional[Mapping[str, Any]] = ...,
) -> Result: ...
def resolve(scenario: Scenario, set: Optional[Mapping[str, Any]] = ...) -> str: ...
def study(
    n: int = ...,
    scenario: Union[str, Mapping[str, Any]] = ...,
    alphabet: str = ...,
    comm: Union[str, Mapping[str, Any]] = ...,
    seed: int = ...,
    configs: Optional[List[str]] = ...,
    out: Optional["os.PathLike[str]"] = ...,
    laws: Optional[Callable[[str, int], Optional[Controller]]] = ...,
    **keys: Any,
) -> Result: ...
def ring(composition: str = ..., out: Optional["os.PathLike[str]"] = ..., **keys: Any) -> Result: ...

class _SteppedRun:
    @property
    def time(self) -> float: ...
    @property
    def finished(self) -> bool: ...
    def run_until(self, t: float) -> None: ...

class Platoon(_SteppedRun):
    def __init__(
        self,
        config: str,
        scenario: Union[str, Mapping[str, Any]] = ...,
        comm: Union[str, Mapping[str, Any]] = ...,
        seed: int = ...,
        laws: Optional[Mapping[int, Controller]] = ...,
        **keys: Any,
    ) -> None: ...
    @property
    def config(self) -> str: ...
    def state(self) -> Dict[str, Any]: ...
    def set_leader_acceleration(self, acceleration: float) -> None: ...
    def set_leader_speed(self, speed: float) -> None: ...
    def finish(self) -> Dict[str, Any]: ...
    def run(self) -> Dict[str, Any]: ...

class Ring(_SteppedRun):
    def __init__(
        self,
        composition: str = ...,
        laws: Optional[Callable[[Dict[str, Any]], Optional[Controller]]] = ...,
        **keys: Any,
    ) -> None: ...
    def state(self) -> Dict[str, Any]: ...
    def lane_changes(self) -> Dict[str, int]: ...
    def finish(self) -> Dict[str, Any]: ...
