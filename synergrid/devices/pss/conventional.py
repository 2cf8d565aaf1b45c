"""The conventional power system stabiliser (PST ``pss``, pss_con types 1 and 2;
docs/theory.md §5.1), and the law of the :class:`~synergrid.control.LeadLagPSS` and SVC
damping controllers, which call :func:`evaluate` on their own parameter row.

Washout, gain and two lead-lag stages with output limits::

    V_s = clip( K (s T_w/(1 + s T_w)) ((1 + s T_1)/(1 + s T_2)) ((1 + s T_3)/(1 + s T_4)) u,
                V_min, V_max )

with input ``u`` the rotor speed (type 1) or the electrical power on the machine base
(type 2).  A stage whose lag time constant is below 1 ms is left out (unit gain), as PST
does for T_4.  States, three: washout, first and second lead-lag.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np

from synergrid._jitcache import kernel
from synergrid.devices.blocks import T_MIN, clip, leadlag, washout, washout_init
from synergrid.devices.pss.columns import K, T1, T2, T3, T4, TW, TYPE, VMAX, VMIN
from synergrid.devices.spec import NOT_STORED, ModelSpec, Param

#: pss_con types: speed input, electrical-power input.
SPEED, POWER = 1, 2
NS = 3
WO, LL1, LL2 = range(NS)
STATE_NAMES = ("washout", "leadlag1", "leadlag2")


def problems(p: np.ndarray) -> Iterator[tuple[np.ndarray, str]]:
    """(bad, message) for each rule the rows ``p`` (B, NP) of one PSS must keep: ``bad``
    flags the batch elements that break it."""
    yield p[:, TW] < T_MIN, "the washout time constant T_w must be > 0"
    for lead, lag, names in ((T1, T2, "T1/T2"), (T3, T4, "T3/T4")):
        yield (p[:, lag] < T_MIN) & (p[:, lead] >= T_MIN), \
            f"lead-lag {names} has a lead but no lag time constant"


def init(p: np.ndarray, u0: np.ndarray) -> np.ndarray:
    """States (..., NS) for a steady input ``u0``: the output is then zero."""
    x = np.zeros(np.shape(u0) + (NS,))
    x[..., WO] = washout_init(u0)
    return x


def input_signal(p: np.ndarray, w: np.ndarray, pe: np.ndarray) -> np.ndarray:
    """The input of each row: the speed (type 1) or the electrical power (type 2)."""
    return np.where(p[..., TYPE] == POWER, pe, w)


@kernel
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, u: float) -> float:
    """Rates of the PSS whose states start at ``x[o]``; returns its limited output V_s."""
    y1, dx[o + WO] = washout(x[o + WO], u, p[TW])
    y2, dx[o + LL1] = leadlag(x[o + LL1], p[K] * y1, p[T1], p[T2])
    y3, dx[o + LL2] = leadlag(x[o + LL2], y2, p[T3], p[T4])
    return clip(y3, p[VMIN], p[VMAX])


def _pst_params(stab1: bool) -> tuple[Param, ...]:
    """PST's PSS parameters; with ``stab1`` the STAB1 record's names for them (its K/T,
    T, T3, T4, HLIM; T1 = (T1/T3) T3, T3 = (T2/T4) T4, V_min = -HLIM by :func:`_stab1`)."""
    d = (lambda name: name) if stab1 else (lambda name: None)
    return (
        Param("K", "pu", "gain (STAB1: K/T, the washout's high-frequency gain)", dyr=d("K/T")),
        Param("Tw", "s", "washout time constant", positive=True, dyr=d("T")),
        Param("T1", "s", "first lead time constant", nonnegative=True, dyr=None),
        Param("T2", "s", "first lag time constant", nonnegative=True, dyr=d("T3")),
        Param("T3", "s", "second lead time constant", nonnegative=True, dyr=None),
        Param("T4", "s", "second lag time constant", nonnegative=True, dyr=d("T4")),
        Param("Vmax", "pu", "output upper limit (STAB1: HLIM)", dyr=d("HLIM"),
              dyr_check="nonnegative"),
        Param("Vmin", "pu", "output lower limit (STAB1: -HLIM)", dyr=None),
        *((Param("T1/T3", "-", "STAB1: first lead-lag ratio", nonnegative=True,
                 column=NOT_STORED),
           Param("T2/T4", "-", "STAB1: second lead-lag ratio", nonnegative=True,
                 column=NOT_STORED)) if stab1 else ()))


def _stab1(r) -> dict[str, float]:
    """STAB1's leads from its ratios and its symmetric limit."""
    return {"T1": r["T1/T3"] * r["T3"], "T3": r["T2/T4"] * r["T4"], "Vmin": -r["HLIM"]}


#: The declarations: PST's pss on the speed (type 1; PSS/E's STAB1 read onto it: the same
#: washout and two lead-lags) and on the electrical power (type 2).
SPEED_SPEC = ModelSpec(
    "pss speed", "pss", "pss_con", SPEED, "PST's PSS, speed input (docs/theory.md §5.1)",
    _pst_params(True), states=STATE_NAMES, equations="docs/theory.md §5.1", pst="pss",
    dyr="STAB1", dyr_record=("K/T", "T", "T1/T3", "T3", "T2/T4", "T4", "HLIM"),
    dyr_row=_stab1, initialise=init, kernel=evaluate)
POWER_SPEC = ModelSpec(
    "pss power", "pss", "pss_con", POWER, "PST's PSS, electrical-power input",
    _pst_params(False), states=STATE_NAMES, equations="docs/theory.md §5.1", pst="pss",
    initialise=init, kernel=evaluate)
