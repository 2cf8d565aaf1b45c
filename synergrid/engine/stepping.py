"""A run that can be advanced, re-parameterised and checkpointed at chosen instants.

:class:`Simulation` is the loop behind :func:`synergrid.simulate.simulate`: it walks the
scenario's segments of constant topology, one call of the compiled
:func:`~synergrid.engine.integrator.run_segment` per piece (CHUNK-step calls while a
progress bar is shown).  Unlike ``simulate`` it can stop at
chosen instants ``breaks`` (each segment is cut there into pieces, so a break is always
a step boundary) and then

- change controller parameters (``set_params({"syn2.alpha": array(B)})``): they are
  piecewise constant over the pieces, every batch element with its own schedule, with
  no rebuild and no recompilation (the compiled call reads the same arrays, rewritten);
- hand out its full state (:meth:`Simulation.state`: device and controller states, the
  time and piece position, the warm-start voltages, the status of every element, the
  recorded outputs so far) as a :class:`SimulationState` of plain arrays, from which
  :meth:`Simulation.resume` continues bit-identically.

The supervisor of :mod:`synergrid.learning` and the environments of
:mod:`synergrid.envs` are built on it.  Breaks change the step grid only where a segment
is cut (each piece has PST's or the uniform step rule of its own), so a run with breaks
is compared with runs that have the same breaks.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np

from synergrid.engine import radau
from synergrid.engine.controllers import line_status
from synergrid.engine.protocol import (METHODS, OUT_SIGNALS, AngleReference, BatchState,
                                       Outputs, SegmentData, StatusCode, StepControl)
from synergrid.engine.grid import pst_steps, uniform_steps
from synergrid.engine.result import Result, Status
from synergrid.engine.threads import BatchStepper
from synergrid.errors import ParamKeyError, SimulationError
from synergrid.keys import parse_param

#: Steps per compiled call while a progress bar is shown (long segments are cut into
#: chunks so that it can move; without one a piece is one call).
CHUNK = 400
#: Runs estimated to take longer than this (s) show a progress bar on a terminal.
PROGRESS_AFTER = 2.0
#: A break closer than this (s) to a segment boundary is that boundary.
TIME_TOL = 1e-9
#: What a Simulation keeps of its outputs.
RECORDS = ("all", "window")


@dataclass(frozen=True)
class Piece:
    """Steps ``n`` of length ``h`` over ``[t0, t1)`` of segment ``segment``; ``fresh`` when
    the piece starts its segment (the network changed there), ``k0`` its first output row."""

    segment: int
    t0: float
    t1: float
    h: float
    n: int
    fresh: bool
    k0: int


@dataclass
class SimulationState:
    """Everything a :class:`Simulation` needs to continue (plain arrays, picklable).

    ``piece``/``done``: the position (piece index, steps done in it); ``k``: the next
    output row; ``x`` (B, nx) states; ``vr`` warm-start retained-bus voltages; ``hold``
    PST's held PSS outputs; ``alive``/``status``/``t_stop`` per element; ``ctl_p`` the
    controller parameter rows in force; ``outputs`` the kept rows ``offset..k`` of every
    output array (an ``integrator.Outputs``); ``t`` the time grid, kept to check that a
    resume uses the same grid.
    """

    piece: int
    done: int
    k: int
    offset: int
    x: np.ndarray
    vr: np.ndarray
    hold: np.ndarray
    alive: np.ndarray
    status: np.ndarray
    t_stop: np.ndarray
    ctl_p: np.ndarray
    outputs: Outputs
    t: np.ndarray
    memory: tuple | None = None


class Simulation:
    """Scenario ``scenario`` for every batch element of ``system``, advanced on demand.

    ``method`` ``"pst"``, ``"heun"`` or ``"rk4"``; ``breaks`` the instants (s) at which
    :meth:`advance` may stop besides the segment boundaries; ``angle_limit`` as in
    :func:`~synergrid.simulate.simulate`; ``progress`` a tqdm bar (None: only for long
    runs on a terminal).  ``record="all"`` keeps every row; ``"window"`` keeps only the
    rows since the previous stop (row 0 is the state there), for long batched runs that
    need just the last interval: every advance must then stop at the next break.
    ``voltages=False`` does not record the bus voltages (``Result.V`` and ``theta`` are
    NaN): a run whose reader never looks at them (a tuning objective) saves the
    nbus x nsources product of every step.  ``signals=False`` (method radau only) records
    no signals of the stage either (E_fd, V_T, P_e, ... are NaN; the states, such as
    angles and speeds, and ``Result.integrals`` are kept): radau then fills its rows from
    the collocation polynomial without evaluating the stage there (docs/theory.md §13.4).
    ``threads``: how many threads step the batch (None: :mod:`synergrid.engine.threads`'s
    default, the available cores); the numbers do not depend on it.
    """

    def __init__(self, system, scenario, *, method: str = "pst",
                 breaks=(), angle_limit: float = np.pi, progress: bool | None = None,
                 record: str = "all", threads: int | None = None, voltages: bool = True,
                 rtol: float | None = None, atol: float | None = None,
                 h_max: float | None = None, signals: bool = True):
        if record not in RECORDS:
            raise SimulationError(f"record must be one of {', '.join(RECORDS)}, got {record!r}")
        if method not in METHODS:
            raise SimulationError(f"unknown method {method!r}; one of {', '.join(METHODS)}")
        if not signals and method != "radau":
            raise SimulationError("signals=False is an option of method radau (an explicit "
                                  "method evaluates the stage at every row anyway)")
        self.system = system
        self.scenario = scenario
        self.method = method
        self.angle_limit = float(angle_limit)
        case = system.case
        self.segments = scenario.segments(case)
        self.pieces = _pieces(self.segments, breaks, scenario.t_end,
                              pst_steps if method == "pst" else uniform_steps)
        nt = sum(p.n for p in self.pieces) + 1
        self.record = record
        rows = nt if record == "all" else _longest_interval(self.pieces, breaks) + 1
        self.t = np.concatenate([p.t0 + np.arange(p.n) * p.h for p in self.pieces]
                                + [np.array([scenario.t_end])])
        self._dpm = _pm_offsets(scenario, case, self.segments, system.models.size)
        reduced = [system.network(s.topology, g)
                   for s, g in zip(self.segments, _pst_ghosts(self.segments))]
        # one numba type for every segment: empty factors on the dense networks only
        # when some network of the run is sparse (Network)
        factors = any(n.solve == "sparse" for n in reduced)
        self._nets = [n.arrays(factors=factors) for n in reduced]
        self._lines = [line_status(system, s.topology) for s in self.segments]
        B, nmac, npss = system.batch_size, system.models.size, system.pss_mac.size
        self.outputs = Outputs.empty(system, rows, voltages=voltages,
                                     integrals=radau.NQ if method == "radau" else 0)
        self.x = system.x0.copy()
        self.vr = np.broadcast_to(system.v_retained0, (B, system.retained.size)).copy()
        self.hold = np.zeros((B, npss))
        self.alive = np.ones(B, dtype=bool)
        self.status = np.zeros(B, dtype=np.int64)
        self.t_stop = np.full(B, np.nan)
        self._state = BatchState(x=self.x, vr=self.vr, alive=self.alive, status=self.status,
                                 t_stop=self.t_stop, vs_hold=self.hold)
        # The controller rows are this run's own copy: set_params never touches the System.
        self._A = system.batch_arrays()._replace(ctl=system.ctl.p.copy())
        self._stepper = BatchStepper(system.work_arrays, B, threads)
        # method radau (error-controlled, steps of its own; the grid is the recording's):
        # its stepper runs the same calls as the explicit methods' one
        self._radau = None if method != "radau" else \
            radau.RadauStepper(system, self._stepper, radau.check_tolerances(rtol, atol, h_max),
                               signals)
        self._runner = self._stepper if self._radau is None else self._radau
        self._S = system.static()
        self._reference = AngleReference.of(system)
        self._code = int(METHODS[method])
        self._compat = bool(system.pst_compat)
        self._compat_hold = self._compat and method == "pst"
        self._piece = 0
        self._done = 0
        self._k = 0
        self._offset = 0
        self._bar = _progress(progress, nt, B, nmac)
        self._keys = {c.key: (j, c) for j, c in enumerate(system.controllers)}

    # ------------------------------------------------------------------ position
    @property
    def time(self) -> float:
        """The time (s) the run has reached."""
        if self._piece >= len(self.pieces):
            return float(self.scenario.t_end)
        p = self.pieces[self._piece]
        return float(p.t0 + self._done * p.h)

    @property
    def row(self) -> int:
        """The row of :attr:`time` in :attr:`outputs` (recorded once :meth:`advance`
        returns)."""
        return self._k - self._offset

    @property
    def first_row(self) -> int:
        """The index in :attr:`t` of row 0 of :attr:`outputs` (0 unless record="window")."""
        return self._offset

    @property
    def finished(self) -> bool:
        """Whether the run reached the end time."""
        return self._piece >= len(self.pieces)

    @property
    def max_step(self) -> float:
        """The longest step of the grid (s)."""
        return max(p.h for p in self.pieces)

    @property
    def controller_params(self) -> np.ndarray:
        """The controller parameter rows in force, (B, nctl, NP) (a view: do not write)."""
        return self._A.ctl

    # ------------------------------------------------------------------ parameters
    def set_params(self, params: dict) -> None:
        """Set controller parameters from now on: ``{"<key>.<name>": scalar or (B,)}``.

        ``key`` is a controller's key (``syn2``; ``@pss3`` or ``pss3`` for a PSS controller,
        the key grammar of :mod:`synergrid.keys`), ``name`` one of its tunable names.  Only
        gains that enter the law directly should be scheduled: a set-point the controller
        derives from its gains when it is built (u_f0 of the synergetic law from k_c)
        keeps its built value.  Values must be finite; no range is imposed (a schedule may
        take a gain where the law is unstable, and the run then reports that element's
        loss of synchronism or divergence).
        """
        B = self.system.batch_size
        p = self._A.ctl
        changed = np.zeros(B, dtype=bool)
        for name, value in params.items():
            try:
                parsed = parse_param(name)
            except ParamKeyError as exc:
                raise SimulationError(f"set_params: {exc}", self.time) from None
            key, par = parsed.controller(self._keys), parsed.name
            if key is None:
                raise SimulationError(f"set_params: {name!r} names the case table "
                                      f"{parsed.table}, not a controller (controllers: "
                                      f"{', '.join(self._keys) or 'none'}); only controller "
                                      "parameters change during a run", self.time)
            if key not in self._keys:
                raise SimulationError(f"set_params: no controller {key!r} (controllers: "
                                      f"{', '.join(self._keys) or 'none'})", self.time)
            j, c = self._keys[key]
            if par not in c.tunable:
                raise SimulationError(f"set_params: {key} has no parameter {par!r} (tunable: "
                                      f"{', '.join(c.tunable)})", self.time, c.describe())
            arr = np.broadcast_to(np.asarray(value, dtype=float), (B,))
            if not np.all(np.isfinite(arr)):
                raise SimulationError(f"set_params: {name} must be finite, got {arr}", self.time,
                                      c.describe())
            for col in c.tunable[par]:
                changed |= p[:, j, col] != arr
                p[:, j, col] = arr
        if self._radau is not None:
            # new gains: a fresh Jacobian and clip modes, for the elements whose gains
            # changed only (an element that holds its gains keeps them across the break)
            self._radau.invalidate(changed)

    # ------------------------------------------------------------------ stepping
    def advance(self, t_next: float | None = None, params: dict | None = None) -> "Simulation":
        """Set ``params`` (see :meth:`set_params`), then integrate up to ``t_next`` (a break,
        a segment boundary or the end time; None: the end) and record the state there."""
        if params:
            self.set_params(params)
        target = self._target(t_next)
        if target <= self._piece:
            return self
        if self.record == "window":
            self._start_window(target)
        S, A = self._S, self._A
        while self._piece < target:
            p = self.pieces[self._piece]
            s = p.segment
            end_of_segment = self._piece + 1 == len(self.pieces) or \
                self.pieces[self._piece + 1].segment != s
            net = self._nets[s]
            nxt = self._nets[s + 1] if s + 1 < len(self.segments) else net
            dpm_next = self._dpm[s + 1] if s + 1 < len(self.segments) else self._dpm[s]
            self._stepper.set_line_status(self._lines[s])
            while self._done < p.n and self.alive.any():
                # radau, or no progress bar to move: the rest of the piece in one call
                m = min(CHUNK, p.n - self._done) if self._radau is None and \
                    self._bar is not None else p.n - self._done
                final = self._done + m == p.n and end_of_segment
                seg = SegmentData(net=net, net_next=nxt if final else net, dpm=self._dpm[s],
                                  dpm_next=dpm_next if final else self._dpm[s])
                ctl = self._control(h=p.h, nsteps=m, t0=p.t0 + self._done * p.h,
                                    k0=self._k - self._offset,
                                    fresh_first=p.fresh and self._done == 0,
                                    record_end=final and self._piece + 1 == len(self.pieces))
                self._runner.run(S, A, seg, ctl, self._state, self.outputs)
                self._k += m
                self._done += m
                if self._bar is not None:
                    self._bar.update(m)
            # A batch with no live element has nothing left to integrate: jump the clock.
            self._k = p.k0 + p.n
            self._piece += 1
            self._done = 0
        if self.finished:
            if self._bar is not None:
                self._bar.close()
                self._bar = None
        else:
            self._record_now()
        return self

    def _target(self, t_next: float | None) -> int:
        """The index of the piece that starts at ``t_next`` (len(pieces) for the end)."""
        if t_next is None or abs(t_next - self.scenario.t_end) <= TIME_TOL:
            return len(self.pieces)
        for j, p in enumerate(self.pieces):
            if abs(p.t0 - t_next) <= TIME_TOL:
                if j < self._piece:
                    raise SimulationError(f"advance: t = {t_next:g} s is behind the run "
                                          f"(now at {self.time:g} s)", t_next)
                return j
        raise SimulationError(f"advance: t = {t_next:g} s is neither a break, a segment "
                              f"boundary nor the end time; pass it in breaks=", t_next)

    def _start_window(self, target: int) -> None:
        """record="window": the row of the current time becomes row 0, the rest is cleared."""
        rows = sum(p.n for p in self.pieces[self._piece:target]) - self._done
        if rows >= self.outputs.machine.shape[0]:
            raise SimulationError("advance: with record='window' every advance must stop at "
                                  "the next break", self.time)
        last = self._k - self._offset
        for out in self.outputs:
            out[0] = out[last]
            out[1:] = np.nan
        self._offset = self._k

    def _record_now(self) -> None:
        """Record row ``k`` (the state at :attr:`time`, on the network that starts there)
        without a step: the next step records the same row again from the same state."""
        p = self.pieces[self._piece]
        net = self._nets[p.segment]
        self._stepper.set_line_status(self._lines[p.segment])
        seg = SegmentData(net=net, net_next=net, dpm=self._dpm[p.segment],
                          dpm_next=self._dpm[p.segment])
        ctl = self._control(h=p.h, nsteps=0, t0=self.time, k0=self._k - self._offset,
                            fresh_first=p.fresh, record_end=True)
        self._runner.run(self._S, self._A, seg, ctl, self._state, self.outputs)

    def _control(self, **call) -> StepControl:
        """The StepControl of one call: this run's method, formulation and out-of-step
        check, with the call's own ``call`` (h, nsteps, t0, k0, fresh_first, record_end)."""
        return StepControl.make(method=self._code, compat=self._compat,
                                compat_hold=self._compat_hold, reference=self._reference,
                                angle_limit=self.angle_limit, **call)

    # ------------------------------------------------------------------ checkpoints
    def state(self) -> SimulationState:
        """A copy of the full state at :attr:`time` (see :class:`SimulationState`)."""
        k = self._k
        return SimulationState(piece=self._piece, done=self._done, k=k, offset=self._offset,
                               x=self.x.copy(),
                               vr=self.vr.copy(), hold=self.hold.copy(), alive=self.alive.copy(),
                               status=self.status.copy(), t_stop=self.t_stop.copy(),
                               ctl_p=self._A.ctl.copy(),
                               outputs=Outputs(*(o[:k - self._offset + 1].copy()
                                                 for o in self.outputs)),
                               t=self.t.copy(),
                               memory=None if self._radau is None else
                               tuple(a.copy() for a in self._radau.memory))

    @classmethod
    def resume(cls, system, scenario, state: SimulationState, **options) -> "Simulation":
        """A Simulation of ``system`` and ``scenario`` (with the same ``options`` as the run
        that made ``state``) that continues from ``state``."""
        sim = cls(system, scenario, **options)
        if sim.t.shape != state.t.shape or not np.array_equal(sim.t, state.t):
            raise SimulationError("resume: the saved run has another time grid (scenario, "
                                  "method or breaks differ)")
        if state.x.shape != sim.x.shape or state.ctl_p.shape != sim._A.ctl.shape:
            raise SimulationError(f"resume: the saved run has states {state.x.shape} and "
                                  f"controller rows {state.ctl_p.shape}, this system "
                                  f"{sim.x.shape} and {sim._A.ctl.shape}")
        sim._piece, sim._done, sim._k, sim._offset = state.piece, state.done, state.k, \
            state.offset
        for name in ("x", "vr", "hold", "alive", "status", "t_stop"):
            getattr(sim, name)[...] = getattr(state, name)
        sim._A.ctl[...] = state.ctl_p
        if sim._radau is not None and state.memory is not None:
            for arr, saved in zip(sim._radau.memory, state.memory):
                arr[...] = saved
        for out, saved in zip(sim.outputs, state.outputs):
            out[:saved.shape[0]] = saved
        if sim._bar is not None:
            sim._bar.update(state.k)
        return sim

    # ------------------------------------------------------------------ results
    def result(self) -> Result:
        """The Result of the rows kept so far (up to :attr:`time`)."""
        n = self._k - self._offset + 1
        res = _result(self.system, self.t[self._offset:self._k + 1],
                      Outputs(*(o[:n] for o in self.outputs)), self.status, self.t_stop)
        if self._radau is not None:
            res.stats = self._radau.stats()
        return res


def _longest_interval(pieces: list[Piece], breaks) -> int:
    """The most steps between two consecutive stops (breaks, the start, the end)."""
    stops = [float(b) for b in breaks]
    longest = run = 0
    for p in pieces:
        run += p.n
        if any(abs(p.t1 - b) <= TIME_TOL for b in stops) or p is pieces[-1]:
            longest = max(longest, run)
            run = 0
    return longest


def _pieces(segments, breaks, t_end: float, rule) -> list[Piece]:
    """Cut every segment at the breaks inside it; each piece gets its own step rule."""
    cuts = sorted(float(b) for b in breaks)
    for b in cuts:
        if not 0.0 < b <= t_end + TIME_TOL:
            raise SimulationError(f"breaks: {b:g} s is outside (0, {t_end:g}] s")
    pieces = []
    k0 = 0
    for s, seg in enumerate(segments):
        inner = [b for b in cuts if seg.t0 + TIME_TOL < b < seg.t1 - TIME_TOL]
        edges = [seg.t0, *inner, seg.t1]
        for j, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
            h, n = rule(a, b, seg.dt_requested)
            pieces.append(Piece(s, a, b, h, n, j == 0, k0))
            k0 += n
    return pieces


def _pst_ghosts(segments) -> list[tuple[tuple[int, int], ...]]:
    """Per segment, the lines that carried a stub fault earlier and are out now.

    PST never removes the dummy bus and stub line it creates when a near end opens; under
    pst_compat the reduction keeps them (see ``reduce_network``).
    """
    seen: dict[int, int] = {}
    out = []
    for seg in segments:
        top = seg.topology
        for row, opened, _ in top.stub_faults:
            seen[row] = opened
        out.append(tuple(sorted((r, b) for r, b in seen.items() if r in top.lines_out)))
    return out


def _pm_offsets(scenario, case, segments, nmac: int) -> list[np.ndarray]:
    """Cumulative mechanical-power steps (machine base) in force in each segment."""
    steps = scenario.pm_steps(case)
    out = []
    for seg in segments:
        d = np.zeros(nmac)
        for t, row, value in steps:
            if t <= seg.t0:
                d[row] += value
        out.append(d)
    return out


def _progress(progress: bool | None, nt: int, B: int, nmac: int):
    """A tqdm bar on stderr when asked, or for long runs on a terminal."""
    if progress is None:
        progress = sys.stderr.isatty() and nt * B * (nmac + 4) * 4e-7 > PROGRESS_AFTER
    if not progress:
        return None
    from tqdm import tqdm
    return tqdm(total=nt - 1, unit="step", file=sys.stderr, leave=False, desc="simulate")


def _result(system, t, outs: Outputs, status, t_stop) -> Result:
    case = system.case
    has_exc = system.mac_exc >= 0
    sig = {name: outs.machine[..., j] for j, name in enumerate(OUT_SIGNALS)}
    for name in ("Efd", "vex"):
        sig[name] = np.where(has_exc[None, None, :], sig[name], np.nan)
    statuses = []
    for b in range(system.batch_size):
        if status[b] == StatusCode.LOST_SYNCHRONISM:
            statuses.append(Status("lost_synchronism", float(t_stop[b]),
                                   "a rotor angle left the reference by more than the limit"))
        elif status[b] == StatusCode.DIVERGED:
            statuses.append(Status("diverged", float(t_stop[b]),
                                   "non-finite state or |omega - 1| > 0.5"))
        elif status[b] == StatusCode.NETWORK_FAILED:
            statuses.append(Status("diverged", float(t_stop[b]),
                                   "the network solution with non-conforming loads did not "
                                   "converge"))
        else:
            statuses.append(Status("completed"))
    numbers = system.machine_numbers
    extra, extra_numbers, units = {}, {}, {}
    for block in system.blocks:          # each device type's recorded signals (registry)
        if not block.count:
            continue
        for out in block.device.outputs:
            values = getattr(outs, out.field)
            if out.field == "states":
                extra[out.name] = values[..., system.recorded_columns[out.name]]
            else:
                extra[out.name] = values if out.column is None else values[..., out.column]
            extra_numbers[out.name] = block.labels
            units[out.name] = out.unit
    if system.controllers:
        sites = np.array([c.site for c in system.controllers])
        extra["control"] = outs.ctl[..., 0]
        extra["phi"] = outs.ctl[..., 1]
        extra_numbers["control"] = extra_numbers["phi"] = sites
        units.update({"control": "pu (each controller's output, in build order)",
                      "phi": "rad/s^2 (macro-variable of the synergetic laws)"})
    if outs.V.shape[2] == len(case.bus):
        V, theta = np.abs(outs.V), np.angle(outs.V)
    else:                                   # not recorded (voltages=False)
        V = theta = np.broadcast_to(np.nan, outs.V.shape[:2] + (len(case.bus),))
    return Result(t=t, machine_numbers=numbers, bus_numbers=np.rint(case.bus.number).astype(int),
                  delta=sig["delta"], omega=sig["omega"], Efd=sig["Efd"], vex=sig["vex"],
                  Vt=sig["Vt"], Pe=sig["Pe"], Qe=sig["Qe"], V=V,
                  theta=theta, status=statuses, extra=extra, units=units,
                  params=system.params, extra_numbers=extra_numbers,
                  integrals=outs.quad if outs.quad.shape[3] else None)


__all__ = ["Simulation", "SimulationState", "Piece", "CHUNK"]
