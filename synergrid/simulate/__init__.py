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
import warnings

import numpy as np

from synergrid.dynamics import machines
from synergrid.dynamics.controllers import line_status
from synergrid.errors import SimulationError
from synergrid.network.topology import Topology
from synergrid.simulate.integrator import (DIVERGED, IND_OUT, LOST_SYNCHRONISM, METHODS,
                                           N_OUT, NETWORK_FAILED, run_segment)
from synergrid.simulate.result import STATUS_KINDS, Result, Status
from synergrid.simulate.scenario import (Event, Scenario, Segment, dump_scenario, load_scenario,
                                         pst_steps, scenario_from_sw_con, uniform_steps)

__all__ = ["simulate", "svc_step_limit", "Scenario", "Event", "Segment", "Result", "Status",
           "STATUS_KINDS", "pst_steps", "uniform_steps", "scenario_from_sw_con", "load_scenario",
           "dump_scenario"]

#: Steps per compiled call; long segments are cut into chunks so a progress bar can move.
CHUNK = 400
#: Runs estimated to take longer than this (s) show a progress bar on a terminal.
PROGRESS_AFTER = 2.0


def simulate(system_or_case, scenario: Scenario | None = None, *, method: str = "pst",
             dt: float | None = None, t_end: float | None = None, params: dict | None = None,
             pst_compat: bool | None = None, progress: bool | None = None,
             angle_limit: float = np.pi, ignore: tuple[str, ...] = (),
             controllers=None, torque: str | None = None) -> Result:
    """Simulate ``scenario`` for every batch element of a system (or of a case, built here).

    Parameters
    ----------
    system_or_case : a :class:`~synergrid.dynamics.System` or a Case (then
        ``build(case, pst_compat=..., params=..., ignore=...)`` is called).
    scenario : the events and time steps; None means the case's own ``sw_con`` if it has
        one, else a flat run of ``t_end`` (default 10 s) with ``dt`` (default 0.01 s, or
        half of :func:`svc_step_limit` when a firing-angle SVC needs less).
    method : ``"pst"`` (PST's predictor-corrector), ``"heun"`` or ``"rk4"``.
    dt, t_end : override the scenario's requested step (everywhere) and end time.
    params, pst_compat : rebuild the system with these batch parameters / formulation.
    controllers : controllers of :mod:`synergrid.control` to attach (a System given with
        ``controllers`` is rebuilt with them; otherwise it keeps its own).
    torque : the swing equation's torque convention, ``"power"`` or ``"speed"``
        (:func:`~synergrid.dynamics.build`; None: the case's own, or the System's).
    progress : show a tqdm bar on stderr; None = only for long runs on a terminal.
    angle_limit : largest rotor-angle distance (rad) from the centre of inertia (or the
        infinite bus) before an element is declared out of step.
    """
    from synergrid.dynamics import System, build

    if method not in METHODS:
        raise SimulationError(f"unknown method {method!r}; one of {', '.join(METHODS)}")
    if isinstance(system_or_case, System):
        system = system_or_case
        rebuild = params is not None or controllers is not None or (
            pst_compat is not None and bool(pst_compat) != system.pst_compat) or (
            torque is not None and torque != system.torque)
        if rebuild:
            models = {int(n): machines.MODEL_NAMES[int(m)]
                      for n, m in zip(system.machine_numbers, system.models)}
            system = build(system.case, system.op,
                           pst_compat=system.pst_compat if pst_compat is None else bool(pst_compat),
                           params=params if params is not None else system.params,
                           ignore=ignore, models=models,
                           controllers=system.controllers if controllers is None else controllers,
                           torque=system.torque if torque is None else torque)
    else:
        system = build(system_or_case, pst_compat=bool(pst_compat), params=params, ignore=ignore,
                       controllers=controllers or (), torque=torque)
    case = system.case
    if scenario is None:
        scenario = (scenario_from_sw_con(case) if case.has("sw_con")
                    else Scenario(t_end=t_end or 10.0,
                                  dt=dt or min(0.01, 0.5 * svc_step_limit(system, method))))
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
    _warn_stiff_svc(system, max(h for h, _ in steps), next(k for k, v in METHODS.items()
                                                             if v == method))
    nt = sum(n for _, n in steps) + 1
    dpm = _pm_offsets(scenario, case, segments, nmac)
    nets = [system.network(s.topology, g).arrays()
            for s, g in zip(segments, _pst_ghosts(segments))]
    out_m = np.full((nt, B, nmac, N_OUT), np.nan)
    out_v = np.full((nt, B, nbus), np.nan + 0j)
    out_pss = np.full((nt, B, npss), np.nan)
    out_pm = np.full((nt, B, nmac), np.nan)
    out_svc = np.full((nt, B, system.svc_bus.size), np.nan)
    out_ind = np.full((nt, B, system.ind_bus.size, len(IND_OUT)), np.nan)
    out_ctl = np.full((nt, B, len(system.controllers), 2), np.nan)
    outs = (out_m, out_v, out_pss, out_pm, out_svc, out_ind, out_ctl)
    t = np.concatenate([seg.t0 + np.arange(n) * h for seg, (h, n) in zip(segments, steps)]
                       + [np.array([scenario.t_end])])
    x = system.x0.copy()
    vr = np.broadcast_to(system.v_retained0, (B, system.retained.size)).copy()
    W = system.work_arrays()
    A = system.batch_arrays()
    alive = np.ones(B, dtype=bool)
    status = np.zeros(B, dtype=np.int64)
    t_stop = np.full(B, np.nan)
    hold = np.zeros((B, npss))
    S = system.static()
    ib = system.mac_p[0, :, machines.INF] != 0
    ref = int(np.flatnonzero(ib)[0]) if ib.any() else -1
    weights = np.where(ib, 0.0, system.mac_p[0, :, machines.H] / system.mac_p[0, :, machines.MPOT])
    compat = system.pst_compat
    compat_hold = compat and method == METHODS["pst"]
    bar = _progress(progress, nt, B, nmac)
    k = 0
    started = time.perf_counter()
    for s, (seg, (h, n)) in enumerate(zip(segments, steps)):
        net = nets[s]
        nxt = nets[s + 1] if s + 1 < len(segments) else net
        dpm_next = dpm[s + 1] if s + 1 < len(segments) else dpm[s]
        W[13][5][:] = line_status(system, seg.topology)
        done = 0
        while done < n:
            m = min(CHUNK, n - done)
            final = done + m == n
            run_segment(method, S, A, net, nxt if final else net, dpm[s],
                        dpm_next if final else dpm[s], x, vr, W, h, m, seg.t0 + done * h, k,
                        done == 0, compat, compat_hold, s == len(segments) - 1 and final,
                        alive, status, t_stop, hold, ref, weights, angle_limit, outs)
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
    return _result(system, scenario, t, outs, status, t_stop, time.perf_counter() - started)


def svc_step_limit(system, method: str = "pst") -> float:
    """The largest step (s) at which ``method`` follows the fastest firing-angle SVC loop.

    That loop's pole is about -(1 + K_p |dV/dalpha|)/T_d, with dV/dalpha from the
    Thevenin impedance at the SVC bus (the pre-disturbance reduced network) and dB/dalpha
    of eq. (4.4); explicit two-stage methods are stable for h |lambda| <= 2, RK4 for 2.78.
    Infinite without such an SVC.
    """
    from synergrid.dynamics import svc

    tcr = np.flatnonzero((system.svc_p[0, :, svc.TYPE] == svc.TCR) &
                         (system.svc_p[0, :, svc.REGULATED] != 0))
    if tcr.size == 0:
        return np.inf
    net = system.network(Topology())
    x0 = system.x0[0]
    off = system.offsets[3]
    bound = 2.785 if method == "rk4" else 2.0
    limit = np.inf
    for k in tcr:
        p = system.svc_p[0, k]
        alpha = x0[off + svc.NS * k + svc.ALPHA]
        r = system.svc_ret[k]
        b = svc.susceptance(p, x0, off + svc.NS * k)
        z_th = 1.0 / abs(net.Y22[r, r] + 1j * b)
        gain = p[svc.KP] * abs(system.v_retained0[r]) * z_th * 4.0 * np.sin(alpha) ** 2 / \
            (np.pi * p[svc.XL])
        limit = min(limit, bound * p[svc.TD] / (1.0 + gain))
    return limit


def _warn_stiff_svc(system, h: float, method: str) -> None:
    limit = svc_step_limit(system, method)
    if h > limit:
        warnings.warn(f"a step of {h:g} s is unstable for the firing-angle SVC's voltage loop "
                      f"(firing delay, K_p) with method {method!r}: use dt <= {limit:.2g} s",
                      RuntimeWarning, stacklevel=4)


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


def _result(system, scenario, t, outs, status, t_stop, wall: float) -> Result:
    out_m, out_v, out_pss, out_pm, out_svc, out_ind, out_ctl = outs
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
        elif status[b] == NETWORK_FAILED:
            statuses.append(Status("diverged", float(t_stop[b]),
                                   "the network solution with non-conforming loads did not "
                                   "converge"))
        else:
            statuses.append(Status("completed"))
    numbers = system.machine_numbers
    extra = {"Pm": out_pm}
    extra_numbers = {"Pm": numbers}
    units = {"Pm": "pu (machine base)", "pss_out": "pu"}
    if system.pss_mac.size:
        extra["pss_out"] = out_pss
        extra_numbers["pss_out"] = numbers[system.pss_mac]
    if system.svc_bus.size:
        extra["B_svc"] = out_svc
        extra_numbers["B_svc"] = system.svc_bus_numbers
        units["B_svc"] = "pu (system base, capacitive > 0)"
    if system.ind_bus.size:
        for j, name in enumerate(IND_OUT):
            extra[f"{name}_ind"] = out_ind[..., j]
            extra_numbers[f"{name}_ind"] = system.induction_numbers
        units.update({"slip_ind": "pu", "P_ind": "pu (system base, drawn)",
                      "Q_ind": "pu (system base, drawn)"})
    if system.controllers:
        sites = np.array([c.site for c in system.controllers])
        extra["control"] = out_ctl[..., 0]
        extra["phi"] = out_ctl[..., 1]
        extra_numbers["control"] = extra_numbers["phi"] = sites
        units.update({"control": "pu (each controller's output, in build order)",
                      "phi": "rad/s^2 (macro-variable of the synergetic laws)"})
    return Result(t=t, machine_numbers=numbers, bus_numbers=np.rint(case.bus.number).astype(int),
                  delta=sig["delta"], omega=sig["omega"], Efd=sig["Efd"], vex=sig["vex"],
                  Vt=sig["Vt"], Pe=sig["Pe"], Qe=sig["Qe"], V=np.abs(out_v),
                  theta=np.angle(out_v), status=statuses, extra=extra, units=units,
                  params=system.params, extra_numbers=extra_numbers)
