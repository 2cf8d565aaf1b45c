"""The conventional power system stabiliser (PST ``pss``, pss_con types 1 and 2; docs/theory.md §5.1).

Washout, gain and two lead-lag stages with output limits::

    V_s = clip( K (s T_w/(1 + s T_w)) ((1 + s T_1)/(1 + s T_2)) ((1 + s T_3)/(1 + s T_4)) u,
                V_min, V_max )

with input ``u`` the rotor speed (type 1) or the electrical power on the machine base
(type 2).  A stage whose lag time constant is below 1 ms is left out (unit gain), as PST
does for T_4.  States, three per PSS: washout, first and second lead-lag.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from synergrid.dynamics.blocks import T_MIN, clip, leadlag, washout, washout_init
from synergrid.dynamics.parameters import fill_columns
from synergrid.errors import SimulationError

NS = 3
WO, LL1, LL2 = range(NS)
STATE_NAMES = ("washout", "leadlag1", "leadlag2")

TYPE, K, TW, T1, T2, T3, T4, VMAX, VMIN = range(9)
NP = 9
#: ``params`` keys ``pss_con.<name>`` that may vary over the batch.
BATCH_COLUMNS = {"K": K, "Tw": TW, "T1": T1, "T2": T2, "T3": T3, "T4": T4,
                 "Vmax": VMAX, "Vmin": VMIN}


def pss_parameters(case, overrides: dict, batch: int) -> np.ndarray:
    """The (B, npss, NP) parameter array, checked (type, washout and lead-lag time constants)."""
    pss = case.pss_con
    n = len(pss)
    p = np.zeros((batch, n, NP))
    p[..., TYPE] = np.rint(pss.type)
    fill_columns(p, pss, BATCH_COLUMNS, overrides)
    for k in range(n):
        where = _where(case, k)
        if p[0, k, TYPE] not in (1, 2):
            raise SimulationError(f"PSS type {p[0, k, TYPE]:g} is not supported "
                                  "(1 speed input, 2 power input)", device=where)
        if np.any(p[:, k, TW] < T_MIN):
            raise SimulationError("the washout time constant T_w must be > 0", device=where)
        for lead, lag, names in ((T1, T2, "T1/T2"), (T3, T4, "T3/T4")):
            if np.any((p[:, k, lag] < T_MIN) & (p[:, k, lead] >= T_MIN)):
                raise SimulationError(f"lead-lag {names} has a lead but no lag time constant",
                                      device=where)
    return p


def _where(case, k: int) -> str:
    return f"PSS of machine {int(case.pss_con.machine[k])} {case.where('pss_con', k)}"


def init_pss(p: np.ndarray, u0: np.ndarray) -> np.ndarray:
    """Initial states (B, npss, NS) for a steady input ``u0``: the output is then zero."""
    x = np.zeros(p.shape[:2] + (NS,))
    x[..., WO] = washout_init(u0)
    return x


@njit(cache=True)
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, u: float) -> float:
    """Rates of the PSS whose states start at ``x[o]``; returns its limited output V_s."""
    y1, dx[o + WO] = washout(x[o + WO], u, p[TW])
    y2, dx[o + LL1] = leadlag(x[o + LL1], p[K] * y1, p[T1], p[T2])
    y3, dx[o + LL2] = leadlag(x[o + LL2], y2, p[T3], p[T4])
    return clip(y3, p[VMIN], p[VMAX])
