"""Scenarios, the batched compiled integrators and their Result.

``simulate(case_or_system, scenario, method="pst"|"heun"|"rk4")`` runs a scenario (events
on a timeline, :mod:`synergrid.simulate.scenario`) for every parameter set of a
:class:`~synergrid.dynamics.System` at once and returns a
:class:`~synergrid.engine.result.Result`.  The time grid follows PST's step rule on every
segment between events (``pst_steps`` for ``pst``, ``uniform_steps`` for the others), so
events are hit exactly by every method.
"""

from __future__ import annotations

import warnings

import numpy as np

from synergrid.engine.protocol import METHODS
from synergrid.engine.result import STATUS_KINDS, Result, Status
from synergrid.engine.stepping import Simulation, SimulationState
from synergrid.errors import SimulationError
from synergrid.network.topology import Topology
from synergrid.simulate.scenario import (Event, Scenario, Segment, dump_scenario, load_scenario,
                                         pst_steps, scenario_from_sw_con, uniform_steps)

__all__ = ["simulate", "svc_step_limit", "Scenario", "Event", "Segment", "Result", "Status",
           "STATUS_KINDS", "pst_steps", "uniform_steps", "scenario_from_sw_con", "load_scenario",
           "dump_scenario", "Simulation", "SimulationState"]



def simulate(system_or_case, scenario: Scenario | None = None, *, method: str = "pst",
             dt: float | None = None, t_end: float | None = None, params: dict | None = None,
             pst_compat: bool | None = None, progress: bool | None = None,
             angle_limit: float = np.pi, ignore: tuple[str, ...] = (),
             controllers=None, torque: str | None = None, threads: int | None = None,
             voltages: bool = True, rtol: float | None = None, atol: float | None = None,
             h_max: float | None = None, signals: bool = True) -> Result:
    """Simulate ``scenario`` for every batch element of a system (or of a case, built here).

    Parameters
    ----------
    system_or_case : a :class:`~synergrid.dynamics.System` or a Case (then
        ``build(case, pst_compat=..., params=..., ignore=...)`` is called).
    scenario : the events and time steps; None means the case's own ``sw_con`` if it has
        one, else a flat run of ``t_end`` (default 10 s) with ``dt`` (default 0.01 s, or
        half of :func:`svc_step_limit` when a firing-angle SVC needs less).
    method : ``"pst"`` (PST's predictor-corrector), ``"heun"``, ``"rk4"`` or ``"radau"``
        (Radau IIA of order 5 with error control, :mod:`synergrid.engine.radau`: it takes
        steps of its own, and ``dt`` is then the spacing of the recorded rows).
    dt, t_end : override the scenario's requested step (everywhere) and end time.
    rtol, atol, h_max : radau's relative and absolute tolerances (default 1e-6, 1e-8) and
        longest step (s; default none); the result's ``stats`` count its work.
    params, pst_compat : rebuild the system with these batch parameters / formulation
        (:meth:`System.with_params`, which keeps the reduced networks already built).
    controllers : controllers of :mod:`synergrid.control` to attach (a System given with
        ``controllers`` is rebuilt with them; otherwise it keeps its own).
    torque : the swing equation's torque convention, ``"power"``, ``"speed"`` or
        ``"shaft"`` (:func:`~synergrid.dynamics.build`; None: the case's own, or the System's).
    progress : show a tqdm bar on stderr; None = only for long runs on a terminal.
    angle_limit : largest rotor-angle distance (rad) from the centre of inertia (or the
        infinite bus) before an element is declared out of step.
    threads : threads that step the batch side by side (None: ``SYNERGRID_THREADS`` or the
        available cores, :mod:`synergrid.engine.threads`); the result does not depend on it.
    voltages : record the bus voltages (``Result.V``, ``theta``); False leaves them NaN and
        saves their computation at every step, for callers that never read them.
    signals : record the stage's signals (E_fd, V_T, P_e, Q_e, P_m, the PSS, controller
        and induction-machine outputs); False (method radau only) leaves them and the bus
        voltages NaN and fills the rows from the states alone (angles, speeds, recorded
        states, SVC susceptances, slips), without an evaluation of the stage at each row:
        for callers that read only those and ``Result.integrals`` (J, ITAE).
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
            system = system.with_params(params, controllers=controllers, pst_compat=pst_compat,
                                        ignore=ignore, torque=torque)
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
    if method != "radau" and (rtol, atol, h_max) != (None, None, None):
        raise SimulationError(f"rtol, atol and h_max are options of method radau, not of "
                              f"{method!r}")
    if not signals and method != "radau":
        raise SimulationError(f"signals=False is an option of method radau, not of "
                              f"{method!r}")
    return _run(system, scenario, method, progress, angle_limit, threads, voltages,
                dict(rtol=rtol, atol=atol, h_max=h_max, signals=signals)
                if method == "radau" else {})


def _run(system, scenario: Scenario, method: str, progress: bool | None,
         angle_limit: float, threads: int | None, voltages: bool, tolerances: dict) -> Result:
    sim = Simulation(system, scenario, method=method, angle_limit=angle_limit,
                     progress=progress, threads=threads, voltages=voltages, **tolerances)
    if method != "radau":
        _warn_stiff_svc(system, sim.max_step, method)
    return sim.advance().result()


def svc_step_limit(system, method: str = "pst") -> float:
    """The largest step (s) at which ``method`` follows the fastest firing-angle SVC loop.

    That loop's pole is about -(1 + K_p |dV/dalpha|)/T_d, with dV/dalpha from the
    Thevenin impedance at the SVC bus (the pre-disturbance reduced network) and dB/dalpha
    of eq. (4.4); explicit two-stage methods are stable for h |lambda| <= 2, RK4 for 2.78.
    Infinite without such an SVC.
    """
    from synergrid.devices import svc

    tcr = np.flatnonzero((system.svc_p[0, :, svc.TYPE] == svc.TCR) &
                         (system.svc_p[0, :, svc.REGULATED] != 0))
    if tcr.size == 0:
        return np.inf
    net = system.network(Topology())
    x0 = system.x0[0]
    off = system.offsets.svc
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
