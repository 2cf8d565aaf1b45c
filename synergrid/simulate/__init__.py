"""Scenarios, the batched compiled integrators and their Result.

``simulate(case_or_system, scenario, method="pst"|"heun"|"rk4")`` runs a scenario (events
on a timeline, :mod:`synergrid.simulate.scenario`) for every parameter set of a
:class:`~synergrid.dynamics.System` at once and returns a
:class:`~synergrid.simulate.result.Result`.  The time grid follows PST's step rule on every
segment between events (``pst_steps`` for ``pst``, ``uniform_steps`` for the others), so
events are hit exactly by every method.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from synergrid.dynamics import machines
from synergrid.errors import SimulationError
from synergrid.simulate.integrator import (DIVERGED, LOST_SYNCHRONISM, METHODS, N_OUT,
                                           run_segment)
from synergrid.simulate.result import STATUS_KINDS, Result, Status
from synergrid.simulate.scenario import (Event, Scenario, Segment, dump_scenario, load_scenario,
                                         pst_steps, scenario_from_sw_con, uniform_steps)

__all__ = ["simulate", "Scenario", "Event", "Segment", "Result", "Status", "STATUS_KINDS",
           "pst_steps", "uniform_steps", "scenario_from_sw_con", "load_scenario", "dump_scenario"]

#: Steps per compiled call; long segments are cut into chunks so a progress bar can move.
CHUNK = 400
#: Runs estimated to take longer than this (s) show a progress bar on a terminal.
PROGRESS_AFTER = 2.0


def simulate(system_or_case, scenario: Scenario | None = None, *, method: str = "pst",
             dt: float | None = None, t_end: float | None = None, params: dict | None = None,
             pst_compat: bool | None = None, progress: bool | None = None,
             angle_limit: float = np.pi, ignore: tuple[str, ...] = ()) -> Result:
    """Simulate ``scenario`` for every batch element of a system (or of a case, built here).

    Parameters
    ----------
    system_or_case : a :class:`~synergrid.dynamics.System` or a Case (then
        ``build(case, pst_compat=..., params=..., ignore=...)`` is called).
    scenario : the events and time steps; None means the case's own ``sw_con`` if it has
        one, else a flat run of ``t_end`` (default 10 s).
    method : ``"pst"`` (PST's predictor-corrector), ``"heun"`` or ``"rk4"``.
    dt, t_end : override the scenario's requested step (everywhere) and end time.
    params, pst_compat : rebuild the system with these batch parameters / formulation.
    progress : show a tqdm bar on stderr; None = only for long runs on a terminal.
    angle_limit : largest rotor-angle distance (rad) from the centre of inertia (or the
        infinite bus) before an element is declared out of step.
    """
    from synergrid.dynamics import System, build

    if method not in METHODS:
        raise SimulationError(f"unknown method {method!r}; one of {', '.join(METHODS)}")
    if isinstance(system_or_case, System):
        system = system_or_case
        rebuild = params is not None or (pst_compat is not None and
                                         bool(pst_compat) != system.pst_compat)
        if rebuild:
            system = build(system.case, system.op,
                           pst_compat=system.pst_compat if pst_compat is None else bool(pst_compat),
                           params=params if params is not None else system.params,
                           ignore=ignore)
    else:
        system = build(system_or_case, pst_compat=bool(pst_compat), params=params, ignore=ignore)
    case = system.case
    if scenario is None:
        scenario = (scenario_from_sw_con(case) if case.has("sw_con")
                    else Scenario(t_end=t_end or 10.0, dt=dt or 0.01))
    if dt is not None:
        scenario = scenario.with_dt(dt)
    if t_end is not None and t_end != scenario.t_end:
        scenario = scenario.until(t_end) if t_end < scenario.t_end else \
            Scenario(t_end=t_end, events=scenario.events, dt=scenario.dt,
                     dt_schedule=scenario.dt_schedule, name=scenario.name)
    return _run(system, scenario, METHODS[method], progress, angle_limit)


def _run(system, scenario: Scenario, method: int, progress: bool | None,
         angle_limit: float) -> Result:
    case = system.case
    segments = scenario.segments(case)
    nmac = system.models.size
    B = system.batch_size
    npss = system.pss_mac.size
    nbus = len(case.bus)
    rule = pst_steps if method == METHODS["pst"] else uniform_steps
    steps = [rule(s.t0, s.t1, s.dt_requested) for s in segments]
    nt = sum(n for _, n in steps) + 1
    dpm = _pm_offsets(scenario, case, segments, nmac)
    nets = [system.network(s.topology, g) for s, g in zip(segments, _pst_ghosts(segments))]
    out_m = np.full((nt, B, nmac, N_OUT), np.nan)
    out_v = np.full((nt, B, nbus), np.nan + 0j)
    out_pss = np.full((nt, B, npss), np.nan)
    out_pm = np.full((nt, B, nmac), np.nan)
    t = np.concatenate([seg.t0 + np.arange(n) * h for seg, (h, n) in zip(segments, steps)]
                       + [np.array([scenario.t_end])])
    x = system.x0.copy()
    alive = np.ones(B, dtype=bool)
    status = np.zeros(B, dtype=np.int64)
    t_stop = np.full(B, np.nan)
    hold = np.zeros((B, npss))
    S = system.static()
    ib = system.mac_p[0, :, machines.INF] != 0
    ref = int(np.flatnonzero(ib)[0]) if ib.any() else -1
    weights = np.where(ib, 0.0, system.mac_p[0, :, machines.H] / system.mac_p[0, :, machines.MPOT])
    compat_hold = system.pst_compat and method == METHODS["pst"]
    bar = _progress(progress, nt, B, nmac)
    k = 0
    started = time.perf_counter()
    for s, (seg, (h, n)) in enumerate(zip(segments, steps)):
        net = nets[s]
        nxt = nets[s + 1] if s + 1 < len(segments) else net
        dpm_next = dpm[s + 1] if s + 1 < len(segments) else dpm[s]
        done = 0
        while done < n:
            m = min(CHUNK, n - done)
            final = done + m == n
            run_segment(method, S, system.mac_p, system.exc_p, system.pss_p, system.tg_p,
                        system.lo, system.hi, system.salient_c, net.Y,
                        nxt.Y if final else net.Y, net.R, dpm[s],
                        dpm_next if final else dpm[s], x, h, m, seg.t0 + done * h, k,
                        done == 0, compat_hold, s == len(segments) - 1 and final, alive,
                        status, t_stop, hold, ref, weights, angle_limit, out_m, out_v,
                        out_pss, out_pm)
            k += m
            done += m
            if bar is not None:
                bar.update(m)
            if not alive.any():
                break
        if not alive.any():
            break
    if bar is not None:
        bar.close()
    return _result(system, scenario, t, out_m, out_v, out_pss, out_pm, status, t_stop,
                   time.perf_counter() - started)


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


def _pm_offsets(scenario: Scenario, case, segments, nmac: int) -> list[np.ndarray]:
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


def _result(system, scenario, t, out_m, out_v, out_pss, out_pm, status, t_stop,
            wall: float) -> Result:
    case = system.case
    has_exc = system.mac_exc >= 0
    sig = {name: out_m[..., j] for j, name in enumerate(("delta", "omega", "Efd", "vex", "Vt",
                                                          "Pe", "Qe"))}
    for name in ("Efd", "vex"):
        sig[name] = np.where(has_exc[None, None, :], sig[name], np.nan)
    statuses = []
    for b in range(system.batch_size):
        if status[b] == LOST_SYNCHRONISM:
            statuses.append(Status("lost_synchronism", float(t_stop[b]),
                                   "a rotor angle left the reference by more than the limit"))
        elif status[b] == DIVERGED:
            statuses.append(Status("diverged", float(t_stop[b]),
                                   "non-finite state or |omega - 1| > 0.5"))
        else:
            statuses.append(Status("completed"))
    numbers = system.machine_numbers
    extra = {"Pm": out_pm}
    extra_numbers = {"Pm": numbers}
    if system.pss_mac.size:
        extra["pss_out"] = out_pss
        extra_numbers["pss_out"] = numbers[system.pss_mac]
    return Result(t=t, machine_numbers=numbers, bus_numbers=np.rint(case.bus.number).astype(int),
                  delta=sig["delta"], omega=sig["omega"], Efd=sig["Efd"], vex=sig["vex"],
                  Vt=sig["Vt"], Pe=sig["Pe"], Qe=sig["Qe"], V=np.abs(out_v),
                  theta=np.angle(out_v), status=statuses, extra=extra,
                  units={"Pm": "pu (machine base)", "pss_out": "pu"},
                  params=system.params, extra_numbers=extra_numbers)
