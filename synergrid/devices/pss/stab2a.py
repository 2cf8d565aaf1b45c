"""PSS/E's STAB2A power-sensitive stabiliser (pss_con type 5; docs/models.md, "STAB2A",
eq. P-2).

The electrical power (pu on the machine base) passes three washouts of gain K_2 (the
first with its sign reversed), then a low-pass branch K_3/(1 + s T_3) beside a
proportional branch K_4, then two lags K_5/(1 + s T_5) and the output limit::

    w   = -(K_2 s T_2/(1 + s T_2))^3 P_e
    V_s = clip( (K_5/(1 + s T_5))^2 (K_3/(1 + s T_3) + K_4) w, -H_LIM, H_LIM )

In the ``pss_con`` row K_2 is ``K``, T_2 is ``Tw``, T_3 and T_5 are ``T3`` and ``T5``,
K_3..K_5 are their own columns and H_LIM is ``Vmax`` (``Vmin`` = -H_LIM).  A lag with T
below 1 ms is its gain.  States, six: three washouts, the low-pass lag, two output lags.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from synergrid._jitcache import kernel
from synergrid.devices.blocks import T_MIN, clip, lag, washout, washout_init
from synergrid.devices.spec import ModelSpec, Param
from synergrid.devices.pss.columns import K, PSS_CON, T3, T5, TW, VMAX, VMIN

CODE = 5
NS = 6
W1, W2, W3, LP, OUT1, OUT2 = range(NS)
STATE_NAMES = ("washout1", "washout2", "washout3", "lowpass", "output1", "output2")
K3, K4, K5 = (PSS_CON.names[n] for n in ("K3", "K4", "K5"))


def problems(p: np.ndarray) -> Iterator[tuple[np.ndarray, str]]:
    """(bad, message) for each rule the rows ``p`` (B, NP) of one STAB2A must keep."""
    yield p[:, TW] < T_MIN, "T2 (the washouts' time constant) must be > 0"
    yield p[:, VMIN] > p[:, VMAX], "HLIM must be >= 0"


def init(p: np.ndarray, pe0: np.ndarray, vt0: np.ndarray) -> np.ndarray:
    """States (..., NS) at the power-flow point: the first washout holds P_e0, so every
    signal after it, and the output, is 0."""
    x = np.zeros(np.shape(pe0) + (NS,))
    x[..., W1] = washout_init(pe0)
    return x


@kernel
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, pe: float) -> float:
    """Rates of the STAB2A whose states start at ``x[o]``; returns its output (eq. P-2)."""
    y, dx[o + W1] = washout(x[o + W1], pe, p[TW])
    y, dx[o + W2] = washout(x[o + W2], -p[K] * y, p[TW])
    y, dx[o + W3] = washout(x[o + W3], p[K] * y, p[TW])
    y = p[K] * y
    low, dx[o + LP] = lag(x[o + LP], y, p[K3], p[T3])
    y, dx[o + OUT1] = lag(x[o + OUT1], low + p[K4] * y, p[K5], p[T5])
    y, dx[o + OUT2] = lag(x[o + OUT2], y, p[K5], p[T5])
    return clip(y, p[VMIN], p[VMAX])


def _dyr_row(r) -> dict[str, float]:
    """The symmetric output limit: V_min = -HLIM."""
    return {"Vmin": -r["HLIM"]}


#: The declaration: PSS/E's STAB2A (its input is the electrical power, machine base).
SPEC = ModelSpec(
    "STAB2A", "pss", "pss_con", CODE, "PSS/E STAB2A: power-sensitive stabilizer (ASEA), "
    "three washouts, a low-pass branch, two output lags",
    (Param("K2", "pu", "washout gain", column="K"),
     Param("T2", "s", "washout time constant", positive=True, column="Tw"),
     Param("K3", "pu", "low-pass branch gain"),
     Param("T3", "s", "low-pass time constant", nonnegative=True),
     Param("K4", "pu", "proportional branch gain"),
     Param("K5", "pu", "output lag gain"),
     Param("T5", "s", "output lag time constant", nonnegative=True),
     Param("HLIM", "pu", "output limit (symmetric: V_max = -V_min = HLIM)", nonnegative=True,
           column="Vmax")),
    states=STATE_NAMES, equations="docs/models.md P-2",
    dyr="STAB2A", dyr_record=("K2", "T2", "K3", "T3", "K4", "K5", "T5", "HLIM"),
    dyr_row=_dyr_row, initialise=init, kernel=evaluate)
