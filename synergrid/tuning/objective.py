"""From a flat parameter vector to a cost: named parameters and batched simulations.

:class:`ParameterSpace` names the p tuned parameters and their ranges, and turns an
(n, p) swarm into the ``params=`` dictionary of :func:`synergrid.simulate.simulate`, so
that tuning the PSSs of two generators, a synergetic controller and an SVC damping
controller together is one call.  A name is a parameter key of :mod:`synergrid.keys`:

* ``"<table>.<column>[<row>]"`` — one row (1-based) of a case table, e.g.
  ``"pss_con.K[2]"``; the other rows keep the case's values;
* any other kind — passed to the engine as it is: ``"pss3.K"`` (the PSS of machine 3),
  ``"exc_con.KA"`` (every exciter), and the controller parameters ``"syn2.alpha"`` etc.
  as the controllers register them.

Names are kept in their canonical spelling (``str(ParamKey.parse(name))``).

``ties`` make one tuned value drive further names (docs/theory.md §10 P2: T3 = T1, T4 = T2).

:class:`SimulationObjective` scores a whole swarm as ONE batched simulation of the same
case and scenario with an objective of :mod:`synergrid.analysis.objectives`;
:class:`SumObjective` adds several (scenarios, operating points) with weights, and the
executors run its parts side by side.
"""

from __future__ import annotations

import json
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from synergrid import _toml
from synergrid._io import write_atomic
from synergrid.errors import ParamKeyError
from synergrid.keys import ROW, ParamKey, by_device, parse_device, parse_param
from synergrid.tuning.errors import TuningError

#: Search ranges proposed in docs/theory.md §6 [A], per controller kind (the ``params``
#: prefix of synergrid.control: ``pss``, ``syn``, ``svcd``) and tunable parameter.
DEFAULT_RANGES: dict[str, dict[str, tuple[float, float]]] = {
    "pss": {"K": (0.1, 100.0), "Tw": (0.5, 20.0), "T1": (0.01, 1.5), "T2": (0.01, 1.5),
            "T3": (0.01, 1.5), "T4": (0.01, 1.5)},
    "syn": {"alpha": (1.0, 70.0), "K": (0.01, 2.0), "kc": (0.5, 10.0),
            "gamma1": (0.1, 120.0), "gamma2": (0.1, 120.0)},
    "svcd": {"KS": (0.1, 100.0), "Tws": (1.0, 10.0), "T1": (0.01, 10.0), "T2": (0.01, 10.0)},
}


class ParameterSpace:
    """Names and [min, max] ranges of the tuned parameters, in the order of the vector.

    Parameters
    ----------
    ranges : name -> (min, max), in vector order.
    ties : name -> tuned name whose value it copies (not tuned itself).
    fixed : name -> value held constant in every run (e.g. the gains of controllers not
        being tuned).
    """

    def __init__(self, ranges: Mapping[str, Sequence[float]],
                 ties: Mapping[str, str] | None = None,
                 fixed: Mapping[str, float] | None = None):
        self.names = [str(tuning_key(k)) for k in ranges]
        if not self.names:
            raise TuningError("no parameters to tune")
        self.bounds = np.array([_range(k, v) for k, v in ranges.items()], dtype=float)
        self.ties = {str(tuning_key(k)): str(tuning_key(v)) for k, v in (ties or {}).items()}
        self.fixed = {str(tuning_key(k)): float(v) for k, v in (fixed or {}).items()}
        for name, source in self.ties.items():
            if source not in self.names:
                raise TuningError(f"tie {name} = {source}: {source} is not a tuned parameter")
            if name in self.names:
                raise TuningError(f"{name} is both tuned and tied to {source}")

    def __len__(self) -> int:
        return len(self.names)

    def __repr__(self) -> str:
        return f"ParameterSpace({', '.join(self.names)})"

    def params(self, X: np.ndarray, case=None) -> dict[str, np.ndarray]:
        """The ``params=`` dictionary of ``simulate`` for the rows of ``X`` (n, p).

        Row names (``table.col[row]``) need the ``case`` for the rows not tuned.
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != len(self.names):
            raise TuningError(f"a parameter vector has {X.shape[1]} entries; the space has "
                              f"{len(self.names)} ({', '.join(self.names)})")
        n = X.shape[0]
        values = {name: X[:, j] for j, name in enumerate(self.names)}
        values.update({name: values[src] for name, src in self.ties.items()})
        values.update({name: np.full(n, v) for name, v in self.fixed.items()})
        return engine_params(values, case)

    def as_dict(self, x: Sequence[float]) -> dict[str, float]:
        """One parameter vector as {name: value}, ties and fixed values included."""
        x = np.asarray(x, dtype=float).ravel()
        d = {name: float(v) for name, v in zip(self.names, x)}
        d.update({name: d[src] for name, src in self.ties.items()})
        d.update(self.fixed)
        return d

    # ------------------------------------------------------------------ construction
    @classmethod
    def for_controllers(cls, controllers: Sequence[str],
                        ranges: Mapping[str, Sequence[float]] | None = None,
                        ties: Mapping[str, str] | None = None,
                        fixed: Mapping[str, float] | None = None) -> "ParameterSpace":
        """The space of named controllers (``"pss2"``, ``"syn3"``, ...).

        ``ranges`` may name ``"<kind>.<param>"`` (every listed controller of that kind) or
        ``"<device>.<param>"`` (one controller).  For a controller whose kind or device
        appears in ``ranges``, exactly the parameters named there are tuned; otherwise
        every parameter of :data:`DEFAULT_RANGES` with its docs/theory.md §6 range.
        """
        given = {tuning_key(k): v for k, v in (ranges or {}).items()}
        out: dict[str, Sequence[float]] = {}
        for dev in controllers:
            kind = controller_device(dev).prefix
            own = {k.name: v for k, v in given.items() if k.head in (kind, dev)}
            own.update({k.name: v for k, v in given.items() if k.head == dev})
            if not own:
                if kind not in DEFAULT_RANGES:
                    raise TuningError(f"controller {dev!r}: no default ranges for kind {kind!r} "
                                      f"(known: {', '.join(DEFAULT_RANGES)}); give its ranges "
                                      "in the bounds file")
                own = dict(DEFAULT_RANGES[kind])
            for param, rng in own.items():
                out[f"{dev}.{param}"] = rng
        owners = set(controllers) | {controller_device(d).prefix for d in controllers}
        unused = [str(k) for k in given if k.head not in owners]
        if unused:
            raise TuningError(f"bounds for {', '.join(unused)} match none of the controllers "
                              f"{', '.join(controllers)}")
        return cls(out, ties, fixed)

    @classmethod
    def from_file(cls, path: str | Path,
                  controllers: Sequence[str] | None = None) -> "ParameterSpace":
        """Read a bounds file (TOML or JSON): tables ``bounds`` (name = [min, max]) and the
        optional ``ties`` (name = tuned name) and ``fixed`` (name = value).

        With ``controllers`` the names are resolved as in :meth:`for_controllers`.
        """
        data = _read_mapping(path)
        unknown = set(data) - {"bounds", "ties", "fixed"}
        if unknown or not isinstance(data.get("bounds", {}), dict):
            raise TuningError(f"{path}: expected the tables [bounds], [ties], [fixed]; "
                              f"got {', '.join(sorted(unknown)) or 'a non-table bounds'}")
        try:
            if controllers:
                return cls.for_controllers(controllers, data.get("bounds"), data.get("ties"),
                                           data.get("fixed"))
            return cls(data.get("bounds", {}), data.get("ties"), data.get("fixed"))
        except TuningError as exc:
            raise TuningError(f"{path}: {exc}") from None


def tuning_key(name) -> ParamKey:
    """``name`` as a parameter key (:func:`synergrid.keys.parse_param`); a TuningError
    naming it and the grammar if it is none."""
    try:
        return parse_param(name)
    except ParamKeyError as exc:
        raise TuningError(str(exc)) from None


def controller_device(name: str) -> ParamKey:
    """A controller named by device, a kind and a number (``pss2``, ``syn3``,
    ``svcd101``); a TuningError otherwise."""
    try:
        return parse_device(name, numbered=True)
    except ParamKeyError:
        raise TuningError(f"controller {name!r}: expected a kind and a machine number, "
                          f"e.g. pss2 or syn3") from None


#: Integrator and step of every objective, for tuning and for the comparisons alike.  At
#: this step J has converged: halving it changes the chapter-3 SMIB J (exciter only, PSS,
#: synergetic, with and without the SVC) by at most 0.1 %, where the scenario files' 10 ms
#: (PST's default) gives 0.414 instead of 0.350 for the synergetic controller and loses
#: synchronism with the SVC (tests/test_tuning_objective.py).
METHOD, DT = "rk4", 5e-4
#: The integrators a run may be given (:func:`synergrid.simulate.simulate`'s methods).
METHODS = ("pst", "rk4", "heun", "radau")


@dataclass(frozen=True)
class Integrator:
    """The integrator of a run: ``method``, radau's relative tolerance ``rtol`` (None: its
    default, :data:`synergrid.engine.radau.DEFAULT_RTOL`; radau only) and ``dt``: the step
    of an explicit method, the spacing of the recorded rows for radau (which takes steps
    of its own; None: the run's automatic choice, e.g. the CCT search's)."""

    method: str
    dt: float | None
    rtol: float | None = None

    def describe(self) -> str:
        """The integrator in words, as the study descriptions name it."""
        step = "the automatic step" if self.dt is None else f"{self.dt:g} s"
        if self.method != "radau":
            return f"{self.method} at {step}"
        from synergrid.engine.radau import DEFAULT_RTOL

        return (f"radau (rtol {self.rtol if self.rtol is not None else DEFAULT_RTOL:g}), "
                f"rows every {step.replace('the automatic step', 'the default spacing')}")

    def as_dict(self) -> dict:
        """Plain data (what a study's result.json records)."""
        return {"method": self.method, "dt": None if self.dt is None else float(self.dt),
                "rtol": None if self.rtol is None else float(self.rtol)}


#: What :func:`integrator` imposes (method, rtol, dt; None: each run's own) and the list
#: it records the integrators of the runs in.
_CHOSEN: ContextVar[tuple | None] = ContextVar("synergrid_integrator", default=None)


@contextmanager
def integrator(method: str | None = None, rtol: float | None = None,
               dt: float | None = None):
    """Record, and with ``method`` impose, the integrators of the runs inside the block.

    Every run that would take its default integrator (the objectives' :data:`METHOD`,
    the chapter-5 studies', the CCT searches') asks :func:`chosen`; within the block it
    takes ``method`` instead (``synergrid reproduce --method``), with ``rtol`` (radau
    only) and at ``dt`` (None: the run's own step for that method).  A run that keeps an
    integrator of its own (a search's cheaper one) still asks, with ``own=True``.  Yields
    the list of every :class:`Integrator` the runs took, each once, in order: what a
    study's result records.
    """
    check_integrator(method, rtol, dt)
    used: list[Integrator] = []
    token = _CHOSEN.set((method, rtol, dt, used))
    try:
        yield used
    finally:
        _CHOSEN.reset(token)


def check_integrator(method: str | None, rtol: float | None = None,
                     dt: float | None = None) -> None:
    """A :class:`~synergrid.tuning.errors.TuningError` naming the option unless ``method``
    is one of :data:`METHODS` (or None), ``rtol`` goes with radau and ``dt`` with a method,
    each > 0."""
    if method is not None and method not in METHODS:
        raise TuningError(f"unknown method {method!r}; one of {', '.join(METHODS)}")
    if rtol is not None and (method != "radau" or not rtol > 0):
        raise TuningError(f"--rtol must be > 0, and is an option of --method radau (got "
                          f"--rtol {rtol:g} with --method {method or 'of the study'})")
    if dt is not None and (method is None or not dt > 0):
        raise TuningError(f"--dt must be > 0, and goes with --method (got --dt {dt:g})")


def chosen(method: str = METHOD, dt: float | None = DT, rtol: float | None = None, *,
           explicit_dt: float | None = None, rows: float | None = None,
           own: bool = False) -> Integrator:
    """The integrator of a run whose default is ``method`` at ``dt`` (with ``rtol``):
    that one, unless :func:`integrator` imposes another.  An imposed method without a
    step of its own runs at the run's own ``explicit_dt`` if it is explicit, with its
    rows ``rows`` apart if it is radau (either None: ``dt``).  ``own``: the run keeps its
    own integrator whatever is imposed (it is only recorded)."""
    state = _CHOSEN.get()
    run = Integrator(method, dt, rtol)
    if state is None:
        return run
    m, r, step, used = state
    if m is not None and not own:
        base = rows if m == "radau" else explicit_dt
        run = Integrator(m, step if step is not None else base if base is not None else dt, r)
    if run not in used:
        used.append(run)
    return run


class SimulationObjective:
    """Cost of each row of a swarm: one batched simulation of ``case`` under ``scenario``.

    Parameters
    ----------
    case, scenario : what is simulated (the same for every particle).
    space : the :class:`ParameterSpace` mapping a row onto named parameters.
    cost : ``"ise"`` (eq. 3.70 / 3.76, :func:`~synergrid.analysis.objectives.ise`),
        ``"itae"`` (eq. 5.4 / 5.34) or a callable ``cost(result, **options) -> (B,)``
        (module level, so that worker processes can receive it).
    options : keyword arguments of the cost; ``t_final`` defaults to the scenario's end.
        The angle reference of ``"ise"`` is that of every comparison
        (:data:`synergrid.analysis.objectives.ANGLE_REFERENCE`, own angles).
    method, pst_compat : integrator and formulation of :func:`~synergrid.simulate.simulate`;
        None: :data:`METHOD`, the integrator of the comparisons, or the one
        :func:`integrator` imposes (:func:`chosen`; its rtol and step then replace
        ``rtol`` and ``dt``).
    rtol : radau's relative tolerance (None: its default; method radau only).
    dt : step in s (radau: the spacing of the rows), replacing the scenario's; :data:`DT`
        by default (None: the scenario's own step).
    controllers : controllers of :mod:`synergrid.control` attached to every run (their
        gains are the starting values; ``space`` names such as ``"syn1.alpha"`` vary them).
    models : machine model per machine number (``"one_axis"``, ...), as in ``build``.
    build_options : further keyword arguments of ``build`` (``op``, ``ignore``,
        ``torque``: what the CLI's case options give, :mod:`synergrid.cli.caseargs`).
    """

    def __init__(self, case, scenario, space: ParameterSpace, cost: str | Callable = "ise",
                 options: Mapping | None = None, method: str | None = None,
                 pst_compat: bool = False,
                 controllers: Sequence = (), models: Mapping[int, str] | None = None,
                 dt: float | None = DT, build_options: Mapping | None = None,
                 rtol: float | None = None):
        self.case = case
        self.build_options = dict(build_options or {})
        self.controllers = tuple(controllers)
        self.models = dict(models) if models else None
        if method is None:                  # the objectives' default, or the one imposed
            run = chosen(METHOD, scenario.dt if dt is None else dt, rtol)
            changed = run.dt != (scenario.dt if dt is None else dt)
            method, rtol = run.method, run.rtol
            dt = run.dt if dt is not None or changed else None
        self.scenario = (scenario if dt is None else scenario.with_dt(dt)).validate(case)
        self.space = space
        self.cost = cost
        self.options = {"t_final": scenario.t_end, **dict(options or {})}
        if cost == "itae":
            self.options.setdefault("case", case)
        self.method = method
        self.rtol = rtol
        self.pst_compat = pst_compat
        self._cost_fn()
        self._system = None

    def __call__(self, X: np.ndarray) -> np.ndarray:
        """(n,) costs of the (n, p) parameter vectors ``X``."""
        from synergrid.analysis.objectives import reads_bus_voltages, reads_signals

        cost = self._cost_fn()
        return cost(self.simulate(X, voltages=reads_bus_voltages(cost, self.options),
                                  signals=reads_signals(cost, self.options)),
                    **self.options)

    def simulate(self, X: np.ndarray | None, voltages: bool = True, signals: bool = True):
        """The batched Result of the rows of ``X`` (None: the case as it is, B = 1);
        ``voltages=False`` leaves the bus voltages unrecorded (NaN), ``signals=False`` the
        stage's signals too where the method is radau (its rows then cost no evaluation;
        the states and ``Result.integrals`` are kept)."""
        from synergrid.dynamics import build
        from synergrid.simulate import simulate

        if self._system is None:
            self._system = build(self.case, pst_compat=self.pst_compat,
                                 controllers=self.controllers, models=self.models,
                                 **self.build_options)
        params = None if X is None else self.space.params(X, self.case)
        return simulate(self._system, self.scenario, method=self.method, params=params,
                        progress=False, voltages=voltages, rtol=self.rtol,
                        signals=signals or self.method != "radau")

    def score_case(self) -> float:
        """J of the case's own parameter values (nothing overridden): the untuned reference."""
        return float(self._cost_fn()(self.simulate(None), **self.options)[0])

    def _cost_fn(self) -> Callable:
        from synergrid.analysis import objectives

        if callable(self.cost):
            return self.cost
        fn = {"ise": objectives.ise, "itae": objectives.itae}.get(self.cost)
        if fn is None:
            raise TuningError(f"unknown cost {self.cost!r}: 'ise', 'itae' or a function "
                              "of a Result")
        return fn

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_system": None}


class SumObjective:
    """sum_j w_j J_j(x): several objectives (scenarios, operating points) added up.

    ``parts`` is the list of (weight, objective); an executor evaluates the parts in
    parallel and adds them with these weights.
    """

    def __init__(self, parts: Sequence[tuple[float, Callable]]):
        self.parts = [(float(w), fn) for w, fn in parts]
        if not self.parts:
            raise TuningError("a SumObjective needs at least one part")

    def __call__(self, X: np.ndarray) -> np.ndarray:
        return sum(w * np.asarray(fn(X), dtype=float) for w, fn in self.parts)


def generator_controllers(devices: Sequence[str], space: ParameterSpace,
                          start: Mapping[str, float] | None = None, *, variant: str = "A",
                          output: str = "B") -> tuple:
    """Synergetic (``synN``) and sliding-mode (``smcN``) controllers of generator N to
    attach to every run, so that the ``space`` can vary their parameters.

    A parameter's starting value (used where it is not tuned, and in the untuned
    reference run) is taken from ``start`` (``"syn2.alpha": value``, e.g. a gains file),
    else from the space's fixed values, else the middle of its tuned range, else the
    controller's default.  Other device names are left out (PSSs are case tables).
    """
    from synergrid.control import SlidingModeExciterController, SynergeticExciterController

    kinds = {"syn": SynergeticExciterController, "smc": SlidingModeExciterController}
    per_device = starting_values(space, start)
    out = []
    for dev in devices:
        device = controller_device(dev)
        if device.prefix not in kinds:
            continue
        cls = kinds[device.prefix]
        gains = {k: float(v) for k, v in per_device.get(dev, {}).items() if k in cls.tunable}
        if "alpha" not in gains:
            raise TuningError(f"{dev}: alpha is neither tuned nor given a starting value")
        out.append(cls(machine=device.number, variant=variant, output=output, **gains))
    return tuple(out)


def starting_values(space: ParameterSpace,
                    start: Mapping[str, float] | None) -> dict[str, dict[str, float]]:
    """Per device, the starting value of each named parameter: from ``start``, else the
    space's fixed values, else the middle of its tuned range."""
    middle = {n: float(b.mean()) for n, b in zip(space.names, space.bounds)}
    values = {**middle, **space.fixed, **{k: float(v) for k, v in (start or {}).items()}}
    return by_device(values)[0]


def save_gains(path: str | Path, gains: Mapping[str, float], meta: Mapping | None = None) -> None:
    """Write tuned gains as TOML (``.toml``) or JSON (``.json``): a ``[params]`` table of
    name = value (the names of the ParameterSpace, readable by :func:`load_gains`) and an
    optional ``[tuning]`` table describing the run."""
    path = Path(path)
    data = {"params": {k: float(v) for k, v in gains.items()}, "tuning": dict(meta or {})}
    if path.suffix == ".json":
        text = json.dumps(data, indent=2) + "\n"
    elif path.suffix == ".toml":
        text = _toml.dumps(_toml_ready(data))
    else:
        raise TuningError(f"{path}: gains are written as .toml or .json")
    try:
        write_atomic(path, text)
    except OSError as exc:
        raise TuningError(f"cannot write {path}: {exc.strerror or exc}") from None


def load_gains(path: str | Path, case=None, batch: int = 1) -> dict[str, np.ndarray]:
    """Read a gains file written by :func:`save_gains` as the ``params=`` of ``simulate``
    (each value repeated ``batch`` times; row names need the ``case``)."""
    data = _read_mapping(path)
    gains = data.get("params")
    if not isinstance(gains, dict) or not gains:
        raise TuningError(f"{path}: no [params] table of name = value")
    try:
        values = {str(k): float(v) for k, v in gains.items()}
    except (TypeError, ValueError):
        raise TuningError(f"{path}: every entry of [params] must be a number") from None
    try:
        return engine_params({k: np.full(batch, v) for k, v in values.items()}, case)
    except TuningError as exc:
        raise TuningError(f"{path}: {exc}") from None


def engine_params(values: Mapping[str, np.ndarray], case=None) -> dict[str, np.ndarray]:
    """Named (n,) value columns as the ``params=`` of ``simulate``: row names
    ``table.col[row]`` are gathered into one (n, rows) array per table column, the other
    rows at the ``case``'s values; every other name is passed on unchanged."""
    out: dict[str, np.ndarray] = {}
    for name, column in values.items():
        parsed = tuning_key(name)
        if parsed.kind != ROW:
            out[name] = np.asarray(column, dtype=float)
            continue
        table, col, row = parsed.table, parsed.name, parsed.row
        key = f"{table}.{col}"
        if key not in out:
            out[key] = _table_column(case, table, col, len(column), name)
        if not 1 <= row <= out[key].shape[1]:
            raise TuningError(f"{name}: {table} has {out[key].shape[1]} rows, not row {row}")
        out[key][:, row - 1] = column
    return out


# ---------------------------------------------------------------------- helpers
def _range(name: str, value) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise TuningError(f"the range of {name} must be [min, max], got {value!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise TuningError(f"the range of {name} must be finite with min < max, "
                          f"got [{lo:g}, {hi:g}]")
    return lo, hi


def _table_column(case, table: str, col: str, n: int, name: str) -> np.ndarray:
    if case is None:
        raise TuningError(f"{name} names a table row; the case is needed to fill the other rows")
    if not case.has(table):
        raise TuningError(f"{name}: case {case.name} has no {table} table")
    try:
        column = np.asarray(case.table(table)[col], dtype=float)
    except (KeyError, AttributeError):
        raise TuningError(f"{name}: {table} has no column {col!r}") from None
    return np.tile(column, (n, 1))


def _read_mapping(path: str | Path) -> dict:
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise TuningError(f"cannot read {path}: {exc.strerror or exc}") from None
    try:
        if path.suffix == ".json":
            data = json.loads(text)
        else:
            data = _toml.loads(text)
    except ValueError as exc:
        raise TuningError(f"{path}: {exc}") from None
    if not isinstance(data, dict):
        raise TuningError(f"{path}: expected a table of tables")
    return data


def _toml_ready(value):
    """``value`` with numpy scalars as Python numbers, tuples as lists and anything TOML
    cannot hold (None, objects) as its text, ready for :func:`synergrid._toml.dumps`."""
    if isinstance(value, Mapping):
        return {str(k): _toml_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_toml_ready(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value)
    return str(value)
