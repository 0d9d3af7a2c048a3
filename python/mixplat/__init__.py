"""mixplat from Python: the mixed-platoon simulator's experiments, a step API like
SUMO's TraCI, and control laws written in Python.

Whole experiments go through the library's own TOML loader and runners, so a scenario
is a TOML file or a dict of the same keys (see ``scenarios/`` and ``docs/model.md``):

>>> import mixplat
>>> res = mixplat.study(n=3, scenario="braking", alphabet="PL", seed=1)
>>> sorted(res.tables)
['configs', 'vehicles']
>>> len(res.configs["config"])
4

Tables are pandas DataFrames when pandas is installed, else dicts of numpy arrays (or
of lists without numpy). Errors in the input raise :class:`MixplatError` (a
``ValueError``) whose ``key`` names the field, with the message ``mixplat validate``
prints.
"""

from __future__ import annotations

import os
from typing import Any, Dict, Mapping, Optional, Protocol

from . import _native
from ._native import (
    Beacon,
    ConfigError,
    ControlInputs,
    EgoState,
    MixplatError,
    RadarTarget,
    RunError,
    SetupError,
)

try:  # optional: tables as numpy arrays
    import numpy as _np
except ImportError:  # pragma: no cover - exercised only without numpy
    _np = None

try:  # optional: tables as DataFrames
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised only without pandas
    _pd = None

__all__ = [
    "Beacon",
    "Controller",
    "ConfigError",
    "ControlInputs",
    "EgoState",
    "MixplatError",
    "Platoon",
    "RadarTarget",
    "Result",
    "Ring",
    "RunError",
    "SetupError",
    "resolve",
    "ring",
    "run",
    "study",
]


class Controller(Protocol):
    """What ``Platoon(..., laws={i: law})`` accepts: any object with these methods
    (``equilibrium_gap`` and the ``letter`` attribute are optional).

    - ``data_needs()``: the data the law reads, names among ``radar``,
      ``predecessor_beacon``, ``leader_beacon``, ``follower_beacon`` (a list of names or
      a dict of booleans); only those beacons reach it.
    - ``desired_acceleration(inputs)``: the acceleration [m/s²] for this tick from a
      :class:`ControlInputs` (the simulator bounds it, then the powertrain lags it).
    - ``equilibrium_gap(speed)``: the gap [m] it holds at a constant speed, where the run
      starts it (default: the gap of the built-in law its letter names).
    - ``letter``: one character broadcast in its beacons (default ``?``); the egoLeader
      election still follows the configuration string.

    An exception raised inside stops the run; ``run_until`` / ``finish`` raise it.
    """

    def data_needs(self) -> Any:
        """The data the law reads."""

    def desired_acceleration(self, inputs: ControlInputs) -> float:
        """The acceleration for this tick [m/s²]."""


def _table(columns: Dict[str, list]) -> Any:
    """A column table as a DataFrame, else a dict of numpy arrays, else of lists."""
    if _pd is not None:
        return _pd.DataFrame(columns)
    return _arrays(columns)


def _arrays(columns: Dict[str, list]) -> Dict[str, Any]:
    if _np is None:
        return dict(columns)
    return {name: _np.asarray(values) for name, values in columns.items()}


class Result:
    """What :func:`run` (and :func:`study`, :func:`ring`) returns.

    Attributes:
        kind: the scenario's ``kind`` (``"braking"``, ``"ring"``, ``"campaign"``, …).
        name: its ``name``.
        report: the text ``mixplat run`` prints (the study's table, the ring's runs…).
        files: the files written into ``out`` (empty without ``out``).
        tables: every CSV the run produced, by name (``configs``, ``vehicles``,
            ``runs``, ``volatility``, ``trace``, ``worst_cases``, …); also readable as
            attributes (``result.configs``).
    """

    def __init__(self, raw: Mapping[str, Any]):
        self.kind: str = raw["kind"]
        self.name: str = raw["name"]
        self.report: str = raw["report"]
        self.files = list(raw["files"])
        self.tables: Dict[str, Any] = {k: _table(v) for k, v in raw["tables"].items()}

    def __getattr__(self, name: str) -> Any:
        tables = self.__dict__.get("tables", {})
        if name in tables:
            return tables[name]
        raise AttributeError(
            f"{type(self).__name__} of kind {self.__dict__.get('kind')!r} has no table "
            f"{name!r} (tables: {', '.join(sorted(tables))})"
        )

    def __repr__(self) -> str:
        return f"<mixplat.Result kind={self.kind!r} name={self.name!r} tables={sorted(self.tables)}>"


def _scenario(scenario: Any) -> Any:
    if isinstance(scenario, Mapping):
        return dict(scenario)
    return os.fspath(scenario)


def _overrides(set: Optional[Mapping[str, Any]]) -> Optional[Dict[str, Any]]:
    return None if set is None else dict(set)


def run(
    scenario: Any,
    out: Optional[os.PathLike] = None,
    set: Optional[Mapping[str, Any]] = None,
) -> Result:
    """Runs a scenario as ``mixplat run`` (or ``mixplat sweep`` for campaigns) does.

    Args:
        scenario: a path to a TOML file, or a dict of the same keys (``{"kind":
            "braking", "n": 4, "alphabet": "PLG", "controllers": {"acc": {...}}}``).
        out: the folder for the outputs (CSV files and figures, as the command line
            writes them); ``None`` runs in a scratch folder, draws no figure and keeps
            nothing but the returned tables.
        set: keys to override, as ``mixplat run FILE --set key=value`` does:
            ``{"warmup_s": 30, "grid.seeds": [1], "lane_change.model": "mobil"}``
            (dotted key paths; values int, float, str, bool, list or dict). The file is
            not changed; each override is checked like the file's keys, and an error
            names it (``set["warmup_s"]``).

    The run releases the GIL (other Python threads go on). Ctrl-C stops it between
    runs (a long ring run between slices) and raises KeyboardInterrupt; an ``out``
    folder then holds only whole chunks, from which the same call resumes (a library
    experiment's kind, such as ``beacon_loss``, runs to its end first). Same scenario,
    same seed: the same tables, bit for bit.

    Raises:
        ConfigError: the loader rejected the scenario (``key`` names the field).
        RunError: a run could not complete.
    """
    target = None if out is None else os.fspath(out)
    return Result(_native.run(_scenario(scenario), target, _overrides(set)))


def resolve(scenario: Any, set: Optional[Mapping[str, Any]] = None) -> str:
    """The scenario validated and with every key spelled out, as TOML text (what
    ``mixplat validate --resolved`` prints), with the overrides ``set`` (see
    :func:`run`) applied."""
    return _native.resolve(_scenario(scenario), _overrides(set))


def _with_scenario(doc: Dict[str, Any], scenario: Any) -> None:
    """``scenario``: the kind (``"braking"``), or the manoeuvre's table with its kind
    (``{"kind": "braking", "deceleration": 6.0}``, as the set-up spells it)."""
    if isinstance(scenario, str):
        doc["kind"] = scenario
        return
    table = dict(scenario)
    if "kind" not in table:
        raise SetupError("`scenario`: a scenario table needs its `kind` (\"braking\" or \"sinusoidal\")")
    doc["kind"] = table.pop("kind")
    if table:
        doc["scenario"] = table


def _with_comm(doc: Dict[str, Any], comm: Any) -> None:
    if comm is None:
        return
    if isinstance(comm, str):
        table = dict(doc.get("comm", {}))
        table["mode"] = comm
        doc["comm"] = table
    else:
        doc["comm"] = dict(comm)


def study(
    n: int = 4,
    scenario: str = "braking",
    alphabet: str = "PLG",
    comm: Any = "plexe",
    seed: int = 1,
    configs: Optional[list] = None,
    out: Optional[os.PathLike] = None,
    laws: Any = None,
    **keys: Any,
) -> Result:
    """The single-platoon study: every configuration of ``n`` vehicles over
    ``alphabet`` (or just ``configs``) with their homogeneous baselines, in the
    ``scenario`` (``"braking"`` or ``"sinusoidal"``, or the manoeuvre's table with its
    kind: ``{"kind": "braking", "deceleration": 6.0}``). Any other key of an experiment
    file may be given (``cruise_speed_kmh=90``, ``controllers={"acc": {"headway_s":
    1.0}}``…). ``comm`` is the mode (``"plexe"``, ``"perfect"``) or the whole ``[comm]``
    table. Tables: ``configs`` and ``vehicles`` (the CSV files of the same names).

    ``laws``: a callable ``laws(config, vehicle)`` asked for every follower of every run
    (the baselines too) that returns a Python law (see :class:`Controller`) to run there
    instead of the built-in one, or None; e.g. ``lambda c, i: MyLaw() if c[i] == "A"
    else None`` studies a new law in the ACC's place. The runs still spread over the
    cores, taking the GIL in turn for the Python calls. Ctrl-C stops the study between
    runs (KeyboardInterrupt)."""
    doc: Dict[str, Any] = {"seed": seed, **keys}
    _with_scenario(doc, scenario)
    if configs is not None:
        doc["configs"] = list(configs)
    else:
        doc["n"] = n
        doc["alphabet"] = alphabet
    _with_comm(doc, comm)
    if laws is not None:
        target = None if out is None else os.fspath(out)
        return Result(_native.study_with_laws(doc, laws, target))
    return run(doc, out)


def ring(composition: str = "acc", out: Optional[os.PathLike] = None, **keys: Any) -> Result:
    """One ring-road run (``kind = "ring"``): ``composition`` (``"acc"``, ``"eidm"``, or
    a platoon follower law with ``n`` and ``r``) and any key of a ring file
    (``density_per_km=20``, ``length_m=1000``, ``lane_change={"model": "mobil"}``…).
    Tables: ``runs`` and ``volatility`` (and ``trace`` with ``output={"trace": True}``)."""
    return run({"kind": "ring", "composition": composition, **keys}, out)


class _SteppedRun:
    """What :class:`Platoon` and :class:`Ring` share: the clock and ``run_until``."""

    _sim: Any

    @property
    def time(self) -> float:
        """Time of the last event run [s]."""
        return self._sim.time

    @property
    def finished(self) -> bool:
        """Whether the run is over (end rule, collision or failed law)."""
        return self._sim.finished

    def run_until(self, t: float) -> None:
        """Runs every event up to and including ``t`` [s] (a control tick at t moves the
        vehicles to t + dt). Releases the GIL unless a Python law runs; Ctrl-C stops it."""
        self._sim.run_until(float(t))


class Platoon(_SteppedRun):
    """One single-platoon run stepped like SUMO's TraCI.

    >>> p = mixplat.Platoon("-PLG", scenario="braking", comm="plexe", seed=1)
    >>> p.run_until(4.0)
    >>> (p.state()["v"] * 3.6).round(6).tolist()   # speeds, V0 first [km/h]
    [100.0, 100.0, 100.0, 100.0]
    >>> p.set_leader_speed(20.0)
    >>> p.run_until(4.5)
    >>> bool(p.state()["v"][0] < 100 / 3.6)
    True
    >>> metrics = p.finish()
    >>> metrics["collision"] is None
    True

    ``scenario`` is the kind or the manoeuvre's table with its kind
    (``{"kind": "braking", "deceleration": 6.0}``). ``laws={2: law}`` runs a Python law
    for follower 2 (an object with
    ``data_needs()`` and ``desired_acceleration(inputs)``, see :class:`ControlInputs`);
    an exception inside it stops the run and is raised from ``run_until`` / ``finish``.
    Any other key of an experiment file may be given (``cruise_speed_kmh=90``…).
    Stepping changes nothing: any sequence of ``run_until`` calls, then ``finish()``,
    gives the run of :func:`run`, bit for bit.
    """

    def __init__(
        self,
        config: str,
        scenario: str = "braking",
        comm: Any = "plexe",
        seed: int = 1,
        laws: Optional[Mapping[int, Any]] = None,
        **keys: Any,
    ):
        doc: Dict[str, Any] = {"configs": [config], "seed": seed, **keys}
        _with_scenario(doc, scenario)
        _with_comm(doc, comm)
        self._sim = _native.Platoon(doc, None if laws is None else dict(laws))

    @property
    def config(self) -> str:
        """The configuration, V0 first."""
        return self._sim.config

    def state(self) -> Dict[str, Any]:
        """``{x, v, a, u, gap}``: position, speed, acceleration, command and gap to the
        predecessor (NaN for V0) per vehicle, V0 first, as numpy arrays (lists without
        numpy)."""
        return _arrays(self._sim.state())

    def set_leader_acceleration(self, acceleration: float) -> None:
        """V0 commands ``acceleration`` [m/s²] from the next tick on (until the
        scenario's next instruction for V0, e.g. braking's start)."""
        self._sim.set_leader_acceleration(float(acceleration))

    def set_leader_speed(self, speed: float) -> None:
        """V0's cruise control holds ``speed`` [m/s] from the next tick on (until the
        scenario's next instruction for V0)."""
        self._sim.set_leader_speed(float(speed))

    def finish(self) -> Dict[str, Any]:
        """Runs what is left; the run's metrics: ``end_time_s``, ``steps``,
        ``max_total_gap``, ``collision`` (None or a dict) and a ``vehicles`` table
        (``max_abs_acc``, ``max_acc``, ``min_gap`` over the metric window, beacons and
        data ages, GSBL's δ)."""
        raw = self._sim.finish()
        raw["vehicles"] = _table(raw["vehicles"])
        return raw

    def run(self) -> Dict[str, Any]:
        """The whole run at once: :meth:`finish`."""
        return self.finish()


class Ring(_SteppedRun):
    """One ring-road run stepped from Python: ``Ring(composition="eidm",
    density_per_km=30, length_m=2000)`` (any key of a ``kind = "ring"`` file).

    ``laws``: a callable asked once for every automated vehicle (single ACC vehicles and
    platoon members) with ``{"id", "kind", "platoon", "index", "desired_speed"}``; it
    returns a Python law (see :class:`Controller`) to run instead of the built-in one, or
    None. The vehicle keeps its kind (its letter in the outputs) and its start."""

    def __init__(self, composition: str = "acc", laws: Any = None, **keys: Any):
        doc = {"kind": "ring", "composition": composition, **keys}
        self._sim = _native.Ring(doc, laws)

    def state(self) -> Dict[str, Any]:
        """``{x, lane, v, gap, kind, lane_changes}`` per vehicle id: ring position in
        [0, L), lane (0 rightmost), speed, gap to the vehicle ahead in its lane (inf when
        alone), law letter, lane changes so far."""
        return _arrays(self._sim.state())

    def lane_changes(self) -> Dict[str, int]:
        """Lane changes of the run so far: ``{left, right, evaluations}``."""
        return self._sim.lane_changes()

    def finish(self) -> Dict[str, Any]:
        """Runs what is left; the outcome: throughput, mean speed, volatility, lane
        changes and a ``vehicles`` table. Ctrl-C stops it as it stops ``run_until`` (the
        run stays where it is)."""
        raw = self._sim.finish()
        raw["vehicles"] = _table(raw["vehicles"])
        return raw
