"""PSS/E's IEEEG1 steam turbine-governor (tg_con type 3; docs/theory.md §12.3, eq (12.6)-(12.8)).

The speed deviation through the gain K and the lead-lag (1 + s T_2)/(1 + s T_1) is taken
from the load reference; the servo 1/T_3 turns the error into a valve speed held within
[U_c, U_o], integrated into the valve position held within [P_min, P_max] (non-windup:
the position stops at a limit and leaves it as soon as the rate turns back); four
turbine stages 1/(1 + s T_4) ... 1/(1 + s T_7) in cascade each deliver their fraction::

    e     = P_ref - K ((1 + s T_2)/(1 + s T_1)) (w - 1)
    dGV/dt = clip(e - GV, T_3 U_c, T_3 U_o)/T_3,         GV within [P_min, P_max]
    P_m   = K_1 y_1 + K_3 y_2 + K_5 y_3 + K_7 y_4,   y_k = y_(k-1)/(1 + s T_(k+3)), y_0 = GV

The fractions K_2, K_4, K_6, K_8 drive a second (low-pressure) machine in PSS/E; the
reader refuses them when non-zero.  The fractions are used as given (ANDES scales them
to sum to 1; the two agree when K_1 + K_3 + K_5 + K_7 = 1).  A stage with T below 1 ms
passes its input at once.  P_m is on the machine base.  States, six: governor
lead-lag, valve position, the four turbine stages.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from synergrid._jitcache import kernel
from synergrid.devices.blocks import T_MIN, clip, lag, leadlag, nonwindup
from synergrid.devices.governors.columns import (KT1, PREF, RINV, T1, T2, TMAX, TS, TT1, UC,
                                                  UO, VMIN)

CODE = 3
NS = 6
LL, GV, STAGE1 = 0, 1, 2
STATE_NAMES = ("leadlag", "valve", "stage1", "stage2", "stage3", "stage4")
#: The non-windup limited state and its limits' columns: the valve position within [P_min, P_max].
LIMITED = (GV, VMIN, TMAX)


def _share(p: np.ndarray) -> np.ndarray:
    """K_1 + K_3 + K_5 + K_7: the steady P_m per unit of valve position."""
    return p[..., KT1:KT1 + 4].sum(axis=-1)


def problems(p: np.ndarray) -> Iterator[tuple[np.ndarray, str]]:
    """(bad, message) for the rules of the rows ``p`` (B, NP)."""
    yield _share(p) <= 0.0, "K1 + K3 + K5 + K7 must be > 0"
    yield (p[:, T1] < T_MIN) & (p[:, T2] >= T_MIN), \
        "the governor lead-lag has a lead T2 but no lag T1"
    yield (p[:, UO] < 0.0) | (p[:, UC] > 0.0), "the rate limits need U_c <= 0 <= U_o"
    yield p[:, VMIN] > p[:, TMAX], "P_min is above P_max"


def power_range(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
    """The mechanical powers the governor can hold in steady state, and their name."""
    share = _share(p)
    return p[..., VMIN] * share, p[..., TMAX] * share, "(K1 + K3 + K5 + K7) [P_min, P_max]"



def init(p: np.ndarray, pm0: np.ndarray) -> np.ndarray:
    """States (..., NS) holding ``pm0`` at rated speed; sets P_ref (the valve position)."""
    gv0 = pm0 / _share(p)
    x = np.zeros(np.shape(pm0) + (NS,))
    x[..., GV:] = gv0[..., None]
    p[..., PREF] = gv0
    return x


@kernel
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, w: float) -> float:
    """Rates of the IEEEG1 whose states start at ``x[o]``; returns P_m (eq (12.8))."""
    droop, dx[o + LL] = leadlag(x[o + LL], p[RINV] * (w - 1.0), p[T2], p[T1])
    gv = x[o + GV]
    speed = clip((p[PREF] - droop - gv) / p[TS], p[UC], p[UO])
    dx[o + GV] = nonwindup(gv, speed, p[VMIN], p[TMAX])
    y = gv
    pm = 0.0
    for k in range(4):
        y, dx[o + STAGE1 + k] = lag(x[o + STAGE1 + k], y, 1.0, p[TT1 + k])
        pm += p[KT1 + k] * y
    return pm
