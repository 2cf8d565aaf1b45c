"""Critical clearing time by batched bracketing (docs/analysis.md, "Critical clearing time").

A :class:`Fault` is a contingency: a three-phase fault applied at t = 0 from the operating
point, cleared after a duration tau by tripping the faulted line (or a named line), or by
removing it with nothing switched.  The critical clearing time is the longest tau for
which the system stays stable over the horizon.

Stability criterion (the engine's, :mod:`synergrid.engine.integrator`): a run is
unstable when a rotor angle leaves the centre of inertia (the infinite bus, if the case
has one) by more than ``angle_limit`` (default 180 degrees), or when it diverges
(non-finite state, |omega - 1| > 0.5, network solution failing), at any time up to the
horizon.

Search: every fault starts with the bracket [0, t_max] (tau = 0 is the undisturbed,
stable system).  Each iteration simulates ``candidates`` clearing times spread evenly
over every open bracket, for all faults at once, in ONE batched run
(:func:`synergrid.simulate.elementwise.simulate_each`: the elements are identical
systems, each with its own clearing time), and keeps the gap between the last stable
candidate below the first unstable one.  With 16 candidates the bracket shrinks 17-fold
per run: 1 ms out of 1 s in three runs, where a bisection needs ten.  ``candidates=1``
is that serial bisection.  If a stable candidate lies above an unstable one (the
stability region is not an interval), the first unstable one bounds the CCT and the
result says ``monotone=False``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

import numpy as np

from synergrid.errors import SimulationError

#: Largest step of a search (s), and h |lambda|_max of the automatic step: inside the
#: stability limits of the methods on the negative real axis (RK4 2.785, Heun 2).
MAX_DT = 0.01
STEP_FACTOR = {"rk4": 2.0, "heun": 1.4}
#: The integrators a search runs: the explicit ones of :data:`STEP_FACTOR` and radau
#: (error-controlled: ``dt`` is then only the spacing of the rows, :data:`MAX_DT` unless
#: given).
METHODS = (*STEP_FACTOR, "radau")


@dataclass(frozen=True)
class Fault:
    """A bolted (or ``impedance``, pu system base) three-phase fault at t = 0.

    ``line=(from, to[, circuit])`` with ``at`` (the faulted end, default ``from``): a
    fault on that line end, cleared by tripping the line.  ``bus``: a bus fault, cleared
    with nothing switched, or by tripping ``trip=(from, to[, circuit])``.
    """

    bus: int | None = None
    line: tuple | None = None
    at: int | None = None
    trip: tuple | None = None
    impedance: complex = 0j
    name: str = ""

    def __post_init__(self):
        if (self.bus is None) == (self.line is None):
            raise SimulationError("a Fault needs either bus= or line=")
        if self.line is not None and self.trip is not None:
            raise SimulationError("a line fault is cleared by tripping its own line; trip= is "
                                  "for bus faults")

    def events(self, t_clear: float) -> tuple:
        """The scenario events of this fault, cleared at ``t_clear`` (s)."""
        from synergrid.simulate.scenario import Event

        z = complex(self.impedance)
        if self.line is not None:
            return (Event(0.0, "fault", line=tuple(self.line), at=self.at, impedance=z),
                    Event(t_clear, "trip_line", line=tuple(self.line)))
        out = [Event(0.0, "fault", bus=self.bus, impedance=z),
               Event(t_clear, "clear_fault", bus=self.bus)]
        if self.trip is not None:
            out.append(Event(t_clear, "trip_line", line=tuple(self.trip)))
        return tuple(out)

    def describe(self) -> str:
        if self.name:
            return self.name
        if self.line is not None:
            at = self.at if self.at is not None else self.line[0]
            c = f":{self.line[2]}" if len(self.line) > 2 else ""
            return f"{self.line[0]}-{self.line[1]}{c}@{at}"
        if self.trip is not None:
            c = f":{self.trip[2]}" if len(self.trip) > 2 else ""
            return f"bus {self.bus}, trip {self.trip[0]}-{self.trip[1]}{c}"
        return f"bus {self.bus}"


def parse_fault(text: str) -> Fault:
    """A Fault from the CLI form: ``3-101@3`` (line 3-101, circuit 1, fault at bus 3,
    cleared by tripping it), ``3-101:2@3``, ``bus7`` (bus fault, cleared with nothing
    switched) or ``bus3/3-101:1`` (bus fault, cleared by tripping that line)."""
    line = r"(\d+)-(\d+)(?::(\d+))?"
    m = re.fullmatch(line + r"@(\d+)", text.strip())
    if m:
        f, t, c, at = m.groups()
        return Fault(line=(int(f), int(t), int(c or 1)), at=int(at), name=text.strip())
    m = re.fullmatch(r"bus\s*(\d+)(?:/" + line + ")?", text.strip())
    if m:
        b, f, t, c = m.groups()
        trip = (int(f), int(t), int(c or 1)) if f else None
        return Fault(bus=int(b), trip=trip, name=text.strip())
    raise SimulationError(f"fault {text!r}: expected FROM-TO[:CIRCUIT]@BUS (e.g. 3-101@3), "
                          "busN or busN/FROM-TO[:CIRCUIT]")


@dataclass
class FaultCCT:
    """The bracket of one fault: stable at ``t_stable``, unstable at ``t_unstable`` (s;
    ``inf`` when even ``t_max`` was stable).  ``runs`` batched runs, ``simulations``
    clearing times simulated for this fault; ``unstable_at`` (s) when the first unstable
    candidate lost stability."""

    fault: Fault
    t_stable: float
    t_unstable: float
    runs: int
    simulations: int
    monotone: bool = True
    unstable_at: float = float("nan")

    @property
    def cct(self) -> float:
        return self.t_stable


@dataclass
class CCTResult:
    """Critical clearing times of a list of faults, with how they were found."""

    faults: list[FaultCCT]
    criterion: str
    horizon: float
    dt: float
    method: str
    tol: float
    candidates: int
    runs: int
    seconds: float
    case: str = ""
    controllers: list[str] = field(default_factory=list)
    #: radau's relative tolerance (None: its default, or an explicit method)
    rtol: float | None = None

    def to_pandas(self):
        """One row per fault: bracket, CCT, runs and the search settings."""
        import pandas as pd
        return pd.DataFrame([{
            "fault": f.fault.describe(), "cct_s": f.cct, "t_stable_s": f.t_stable,
            "t_unstable_s": f.t_unstable, "monotone": f.monotone, "runs": f.runs,
            "simulations": f.simulations, "criterion": self.criterion,
            "horizon_s": self.horizon, "dt_s": self.dt, "method": self.method}
            for f in self.faults])


def critical_clearing_time(system_or_case, faults, *, tol: float = 1e-3,
                           t_max: float = 1.0, horizon: float = 5.0, dt: float | None = None,
                           method: str = "rk4", candidates: int = 16,
                           angle_limit: float = math.pi, controllers=(),
                           models: dict | None = None, progress: bool | None = None,
                           checkpoint=None, rtol: float | None = None) -> CCTResult:
    """The critical clearing time of every fault in ``faults`` (Fault objects or CLI strings).

    Parameters
    ----------
    system_or_case : a System of one parameter set, a Case or a built-in case name (built
        here with ``controllers`` and ``models``).
    tol : width (s) the bracket [t_stable, t_unstable] is narrowed to.
    t_max : longest clearing time tried (s).
    horizon : simulated time from the fault inception (s), at least t_max + 1 s.
    dt, method : requested step (s; None: :func:`automatic_step`) and integrator (``heun``,
        ``rk4`` or ``radau``, :data:`METHODS`; radau: ``dt`` is the spacing of the rows,
        None: :data:`MAX_DT`).
    rtol : radau's relative tolerance (None: its default; radau only).
    candidates : clearing times per fault per batched run (1 = serial bisection).
    angle_limit : rotor-angle distance from the centre of inertia (rad) that counts as
        loss of synchronism.
    progress : tqdm bar over simulated seconds (None: on a terminal).
    checkpoint : a JSON file: the brackets are written there (atomically) after every
        batched run, and a search started with an existing file continues from it (its
        settings must be the same).
    """
    import sys
    import time

    from synergrid.dynamics import System, build
    from synergrid.devices import machines as mac
    from synergrid.simulate.elementwise import simulate_each
    from synergrid.simulate.scenario import Scenario

    if not (tol > 0 and t_max > tol and candidates >= 1):
        raise SimulationError(f"cct: need tol > 0, t_max > tol and candidates >= 1 (got "
                              f"tol={tol}, t_max={t_max}, candidates={candidates})")
    if horizon < t_max + 1.0:
        raise SimulationError(f"cct: the horizon ({horizon} s) must be at least t_max + 1 s "
                              f"({t_max + 1.0} s) so that every cleared fault is watched")
    faults = [parse_fault(f) if isinstance(f, str) else f for f in faults]
    if not faults:
        raise SimulationError("cct: no faults given")
    started = time.perf_counter()
    if isinstance(system_or_case, System):
        base = system_or_case
        if controllers or models:
            raise SimulationError("cct: pass controllers= and models= to build(), or give a case")
    else:
        case = system_or_case
        if isinstance(case, str):
            from synergrid.case import load_case
            case = load_case(case)
        base = build(case, models=models, controllers=controllers)
    if base.batch_size != 1:
        raise SimulationError(f"cct: the system has {base.batch_size} parameter sets; give one")
    if method not in METHODS:
        raise SimulationError(f"cct: method {method!r}; one of {', '.join(METHODS)}")
    if rtol is not None and (method != "radau" or not rtol > 0):
        raise SimulationError(f"cct: rtol must be > 0 and goes with method radau (got "
                              f"rtol={rtol} with {method})")
    if dt is None:
        dt = MAX_DT if method == "radau" else automatic_step(base, method)
    for f in faults:  # every fault checked against the case before any run
        Scenario(t_end=horizon, dt=dt, events=f.events(0.5 * t_max)).validate(base.case)
    model_names = {int(n): mac.MODEL_NAMES[int(m)]
                   for n, m in zip(base.machine_numbers, base.models)}
    systems: dict[int, object] = {}

    def batch_system(n: int):
        if n not in systems:
            params = None if not base.params else \
                {k: np.repeat(np.asarray(v, dtype=float)[:1], n, axis=0)
                 for k, v in base.params.items()}
            s = build(base.case, base.op, models=model_names, controllers=base.controllers,
                      params=params, batch=None if params else n)
            s._networks = base._networks  # the reduced networks do not depend on the batch
            systems[n] = s
        return systems[n]

    settings = {"case": base.case.name, "faults": [f.describe() for f in faults], "tol": tol,
                "t_max": t_max, "horizon": horizon, "dt": dt, "method": method,
                "candidates": candidates, "angle_limit": angle_limit,
                "controllers": [c.key for c in base.controllers],
                **({} if rtol is None else {"rtol": rtol})}
    state = _resume(checkpoint, settings, len(faults), t_max)
    lo, hi, hi_tested, found = state["lo"], state["hi"], state["hi_tested"], state["found"]
    unstable_at, monotone = state["unstable_at"], state["monotone"]
    sims, runs_per = state["sims"], state["runs_per"]
    runs = int(state["runs"][0])
    bar = None
    if progress or (progress is None and sys.stderr.isatty()):
        from tqdm import tqdm
        bar = tqdm(unit="sim-s", file=sys.stderr, leave=False, desc="cct")
    while True:
        open_ = [k for k in range(len(faults)) if not _closed(lo[k], hi[k], hi_tested[k], tol)]
        if not open_:
            break
        times, owner = [], []
        for k in open_:
            t = _candidates(lo[k], hi[k], hi_tested[k], tol, candidates)
            times += list(t)
            owner += [k] * t.size
        scenarios = [Scenario(t_end=horizon, dt=dt, events=faults[k].events(float(t)))
                     for t, k in zip(times, owner)]
        if bar is not None:
            bar.reset(total=horizon)
        outcome = simulate_each(batch_system(len(scenarios)), scenarios, method=method,
                                angle_limit=angle_limit, progress=bar, rtol=rtol)
        runs += 1
        times, owner = np.array(times), np.array(owner)
        for k in open_:
            mine = owner == k
            t, ok, when = times[mine], outcome.stable[mine], outcome.t_stop[mine]
            sims[k] += t.size
            runs_per[k] += 1
            bad = np.flatnonzero(~ok)
            if bad.size == 0:
                lo[k] = t[-1]
            else:
                first = bad[0]
                if ok[first + 1:].any():
                    monotone[k] = False
                hi[k] = t[first]
                unstable_at[k] = when[first]
                found[k] = True
                lo[k] = t[first - 1] if first > 0 else lo[k]
            hi_tested[k] = True
        state["runs"][0] = runs
        if checkpoint is not None:
            _save(checkpoint, settings, state)
    if bar is not None:
        bar.close()
    rows = [FaultCCT(fault=f, t_stable=float(lo[k]),
                     t_unstable=float(hi[k]) if found[k] else math.inf, runs=int(runs_per[k]),
                     simulations=int(sims[k]), monotone=bool(monotone[k]),
                     unstable_at=float(unstable_at[k]))
            for k, f in enumerate(faults)]
    ref = "the infinite bus" if np.any(base.mac_p[0, :, mac.INF] != 0) else "the centre of inertia"
    criterion = (f"a rotor angle more than {math.degrees(angle_limit):g} deg from {ref}, or "
                 f"divergence, within {horizon:g} s of the fault")
    return CCTResult(faults=rows, criterion=criterion, horizon=horizon, dt=dt, method=method,
                     tol=tol, candidates=candidates, runs=runs,
                     seconds=time.perf_counter() - started, case=base.case.name,
                     controllers=[c.key for c in base.controllers], rtol=rtol)


_STATE = {"lo": float, "hi": float, "hi_tested": bool, "found": bool, "unstable_at": float,
          "monotone": bool, "sims": int, "runs_per": int, "runs": int}


def _resume(path, settings: dict, n: int, t_max: float) -> dict:
    """The search state: fresh, or read back from the checkpoint ``path``."""
    import json
    from pathlib import Path

    fresh = {"lo": np.zeros(n), "hi": np.full(n, float(t_max)),
             "hi_tested": np.zeros(n, dtype=bool), "found": np.zeros(n, dtype=bool),
             "unstable_at": np.full(n, np.nan), "monotone": np.ones(n, dtype=bool),
             "sims": np.zeros(n, dtype=int), "runs_per": np.zeros(n, dtype=int),
             "runs": np.zeros(1, dtype=int)}
    if path is None or not Path(path).is_file():
        return fresh
    try:
        saved = json.loads(Path(path).read_text())
        if saved["settings"] != json.loads(json.dumps(settings)):
            raise SimulationError(f"the checkpoint {path} is of another search (case, faults "
                                  "or settings differ); remove it or give another file")
        return {k: np.array([np.nan if v is None else v for v in saved["state"][k]],
                            dtype=kind) for k, kind in _STATE.items()}
    except (ValueError, KeyError, TypeError) as exc:
        raise SimulationError(f"the checkpoint {path} cannot be read: {exc}") from None


def _save(path, settings: dict, state: dict) -> None:
    """Write the search state through a temporary file renamed over ``path``."""
    import json

    from synergrid._io import write_atomic

    data = {"settings": settings,
            "state": {k: [None if isinstance(v, float) and math.isnan(v) else v
                          for v in state[k].tolist()] for k in _STATE}}
    write_atomic(path, json.dumps(data))


def automatic_step(system, method: str = "rk4") -> float:
    """The step (s) at which ``method`` follows the fastest mode of the linearisation at
    the operating point: min(:data:`MAX_DT`, STEP_FACTOR / |lambda|_max).  Fast loops (a
    synergetic controller's x3 loop through K_A, a firing-angle SVC) set it; a slower
    system gets :data:`MAX_DT`."""
    from synergrid.analysis.modal import linearise

    A = linearise(system).A
    fastest = float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0
    return MAX_DT if fastest == 0.0 else min(MAX_DT, STEP_FACTOR[method] / fastest)


def _closed(lo: float, hi: float, hi_tested: bool, tol: float) -> bool:
    """Done: t_max itself was stable, or the bracket is at most ``tol`` wide."""
    return hi_tested and hi - lo <= tol * (1 + 1e-9)


def _candidates(lo: float, hi: float, hi_tested: bool, tol: float, k: int) -> np.ndarray:
    """Clearing times to try in (lo, hi]: up to ``k`` evenly spaced, ``hi`` itself only
    while it is untested, never more than needed to reach ``tol``."""
    if not hi_tested:
        return lo + (hi - lo) * np.arange(1, k + 1) / k
    need = max(1, math.ceil((hi - lo) / tol * (1 - 1e-9)) - 1)
    k = min(k, need)
    return lo + (hi - lo) * np.arange(1, k + 1) / (k + 1)
