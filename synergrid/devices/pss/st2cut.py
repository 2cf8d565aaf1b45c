"""PSS/E's ST2CUT dual-input stabiliser (pss_con type 4; docs/theory.md §12.2, eq (12.5)).

Two inputs (each the speed deviation, the electrical power or none, :mod:`.psse`) pass
their transducers K_1/(1 + s T_1) and K_2/(1 + s T_2); their sum passes a washout
s T_3/(1 + s T_4) and three lead-lags, then the output limits and the terminal-voltage
cut-off::

    V_s = cut( clip( (s T_3/(1 + s T_4)) ((1 + s T_5)/(1 + s T_6)) ((1 + s T_7)/(1 + s T_8))
                     ((1 + s T_9)/(1 + s T_10)) (K_1 u_1/(1 + s T_1) + K_2 u_2/(1 + s T_2)),
                     L_SMIN, L_SMAX ), V_t )

The cut-off thresholds are read relative to the initial terminal voltage (V_CU + V_t0,
V_CL + V_t0), as ANDES reads PSS/E's ST2CUT; a threshold of 0 is no cut-off.  In the
``pss_con`` row K_1 is ``K``, T_3/T_4 are ``Twn``/``Tw``, T_5..T_10 are ``T1``..``T6``
(docs/models.md, "PSS/E models").  States, six: the two transducers, washout, three
lead-lags (a transducer with T below 1 ms is algebraic and keeps a zero rate).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from synergrid._jitcache import kernel
from synergrid.devices.blocks import T_MIN, clip, lag, lag_init, leadlag, washout
from synergrid.devices.pss import conventional, psse
from synergrid.devices.spec import NOT_STORED, ModelSpec, Param
from synergrid.devices.pss.columns import (CUT_HI, CUT_LO, INPUT, INPUT2, K, K2, T1, T2, T3,
                                            T4, T5, T6, TIN1, TIN2, TW, TWN, VCL, VCU, VMAX,
                                            VMIN)

CODE = 4
NS = 6
IN1, IN2, WO, LL1, LL2, LL3 = range(NS)
STATE_NAMES = ("transducer1", "transducer2", "washout", "leadlag1", "leadlag2", "leadlag3")


def problems(p: np.ndarray) -> Iterator[tuple[np.ndarray, str]]:
    """(bad, message) for each rule the rows ``p`` (B, NP) of one ST2CUT must keep."""
    yield from conventional.problems(p)
    yield (p[:, T6] < T_MIN) & (p[:, T5] >= T_MIN), \
        "lead-lag T9/T10 has a lead but no lag time constant"
    yield p[:, TWN] < T_MIN, ("T3 (the washout's numerator) must be > 0: PSS/E programs "
                              "differ on T3 = 0")
    yield p[:, VMIN] > p[:, VMAX], "LSMIN is above LSMAX"


def init(p: np.ndarray, pe0: np.ndarray, vt0: np.ndarray) -> np.ndarray:
    """States (..., NS) at the power-flow point; sets the cut-off window around ``vt0``."""
    u1 = p[..., K] * psse.signal0(p[..., INPUT], pe0)
    u2 = p[..., K2] * psse.signal0(p[..., INPUT2], pe0)
    x = np.zeros(np.shape(u1) + (NS,))
    x[..., IN1], x[..., IN2] = lag_init(u1), lag_init(u2)
    x[..., WO] = u1 + u2
    p[..., CUT_LO], p[..., CUT_HI] = psse.cutoff_window(p[..., VCU], p[..., VCL], vt0)
    return x


@kernel
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, w: float, pe: float,
             vt: float) -> float:
    """Rates of the ST2CUT whose states start at ``x[o]``; returns its output (eq (12.5))."""
    y1, dx[o + IN1] = lag(x[o + IN1], psse.signal(p[INPUT], w, pe), p[K], p[TIN1])
    y2, dx[o + IN2] = lag(x[o + IN2], psse.signal(p[INPUT2], w, pe), p[K2], p[TIN2])
    y, dx[o + WO] = washout(x[o + WO], y1 + y2, p[TW])
    y, dx[o + LL1] = leadlag(x[o + LL1], p[TWN] / p[TW] * y, p[T1], p[T2])
    y, dx[o + LL2] = leadlag(x[o + LL2], y, p[T3], p[T4])
    y, dx[o + LL3] = leadlag(x[o + LL3], y, p[T5], p[T6])
    return psse.cutoff(clip(y, p[VMIN], p[VMAX]), vt, p[CUT_LO], p[CUT_HI])


def _dyr_row(r) -> dict[str, float]:
    """Refuse an input the engine lacks (ICS1 other than 1 or 3, ICS2 other than 0, 1 or
    3, a remote bus IB1 or IB2)."""
    psse.check_record_input(r, "ICS1", "IB1")
    psse.check_record_input(r, "ICS2", "IB2", allow_none=True)
    return {}


#: pss_con columns of ST2CUT's T1..T10.
_T_COLUMNS = ("Tin1", "Tin2", "Twn", "Tw", "T1", "T2", "T3", "T4", "T5", "T6")
_T_MEANING = ("first input transducer lag", "second input transducer lag",
              "washout numerator", "washout time constant", "first lead", "first lag",
              "second lead", "second lag", "third lead", "third lag")

#: The declaration: PSS/E's ST2CUT.
SPEC = ModelSpec(
    "ST2CUT", "pss", "pss_con", CODE, "PSS/E ST2CUT: dual-input stabilizer",
    (Param("ICS1", "-", "first input signal code (1 speed deviation, 3 electrical power)",
           integer=True, column="input"),
     Param("IB1", "-", "remote bus of the first input (0: own bus)", integer=True,
           column=NOT_STORED),
     Param("ICS2", "-", "second input signal code (0 none, 1, 3)", integer=True,
           column="input2"),
     Param("IB2", "-", "remote bus of the second input (0: own bus)", integer=True,
           column=NOT_STORED),
     Param("K1", "pu", "first input gain", column="K"),
     Param("K2", "pu", "second input gain"),
     *(Param(f"T{k}", "s", f"{_T_MEANING[k - 1]} time constant T_{k}", nonnegative=True,
             column=_T_COLUMNS[k - 1]) for k in range(1, 11)),
     Param("LSMAX", "pu", "output upper limit", column="Vmax"),
     Param("LSMIN", "pu", "output lower limit", column="Vmin"),
     Param("VCU", "pu", "cutoff voltage above which the output is 0 (0: none)"),
     Param("VCL", "pu", "cutoff voltage below which the output is 0 (0: none)")),
    states=STATE_NAMES, equations="docs/theory.md §12.2",
    dyr="ST2CUT", dyr_record=("ICS1", "IB1", "ICS2", "IB2", "K1", "K2",
                              *(f"T{k}" for k in range(1, 11)), "LSMAX", "LSMIN", "VCU", "VCL"),
    dyr_ordered=(("LSMAX", "LSMIN"),), dyr_row=_dyr_row, initialise=init, kernel=evaluate)
