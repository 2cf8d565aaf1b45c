"""Control blocks shared by every device model: lag, lead-lag, washout, limiter, non-windup state.

Each block is a small jitted function of its state and input that returns the block
output and the state derivative, so that a device model reads like its block diagram.
Each block also has a backward initialisation (``*_init``, plain numpy): given the
steady-state input (or output) it returns the state, so that chains such as
exciter <- PSS <- washout initialise themselves from the power-flow point and a run
with no disturbance stays exactly flat.

State conventions (docs/models.md, "Blocks"):

- lead-lag ``(1 + s T1)/(1 + s T2)``: ``y = (T1/T2) u + x``,
  ``dx/dt = ((1 - T1/T2) u - x)/T2``; with ``T2`` below :data:`T_MIN` the block is a
  unit gain (``y = u``), as PST does;
- washout ``s Tw/(1 + s Tw)``: ``y = u - x``, ``dx/dt = (u - x)/Tw`` (docs/theory.md §5.1);
- lag ``K/(1 + s T)``: ``y = x``, ``dx/dt = (K u - x)/T``;
- non-windup limited state: the state itself is held in ``[lo, hi]`` and its rate is
  zeroed while it sits beyond a limit and pushes outwards (IEEE 421.5 non-windup limit);
- PST's limiter (:func:`pst_limit`, used under ``pst_compat``): the rate is computed from
  the unlimited state, then the stored state is clamped and, where PST does so, an
  outward rate zeroed (docs/models.md, "PST 3.0 behaviours").
"""

from __future__ import annotations

import numpy as np

from synergrid._jitcache import kernel

#: Time constants below this (s) are treated as zero, as PST's index functions do.
T_MIN = 0.001


@kernel
def clip(v: float, lo: float, hi: float) -> float:
    """``v`` limited to ``[lo, hi]`` (a windup limiter on an algebraic signal)."""
    if v > hi:
        return hi
    if v < lo:
        return lo
    return v


@kernel
def lag(x: float, u: float, gain: float, T: float) -> tuple[float, float]:
    """First-order lag ``gain/(1 + sT)``: (output, state rate); algebraic when ``T < T_MIN``."""
    if T < T_MIN:
        return gain * u, 0.0
    return x, (gain * u - x) / T


@kernel
def leadlag(x: float, u: float, T1: float, T2: float) -> tuple[float, float]:
    """Lead-lag ``(1 + s T1)/(1 + s T2)``: (output, state rate); unit gain when ``T2 < T_MIN``."""
    if T2 < T_MIN:
        return u, 0.0
    a = T1 / T2
    return a * u + x, ((1.0 - a) * u - x) / T2


@kernel
def washout(x: float, u: float, Tw: float) -> tuple[float, float]:
    """Washout ``s Tw/(1 + s Tw)``: (output, state rate) (docs/theory.md §5.1)."""
    y = u - x
    return y, y / Tw


@kernel
def nonwindup(x: float, rate: float, lo: float, hi: float) -> float:
    """The rate of a non-windup limited state: zero while beyond a limit and pushing outwards."""
    if x >= hi and rate > 0.0:
        return 0.0
    if x <= lo and rate < 0.0:
        return 0.0
    return rate


@kernel
def pst_limit(x: np.ndarray, k: int, rate: float, lo: float, hi: float,
              zero_lo: bool, zero_hi: bool) -> tuple[float, float]:
    """PST's derivative-stage limiter on ``x[k]``: clamp it in place, zero an outward rate
    at the limits flagged ``zero_lo``/``zero_hi``; returns (clamped state, rate)."""
    v = x[k]
    if v > hi:
        v = hi
        if zero_hi and rate > 0.0:
            rate = 0.0
    elif v < lo:
        v = lo
        if zero_lo and rate < 0.0:
            rate = 0.0
    x[k] = v
    return v, rate


def leadlag_init(u: np.ndarray, T1: np.ndarray, T2: np.ndarray) -> np.ndarray:
    """Steady state of a lead-lag with constant input ``u`` (its output is then ``u``)."""
    safe = np.where(T2 < T_MIN, 1.0, T2)
    return np.where(T2 < T_MIN, 0.0, (1.0 - T1 / safe) * u)


def washout_init(u: np.ndarray) -> np.ndarray:
    """Steady state of a washout with constant input ``u`` (its output is then 0)."""
    return np.asarray(u, dtype=float).copy()


def lag_init(y: np.ndarray) -> np.ndarray:
    """Steady state of a lag whose output must be ``y``."""
    return np.asarray(y, dtype=float).copy()
