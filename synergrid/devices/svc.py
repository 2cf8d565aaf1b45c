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
from synergrid.devices.spec import (Column, DeviceOutput, ModelSpec, Param, derived_table,
                                    slot_map)
from synergrid.errors import SimulationError

PST, TCR = 0, 1
MODEL_NAMES = ("pst", "tcr")
NS = 3
BCV, BCON = 0, 1
ALPHA, XI = 0, 1
STATE_NAMES = {PST: ("B_cv", "B_con", "unused"), TCR: ("alpha", "pi_integrator", "unused")}

#: PST's ``svc`` (declared once: :data:`PST_SPEC`; ``svc_con`` columns 3 on, in order).
_PST_PARAMS = (
    Param("mva", "MVA", "SVC base", 100.0, positive=True, dyr=None),
    Param("Bmax", "pu", "maximum susceptance (SVC base)", dyr=None),
    Param("Bmin", "pu", "minimum susceptance (SVC base)", dyr=None),
    Param("Kr", "pu", "regulator gain", dyr=None),
    Param("Tr", "s", "regulator time constant", nonnegative=True, dyr=None),
    Param("Tc", "s", "lead time constant of the regulator's lead-lag", nonnegative=True,
          dyr=None),
    Param("Tb", "s", "lag time constant of the regulator's lead-lag (0: none)",
          nonnegative=True, dyr=None))


def _shc(name, unit, meaning, default=0.0, **flags) -> Param:
    return Param(name, unit, meaning, default, dyr=None, **flags)


def _ctrl(name, unit, meaning, **flags) -> Param:
    return Param(name, unit, meaning, dyr=None, table="svcm_ctrl", **flags)


#: The dissertation's TCR (:data:`TCR_SPEC`): ``shc_con`` columns 3 on, then its PI
#: regulator's ``svcm_ctrl`` columns 3 on (the columns it does not model are named so).
_TCR_PARAMS = (
    _shc("control", "-", "0 fixed reactance/voltage, 1 voltage magnitude control",
         integer=True),
    _shc("model", "-", "0 SVC, 1 STATCOM", integer=True, nonnegative=True),
    _shc("xt", "pu", "transformer reactance", nonnegative=True),
    _shc("Xc", "pu", "|Xc| capacitor reactance", positive=True),
    _shc("XlXc", "-", "ratio Xl/Xc", positive=True),
    _shc("lf", "-", "load-flow solution flag"),
    _shc("alpha_crit", "rad", "critical firing angle"),
    _shc("Cdc", "pu", "dc side capacitor (STATCOM)"),
    _shc("Vdc", "kV", "dc side voltage level (STATCOM)"),
    _shc("kV", "kV", "ac base voltage"),
    _shc("turns", "-", "transformer turns ratio"),
    _ctrl("Kp", "pu", "proportional gain"),
    _ctrl("Ki", "pu/s", "integral gain"),
    _ctrl("c5", "-", "unused"),
    _ctrl("c6", "-", "unused"),
    _ctrl("Ilim", "pu", "limit of the regulator current"),
    _ctrl("c8", "-", "unused"))

#: Parameter slots, by name: the declared parameters the kernel reads (PST's, on the
#: system base, then the TCR's), then those the builder derives (the model code, the
#: lead ratio a = T_C/T_B, V_ref, X_L = X_C X_L/X_C, the firing delay, the regulator's
#: switch and the PST-compatibility flag).  A TCR's B_max, B_min are derived from its
#: reactances.
SLOTS = slot_map((*_PST_PARAMS, *_TCR_PARAMS),
                 ("Bmax", "Bmin", "Kr", "Tr", "Tb", "Xc", "Kp", "Ki"),
                 ("type", "a", "Vref", "Xl", "Td", "regulated", "compat"))
(BMAX, BMIN, KR, TR, TB, XC, KP, KI, TYPE, A, VREF, XL, TD, REGULATED, COMPAT) = \
    SLOTS.values()
NP = len(SLOTS)
#: The dissertation's firing delay, "about 3 ms" (docs/theory.md §3.3); no data column holds it.
FIRING_DELAY = 0.003
#: Firing-angle range of the TCR (rad).
ALPHA_MIN, ALPHA_MAX = 0.5 * math.pi, math.pi
#: PST drops a negative damping signal while the SVC bus voltage is below this (pu).
PST_LOW_VOLTAGE_DAMPING = 0.9
#: The signal recorded for every SVC.
OUTPUTS = (DeviceOutput("B_svc", "svc", None, "pu (system base, capacitive > 0)"),)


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


def _col(table: str, name: str) -> int:
    """The 1-based column of ``table`` that holds ``name`` (for messages)."""
    return TABLES[table].names[name] + 1


def svc_parameters(case, op, batch: int, pst_compat: bool):
    """Parameters (B, nsvc, NP), initial states (B, nsvc, NS), bus rows and names.

    Returns ``(p, x0, bus_pos, where)``; ``bus_pos`` are 0-based bus rows, ``where`` a
    description per SVC for messages.  ``pst`` SVCs come first (``svc_con`` order), then
    ``tcr`` SVCs (``shc_con`` order).
    """
    rows, buses, where = [], [], []
    if case.has("svc_con"):
        t = case.svc_con
        for k in range(len(t)):
            r = np.zeros(NP)
            r[TYPE] = PST
            mva = t.mva[k]
            r[BMAX], r[BMIN] = t.Bmax[k] * mva / case.basmva, t.Bmin[k] * mva / case.basmva
            r[KR], r[TR] = t.Kr[k], t.Tr[k]
            # PST's svc: T_C is the lead, T_B the lag (0: no lead-lag).
            lead, lagt = t.Tc[k], t.Tb[k]
            r[TB] = lagt
            r[A] = lead / lagt if lagt != 0 else 1.0
            r[REGULATED] = 1.0
            w = _where(case, "svc_con", k)
            if r[TR] < T_MIN:
                raise SimulationError(f"the SVC regulator needs T_R > 0 (svc_con column "
                                      f"{_col('svc_con', 'Tr')})", device=w)
            if r[KR] == 0:
                raise SimulationError(f"the SVC regulator gain K_R (svc_con column "
                                      f"{_col('svc_con', 'Kr')}) is zero", device=w)
            if r[BMIN] > r[BMAX]:
                raise SimulationError(f"B_min = {t.Bmin[k]:g} exceeds B_max = {t.Bmax[k]:g}",
                                      device=w)
            rows.append(r)
            buses.append(t.bus[k])
            where.append(w)
    if case.has("shc_con"):
        shc = case.shc_con
        ctrl = case.table("svcm_ctrl").array if case.has("svcm_ctrl") else \
            np.zeros((0, SVCM_CTRL.width))
        number, on, kp, ki = (SVCM_CTRL.names[n] for n in ("number", "on", "Kp", "Ki"))
        for k in range(len(shc)):
            w = _where(case, "shc_con", k)
            if shc.model[k] != 0:
                raise SimulationError(f"a STATCOM (shc_con column {_col('shc_con', 'model')} "
                                      "= 1) is not modelled; only the SVC (0) is", device=w)
            if shc.xt[k] != 0:
                raise SimulationError("an SVC behind a coupling transformer (shc_con column "
                                      f"{_col('shc_con', 'xt')} != 0) is not modelled",
                                      device=w)
            r = np.zeros(NP)
            r[TYPE] = TCR
            r[XC] = shc.Xc[k]
            r[XL] = shc.Xc[k] * shc.XlXc[k]
            r[BMIN], r[BMAX] = 1.0 / r[XC] - 1.0 / r[XL], 1.0 / r[XC]
            reg = [j for j in range(len(ctrl)) if ctrl[j, number] == k + 1]
            if len(reg) > 1:
                raise SimulationError(f"svcm_ctrl has {len(reg)} rows for this SVC", device=w)
            active = bool(reg) and ctrl[reg[0], on] != 0 and shc.control[k] != 0
            if active:
                r[KP], r[KI] = ctrl[reg[0], kp], ctrl[reg[0], ki]
            r[TD] = FIRING_DELAY
            r[REGULATED] = 1.0 if active else 0.0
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


#: The two SVC models' declarations: their parameters (unit, range, default, table
#: column; neither is read from DYR files), states, equations, functions and recorded
#: signal.  The registry line reads :data:`NS`, :data:`STATE_NAMES` and :data:`OUTPUTS`.
PST_SPEC = ModelSpec(
    "svc", "svc", "svc_con", PST, "PST's SVC: a susceptance regulator with lead-lag",
    _PST_PARAMS, states=STATE_NAMES[PST], equations="docs/models.md S-1", pst="svc",
    parameters=svc_parameters, initialise=init_svcs, kernel=evaluate, outputs=OUTPUTS)
TCR_SPEC = ModelSpec(
    "tcr", "svc", "shc_con", TCR, "the dissertation's TCR with a fixed capacitor, PI "
    "firing-angle control", _TCR_PARAMS, states=STATE_NAMES[TCR],
    equations="docs/models.md S-2, docs/theory.md (4.4)", parameters=svc_parameters,
    initialise=init_svcs, kernel=evaluate, outputs=OUTPUTS)
SPECS = (PST_SPEC, TCR_SPEC)


def _key(name: str, meaning: str, default: float = 0.0, **flags) -> Column:
    return Column(name, "-", meaning, default, **flags)


#: The three tables, derived from the declarations: number (or bus) and the columns
#: that are no model parameter, then the declared parameters' columns in order.
SVC_CON = derived_table(
    "svc_con", "PST static var compensators (susceptance regulator)",
    (_key("number", "SVC number", integer=True, positive=True),
     _key("bus", "bus number", integer=True, positive=True)), SPECS, min_columns=7)
SHC_CON = derived_table(
    "shc_con", "the dissertation's thyristor-controlled SVC / STATCOM (PAT format)",
    (_key("bus", "bus number", integer=True, positive=True),
     Column("Vref", "pu", "reference |V| at the bus", 1.0)), SPECS, min_columns=7)
SVCM_CTRL = derived_table(
    "svcm_ctrl", "the dissertation's SVC internal PI regulator",
    (_key("number", "SVC number", integer=True, positive=True),
     _key("on", "1 controller active, 0 inactive", 1.0, integer=True)), SPECS,
    min_columns=4)
TABLES = {t.name: t for t in (SVC_CON, SHC_CON, SVCM_CTRL)}
