"""PSS/E's TGOV1 steam turbine-governor (tg_con type 2; docs/models.md, "TGOV1").

The limit sits on the valve lag, non-windup, and the turbine damping D_t acts on the
speed deviation after the turbine::

    valve = 1/(1 + s T_1) (P_ref - (w - 1)/R),   held within [V_min, V_max]
    P_m   = ((1 + s T_2)/(1 + s T_3)) valve - D_t (w - 1)

In the ``tg_con`` row R_inv = 1/R, T_max = V_max, T_s = T_1, T_c = T_3 and the lead T_3 =
T_2 (the PST slots), with V_min and D_t.  P_m is on the machine base.  States, two: the
valve and the turbine lead-lag.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from synergrid._jitcache import kernel
from synergrid.devices.blocks import lag, lag_init, leadlag, leadlag_init, nonwindup
from synergrid.devices.spec import NOT_STORED, ModelSpec, Param
from synergrid.devices.governors.columns import DT, PREF, RINV, T3, TC, TMAX, TS, VMIN

CODE = 2
NS = 2
VALVE, TURBINE = range(NS)
STATE_NAMES = ("valve", "turbine")
#: The non-windup limited state and its limits' columns: the valve within [V_min, V_max].
LIMITED = (VALVE, VMIN, TMAX)


def problems(p: np.ndarray) -> Iterator[tuple[np.ndarray, str]]:
    """(bad, message) for the rules of the rows ``p`` (B, NP)."""
    yield p[:, VMIN] > p[:, TMAX], "V_min is above V_max"


def power_range(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
    """The mechanical powers the governor can hold in steady state, and their name."""
    return p[..., VMIN], p[..., TMAX], "[V_min, V_max]"



def init(p: np.ndarray, pm0: np.ndarray) -> np.ndarray:
    """States (..., NS) holding ``pm0`` at rated speed; sets P_ref."""
    x = np.zeros(np.shape(pm0) + (NS,))
    x[..., VALVE] = lag_init(pm0)
    x[..., TURBINE] = leadlag_init(pm0, p[..., T3], p[..., TC])
    p[..., PREF] = pm0
    return x


@kernel
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, w: float) -> float:
    """Rates of the TGOV1 whose states start at ``x[o]``; returns P_m (machine base).

    The valve state arrives held within its limits (the stage's non-windup clamp)."""
    dw = w - 1.0
    valve, rate = lag(x[o + VALVE], p[PREF] - dw * p[RINV], 1.0, p[TS])
    dx[o + VALVE] = nonwindup(valve, rate, p[VMIN], p[TMAX])
    turbine, dx[o + TURBINE] = leadlag(x[o + TURBINE], valve, p[T3], p[TC])
    return turbine - p[DT] * dw


def _dyr_row(r) -> dict[str, float]:
    """R_inv = 1/R; the unused T4 is 0 and T5 = 1 s (the table requires T5 > 0)."""
    return {"R_inv": 1.0 / r["R"], "T4": 0.0, "T5": 1.0}


#: The declaration: PSS/E's TGOV1.
SPEC = ModelSpec(
    "TGOV1", "governor", "tg_con", CODE, "PSS/E TGOV1: steam turbine-governor",
    (Param("R", "pu", "permanent droop (R_inv = 1/R)", positive=True, column=NOT_STORED),
     Param("T1", "s", "valve (governor) time constant", positive=True, column="Ts"),
     Param("VMAX", "pu", "valve upper limit", column="Tmax"),
     Param("VMIN", "pu", "valve lower limit", column="Vmin"),
     Param("T2", "s", "turbine lead time constant", nonnegative=True, column="T3"),
     Param("T3", "s", "turbine lag time constant", positive=True, column="Tc"),
     Param("Dt", "pu", "turbine damping on the speed deviation")),
    states=STATE_NAMES, equations='docs/models.md, "TGOV1"',
    dyr="TGOV1", dyr_record=("R", "T1", "VMAX", "VMIN", "T2", "T3", "Dt"),
    dyr_ordered=(("VMAX", "VMIN"),), dyr_row=_dyr_row, initialise=init, kernel=evaluate)
