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
from synergrid.devices.spec import NOT_STORED, ModelSpec, Param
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


#: Parameters of the second (low-pressure) machine, which the engine lacks.
_SECOND = ("JBUS", "M", "K2", "K4", "K6", "K8")


def _dyr_row(r) -> dict[str, float]:
    """Refuse a record that drives a second machine; T_c = T_5 = 1 s (unused)."""
    second = [n for n in _SECOND if r[n] != 0]
    if second:
        raise ValueError(f"{', '.join(second)} non-zero: a second (low-pressure) machine "
                         "is not supported")
    return {"Tc": 1.0, "T5": 1.0}


#: The declaration: PSS/E's IEEEG1 (one machine: its low-pressure outputs must be 0).
SPEC = ModelSpec(
    "IEEEG1", "governor", "tg_con", CODE, "PSS/E IEEEG1: IEEE type 1 speed-governing model",
    (Param("JBUS", "-", "bus of the low-pressure unit (0: none)", integer=True,
           column=NOT_STORED),
     Param("M", "-", "machine ID of the low-pressure unit (0: none)", integer=True,
           column=NOT_STORED),
     Param("K", "pu", "governor gain (1/droop)", column="R_inv"),
     Param("T1", "s", "governor lag time constant", nonnegative=True),
     Param("T2", "s", "governor lead time constant", nonnegative=True),
     Param("T3", "s", "valve positioner time constant", positive=True, column="Ts"),
     Param("Uo", "pu/s", "maximum valve opening rate"),
     Param("Uc", "pu/s", "maximum valve closing rate (<= 0)"),
     Param("PMAX", "pu", "maximum valve position", column="Tmax"),
     Param("PMIN", "pu", "minimum valve position", column="Vmin"),
     *(Param(f"T{k + 3}", "s", f"time constant of turbine stage {k}", nonnegative=True,
             column=f"Tt{k}") for k in range(1, 5)),
     *(Param(f"K{2 * k - 1}", "-", f"fraction of the power after turbine stage {k}",
             column=f"Kt{k}") for k in range(1, 5)),
     *(Param(f"K{2 * k}", "-", f"low-pressure fraction after stage {k} (must be 0)",
             column=NOT_STORED) for k in range(1, 5))),
    states=STATE_NAMES, equations="docs/theory.md §12.3",
    dyr="IEEEG1", dyr_record=("JBUS", "M", "K", "T1", "T2", "T3", "Uo", "Uc", "PMAX", "PMIN",
                              "T4", "K1", "K2", "T5", "K3", "K4", "T6", "K5", "K6", "T7", "K7",
                              "K8"),
    dyr_ordered=(("PMAX", "PMIN"), ("Uo", "Uc")), dyr_row=_dyr_row,
    initialise=init, kernel=evaluate)
