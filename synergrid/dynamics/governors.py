"""The simple thermal turbine-governor (PST ``tg``, tg_con type 1).

Speed droop, servo lag, governor lead-lag and turbine (HP + reheater) lead-lag
(docs/models.md, "Governor")::

    demand = clip(P_ref + (w_f - w)/R, 0, T_max)
    P_m    = ((1 + s T_4)/(1 + s T_5)) ((1 + s T_3)/(1 + s T_c)) (1/(1 + s T_s)) demand

P_m is on the machine base.  States, three per governor: servo, governor lead-lag,
turbine lead-lag.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from synergrid.dynamics.blocks import clip, lag, lag_init, leadlag, leadlag_init
from synergrid.dynamics.parameters import fill_columns
from synergrid.errors import SimulationError

NS = 3
SERVO, GOV, TURB = range(NS)
STATE_NAMES = ("servo", "governor", "turbine")

WF, RINV, TMAX, TS, TC, T3, T4, T5, PREF = range(9)
NP = 9
#: ``params`` keys ``tg_con.<name>`` that may vary over the batch.
BATCH_COLUMNS = {"wf": WF, "R_inv": RINV, "Tmax": TMAX, "Ts": TS, "Tc": TC, "T3": T3,
                 "T4": T4, "T5": T5}


def governor_parameters(case, overrides: dict, batch: int) -> np.ndarray:
    """The (B, ntg, NP) parameter array (P_ref is set by :func:`init_governors`)."""
    tg = case.tg_con
    n = len(tg)
    for k in range(n):
        if int(round(tg.type[k])) != 1:
            raise SimulationError(f"turbine-governor type {tg.type[k]:g} is not supported "
                                  "(1: simple thermal)", device=_where(case, k))
    p = np.zeros((batch, n, NP))
    fill_columns(p, tg, BATCH_COLUMNS, overrides)
    return p


def _where(case, k: int) -> str:
    return f"governor of machine {int(case.tg_con.machine[k])} {case.where('tg_con', k)}"


def init_governors(case, p: np.ndarray, pm0: np.ndarray) -> np.ndarray:
    """Initial states (B, ntg, NS) that hold the mechanical power ``pm0``; sets ``P_ref``."""
    for k in range(p.shape[1]):
        if np.any(pm0[:, k] > p[:, k, TMAX]) or np.any(pm0[:, k] < 0):
            raise SimulationError(f"initial mechanical power {pm0[0, k]:.4g} pu (machine base) "
                                  f"is outside [0, T_max = {p[0, k, TMAX]:g}]; check the "
                                  "machine base", device=_where(case, k))
    x = np.zeros(p.shape[:2] + (NS,))
    x[..., SERVO] = lag_init(pm0)
    x[..., GOV] = leadlag_init(pm0, p[..., T3], p[..., TC])
    x[..., TURB] = leadlag_init(pm0, p[..., T4], p[..., T5])
    p[..., PREF] = pm0
    return x


@njit(cache=True)
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, w: float) -> float:
    """Rates of the governor whose states start at ``x[o]``; returns P_m (machine base)."""
    demand = clip(p[PREF] + (p[WF] - w) * p[RINV], 0.0, p[TMAX])
    servo, dx[o + SERVO] = lag(x[o + SERVO], demand, 1.0, p[TS])
    gov, dx[o + GOV] = leadlag(x[o + GOV], servo, p[T3], p[TC])
    pm, dx[o + TURB] = leadlag(x[o + TURB], gov, p[T4], p[T5])
    return pm
