"""What one agent sees of its generator, and its performance index J_i (eq 5.4).

:func:`local_window` is the agent's only view of a run, as ``gather`` is a controller's
(docs/control.md, "Decentralisation"): the recorded rows of ONE machine's speed, terminal
voltage and electrical power (converted to that machine's own base, R4), and that
machine's pre-fault values.  Nothing of any other machine enters a :class:`LocalWindow`.

:func:`performance` turns a window into J_i (docs/theory.md §7, eq 5.4):
J_i = integral of w(t) [k1 |dP_ei| + k2 |dOmega_i| + k3 |dV_Ti|] dt, k = (200, 500, 10),
with w(t) = t (ITAE) or 1 (R9), over the last sample interval (R1, default), from t = 0
(cumulative) or as the integrand at the sample instant (instantaneous).  The integral is
the trapezoidal rule over the recorded rows, as ``analysis.objectives.itae`` takes it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from synergrid.devices import machines
from synergrid.errors import SynergridError

#: kappa_1..3 of eq 5.4 (weights of |dP_e|, |dOmega|, |dV_T|).
KAPPA = (200.0, 500.0, 10.0)
#: R1 readings of the RL state J.
WINDOWS = ("window", "cumulative", "instantaneous")
#: Output columns of the engine's machine record (integrator.OUT_SIGNALS).
_OMEGA, _VT, _PE = 1, 4, 5


@dataclass(frozen=True)
class LocalWindow:
    """One machine's recorded rows ``t`` (n,), ``omega`` (n, B) pu, ``Vt`` (n, B) pu, ``Pe``
    (n, B) pu on the machine's own base, and its pre-fault ``Pe0``, ``Vt0`` (B,)."""

    t: np.ndarray
    omega: np.ndarray
    Vt: np.ndarray
    Pe: np.ndarray
    Pe0: np.ndarray
    Vt0: np.ndarray

    @property
    def dPe(self) -> np.ndarray:
        """P_e - P_e0 at the last row (machine base), (B,)."""
        return self.Pe[-1] - self.Pe0

    @property
    def dOmega(self) -> np.ndarray:
        """omega - 1 at the last row, (B,)."""
        return self.omega[-1] - 1.0


def local_window(t: np.ndarray, out_m: np.ndarray, machine: int, to_machine_base: np.ndarray,
                 start: int, stop: int, pre: tuple | None = None) -> LocalWindow:
    """Rows ``start..stop`` (inclusive) of machine row ``machine`` of the engine's machine
    record ``out_m`` (nt, B, nmac, N_OUT); ``to_machine_base`` (B,) multiplies its P_e
    (system base) onto its own base (``mac_p[:, i, MPOT]``).  ``pre`` = (P_e0 on the
    system base, V_T0), each (B,), the pre-fault point (None: row 0 of ``out_m``)."""
    rows = slice(start, stop + 1)
    col = out_m[:, :, machine]
    scale = np.asarray(to_machine_base, dtype=float)
    pe0, vt0 = (col[0, :, _PE], col[0, :, _VT]) if pre is None else pre
    return LocalWindow(t=t[rows], omega=col[rows, :, _OMEGA], Vt=col[rows, :, _VT],
                       Pe=col[rows, :, _PE] * scale, Pe0=pe0 * scale, Vt0=vt0)


def pre_fault(out_m: np.ndarray, machine: int) -> tuple[np.ndarray, np.ndarray]:
    """(P_e0 on the system base, V_T0) of machine row ``machine`` from row 0 (t = 0)."""
    return out_m[0, :, machine, _PE].copy(), out_m[0, :, machine, _VT].copy()


def machine_base_factor(system, machine: int) -> np.ndarray:
    """(B,) factor from the system base to machine row ``machine``'s own base."""
    return system.mac_p[:, machine, machines.MPOT]


def integrand(w: LocalWindow, kappa=KAPPA, time_weighted: bool = True) -> np.ndarray:
    """(n, B) the weighted absolute errors of eq 5.4, times t when ``time_weighted``."""
    k1, k2, k3 = kappa
    e = k1 * np.abs(w.Pe - w.Pe0) + k2 * np.abs(w.omega - 1.0) + k3 * np.abs(w.Vt - w.Vt0)
    return e * w.t[:, None] if time_weighted else e


def performance(w: LocalWindow, *, window: str = "window", time_weighted: bool = True,
                kappa=KAPPA, previous: np.ndarray | None = None,
                integrals: np.ndarray | None = None, base=1.0) -> np.ndarray:
    """J_i (B,) of the window (see the module docstring).  ``window="cumulative"`` adds the
    window's integral to ``previous`` (the cumulative J of the sample before).
    ``integrals`` (2, B, NQ): the machine's ``Result.integrals`` row at the window's
    start and end (method radau, docs/theory.md eq (13.11)), which then give the
    window's integral instead of the trapezoid over its rows; ``base`` (B,) the factor of
    its P_e (system base) onto the machine's base."""
    if window not in WINDOWS:
        raise SynergridError(f"window must be one of {', '.join(WINDOWS)}, got {window!r}")
    f = integrand(w, kappa, time_weighted)
    if window == "instantaneous":
        return f[-1]
    if integrals is not None:
        from synergrid.engine.result import INTEGRALS

        names = ("t_dPe", "t_domega", "t_dVt") if time_weighted else ("dPe", "domega", "dVt")
        d = integrals[1] - integrals[0]
        k1, k2, k3 = kappa
        J = k1 * base * d[:, INTEGRALS.index(names[0])] + \
            k2 * d[:, INTEGRALS.index(names[1])] + k3 * d[:, INTEGRALS.index(names[2])]
    else:
        dt = np.diff(w.t)[:, None]
        # Summed along contiguous rows, one per element: the same rounding in a batch as
        # alone.
        J = np.ascontiguousarray((0.5 * dt * (f[1:] + f[:-1])).T).sum(axis=1)
    if window == "cumulative" and previous is not None:
        J = J + previous
    return J


__all__ = ["LocalWindow", "local_window", "pre_fault", "machine_base_factor", "performance",
           "integrand",
           "KAPPA", "WINDOWS"]
