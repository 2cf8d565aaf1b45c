"""PSS/E's IEEEST stabiliser (pss_con type 3; docs/theory.md §12.1, eqs (12.1)-(12.4)).

The input (speed deviation or electrical power, :mod:`.psse`) passes a filter of up to
fourth order, two lead-lags, the gain K_S and a washout, then the output limits and the
terminal-voltage cut-off::

    F(s)  = (1 + A_5 s + A_6 s^2) / ((1 + A_1 s + A_2 s^2)(1 + A_3 s + A_4 s^2))
    V_s   = cut( clip( K_S (s T_5/(1 + s T_6)) ((1 + s T_1)/(1 + s T_2))
                       ((1 + s T_3)/(1 + s T_4)) F(s) u, L_SMIN, L_SMAX ), V_t )

The filter is realised in controllable canonical form on its denominator
D(s) = 1 + d_1 s + ... + d_n s^n (n <= 4, the highest non-zero coefficient; eq (12.1)):
z_1 follows u / D(s), z_k = z_1^(k-1), and the output is z_1 + A_5 z_1' + A_6 z_1''.  A
numerator of higher degree than D is refused (an improper filter).  The limits act on
the algebraic output (no state winds up behind them).  States, seven: filter z_1..z_4
(unused ones have zero rate), lead-lag 1, lead-lag 2, washout.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from synergrid._jitcache import kernel
from synergrid.devices.blocks import T_MIN, clip, leadlag, leadlag_init, washout, washout_init
from synergrid.devices.pss import conventional, psse
from synergrid.devices.spec import NOT_STORED, ModelSpec, Param
from synergrid.devices.pss.columns import (A1, A2, A3, A4, A5, A6, CUT_HI, CUT_LO, FD1, FN,
                                            INPUT, K, T1, T2, T3, T4, TW, TWN, VCL, VCU, VMAX,
                                            VMIN)

CODE = 3
NS = 7
F1, F2, F3, F4, LL1, LL2, WO = range(NS)
STATE_NAMES = ("filter1", "filter2", "filter3", "filter4", "leadlag1", "leadlag2", "washout")


def derive(p: np.ndarray) -> None:
    """Fill the filter's order and denominator coefficients (eq (12.1)) and the cut-off
    window into the derived slots of the rows ``p`` (..., NP)."""
    a1, a2, a3, a4 = p[..., A1], p[..., A2], p[..., A3], p[..., A4]
    d = np.stack([a1 + a3, a2 + a4 + a1 * a3, a1 * a4 + a2 * a3, a2 * a4], axis=-1)
    p[..., FD1:FD1 + 4] = d
    nonzero = d != 0.0
    p[..., FN] = np.where(nonzero.any(axis=-1), 4 - np.argmax(nonzero[..., ::-1], axis=-1), 0)
    p[..., CUT_LO], p[..., CUT_HI] = psse.cutoff_window(p[..., VCU], p[..., VCL])


def problems(p: np.ndarray) -> Iterator[tuple[np.ndarray, str]]:
    """(bad, message) for each rule the rows ``p`` (B, NP) of one IEEEST must keep."""
    yield from conventional.problems(p)
    yield p[:, TWN] < T_MIN, ("T5 (the washout's numerator) must be > 0: PSS/E programs "
                              "differ on T5 = 0")
    degree = np.where(p[:, A6] != 0.0, 2, np.where(p[:, A5] != 0.0, 1, 0))
    yield degree > p[:, FN], ("the filter's numerator 1 + A5 s + A6 s^2 has a higher degree "
                              "than its denominator (A1..A4): an improper filter")
    yield p[:, VMIN] > p[:, VMAX], "LSMIN is above LSMAX"


def init(p: np.ndarray, pe0: np.ndarray, vt0: np.ndarray) -> np.ndarray:
    """States (..., NS) at the power-flow point (speed deviation 0, power ``pe0``):
    every stage passes its steady input and the washout holds it, so the output is 0."""
    u0 = psse.signal0(p[..., INPUT], pe0)
    x = np.zeros(np.shape(u0) + (NS,))
    x[..., F1] = np.where(p[..., FN] > 0, u0, 0.0)
    x[..., LL1] = leadlag_init(u0, p[..., T1], p[..., T2])
    x[..., LL2] = leadlag_init(u0, p[..., T3], p[..., T4])
    x[..., WO] = washout_init(p[..., K] * u0)
    return x


@kernel
def filter_stage(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, u: float) -> float:
    """The filter F(s) in canonical form from ``x[o]`` (eq (12.1)): rates, and its output."""
    n = int(p[FN])
    if n == 0:
        return u
    top = u - x[o]
    for k in range(1, n):
        top -= p[FD1 + k - 1] * x[o + k]
    top /= p[FD1 + n - 1]
    for k in range(n - 1):
        dx[o + k] = x[o + k + 1]
    dx[o + n - 1] = top
    z1 = x[o + 1] if n > 1 else top
    z2 = x[o + 2] if n > 2 else top
    return x[o] + p[A5] * z1 + p[A6] * z2


@kernel
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, w: float, pe: float,
             vt: float) -> float:
    """Rates of the IEEEST whose states start at ``x[o]``; returns its output (eq (12.2))."""
    y = filter_stage(p, x, dx, o + F1, psse.signal(p[INPUT], w, pe))
    y, dx[o + LL1] = leadlag(x[o + LL1], y, p[T1], p[T2])
    y, dx[o + LL2] = leadlag(x[o + LL2], y, p[T3], p[T4])
    y, dx[o + WO] = washout(x[o + WO], p[K] * y, p[TW])
    return psse.cutoff(clip(p[TWN] / p[TW] * y, p[VMIN], p[VMAX]), vt, p[CUT_LO], p[CUT_HI])


def _dyr_row(r) -> dict[str, float]:
    """Refuse an input the engine lacks (ICS other than 1 or 3, a remote bus IB)."""
    psse.check_record_input(r, "ICS", "IB")
    return {}


#: The declaration: PSS/E's IEEEST.
SPEC = ModelSpec(
    "IEEEST", "pss", "pss_con", CODE, "PSS/E IEEEST: IEEE standard stabilizer",
    (Param("ICS", "-", "input signal code (1 speed deviation, 3 electrical power)",
           integer=True, column="input"),
     Param("IB", "-", "remote bus for the input signal (0: own bus)", integer=True,
           column=NOT_STORED),
     *(Param(f"A{k}", "s" if k % 2 else "s^2", f"filter coefficient A_{k}")
       for k in range(1, 7)),
     *(Param(f"T{k}", "s", f"{'lead' if k % 2 else 'lag'} time constant T_{k}",
             nonnegative=True) for k in range(1, 5)),
     Param("T5", "s", "washout numerator T_5 (> 0)", nonnegative=True, column="Twn"),
     Param("T6", "s", "washout time constant T_6", nonnegative=True, column="Tw"),
     Param("KS", "pu", "stabilizer gain", column="K"),
     Param("LSMAX", "pu", "output upper limit", column="Vmax"),
     Param("LSMIN", "pu", "output lower limit", column="Vmin"),
     Param("VCU", "pu", "cutoff voltage above which the output is 0 (0: none)"),
     Param("VCL", "pu", "cutoff voltage below which the output is 0 (0: none)")),
    states=STATE_NAMES, equations="docs/theory.md §12.1",
    dyr="IEEEST", dyr_record=("ICS", "IB", *(f"A{k}" for k in range(1, 7)),
                              *(f"T{k}" for k in range(1, 7)), "KS", "LSMAX", "LSMIN", "VCU",
                              "VCL"),
    dyr_ordered=(("LSMAX", "LSMIN"),), dyr_row=_dyr_row, initialise=init, kernel=evaluate)
