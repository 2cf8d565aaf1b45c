"""PSS/E's IEESGO, the IEEE standard steam turbine-governor (tg_con type 5; docs/models.md,
"IEESGO", eq. G-3).

The speed deviation through the controller K_1/(1 + s T_1) and the lead-lag
(1 + s T_2)/(1 + s T_3) is taken from the load reference and limited (algebraically,
no state winds up behind the limit); three lags in cascade, the second and third with
the gains K_2 and K_3, model the steam chest, the reheater and the crossover, and the
mechanical power collects the share each stage passes on::

    P_gv = clip(P_ref - (K_1/(1 + s T_1)) ((1 + s T_2)/(1 + s T_3)) (w - 1), P_MIN, P_MAX)
    y_1 = P_gv/(1 + s T_4),  y_2 = K_2 y_1/(1 + s T_5),  y_3 = K_3 y_2/(1 + s T_6)
    P_m = (1 - K_2) y_1 + (1 - K_3) y_2 + y_3

so that P_m = P_gv in steady state whatever K_2, K_3.  In the ``tg_con`` row K_1 is
``R_inv``, T_3 ``Ts``, T_4..T_6 ``Tt1``..``Tt3``, K_2, K_3 ``Kt1``, ``Kt2``, P_MAX ``Tmax``
and P_MIN ``Vmin``.  A lag with T below 1 ms passes its input at once.  P_m is on the
machine base.  States, five: controller lag, lead-lag, the three turbine stages.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from synergrid._jitcache import kernel
from synergrid.devices.blocks import clip, lag, leadlag, leadlag_init
from synergrid.devices.spec import ModelSpec, Param
from synergrid.devices.governors.columns import KT1, PREF, RINV, T1, T2, TMAX, TS, TT1, VMIN

CODE = 5
NS = 5
CTRL, LL, STAGE1, STAGE2, STAGE3 = range(NS)
STATE_NAMES = ("controller", "leadlag", "chest", "reheater", "crossover")
#: No state is limited (the power limit is algebraic).
LIMITED = None
K2, K3 = KT1, KT1 + 1


def problems(p: np.ndarray) -> Iterator[tuple[np.ndarray, str]]:
    """(bad, message) for the rules of the rows ``p`` (B, NP)."""
    yield p[:, VMIN] > p[:, TMAX], "P_MIN is above P_MAX"


def power_range(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
    """The mechanical powers the governor can hold in steady state, and their name."""
    return p[..., VMIN], p[..., TMAX], "[P_MIN, P_MAX]"


def init(p: np.ndarray, pm0: np.ndarray) -> np.ndarray:
    """States (..., NS) holding ``pm0`` at rated speed; sets P_ref = P_m0."""
    x = np.zeros(np.shape(pm0) + (NS,))
    x[..., LL] = leadlag_init(np.zeros_like(pm0), p[..., T2], p[..., TS])
    x[..., STAGE1] = pm0
    x[..., STAGE2] = p[..., K2] * pm0
    x[..., STAGE3] = p[..., K3] * p[..., K2] * pm0
    p[..., PREF] = pm0
    return x


@kernel
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, w: float) -> float:
    """Rates of the IEESGO whose states start at ``x[o]``; returns P_m (eq. G-3)."""
    y, dx[o + CTRL] = lag(x[o + CTRL], w - 1.0, p[RINV], p[T1])
    y, dx[o + LL] = leadlag(x[o + LL], y, p[T2], p[TS])
    pgv = clip(p[PREF] - y, p[VMIN], p[TMAX])
    y1, dx[o + STAGE1] = lag(x[o + STAGE1], pgv, 1.0, p[TT1])
    y2, dx[o + STAGE2] = lag(x[o + STAGE2], y1, p[K2], p[TT1 + 1])
    y3, dx[o + STAGE3] = lag(x[o + STAGE3], y2, p[K3], p[TT1 + 2])
    return (1.0 - p[K2]) * y1 + (1.0 - p[K3]) * y2 + y3


def _dyr_row(r) -> dict[str, float]:
    """T_c = T_5 = 1 s (PST columns the table requires > 0, unused)."""
    return {"Tc": 1.0, "T5": 1.0}


#: The declaration: PSS/E's IEESGO.
SPEC = ModelSpec(
    "IEESGO", "governor", "tg_con", CODE, "PSS/E IEESGO: IEEE standard steam turbine-governor",
    (Param("T1", "s", "controller lag", nonnegative=True),
     Param("T2", "s", "lead compensation", nonnegative=True),
     Param("T3", "s", "governor lag", positive=True, column="Ts"),
     Param("T4", "s", "steam inlet delay", nonnegative=True, column="Tt1"),
     Param("T5", "s", "reheater delay", nonnegative=True, column="Tt2"),
     Param("T6", "s", "crossover delay", nonnegative=True, column="Tt3"),
     Param("K1", "pu", "governor gain (1/regulation)", column="R_inv"),
     Param("K2", "-", "fraction K_2", column="Kt1"),
     Param("K3", "-", "fraction K_3", column="Kt2"),
     Param("PMAX", "pu", "upper power limit", column="Tmax"),
     Param("PMIN", "pu", "lower power limit", column="Vmin")),
    states=STATE_NAMES, equations="docs/models.md G-3",
    dyr="IEESGO", dyr_record=("T1", "T2", "T3", "T4", "T5", "T6", "K1", "K2", "K3", "PMAX",
                              "PMIN"),
    dyr_ordered=(("PMAX", "PMIN"),), dyr_row=_dyr_row, initialise=init, kernel=evaluate)
