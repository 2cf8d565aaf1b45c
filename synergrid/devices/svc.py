"""Static var compensators: a variable shunt susceptance at a retained bus, two models.

- ``pst`` (``svc_con``, PST 3.0 ``svc``): a regulator K_R (1 + s T_C)/((1 + s T_B)(1 + s T_R))
  on the voltage error drives the susceptance B_cv within [B_min, B_max] (eq. S-1).
- ``tcr`` (``shc_con`` + ``svcm_ctrl``, the dissertation's thyristor-controlled reactor
  with a fixed capacitor, docs/theory.md §3.3): a PI regulator with anti-windup orders the
  firing angle alpha in [pi/2, pi], a first-order firing delay T_d follows it, and the
  susceptance is B(alpha) = 1/X_C - (2(pi - alpha) + sin 2 alpha)/(pi X_L) (eq. 4.4, S-2).

Both are capacitive positive, per unit on the system base, and inject Q = B |V|^2.  Each
is initialised from the load-flow reactive generation Q_g at its bus (B_0 = Q_g/V_0^2);
that generation is then no longer a negative load.  Each has a supplementary input u
added to its voltage reference, where a damping controller puts its signal
(docs/models.md, "Extension points").

States, three per SVC: ``pst``: B_cv, the lead-lag state B_con, (unused); ``tcr``: alpha,
the PI integrator (its output, rad), (unused).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from synergrid._jitcache import kernel
from synergrid.devices.blocks import T_MIN, clip, nonwindup, pst_limit
from synergrid.errors import SimulationError

PST, TCR = 0, 1
MODEL_NAMES = ("pst", "tcr")
NS = 3
BCV, BCON = 0, 1
ALPHA, XI = 0, 1
STATE_NAMES = {PST: ("B_cv", "B_con", "unused"), TCR: ("alpha", "pi_integrator", "unused")}

(TYPE, BMAX, BMIN, KR, TR, A, TB, VREF, XC, XL, KP, KI, TD, REGULATED, COMPAT) = range(15)
NP = 15
#: The dissertation's firing delay, "about 3 ms" (docs/theory.md §3.3); no data column holds it.
FIRING_DELAY = 0.003
#: Firing-angle range of the TCR (rad).
ALPHA_MIN, ALPHA_MAX = 0.5 * math.pi, math.pi
#: PST drops a negative damping signal while the SVC bus voltage is below this (pu).
PST_LOW_VOLTAGE_DAMPING = 0.9


def has_svc(case) -> bool:
    """Whether the case has SVCs of either model."""
    return case.has("svc_con") or case.has("shc_con")


def tcr_susceptance(alpha, xc, xl):
    """B(alpha) of a TCR beside a fixed capacitor, docs/theory.md eq (4.4) (system base)."""
    return 1.0 / xc - (2.0 * (np.pi - alpha) + np.sin(2.0 * alpha)) / (np.pi * xl)


def tcr_firing_angle(B: np.ndarray, xc: np.ndarray, xl: np.ndarray) -> np.ndarray:
    """The firing angle in [pi/2, pi] with B(alpha) = B (B is increasing in alpha)."""
    lo = np.full(np.shape(B), ALPHA_MIN)
    hi = np.full(np.shape(B), ALPHA_MAX)
    for _ in range(64):
        mid = 0.5 * (lo + hi)
        above = tcr_susceptance(mid, xc, xl) > B
        hi = np.where(above, mid, hi)
        lo = np.where(above, lo, mid)
    return 0.5 * (lo + hi)


def _where(case, table: str, k: int) -> str:
    return f"SVC at bus {int(case.table(table).bus[k])} {case.where(table, k)}"


def svc_parameters(case, op, batch: int, pst_compat: bool):
    """Parameters (B, nsvc, NP), initial states (B, nsvc, NS), bus rows and names.

    Returns ``(p, x0, bus_pos, where)``; ``bus_pos`` are 0-based bus rows, ``where`` a
    description per SVC for messages.  ``pst`` SVCs come first (``svc_con`` order), then
    ``tcr`` SVCs (``shc_con`` order).
    """
    rows, buses, where = [], [], []
    if case.has("svc_con"):
        raw = case.svc_con.array
        for k in range(len(raw)):
            r = np.zeros(NP)
            r[TYPE] = PST
            mva = raw[k, 2]
            r[BMAX], r[BMIN] = raw[k, 3] * mva / case.basmva, raw[k, 4] * mva / case.basmva
            r[KR], r[TR] = raw[k, 5], raw[k, 6]
            # PST's svc: column 8 is the lead T_C, column 9 the lag T_B (0: no lead-lag).
            lead, lagt = raw[k, 7], raw[k, 8]
            r[TB] = lagt
            r[A] = lead / lagt if lagt != 0 else 1.0
            r[REGULATED] = 1.0
            w = _where(case, "svc_con", k)
            if r[TR] < T_MIN:
                raise SimulationError("the SVC regulator needs T_R > 0 (svc_con column 7)",
                                      device=w)
            if r[KR] == 0:
                raise SimulationError("the SVC regulator gain K_R (svc_con column 6) is zero",
                                      device=w)
            if r[BMIN] > r[BMAX]:
                raise SimulationError(f"B_min = {raw[k, 4]:g} exceeds B_max = {raw[k, 3]:g}",
                                      device=w)
            rows.append(r)
            buses.append(raw[k, 1])
            where.append(w)
    if case.has("shc_con"):
        shc = case.shc_con
        ctrl = case.table("svcm_ctrl").array if case.has("svcm_ctrl") else np.zeros((0, 8))
        for k in range(len(shc)):
            w = _where(case, "shc_con", k)
            if shc.model[k] != 0:
                raise SimulationError("a STATCOM (shc_con column 4 = 1) is not modelled; only "
                                      "the SVC (0) is", device=w)
            if shc.xt[k] != 0:
                raise SimulationError("an SVC behind a coupling transformer (shc_con column 5 "
                                      "!= 0) is not modelled", device=w)
            r = np.zeros(NP)
            r[TYPE] = TCR
            r[XC] = shc.Xc[k]
            r[XL] = shc.Xc[k] * shc.XlXc[k]
            r[BMIN], r[BMAX] = 1.0 / r[XC] - 1.0 / r[XL], 1.0 / r[XC]
            reg = [j for j in range(len(ctrl)) if ctrl[j, 0] == k + 1]
            if len(reg) > 1:
                raise SimulationError(f"svcm_ctrl has {len(reg)} rows for this SVC", device=w)
            on = bool(reg) and ctrl[reg[0], 1] != 0 and shc.control[k] != 0
            if on:
                r[KP], r[KI] = ctrl[reg[0], 2], ctrl[reg[0], 3]
            r[TD] = FIRING_DELAY
            r[REGULATED] = 1.0 if on else 0.0
            rows.append(r)
            buses.append(shc.bus[k])
            where.append(w)
    n = len(rows)
    p = np.zeros((batch, n, NP))
    if n:
        p[:] = np.array(rows)[None]
    p[..., COMPAT] = 1.0 if pst_compat else 0.0
    bus_pos = op.index.positions(np.array(buses), case=case,
                                 table="svc_con") if n else np.zeros(0, np.int64)
    if len(set(bus_pos.tolist())) < n:
        raise SimulationError("two SVCs at one bus are not supported", device=where[0])
    x0 = np.zeros((batch, n, NS))
    return p, x0, np.asarray(bus_pos, dtype=np.int64), where


def init_svcs(p: np.ndarray, x0: np.ndarray, q_svc: np.ndarray, v0: np.ndarray,
              where: list[str]) -> None:
    """Initial states and V_ref, in place, from each SVC's load-flow Q (system base) and
    bus voltage: B_0 = Q/V_0^2; ``pst``: V_ref = V_0 + B_0/K_R (PST); ``tcr``: V_ref = V_0
    (the integrator holds the error at zero), alpha_0 = B^-1(B_0)."""
    b0 = q_svc / v0 ** 2
    for k in range(p.shape[1]):
        lo, hi = p[0, k, BMIN], p[0, k, BMAX]
        if not lo - 1e-9 <= b0[k] <= hi + 1e-9:
            raise SimulationError(
                f"the initial susceptance B_0 = Q_g/V^2 = {b0[k]:.4g} pu (system base) is "
                f"outside [{lo:.4g}, {hi:.4g}]: the load flow asks for more reactive power "
                "than the SVC has", device=where[k])
    pst = p[..., TYPE] == PST
    kr = np.where(pst, p[..., KR], 1.0)
    p[..., VREF] = np.where(pst, v0 + b0 / kr, v0)
    x0[..., BCV] = np.where(pst, b0, 0.0)
    x0[..., BCON] = np.where(pst, b0 * (1.0 - p[..., A]) / kr, 0.0)
    alpha = tcr_firing_angle(np.broadcast_to(b0, p.shape[:2]), np.where(pst, 1.0, p[..., XC]),
                             np.where(pst, 1.0, p[..., XL]))
    x0[..., ALPHA] = np.where(pst, x0[..., ALPHA], alpha)
    x0[..., XI] = np.where(pst, x0[..., XI], alpha)


def state_limits(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (B, nsvc, NS): the non-windup bounds (B_cv of ``pst``; the TCR's
    integrator, whose output is the firing angle order)."""
    lo = np.full(p.shape[:2] + (NS,), -np.inf)
    hi = np.full(p.shape[:2] + (NS,), np.inf)
    pst = p[..., TYPE] == PST
    lo[..., BCV] = np.where(pst, p[..., BMIN], -np.inf)
    hi[..., BCV] = np.where(pst, p[..., BMAX], np.inf)
    lo[..., XI] = np.where(pst, -np.inf, ALPHA_MIN)
    hi[..., XI] = np.where(pst, np.inf, ALPHA_MAX)
    return lo, hi


@njit(cache=True)
def susceptance(p: np.ndarray, x: np.ndarray, o: int) -> float:
    """The SVC's susceptance (system base, capacitive positive) at state ``x[o:]``."""
    if p[TYPE] == PST:
        return x[o + BCV]
    a = x[o + ALPHA]
    return 1.0 / p[XC] - (2.0 * (math.pi - a) + math.sin(2.0 * a)) / (math.pi * p[XL])


@kernel
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, v: float, u: float) -> None:
    """Rates of the SVC whose states start at ``x[o]``, for bus voltage ``v`` and the
    supplementary input ``u`` (eqs. S-1, S-2)."""
    dx[o] = 0.0
    dx[o + 1] = 0.0
    dx[o + 2] = 0.0
    if p[REGULATED] == 0.0:
        return
    if p[TYPE] == PST:
        if v < PST_LOW_VOLTAGE_DAMPING and u < 0.0:
            u = 0.0
        err = p[VREF] + u - v
        if p[TB] >= T_MIN:
            dx[o + BCON] = ((1.0 - p[A]) * err - x[o + BCON]) / p[TB]
        rate = (p[KR] * (p[A] * err + x[o + BCON]) - x[o + BCV]) / p[TR]
        if p[COMPAT] != 0.0:
            _, dx[o + BCV] = pst_limit(x, o + BCV, rate, p[BMIN], p[BMAX], False, True)
        else:
            dx[o + BCV] = nonwindup(x[o + BCV], rate, p[BMIN], p[BMAX])
        return
    xi = clip(x[o + XI], ALPHA_MIN, ALPHA_MAX)
    x[o + XI] = xi
    err = p[VREF] + u - v
    order = xi + p[KP] * err
    rate = p[KI] * err
    if (order >= ALPHA_MAX and rate > 0.0) or (order <= ALPHA_MIN and rate < 0.0):
        rate = 0.0
    dx[o + XI] = nonwindup(xi, rate, ALPHA_MIN, ALPHA_MAX)
    dx[o + ALPHA] = (clip(order, ALPHA_MIN, ALPHA_MAX) - x[o + ALPHA]) / p[TD]
