"""PSS/E's HYGOV hydro turbine-governor (tg_con type 4; docs/theory.md §12.4, eq (12.9)-(12.12)).

Governor: the speed deviation and the droop R on the gate command c are taken from the
reference and filtered (T_f); a PI law (1 + s T_r)/(r T_r s) turns the filtered error
into the gate command, whose rate is held within [U_c, U_o] = [-V_ELM, V_ELM] and whose value within
[G_min, G_max] (non-windup); the gate servo 1/(1 + s T_g) moves the gate g.  Turbine:
the water column (T_w) with the head h = (q/g)^2 and the no-load flow q_NL::

    T_f de/dt = P_ref - (w - 1) - R c - e
    dc/dt     = clip((e + T_r de/dt)/(r T_r), U_c, U_o),     c within [G_min, G_max]
    T_g dg/dt = c - g
    T_w dq/dt = 1 - (q/g)^2
    P_m       = A_t (q/g)^2 (q - q_NL) - D_turb (w - 1) g

The velocity limit acts on the whole PI rate (proportional and integral parts), which is
where the block diagram places it.  P_m is on the machine base.  States, four: filter,
gate command, gate, water flow.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from synergrid._jitcache import kernel
from synergrid.devices.blocks import T_MIN, clip, lag, nonwindup
from synergrid.devices.spec import NOT_STORED, ModelSpec, Param
from synergrid.devices.governors.columns import (AT, DT, PREF, QNL, RINV, TEMP_DROOP, TF,
                                                  TMAX, TR, TS, TW, UC, UO, VMIN)

CODE = 4
NS = 4
E, C, G, Q = range(NS)
STATE_NAMES = ("filter", "gate_command", "gate", "flow")
#: The non-windup limited state and its limits' columns: the gate command within [G_min, G_max].
LIMITED = (C, VMIN, TMAX)
#: Smallest gate opening the head divides by (pu).
G_FLOOR = 1e-6


def problems(p: np.ndarray) -> Iterator[tuple[np.ndarray, str]]:
    """(bad, message) for the rules of the rows ``p`` (B, NP)."""
    yield p[:, RINV] <= 0.0, "the permanent droop R must be > 0 (R_inv = 1/R)"
    yield p[:, TEMP_DROOP] <= 0.0, "the temporary droop r must be > 0"
    for col, name in ((TR, "T_r"), (TF, "T_f"), (TW, "T_w")):
        yield p[:, col] < T_MIN, f"{name} must be > 0"
    yield p[:, AT] <= 0.0, "the turbine gain A_t must be > 0"
    yield (p[:, UO] <= 0.0) | (p[:, UC] >= 0.0), \
        "the gate velocity limits need U_c < 0 < U_o (-V_ELM, V_ELM)"
    yield p[:, VMIN] > p[:, TMAX], "G_min is above G_max"


def _flow0(p: np.ndarray, pm0: np.ndarray) -> np.ndarray:
    """The steady flow (= gate opening, head 1) that delivers ``pm0``."""
    return pm0 / p[..., AT] + p[..., QNL]


def power_range(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, str]:
    """The mechanical powers the governor can hold in steady state, and their name."""
    return (p[..., AT] * (np.maximum(p[..., VMIN], G_FLOOR) - p[..., QNL]),
            p[..., AT] * (p[..., TMAX] - p[..., QNL]), "A_t ([G_min, G_max] - q_NL)")



def init(p: np.ndarray, pm0: np.ndarray) -> np.ndarray:
    """States (..., NS) holding ``pm0`` at rated speed (head 1, filter output 0); sets
    P_ref = R c_0."""
    q0 = _flow0(p, pm0)
    x = np.zeros(np.shape(pm0) + (NS,))
    x[..., C] = x[..., G] = x[..., Q] = q0
    p[..., PREF] = q0 / p[..., RINV]
    return x


@kernel
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, w: float) -> float:
    """Rates of the HYGOV whose states start at ``x[o]``; returns P_m (eq (12.12))."""
    dw = w - 1.0
    c = x[o + C]
    e, de = lag(x[o + E], p[PREF] - dw - c / p[RINV], 1.0, p[TF])
    dx[o + E] = de
    rate = clip((e + p[TR] * de) / (p[TEMP_DROOP] * p[TR]), p[UC], p[UO])
    dx[o + C] = nonwindup(c, rate, p[VMIN], p[TMAX])
    g, dx[o + G] = lag(x[o + G], c, 1.0, p[TS])
    g = max(g, G_FLOOR)
    q = x[o + Q]
    head = (q / g) ** 2
    dx[o + Q] = (1.0 - head) / p[TW]
    return p[AT] * head * (q - p[QNL]) - p[DT] * dw * g


def _dyr_row(r) -> dict[str, float]:
    """R_inv = 1/R, the closing rate -VELM; T_c = T_5 = 1 s (unused)."""
    return {"R_inv": 1.0 / r["R"], "Uc": -r["VELM"], "Tc": 1.0, "T5": 1.0}


#: The declaration: PSS/E's HYGOV.
SPEC = ModelSpec(
    "HYGOV", "governor", "tg_con", CODE, "PSS/E HYGOV: hydro turbine-governor",
    (Param("R", "pu", "permanent droop (R_inv = 1/R)", positive=True, column=NOT_STORED),
     Param("r", "pu", "temporary droop"),
     Param("Tr", "s", "governor (reset) time constant", positive=True),
     Param("Tf", "s", "filter time constant", positive=True),
     Param("Tg", "s", "servo time constant", positive=True, column="Ts"),
     Param("VELM", "pu/s", "gate velocity limit (U_o = VELM, U_c = -VELM)", column="Uo"),
     Param("GMAX", "pu", "maximum gate opening", column="Tmax"),
     Param("GMIN", "pu", "minimum gate opening", column="Vmin"),
     Param("TW", "s", "water time constant", positive=True, column="Tw"),
     Param("At", "pu", "turbine gain"),
     Param("Dturb", "pu", "turbine damping", column="Dt"),
     Param("qNL", "pu", "no-load flow")),
    states=STATE_NAMES, equations="docs/theory.md §12.4",
    dyr="HYGOV", dyr_record=("R", "r", "Tr", "Tf", "Tg", "VELM", "GMAX", "GMIN", "TW", "At",
                             "Dturb", "qNL"),
    dyr_ordered=(("GMAX", "GMIN"),), dyr_row=_dyr_row, initialise=init, kernel=evaluate)
