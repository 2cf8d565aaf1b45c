"""PST's simple thermal turbine-governor (``tg``, tg_con type 1; docs/models.md, "Governor").

Speed droop, servo lag, governor lead-lag and turbine (HP + reheater) lead-lag::

    demand = clip(P_ref + (w_f - w)/R, 0, T_max)
    P_m    = ((1 + s T_4)/(1 + s T_5)) ((1 + s T_3)/(1 + s T_c)) (1/(1 + s T_s)) demand

P_m is on the machine base.  States, three: servo, governor lead-lag, turbine lead-lag.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from synergrid._jitcache import kernel
from synergrid.devices.blocks import clip, lag, lag_init, leadlag, leadlag_init
from synergrid.devices.spec import ModelSpec, Param
from synergrid.devices.governors.columns import PREF, RINV, T3, T4, T5, TC, TMAX, TS, WF

CODE = 1
NS = 3
SERVO, GOV, TURB = range(NS)
STATE_NAMES = ("servo", "governor", "turbine")
#: No state is limited (the limit is on the algebraic demand).
LIMITED = None


def problems(p: np.ndarray) -> Iterator[tuple[np.ndarray, str]]:
    """(bad, message) for the rules of the rows ``p`` (B, NP) (the table checks the rest)."""
    yield from ()


def power_range(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
    """The mechanical powers the governor can hold in steady state, and their name."""
    return np.zeros_like(p[..., TMAX]), p[..., TMAX], "[0, T_max]"



def init(p: np.ndarray, pm0: np.ndarray) -> np.ndarray:
    """States (..., NS) holding ``pm0``; sets P_ref."""
    x = np.zeros(np.shape(pm0) + (NS,))
    x[..., SERVO] = lag_init(pm0)
    x[..., GOV] = leadlag_init(pm0, p[..., T3], p[..., TC])
    x[..., TURB] = leadlag_init(pm0, p[..., T4], p[..., T5])
    p[..., PREF] = pm0
    return x


@kernel
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, w: float) -> float:
    """Rates of the governor whose states start at ``x[o]``; returns P_m (machine base)."""
    demand = clip(p[PREF] + (p[WF] - w) * p[RINV], 0.0, p[TMAX])
    servo, dx[o + SERVO] = lag(x[o + SERVO], demand, 1.0, p[TS])
    gov, dx[o + GOV] = leadlag(x[o + GOV], servo, p[T3], p[TC])
    pm, dx[o + TURB] = leadlag(x[o + TURB], gov, p[T4], p[T5])
    return pm


#: The declaration: PST's tg (simple thermal governor).
SPEC = ModelSpec(
    "tg", "governor", "tg_con", CODE, "PST's simple thermal turbine-governor",
    (Param("wf", "pu", "speed set point", 1.0),
     Param("R_inv", "pu", "steady-state gain 1/R", nonnegative=True),
     Param("Tmax", "pu", "maximum power order"),
     Param("Ts", "s", "servo time constant", positive=True),
     Param("Tc", "s", "governor (transient gain) lag time constant", positive=True),
     Param("T3", "s", "transient gain lead time constant", nonnegative=True),
     Param("T4", "s", "HP section lead time constant (negative: non-minimum phase)"),
     Param("T5", "s", "reheater time constant", positive=True)),
    states=STATE_NAMES, equations="docs/models.md G-1, G-2", pst="tg",
    initialise=init, kernel=evaluate)
