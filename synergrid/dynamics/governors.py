"""Turbine-governors: PST's simple thermal one (``tg``, tg_con type 1) and PSS/E's TGOV1
(tg_con type 2).

PST's: speed droop, servo lag, governor lead-lag and turbine (HP + reheater) lead-lag
(docs/models.md, "Governor")::

    demand = clip(P_ref + (w_f - w)/R, 0, T_max)
    P_m    = ((1 + s T_4)/(1 + s T_5)) ((1 + s T_3)/(1 + s T_c)) (1/(1 + s T_s)) demand

TGOV1 (docs/models.md, "TGOV1"): the limit sits on the valve lag, non-windup, and the
turbine damping D_t acts on the speed deviation after the turbine::

    valve = 1/(1 + s T_1) (P_ref - (w - 1)/R),   held within [V_min, V_max]
    P_m   = ((1 + s T_2)/(1 + s T_3)) valve - D_t (w - 1)

P_m is on the machine base.  States, three per governor: servo (TGOV1: the valve),
governor lead-lag (TGOV1: the turbine lead-lag), turbine lead-lag (unused by TGOV1).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from synergrid.dynamics.blocks import clip, lag, lag_init, leadlag, leadlag_init, nonwindup
from synergrid.dynamics.parameters import fill_columns
from synergrid.errors import SimulationError

NS = 3
SERVO, GOV, TURB = range(NS)
STATE_NAMES = ("servo", "governor", "turbine")

#: Governor types (tg_con column 1).
PST_TG, TGOV1 = 1, 2
# Parameter columns; TGOV1 keeps R_inv = 1/R, T_max = V_max, T_s = T_1, T_c = T_3 and
# T_3 = T_2 (lead) in the PST slots and adds V_min and D_t.
WF, RINV, TMAX, TS, TC, T3, T4, T5, PREF, TYPE, VMIN, DT = range(12)
NP = 12
#: ``params`` keys ``tg_con.<name>`` that may vary over the batch.
BATCH_COLUMNS = {"wf": WF, "R_inv": RINV, "Tmax": TMAX, "Ts": TS, "Tc": TC, "T3": T3,
                 "T4": T4, "T5": T5}


def governor_parameters(case, overrides: dict, batch: int) -> np.ndarray:
    """The (B, ntg, NP) parameter array (P_ref is set by :func:`init_governors`)."""
    tg = case.tg_con
    n = len(tg)
    for k in range(n):
        if int(round(tg.type[k])) not in (PST_TG, TGOV1):
            raise SimulationError(f"turbine-governor type {tg.type[k]:g} is not supported "
                                  "(1: simple thermal, 2: TGOV1)", device=_where(case, k))
    p = np.zeros((batch, n, NP))
    fill_columns(p, tg, BATCH_COLUMNS, overrides)
    p[..., TYPE] = np.rint(tg.type)
    tgov1 = p[..., TYPE] == TGOV1
    p[..., VMIN] = np.where(tgov1, tg["Vmin"], -np.inf)
    p[..., DT] = np.where(tgov1, tg["Dt"], 0.0)
    return p


def state_limits(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (B, ntg, NS): TGOV1's valve is held within [V_min, V_max]
    (non-windup); every other state is free."""
    lo = np.full(p.shape[:2] + (NS,), -np.inf)
    hi = np.full(p.shape[:2] + (NS,), np.inf)
    tgov1 = p[..., TYPE] == TGOV1
    lo[..., SERVO] = np.where(tgov1, p[..., VMIN], -np.inf)
    hi[..., SERVO] = np.where(tgov1, p[..., TMAX], np.inf)
    return lo, hi


def _where(case, k: int) -> str:
    return f"governor of machine {int(case.tg_con.machine[k])} {case.where('tg_con', k)}"


def init_governors(case, p: np.ndarray, pm0: np.ndarray) -> np.ndarray:
    """Initial states (B, ntg, NS) that hold the mechanical power ``pm0``; sets ``P_ref``."""
    for k in range(p.shape[1]):
        tgov1 = p[0, k, TYPE] == TGOV1
        low = p[:, k, VMIN] if tgov1 else 0.0
        if np.any(pm0[:, k] > p[:, k, TMAX]) or np.any(pm0[:, k] < low):
            name = "[V_min, V_max]" if tgov1 else "[0, T_max]"
            raise SimulationError(f"initial mechanical power {pm0[0, k]:.4g} pu (machine base) "
                                  f"is outside {name} = [{np.min(low):g}, {p[0, k, TMAX]:g}]; "
                                  "check the machine base", device=_where(case, k))
    x = np.zeros(p.shape[:2] + (NS,))
    x[..., SERVO] = lag_init(pm0)
    x[..., GOV] = leadlag_init(pm0, p[..., T3], p[..., TC])
    x[..., TURB] = np.where(p[..., TYPE] == TGOV1, 0.0,
                            leadlag_init(pm0, p[..., T4], p[..., T5]))
    p[..., PREF] = pm0
    return x


@njit(cache=True)
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, w: float) -> float:
    """Rates of the governor whose states start at ``x[o]``; returns P_m (machine base).

    TGOV1's valve state arrives held within its limits (the stage's non-windup clamp)."""
    if p[TYPE] == TGOV1:
        dw = w - 1.0
        valve, rate = lag(x[o + SERVO], p[PREF] - dw * p[RINV], 1.0, p[TS])
        dx[o + SERVO] = nonwindup(valve, rate, p[VMIN], p[TMAX])
        turbine, dx[o + GOV] = leadlag(x[o + GOV], valve, p[T3], p[TC])
        dx[o + TURB] = 0.0
        return turbine - p[DT] * dw
    demand = clip(p[PREF] + (p[WF] - w) * p[RINV], 0.0, p[TMAX])
    servo, dx[o + SERVO] = lag(x[o + SERVO], demand, 1.0, p[TS])
    gov, dx[o + GOV] = leadlag(x[o + GOV], servo, p[T3], p[TC])
    pm, dx[o + TURB] = leadlag(x[o + TURB], gov, p[T4], p[T5])
    return pm
