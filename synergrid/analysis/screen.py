"""N-1 transient screening: a bolted fault at a branch end, cleared by tripping the branch,
for every contingency of a list (docs/analysis.md, "N-1 screening"; docs/performance.md).

A contingency is one branch outage: a row of a MATPOWER contingency table (``contab``:
``label prob CT_TBRCH row BR_STATUS CT_REP 0``, the branch named by its ``mpc.branch``
row) or, with ``"all-lines"``, every in-service branch.  Each becomes one or two
*elements* (``fault_at="from"``, ``"to"`` or ``"both-ends"``): a bolted three-phase fault
at that end at t = 0 from the operating point, cleared at ``t_clear`` by tripping the
branch (:class:`synergrid.analysis.cct.Fault`), watched for ``horizon`` seconds after the
fault with the engine's stability criterion (:mod:`synergrid.simulate.integrator`).  The
outcome is ``stable`` or the way stability was lost, with the time; ``cct=True`` adds the
critical clearing time by the batched bracketing of :func:`critical_clearing_time`.

Work is cut into *tasks* of ``chunk`` elements, always the same way: elements are
ordered by branch (both ends of one branch side by side), so the networks a task needs
(the fault-on network of each end, the post-contingency network of each branch) are
reduced once, in that task, and dropped when it ends (:meth:`System.network` caches them).
A task is a pure function of the case and its element list, so the serial executor and
a Dask cluster (:class:`synergrid.tuning.executors.DaskExecutor`) give the same results
bit for bit.  On Dask the case is scattered once to every worker (``broadcast=True``),
and each worker builds its system once (each thread of a threaded worker its own); a
task ships only its element list and returns two small arrays per element.  Results are
checkpointed after every task, by appending the task to a journal (:class:`Journal`:
O(n) bytes for n tasks, rewritten atomically in task order at the end); a run started
with an existing checkpoint of the same settings skips the tasks it holds.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import threading
import warnings
from dataclasses import dataclass, field

import numpy as np

from synergrid._io import atomic_file
from synergrid.errors import CaseFormatError, SimulationError

#: The ends a fault can be put at.
FAULT_AT = ("from", "to", "both-ends")
#: The engine's status codes by name (``integrator.StatusCode``), for the table.
_STATUS = {0: "stable", 1: "lost synchronism", 2: "diverged", 3: "network failed"}
_FAILED = _STATUS[3]
#: The one-line reason of each engine outcome (``reason`` column; an unbuildable network
#: gives its own).
_REASON = {1: "a rotor angle left the reference (centre of inertia or infinite bus) by more "
              "than the angle limit",
           2: "non-finite state or |omega - 1| > 0.5",
           3: "the network solution with non-conforming loads did not converge"}


@dataclass(frozen=True)
class Contingency:
    """One branch outage: ``row`` is the 0-based ``case.line`` row, ``label`` the
    contingency's name (the contab label, or the branch), ``source`` the file and line
    it came from (None for ``all-lines``)."""

    row: int
    label: str
    source: str | None = None


@dataclass
class ScreenResult:
    """One row per element: contingency, branch, fault end, outcome (and CCT)."""

    case: str
    t_clear: float
    horizon: float
    rows: list[dict] = field(default_factory=list)
    seconds: float = 0.0
    executor: str = "serial"
    rule: str | None = None
    #: Wall seconds of each phase of the run: ``build`` (the case's system, here),
    #: ``ship`` (Dask only: the case scattered to every worker and each worker prepared)
    #: and ``tasks`` (submitting and running the tasks, checkpoints included).
    phases: dict = field(default_factory=dict)
    #: Per task run (resumed tasks have none): ``task``, ``elements``, ``worker`` (host and
    #: process id), ``cpu`` (CPU seconds of the thread that ran it) and ``wall`` seconds.
    timings: list = field(default_factory=list)

    def to_pandas(self):
        import pandas as pd

        return pd.DataFrame(self.rows)

    @property
    def failed(self) -> list[dict]:
        """The elements that could not be screened (``network failed``: a network that could
        not be built or solved; the ``reason`` column says why)."""
        return [r for r in self.rows if r["status"] == _FAILED]

    def weakest(self, n: int = 20) -> list[dict]:
        """The ``n`` weakest elements: lost ones first (earliest loss first), then by CCT
        (elements that could not be screened are not among them: :attr:`failed`)."""
        def key(r):
            lost = r["status"] != "stable"
            return (not lost, r["t_lost"] if lost else 0.0, r.get("cct", math.inf))
        return sorted((r for r in self.rows if r["status"] != _FAILED), key=key)[:n]

    def to_csv(self, path) -> None:
        """Write the table as CSV (atomically)."""
        import csv

        if not self.rows:
            return
        with atomic_file(path) as fh:
            w = csv.DictWriter(fh, fieldnames=list(self.rows[0]))
            w.writeheader()
            for r in self.rows:
                w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})

    def summary(self) -> str:
        failed = len(self.failed)
        lost = sum(r["status"] not in ("stable", _FAILED) for r in self.rows)
        return (f"{self.case}: {len(self.rows)} elements screened, {lost} lose stability "
                f"(fault cleared at {self.t_clear:g} s, {self.horizon:g} s watched)"
                f"{f', {failed} could not be screened (network failed)' if failed else ''} "
                f"in {self.seconds:.1f} s on {self.executor}")


def circuit_numbers(case) -> np.ndarray:
    """The circuit number of every ``case.line`` row: its 1-based position among the rows
    joining the same two buses (either order), as scenarios name lines."""
    seen: dict[tuple[int, int], int] = {}
    out = np.zeros(len(case.line), dtype=int)
    for k, (f, t) in enumerate(zip(case.line.from_bus.astype(int), case.line.to_bus.astype(int))):
        pair = (min(f, t), max(f, t))
        seen[pair] = seen.get(pair, 0) + 1
        out[k] = seen[pair]
    return out


def all_lines(case) -> list[Contingency]:
    """Every branch of the case (in service: the case holds only those)."""
    f, t = case.line.from_bus.astype(int), case.line.to_bus.astype(int)
    c = circuit_numbers(case)
    return [Contingency(k, f"{f[k]}-{t[k]}:{c[k]}") for k in range(len(case.line))]


def read_contingencies(path, case) -> list[Contingency]:
    """The branch outages of a MATPOWER contingency table (``chgtab``) for ``case``.

    Every row must be a single branch outage (``CT_TBRCH``, column ``BR_STATUS``, change
    ``CT_REP``, new value 0) of a branch the case has in service, or a generator outage
    (``CT_TGEN``, ``GEN_STATUS``, ``CT_REP``, 0), which is left out with a warning saying
    how many; anything else is a one-line error naming the file and the row's line.
    """
    from synergrid.case.mlang import evaluate
    from synergrid.case.pst import read_text

    file = str(path)
    try:
        text = read_text(path)
    except CaseFormatError as exc:
        raise CaseFormatError(f"{exc.reason.replace('case file', 'contingency table')} "
                              "(--contingencies takes a MATPOWER contab_*.m file or all-lines)",
                              file) from None
    script = evaluate(text, file, matpower=True)
    name = script.function_output or "chgtab"
    if name not in script.values:
        raise CaseFormatError(f"the file does not set {name} (a MATPOWER contingency table)",
                              file)
    table, lines = script.values[name], script.lines[name]
    if table.size == 0:
        raise CaseFormatError(f"{name} is empty: no contingency to screen", file,
                              lines[0] if lines else script.assigned.get(name))
    if table.shape[1] != 7:
        raise CaseFormatError(f"{name} rows have {table.shape[1]} columns; a MATPOWER change "
                              "table has 7 (label prob table row col chgtype newval)", file,
                              lines[0])
    mp = getattr(case, "matpower", None)
    if mp is None or mp.branch_rows is None:
        raise CaseFormatError("a MATPOWER contingency table needs a case read from a MATPOWER "
                              "file (it names branches by their mpc.branch row)", file)
    where = np.full(mp.branch_count, -1)
    where[mp.branch_rows] = np.arange(mp.branch_rows.size)
    out = []
    generators = 0
    first_row: dict[str, int] = {}
    for k, (label, _, kind, row, col, change, value) in enumerate(table.tolist()):
        at = lines[k] if k < len(lines) else None
        if not (math.isfinite(label) and label == int(label)):
            raise CaseFormatError(f"{name} row {k + 1}: label {label:g} is not a whole number "
                                  "(column 1 numbers the contingency)", file, at)
        if (kind, col, change, value) == (2, 8, 1, 0):
            generators += 1            # a generator outage: no branch fault to screen
            continue
        if (kind, col, change, value) != (3, 11, 1, 0):
            raise CaseFormatError(f"{name} row {k + 1}: only branch outages (CT_TBRCH, "
                                  "BR_STATUS, CT_REP, 0) are screened", file, at)
        if not (math.isfinite(row) and row == int(row) and 1 <= row <= mp.branch_count):
            raise CaseFormatError(f"{name} row {k + 1}: branch {row:g} does not exist (the case "
                                  f"has {mp.branch_count} branches)", file, at)
        line_row = int(where[int(row) - 1])
        if line_row < 0:
            raise CaseFormatError(f"{name} row {k + 1}: branch {int(row)} is out of service in "
                                  "the case (or joins an isolated bus)", file, at)
        tag = f"{int(label)}"
        if tag in first_row:
            raise CaseFormatError(f"{name} row {k + 1}: contingency {tag} (also row "
                                  f"{first_row[tag] + 1}) has more than one change; only "
                                  "single-branch outages are screened", file, at)
        first_row[tag] = k
        out.append(Contingency(line_row, tag, f"{file}:{at}"))
    if not out:
        raise CaseFormatError(f"{name} holds no branch outage to screen ({generators} "
                              "generator outages)", file, lines[0])
    if generators:
        warnings.warn(f"{file}: {generators} generator outage(s) (CT_TGEN) left out: "
                      "screening faults branches", stacklevel=2)
    return out


def elements(case, contingencies: list[Contingency], fault_at: str) -> list[tuple]:
    """(contingency index, line row, from, to, circuit, fault bus) per element, by branch."""
    if fault_at not in FAULT_AT:
        raise SimulationError(f"fault_at must be one of {', '.join(FAULT_AT)}, not {fault_at!r}")
    f, t = case.line.from_bus.astype(int), case.line.to_bus.astype(int)
    c = circuit_numbers(case)
    out = []
    for k, con in sorted(enumerate(contingencies), key=lambda kc: (kc[1].row, kc[0])):
        ends = {"from": (f[con.row],), "to": (t[con.row],),
                "both-ends": (f[con.row], t[con.row])}[fault_at]
        out += [(k, con.row, int(f[con.row]), int(t[con.row]), int(c[con.row]), int(e))
                for e in ends]
    return out


#: This thread's built systems (``_LOCAL.systems``: by the settings token; the case ships
#: once per worker).  Per thread, not per process: a task adds its networks to its
#: system's cache and drops them when it ends, so the threads of a threaded worker (a
#: LocalCluster with ``processes=False``, or more than one thread per worker) must not
#: share a system; each builds its own.
_LOCAL = threading.local()


def _systems() -> dict:
    """The calling thread's built systems, by settings token (:data:`_LOCAL`)."""
    systems = getattr(_LOCAL, "systems", None)
    if systems is None:
        systems = _LOCAL.systems = {}
    return systems


def _system(spec: dict, batch: int | None = None):
    """The worker thread's system of ``spec`` (built once per worker thread), or with
    ``batch`` the batch of that many elements a task runs on (built once per size; it
    shares the base system's networks, whose cache holds the pre-fault network and the
    current task's)."""
    from synergrid.dynamics import build

    systems = _systems()
    token = spec["token"]
    if token not in systems:
        systems.clear()
        systems[token] = build(spec["case"], spec["op"], ignore=tuple(spec["ignore"]),
                               torque=spec["torque"])
    base = systems[token]
    if batch is None:
        return base
    key = f"{token}/{batch}"
    if key not in systems:
        models = {int(n): m for n, m in zip(base.machine_numbers, spec["models"])}
        systems[key] = build(base.case, base.op, models=models, batch=batch,
                             ignore=tuple(spec["ignore"]), torque=spec["torque"])
    system = systems[key]
    system._networks = base._networks
    return system


def _prepare_worker(spec: dict) -> None:
    """On a Dask worker, before its first task: one thread per batch (the workers already
    share the cores; not in a threaded worker, which runs in the caller's process, whose
    environment is left alone), the system built from the case shipped to it, and the compiled
    kernels loaded by one step of one element, so that no task pays for them."""
    from synergrid.simulate.elementwise import simulate_each
    from synergrid.simulate.scenario import Scenario

    if _process() != spec["process"]:
        _one_thread()          # not in a threaded worker: that is the caller's process
    simulate_each(_system(spec, 1), [Scenario(t_end=spec["dt"], dt=spec["dt"])],
                  method=spec["method"], angle_limit=spec["angle_limit"])


def _unbuildable(base, scenarios) -> dict[int, tuple[float, str]]:
    """The elements whose networks cannot be built: (the time their failing network would
    come into force, the one-line reason), by position.  The networks that can be built
    are left in the base system's cache for the run."""
    out = {}
    for b, scenario in enumerate(scenarios):
        for seg in scenario.segments(base.case):
            try:
                base.network(seg.topology)
            except SimulationError as exc:
                out[b] = (float(seg.t0), str(exc))
                break
    return out


def cut_tasks(todo: list[tuple], chunk: int) -> list[list[tuple]]:
    """The elements cut into tasks of at most ``chunk`` elements, in order, never parting
    the elements of one branch (whose post-contingency network they share): a branch's
    elements that would not fit start the next task (a branch with more than ``chunk``
    elements is a task of its own)."""
    from itertools import groupby

    chunk = max(1, int(chunk))
    tasks: list[list[tuple]] = []
    for _, same in groupby(todo, key=lambda e: e[1]):    # elements() orders them by branch
        group = list(same)
        if tasks and len(tasks[-1]) + len(group) <= chunk:
            tasks[-1] += group
        else:
            tasks.append(group)
    return tasks


def _timed_task(spec: dict, task: list[tuple]) -> tuple[list[list], dict]:
    """:func:`run_task` and what it cost: the CPU time of the thread that ran it (which
    the load of other processes does not inflate) and its wall time."""
    import time

    wall, cpu = time.perf_counter(), time.thread_time()
    rows = run_task(spec, task)
    return rows, {"worker": _process(),
                  "cpu": time.thread_time() - cpu, "wall": time.perf_counter() - wall}


def run_task(spec: dict, task: list[tuple]) -> list[list]:
    """Screen one task's elements: a row per element (status code, time lost, CCT lo,
    CCT hi, reason).  An element whose network cannot be built (a singular network, say)
    is a ``network failed`` row with the reason, and the task's other elements run."""
    from synergrid.analysis.cct import Fault, critical_clearing_time
    from synergrid.engine.protocol import StatusCode
    from synergrid.simulate.elementwise import simulate_each
    from synergrid.simulate.scenario import Scenario

    base = _system(spec)
    faults = [Fault(line=(f, t, c), at=at) for _, _, f, t, c, at in task]
    scenarios = [Scenario(t_end=spec["horizon"], dt=spec["dt"],
                          events=fault.events(spec["t_clear"])) for fault in faults]
    keep = set(base._networks)
    out = np.full((len(task), 4), np.nan)
    reasons = [""] * len(task)
    try:
        failed = _unbuildable(base, scenarios)
        for b, (when, why) in failed.items():
            out[b, :2] = StatusCode.NETWORK_FAILED, when
            reasons[b] = why
        run = [b for b in range(len(task)) if b not in failed]
        if run:
            outcome = simulate_each(_system(spec, len(run)), [scenarios[b] for b in run],
                                    method=spec["method"], angle_limit=spec["angle_limit"])
            out[run, 0] = outcome.status
            out[run, 1] = outcome.t_stop
            for b, code in zip(run, outcome.status.tolist()):
                reasons[b] = _REASON.get(int(code), "")
        if spec["cct"] and run:
            res = critical_clearing_time(base, [faults[b] for b in run], tol=spec["cct_tol"],
                                         t_max=spec["t_max"], horizon=spec["horizon"],
                                         dt=spec["dt"], method=spec["method"],
                                         angle_limit=spec["angle_limit"], progress=False)
            out[run, 2] = [r.t_stable for r in res.faults]
            out[run, 3] = [r.t_unstable for r in res.faults]
    finally:
        for key in set(base._networks) - keep:   # this task's networks: not needed again
            del base._networks[key]
    return [row + [why] for row, why in zip(out.tolist(), reasons)]


def screen(case, contingencies="all-lines", *, t_clear: float = 0.1, horizon: float = 3.0,
           fault_at: str = "from", cct: bool = False, dt: float = 0.01, method: str = "rk4",
           angle_limit: float = math.pi, cct_tol: float = 5e-3, t_max: float = 1.0,
           chunk: int = 32, executor=None, checkpoint=None, progress: bool | None = None,
           limit: int | None = None, op=None, ignore: tuple[str, ...] = (),
           torque: str | None = None) -> ScreenResult:
    """Screen every contingency of ``contingencies`` on ``case`` (module docstring).

    ``case`` must have machines (for a MATPOWER case: :func:`with_typical_dynamics`).
    ``op``, ``ignore`` and ``torque`` are those of :func:`synergrid.dynamics.build`: the
    operating point (None: solved, with reactive limits), the device tables left out
    (``("load_con",)`` makes every load constant impedance) and the swing equation's
    torque convention; the CLI's case options give them (``--no-q-limits``, ``--loads``,
    ``--torque``).
    ``contingencies``: ``"all-lines"``, a contingency-table path, or Contingency objects.
    ``executor``: None (serial, in this process) or a
    :class:`~synergrid.tuning.executors.DaskExecutor` (a LocalCluster, or a scheduler
    address for a real cluster).  ``limit`` screens only the first
    ``limit`` contingencies (in the table's order).
    """
    import sys
    import time

    started = time.perf_counter()
    if len(case.mac_con) == 0:
        raise SimulationError(f"{case.name} has no machines: give it dynamic data first "
                              "(synergrid.case.typical.with_typical_dynamics, or a DYR file)")
    if isinstance(contingencies, str) and contingencies == "all-lines":
        contingencies = all_lines(case)
    elif isinstance(contingencies, (str, os.PathLike)):
        contingencies = read_contingencies(contingencies, case)
    contingencies = list(contingencies)[:limit]
    if not contingencies:
        raise SimulationError("no contingency to screen")
    if not 0 < t_clear < horizon:
        raise SimulationError(f"t_clear ({t_clear} s) must lie inside the horizon ({horizon} s)")
    todo = elements(case, contingencies, fault_at)
    tasks = cut_tasks(todo, chunk)
    from synergrid.dynamics import build
    from synergrid.devices import machines as mac

    base = build(case, op, ignore=tuple(ignore), torque=torque)
    point = hashlib.sha1(np.concatenate([base.op.V, base.op.theta]).tobytes()).hexdigest()
    settings = {"case": case.name, "t_clear": t_clear, "horizon": horizon, "dt": dt,
                "method": method, "angle_limit": angle_limit, "cct": bool(cct),
                "cct_tol": cct_tol, "t_max": t_max, "elements": len(todo), "chunk": chunk,
                "first": [list(e) for e in todo[:3]], "tasks": len(tasks),
                "ignore": sorted(ignore),
                "torque": base.torque, "operating_point": point[:16]}
    spec = dict(settings, case=base.case, op=base.op, token=f"{id(base)}-{time.time()}",
                process=_process(),
                models=[mac.MODEL_NAMES[int(m)] for m in base.models])
    journal = Journal(checkpoint, settings) if checkpoint is not None else None
    done = journal.load() if journal is not None else {}
    client = getattr(executor, "client", None)   # a DaskExecutor (or anything with one)
    if executor is not None and client is None:
        raise SimulationError(f"screen runs serially (executor=None) or on a Dask client "
                              f"(synergrid.tuning.executors.DaskExecutor), not {executor!r}")
    bar = None
    if progress or (progress is None and sys.stderr.isatty()):
        from tqdm import tqdm
        bar = tqdm(total=len(todo), unit="element", file=sys.stderr, desc="screen")
        bar.update(sum(len(tasks[int(k)]) for k in done))
    phases = {"build": time.perf_counter() - started}
    timings = []

    def finished(k: int, answer) -> None:
        rows, cost = answer
        done[str(k)] = rows
        timings.append(dict(cost, task=k, elements=len(tasks[k])))
        if journal is not None:
            journal.append(k, rows)
        if bar is not None:
            bar.update(len(tasks[k]))

    try:
        pending = [k for k in range(len(tasks)) if str(k) not in done]
        if client is not None:
            t0 = time.perf_counter()
            shared = client.scatter([spec], broadcast=True)[0]   # the case, once per worker
            from distributed import wait
            wait([client.submit(_prepare_worker, shared, workers=[w], allow_other_workers=False,
                                pure=False) for w in client.scheduler_info()["workers"]])
            phases["ship"] = time.perf_counter() - t0
            t0 = time.perf_counter()
            futures = {client.submit(_timed_task, shared, tasks[k], pure=False): k
                       for k in pending}
            from distributed import as_completed
            for fut in as_completed(futures):
                finished(futures[fut], fut.result())
        else:
            t0 = time.perf_counter()
            _systems().clear()
            _systems()[spec["token"]] = base
            for k in pending:
                finished(k, _timed_task(spec, tasks[k]))
        phases["tasks"] = time.perf_counter() - t0
        if journal is not None and pending:
            journal.rewrite(done)          # every task done: the journal in task order
    finally:
        if bar is not None:
            bar.close()
    table = [row for k in range(len(tasks)) for row in done[str(k)]]
    rows = []
    for (k, row, f, t, c, at), (code, when, lo, hi, *why) in zip(todo, table):
        r = {"contingency": contingencies[k].label, "branch_row": row + 1, "from_bus": f,
             "to_bus": t, "circuit": c, "fault_at": at, "status": _STATUS.get(int(code), "?"),
             "t_lost": float(when)}
        if cct:
            r["cct"] = float(lo)
            r["cct_unstable"] = float(hi)
        r["reason"] = why[0] if why else _REASON.get(int(code), "")
        rows.append(r)
    from synergrid.case.typical import describe

    rule = describe(case)
    return ScreenResult(case=case.name, t_clear=t_clear, horizon=horizon, rows=rows,
                        seconds=time.perf_counter() - started,
                        executor=executor.describe() if executor is not None else "serial",
                        rule=rule, phases=phases, timings=sorted(timings, key=lambda t: t["task"]))


def plot_weakest(result: ScreenResult, path, n: int = 20) -> None:
    """A bar chart of the ``n`` weakest elements: CCT when searched, else the time each
    lost element lost stability (written atomically by matplotlib's savefig to a temp)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result.weakest(n)
    labels = [f"{r['contingency']} @{r['fault_at']}" for r in rows]
    if rows and "cct" in rows[0]:
        values, xlabel = [r["cct"] for r in rows], "critical clearing time (s)"
    else:
        values = [r["t_lost"] if r["status"] != "stable" else result.horizon for r in rows]
        xlabel = f"time stability was lost (s; {result.horizon:g} = stable over the horizon)"
    fig, ax = plt.subplots(figsize=(7, 0.3 * len(rows) + 1.5))
    ax.barh(range(len(rows)), values, color=["C3" if r["status"] != "stable" else "C0"
                                              for r in rows])
    ax.set_yticks(range(len(rows)), labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlabel(xlabel)
    ax.set_title(f"{result.case}: weakest contingencies, fault cleared at {result.t_clear:g} s")
    fig.tight_layout()
    tmp = f"{path}.tmp.png"
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, path)


def _process() -> str:
    """This process, as ``host:pid``."""
    import socket

    return f"{socket.gethostname()}:{os.getpid()}"


def _one_thread() -> None:
    """On a Dask worker: step each batch on one thread (as ProcessExecutor's workers do)."""
    from synergrid.engine.threads import ENV

    os.environ[ENV] = "1"


class Journal:
    """The checkpoint of a screening: an append-only journal of completed tasks.

    The file is JSON lines: the first holds the settings (``{"settings": ...}``), each
    further line one completed task (``{"task": k, "rows": [...]}``, floats written
    exactly, NaN as JSON's ``NaN``).  A task is appended in one write and flushed to disk
    (``fsync``) when it finishes, so each checkpoint costs the bytes of that task alone and
    a screening of n tasks writes O(n) bytes in all (rewriting the whole file after every
    task, as before, wrote O(n²)); :attr:`written` counts them.  A run that finishes
    rewrites the journal once, atomically (:func:`synergrid._io.atomic_file`), with its
    tasks in task order.  A kill can tear only the last line (the one being appended):
    :meth:`load` drops such a line and that task runs again, and the journal is rewritten
    atomically without it before anything is appended.  A damaged line before the last
    is an error naming the file and line.  The single JSON object of the checkpoints
    written before the journal (``{"settings": ..., "done": {...}}``) is read too."""

    def __init__(self, path, settings: dict):
        self.path = os.fspath(path)
        self.settings = json.loads(json.dumps(settings))
        #: bytes written to the checkpoint so far (appends and rewrites)
        self.written = 0

    def load(self) -> dict:
        """The completed tasks' rows by task number (as text), from the journal if it
        exists (checking its settings), and the journal ready for appends."""
        done: dict[str, list] = {}
        clean = True
        if os.path.exists(self.path):
            with open(self.path, encoding="utf-8", newline="") as fh:
                lines = fh.read().split("\n")
            torn = lines.pop()                 # "" when the last line ended properly
            if not lines and torn.lstrip().startswith('{"settings"'):
                lines, torn = [torn], ""       # a checkpoint of old: one object, no newline
            records = []
            for k, text in enumerate(lines, start=1):
                try:
                    records.append(json.loads(text))
                except ValueError:
                    if k == len(lines) and not torn:
                        torn = text            # an unfinished last line, newline written
                        break
                    raise SimulationError(f"{self.path}:{k}: the checkpoint's line {k} is "
                                          "damaged (not one completed task); remove the file "
                                          "to screen from the start") from None
            if not records:
                raise SimulationError(f"{self.path}: the checkpoint is empty (no settings "
                                      "line); remove it or pass another")
            head = records[0]
            if not isinstance(head, dict) or head.get("settings") != self.settings:
                raise SimulationError(f"{self.path}: the checkpoint is of another screening "
                                      "(different case, contingencies or settings); remove "
                                      "it or pass another")
            if "done" in head:                 # the single-object checkpoint of old
                done.update(head["done"])
                clean = False
            for k, rec in enumerate(records[1:], start=2):
                if not (isinstance(rec, dict) and isinstance(rec.get("rows"), list)
                        and isinstance(rec.get("task"), int)):
                    raise SimulationError(f"{self.path}:{k}: the checkpoint's line {k} is not "
                                          "a completed task; remove the file to screen from "
                                          "the start")
                done[str(rec["task"])] = rec["rows"]
            clean = clean and not torn
        else:
            clean = False
        if not clean:
            self.rewrite(done)
        return done

    def append(self, task: int, rows: list) -> None:
        """Add one completed task to the journal (one write, flushed to disk)."""
        line = (json.dumps({"task": task, "rows": rows}) + "\n").encode("utf-8")
        try:
            with open(self.path, "ab") as fh:
                fh.write(line)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:
            raise self._unwritable(exc) from None
        self.written += len(line)

    def rewrite(self, done: dict) -> None:
        """The whole journal written anew, atomically: the settings, then ``done``'s tasks
        in task order."""
        lines = [json.dumps({"settings": self.settings})]
        lines += [json.dumps({"task": int(k), "rows": done[k]})
                  for k in sorted(done, key=int)]
        text = "\n".join(lines) + "\n"
        try:
            with atomic_file(self.path) as fh:
                fh.write(text)
        except OSError as exc:
            raise self._unwritable(exc) from None
        self.written += len(text.encode("utf-8"))

    def _unwritable(self, exc: OSError) -> SimulationError:
        return SimulationError(f"{self.path}: cannot write the checkpoint: "
                               f"{exc.strerror or exc}")
