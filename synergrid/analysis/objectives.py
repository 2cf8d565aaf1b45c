"""The dissertation's performance indices J, computed from a Result for every batch element.

Every function here takes a :class:`~synergrid.simulate.Result` of B parameter sets and
returns an array of shape (B,) (or (B, n_machines) with ``per_machine=True``), so that a
whole PSO swarm simulated as one batch is scored in one call (docs/theory.md §7):

* :func:`ise` — eq. 3.70 (SMIB) and 3.76 (sum over generators):
  J = sum_i integral_0^t_f [k1 dDelta_i^2 + k2 dOmega_i^2 + k3 dV_Ti^2] dt;
* :func:`ise` with ``svc_bus`` — eq. 4.26, plus k4 integral dV_svc^2 dt;
* :func:`itae` — eq. 5.4 / 5.34: sum_i integral t [kp |dP_ei| + kw |dOmega_i| + kv |dV_Ti|] dt;
* :func:`tie_line_power` and :func:`tie_line_ise` — the tie-line term of eq. 4.33 (assumed
  [A] k4 integral dP_tie^2 dt), to be added to :func:`ise` of the controlled generators.

Deviations are taken from the first time point of the run (the pre-disturbance
equilibrium), speeds from 1 pu.  A batch element that lost synchronism or diverged
before ``t_final`` scores a large finite penalty (:func:`penalise`), never NaN, so that an
optimiser can always compare two particles.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from synergrid.errors import SynergridError

#: k1 (angle, rad), k2 (speed, pu), k3 (terminal voltage, pu) of eq. 3.70 / 3.76.  The
#: dissertation does not give them [A, docs/theory.md §7]; one weighting serves every
#: study, decided on all nine reported numbers together (the chapter-3 SMIB triple and
#: Table 3.2's six J_i), never per study.  Over the half-decade grid k3 in {0, 0.3, 1, 3,
#: 10}, k2 in {1, 10, 100} (``synergrid reproduce c3-smib``, weights.csv), the RMS log10
#: ratio of our J to those numbers, averaged over every plant and fault reading that
#: completes, is 0.25 for k3 = 3, 0.30 for k3 = 1, 0.47 for k3 = 10 (the former
#: assumption) and 0.84 for k3 = 0.  k2 is not decided by the evidence: with k2 = 100 the
#: speed term is at most 4 % of any J, and k2 = 1, 10, 100 score within 1 %; 100 is kept.
ISE_WEIGHTS = (1.0, 100.0, 3.0)
#: k4 of eq. 4.26 (SVC-bus voltage deviation, pu); not given in the dissertation [A]: the
#: weight of the terminal voltage.
SVC_WEIGHT = ISE_WEIGHTS[2]
#: kappa1 (P_e), kappa2 (speed), kappa3 (terminal voltage) of eq. 5.4, also the default of 5.34.
ITAE_WEIGHTS = (200.0, 500.0, 10.0)
#: Angle deviations in J (3.70/3.76): each machine's own angle from its pre-fault value
#: (None), not relative to machine 1.  Table 3.2's PSS values J_i (0.3238, 0.3231, 0.3269)
#: are nearly equal, generator 1 included, which own-angle deviations give and relative
#: ones cannot (generator 1 would have no angle term).  Tuning and every comparison use it.
ANGLE_REFERENCE = None
#: Integration horizon t_f (s) [A, docs/theory.md §7].
T_FINAL = 10.0
#: Score of a run that lost synchronism or diverged at t = 0; one that fails at t_f scores
#: exactly this, earlier failures up to twice as much.
PENALTY = 1e6

#: Tolerance (s) when comparing the end of a run with the requested horizon.
_T_TOL = 1e-9


def reads_bus_voltages(cost, options) -> bool:
    """Whether scoring with ``cost(result, **options)`` reads ``Result.V`` or ``theta``: the
    run may skip recording them when it does not.  :func:`ise` reads them only with an
    ``svc_bus`` (eq. 4.26), :func:`itae` never; any other function is assumed to."""
    if cost is ise:
        return options.get("svc_bus") is not None
    return cost is not itae


def reads_signals(cost, options) -> bool:
    """Whether scoring with ``cost(result, **options)`` reads the stage's signals (V_T,
    P_e, ...) of the rows rather than only states and ``Result.integrals`` (which method
    radau always has): a radau run may then fill its rows without evaluating the stage
    (``simulate(..., signals=False)``).  :func:`ise` reads them only with an angle
    ``reference`` (its row-based path) or an ``svc_bus``, :func:`itae` never; any other
    function is assumed to."""
    if cost is ise:
        return options.get("reference") is not None or options.get("svc_bus") is not None
    return cost is not itae


def ise(result, *, weights: Sequence[float] = ISE_WEIGHTS, t_final: float | None = T_FINAL,
        machines: Sequence[int] | None = None, reference: int | str | None = ANGLE_REFERENCE,
        svc_bus: int | None = None, svc_weight: float = SVC_WEIGHT, per_machine: bool = False,
        penalty: float = PENALTY) -> np.ndarray:
    """Weighted integral of squared deviations, eq. 3.70 (one machine) / 3.76 (summed J_i).

    Parameters
    ----------
    weights : (k1, k2, k3) for the rotor angle (rad), speed (pu) and terminal voltage (pu).
    t_final : horizon t_f in s; None = the whole run.  The run must reach it.
    machines : machine numbers to sum over; None = every machine except infinite buses.
    reference : angle reference (see :func:`angle_deviation`); the default
        :data:`ANGLE_REFERENCE` is each machine's own angle.
    svc_bus : bus number of an SVC; adds ``svc_weight`` times the integral of its squared
        voltage-magnitude deviation, eq. 4.26 (in the total, not in per-machine values).
    per_machine : return the (B, n) values J_i of eq. 3.76 instead of their sum.
    penalty : see :func:`penalise`.
    """
    k = np.array(_weights(weights, 3, "weights"))
    t_end = _horizon(result, t_final)
    per = ise_terms(result, t_final=t_end, machines=machines, reference=reference) @ k
    if per_machine:
        return penalise(result, per, t_end, penalty)
    total = per.sum(axis=1)
    if svc_bus is not None:
        v = result.V[:, :, _bus_column(result, svc_bus)]
        total = total + float(svc_weight) * integrate(result.t, (v - v[:1]) ** 2, 0.0, t_end)
    return penalise(result, total, t_end, penalty)


def ise_terms(result, *, t_final: float | None = T_FINAL, machines: Sequence[int] | None = None,
              reference: int | str | None = ANGLE_REFERENCE) -> np.ndarray:
    """The three unweighted integrals of eq. 3.70 / 3.76 per machine, (B, n, 3):
    integral dDelta^2, integral dOmega^2, integral dV_T^2 over [0, t_f].

    J is linear in the weights, J_i = terms[..., :] @ (k1, k2, k3), so a table of J over
    several weight readings needs one simulation (the sensitivity of docs/theory.md §7).
    No penalty is applied: a failed run's terms are those of the part it completed.
    """
    t_end = _horizon(result, t_final)
    cols = _machine_columns(result, machines)
    if reference is None and result.integrals is not None:
        return _integrals(result, ("ddelta2", "domega2", "dVt2"), 0.0, t_end)[:, cols]
    d_delta = angle_deviation(result, reference)[:, :, cols]
    d_omega = result.omega[:, :, cols] - 1.0
    d_vt = result.Vt[:, :, cols] - result.Vt[:1, :, cols]
    squares = np.stack([d_delta ** 2, d_omega ** 2, d_vt ** 2], axis=-1)
    return integrate(result.t, squares, 0.0, t_end)


def itae(result, *, weights: Sequence[float] = ITAE_WEIGHTS, t_start: float = 0.0,
         t_final: float | None = T_FINAL, machines: Sequence[int] | None = None, case=None,
         per_machine: bool = False, penalty: float = PENALTY) -> np.ndarray:
    """Integral of time-weighted absolute errors, eq. 5.4 (one machine) / 5.34 (summed).

    J = sum_i integral_{t_start}^{t_final} t [kp |dP_ei| + kw |dOmega_i| + kv |dV_Ti|] dt
    with the absolute time t as weight, so a window [t_start, t_final] gives the windowed
    ITAE of docs/theory.md §10 (R1).  ``weights`` = (kp, kw, kv).  dP_e is on the machine base (R4)
    when ``case`` is given (its ``mac_con`` bases and ``basmva``), else on the system
    base of the Result.  Other arguments as in :func:`ise`.
    """
    kp, kw, kv = _weights(weights, 3, "weights")
    t_end = _horizon(result, t_final)
    if not 0.0 <= t_start < t_end:
        raise SynergridError(f"itae: t_start must lie in [0, {t_end:g}) s, got {t_start:g}")
    cols = _machine_columns(result, machines)
    to_base = 1.0 if case is None else case.basmva / _machine_bases(result, case)[cols]
    if result.integrals is not None:
        terms = _integrals(result, ("t_dPe", "t_domega", "t_dVt"), t_start, t_end)[:, cols]
        per = kp * to_base * terms[..., 0] + kw * terms[..., 1] + kv * terms[..., 2]
        return penalise(result, per if per_machine else per.sum(axis=1), t_end, penalty)
    pe = result.Pe[:, :, cols] * to_base
    d_pe = np.abs(pe - pe[:1])
    d_omega = np.abs(result.omega[:, :, cols] - 1.0)
    d_vt = np.abs(result.Vt[:, :, cols] - result.Vt[:1, :, cols])
    t = result.t[:, None, None]
    per = integrate(result.t, t * (kp * d_pe + kw * d_omega + kv * d_vt), t_start, t_end)
    return penalise(result, per if per_machine else per.sum(axis=1), t_end, penalty)


def tie_line_power(result, case, lines: Sequence[Sequence[int]], scenario=None) -> np.ndarray:
    """Active power (pu, system base) sent over the listed circuits, (nt, B).

    ``lines`` are ``(from bus, to bus, circuit)`` triples as in scenario files; the flow is
    measured at the first bus named, P = Re(V_f conj(y_ff V_f + y_ft V_t)) with the pi-model
    admittances of the line table.  A circuit that the ``scenario`` has out of service
    (or open at either end) carries nothing in that interval.
    """
    from synergrid.network.ybus import BusIndex, branch_admittances

    if len(lines) == 0:
        raise SynergridError("tie_line_power: name at least one circuit (from, to, circuit)")
    index = BusIndex.of(case)
    br = branch_admittances(case)
    open_rows = _open_rows(result, case, scenario)
    vc = result.V * np.exp(1j * result.theta)
    total = np.zeros(result.V.shape[:2])
    for spec in lines:
        row, forward = _circuit(case, spec)
        f, t = (case.line.from_bus[row], case.line.to_bus[row])
        pf, pt = index.position(f), index.position(t)
        if forward:
            current = br.yff[row] * vc[:, :, pf] + br.yft[row] * vc[:, :, pt]
            p = (vc[:, :, pf] * current.conj()).real
        else:
            current = br.ytf[row] * vc[:, :, pf] + br.ytt[row] * vc[:, :, pt]
            p = (vc[:, :, pt] * current.conj()).real
        total += np.where(open_rows[:, row][:, None], 0.0, p)
    return total


def tie_line_ise(result, case, lines: Sequence[Sequence[int]], scenario=None, *,
                 weight: float = 1.0, t_final: float | None = T_FINAL,
                 penalty: float = PENALTY) -> np.ndarray:
    """weight * integral_0^t_f dP_tie^2 dt, the tie-line term of eq. 4.33 [A], (B,).

    dP_tie is the deviation of :func:`tie_line_power` from its pre-disturbance value.
    """
    t_end = _horizon(result, t_final)
    p = tie_line_power(result, case, lines, scenario)
    value = float(weight) * integrate(result.t, (p - p[:1]) ** 2, 0.0, t_end)
    return penalise(result, value, t_end, penalty)


def angle_deviation(result, reference: int | str | None = "auto") -> np.ndarray:
    """Rotor-angle deviations from their pre-disturbance values, (nt, B, nmac) in rad.

    ``reference``: a machine number (angles relative to that machine), None (each
    machine's own angle), or ``"auto"``: own angles when the run holds an infinite bus
    (:func:`infinite_buses`), else relative to machine 1 (docs/theory.md §7 [A]),
    so that a common drift of the system frequency does not count as a swing.
    """
    if reference == "auto":
        reference = None if infinite_buses(result).any() else \
            int(result.machine_numbers[0] if 1 not in result.machine_numbers else 1)
    if reference is None:
        delta = result.delta
    elif isinstance(reference, (int, np.integer)):
        delta = result.relative_angles(int(reference))
    else:
        raise SynergridError(f"reference must be a machine number, None or 'auto', "
                             f"got {reference!r}")
    return delta - delta[:1]


def infinite_buses(result) -> np.ndarray:
    """(nmac,) bool: machines held still (speed exactly 1 pu, angle constant) in every
    element while some other machine moves: the infinite buses of the run.

    In a run where nothing moves (a flat start) no machine is singled out.
    """
    omega = np.where(np.isnan(result.omega), 1.0, result.omega)
    delta = result.delta
    steady = np.where(np.isnan(delta), delta[:1], delta) == delta[:1]
    held = (omega == 1.0).all(axis=(0, 1)) & steady.all(axis=(0, 1))
    return held if not held.all() else np.zeros_like(held)


def integrate(t: np.ndarray, f: np.ndarray, t_start: float, t_end: float) -> np.ndarray:
    """Trapezoidal integral of ``f`` (nt, ...) over [t_start, t_end], the ends interpolated.

    Between two grid points f is taken as linear, so a window that does not start or end
    on a grid point is integrated exactly for that interpolant.  Returns f's shape without
    the time axis.
    """
    t = np.asarray(t, dtype=float)
    inner = np.flatnonzero((t > t_start) & (t < t_end))
    grid = np.concatenate([[t_start], t[inner], [t_end]])
    return np.trapezoid(_interpolate(t, f, grid), grid, axis=0)


def _integrals(result, names: Sequence[str], t_start: float, t_end: float) -> np.ndarray:
    """(B, nmac, len(names)): the integrals ``names`` (``Result.integrals`` columns) over
    [t_start, t_end], from the run's own integrals (docs/theory.md eq (13.11)); between two
    rows they are interpolated linearly."""
    from synergrid.engine.result import INTEGRALS

    q = result.integrals[..., [INTEGRALS.index(n) for n in names]]
    ends = _interpolate(np.asarray(result.t, dtype=float), q, np.array([t_start, t_end]))
    return ends[1] - ends[0]


def penalise(result, values: np.ndarray, t_final: float, penalty: float = PENALTY) -> np.ndarray:
    """``values`` with every element that failed before ``t_final`` replaced by a penalty.

    An element that lost synchronism or diverged at t_stop <= t_final scores
    ``penalty * (2 - t_stop / t_final)``: at least ``penalty``, more the earlier it failed,
    so that the optimiser still ranks failed particles.  A value that is not finite for
    any other reason scores ``2 * penalty``.  Per-machine values (B, n) are replaced row
    by row.
    """
    values = np.array(values, dtype=float)
    if not np.isfinite(penalty) or penalty <= 0:
        raise SynergridError(f"penalty must be a finite positive number, got {penalty!r}")
    for b, status in enumerate(result.status):
        if not status.ok and status.t is not None and status.t <= t_final + _T_TOL:
            values[b] = penalty * (2.0 - max(status.t, 0.0) / t_final)
    return np.where(np.isfinite(values), values, 2.0 * penalty)


# ---------------------------------------------------------------------- helpers
def _weights(weights: Sequence[float], n: int, name: str) -> tuple[float, ...]:
    w = np.asarray(weights, dtype=float).ravel()
    if w.size != n or not np.all(np.isfinite(w)) or np.any(w < 0):
        raise SynergridError(f"{name} must be {n} finite non-negative numbers, got {list(weights)}")
    return tuple(float(x) for x in w)


def _horizon(result, t_final: float | None) -> float:
    """The end of the integration window, checked against the run."""
    end = float(result.t[-1])
    if t_final is None:
        return end
    t_final = float(t_final)
    if not t_final > 0:
        raise SynergridError(f"t_final must be > 0 s, got {t_final:g}")
    if t_final > end + _T_TOL:
        raise SynergridError(f"t_final = {t_final:g} s is beyond the end of the run "
                             f"({end:g} s): simulate longer or pass a shorter t_final")
    return t_final


def _machine_columns(result, machines: Sequence[int] | None) -> np.ndarray:
    if machines is None:
        cols = np.flatnonzero(~infinite_buses(result))
        if cols.size == 0:
            raise SynergridError("the run has no machine other than infinite buses to score")
        return cols
    cols = np.array([result.machine_index(int(m)) for m in machines], dtype=int)
    if cols.size == 0:
        raise SynergridError("machines: name at least one machine number")
    return cols


def _bus_column(result, bus: int) -> int:
    hits = np.flatnonzero(result.bus_numbers == int(bus))
    if hits.size == 0:
        raise SynergridError(f"there is no bus {bus} in the result")
    return int(hits[0])


def _machine_bases(result, case) -> np.ndarray:
    """MVA base of each machine of the Result, from the case's mac_con."""
    numbers = np.rint(case.mac_con.number).astype(int)
    if not np.array_equal(np.sort(numbers), np.sort(result.machine_numbers)):
        raise SynergridError(f"case {case.name} does not have the machines of the result")
    order = {int(n): i for i, n in enumerate(numbers)}
    return np.array([case.mac_con.mva[order[int(n)]] for n in result.machine_numbers])


def _interpolate(t: np.ndarray, f: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """Linear interpolation of f (nt, ...) along axis 0 onto ``grid`` (inside [t0, t_end])."""
    k = np.clip(np.searchsorted(t, grid, side="right") - 1, 0, t.size - 2)
    span = t[k + 1] - t[k]
    w = np.where(span > 0, (grid - t[k]) / np.where(span > 0, span, 1.0), 0.0)
    w = w.reshape((-1,) + (1,) * (f.ndim - 1))
    return (1.0 - w) * f[k] + w * f[k + 1]


def _circuit(case, spec: Sequence[int]) -> tuple[int, bool]:
    """(line row, measured at the row's from end?) of circuit ``(a, b, c)``."""
    try:
        a, b, c = (int(x) for x in spec)
    except (TypeError, ValueError):
        raise SynergridError(f"a tie line is (from bus, to bus, circuit), got {spec!r}") from None
    lf = np.rint(case.line.from_bus).astype(int)
    lt = np.rint(case.line.to_bus).astype(int)
    rows = [r for r in range(lf.size) if {lf[r], lt[r]} == {a, b}]
    if not 1 <= c <= len(rows):
        raise SynergridError(f"case {case.name} has {len(rows)} circuit(s) between buses {a} "
                             f"and {b}, not circuit {c}")
    row = rows[c - 1]
    return row, bool(lf[row] == a)


def _open_rows(result, case, scenario) -> np.ndarray:
    """(nt, nline) bool: line rows out of service (or open at one end) at each time point."""
    nline = len(case.line)
    out = np.zeros((result.t.size, nline), dtype=bool)
    if scenario is None:
        return out
    segments = scenario.segments(case)
    for k, seg in enumerate(segments):
        last = k == len(segments) - 1
        at = (result.t >= seg.t0 - _T_TOL) & ((result.t < seg.t1 - _T_TOL) | last)
        rows = list(seg.topology.lines_out) + [r for r, _, _ in seg.topology.stub_faults]
        if rows:
            out[np.ix_(at, rows)] = True
    return out
