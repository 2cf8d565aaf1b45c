"""Exciters: PST's simple static exciter (``smpexc``, type 0) and IEEE DC1 (``exc_dc12``, type 1).

Both share one block chain (docs/models.md, "Exciters"): transducer lag T_R on the
terminal voltage, summing junction ``err = V_ref - V_TR - V_FB + V_s`` (V_s: the PSS
output), transient gain reduction lead-lag (T_C, T_B), regulator gain K_A with lag T_A
and output limits [V_Rmin, V_Rmax].  For the simple exciter the regulator output is
E_fd; the DC1 adds the exciter field (K_E, T_E and PST's saturation function) and the
rate feedback K_F s/(1 + s T_F).

Limits are physical: with T_A > 0 the regulator state is a non-windup limited state;
with T_A = 0 the regulator output is clipped.  ``pst_compat`` reproduces PST's simple
exciter with T_A = 0: the field voltage applied to the machine is the UNLIMITED
``K_A V_A``; only the reported E_fd is clipped (pst-ref README, item 4).

States, five per exciter: V_TR, the lead-lag state, V_R (DC1 regulator with T_A > 0),
E_fd (simple exciter with T_A > 0; DC1 with T_E > 0), R_f (DC1 rate feedback).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from synergrid.dynamics.blocks import T_MIN, clip, lag, leadlag, leadlag_init, nonwindup
from synergrid.errors import SimulationError

SMPEXC, DC1 = 0, 1
NS = 5
VTR, LL, VR, EFD, RF = range(NS)
STATE_NAMES = ("V_TR", "V_LL", "V_R", "Efd", "R_f")

(TYPE, TR, KA, TA, TB, TC, VRMAX, VRMIN, KE, TE, ASAT, BSAT, KF, TF, VREF,
 UNLIMITED_VEX) = range(16)
NP = 16
#: ``params`` keys ``exc_con.<name>`` that may vary over the batch.
BATCH_COLUMNS = {"TR": TR, "KA": KA, "TA": TA, "TB": TB, "TC": TC, "VRmax": VRMAX,
                 "VRmin": VRMIN, "KE": KE, "TE": TE, "KF": KF, "TF": TF}


def exciter_parameters(case, overrides: dict, batch: int, pst_compat: bool) -> np.ndarray:
    """The (B, nexc, NP) parameter array (V_ref and saturation are set by :func:`init_exciters`)."""
    exc = case.exc_con
    n = len(exc)
    types = np.rint(exc.type).astype(int)
    for k, t in enumerate(types):
        if t not in (SMPEXC, DC1):
            name = {2: "IEEE DC2", 3: "ST3", 4: "smppi"}.get(int(t), f"type {t}")
            raise SimulationError(f"exciter {name} (exc_con type {t}) is not supported yet; "
                                  "supported: 0 (smpexc), 1 (IEEE DC1)", device=_where(case, k))
    p = np.zeros((batch, n, NP))
    p[..., TYPE] = types
    for name, k in BATCH_COLUMNS.items():
        v = overrides.get(name)
        p[..., k] = exc[name] if v is None else v
    p[..., UNLIMITED_VEX] = 1.0 if pst_compat else 0.0
    return p


def _where(case, k: int) -> str:
    line = case.line_of("exc_con", k)
    src = f" ({case.source}:{line})" if case.source and line else ""
    return f"exciter of machine {int(case.exc_con.machine[k])} (exc_con row {k + 1}{src})"


def dc_saturation(case, p: np.ndarray) -> None:
    """PST's DC exciter saturation ``S_E(E) = A exp(B |E|) sign(E)`` (eq. E-6), set in place.

    With E_2 given, A and B follow PST's fit through (E_1, S_E1) and (E_2, S_E2); with
    E_2 = 0 the S_E1 and S_E2 columns hold A and B directly; no saturation without T_E.
    """
    exc = case.exc_con
    E1, S1, E2, S2 = exc.E1, exc.SE1, exc.E2, exc.SE2
    fit = (E2 != 0) & (S1 > 0) & (S2 > 0) & (E1 > 0) & (E2 != E1)
    with np.errstate(divide="ignore", invalid="ignore"):
        B = np.where(fit, np.log(np.where(fit, S2 * E2 / (E1 * S1), 1.0)) /
                     np.where(fit, E2 - E1, 1.0), np.where(E2 == 0, S2, 0.0))
        A = np.where(fit, S1 / np.exp(B * E1), np.where(E2 == 0, S1, 0.0))
    on = p[..., TE] >= T_MIN
    p[..., ASAT] = np.where(on, A, 0.0)
    p[..., BSAT] = np.where(on, B, 0.0)


def init_exciters(case, p: np.ndarray, efd0: np.ndarray, vt0: np.ndarray,
                  pst_compat: bool) -> np.ndarray:
    """Initial states (B, nexc, NS) from each machine's field voltage and terminal voltage.

    Backward through the chain: E_fd -> V_R (exciter field balance) -> V_A = V_R/K_A ->
    lead-lag state (steady input V_A) -> V_ref = V_t + V_A; sets ``p[..., VREF]``.
    """
    n = p.shape[1]
    x = np.zeros(p.shape[:2] + (NS,))
    dc_saturation(case, p)
    dc = p[..., TYPE] == DC1
    te_on = p[..., TE] >= T_MIN
    A, Bs = p[..., ASAT], p[..., BSAT]
    se = A * np.exp(Bs * np.abs(efd0))
    no_ke = dc & (p[..., KE] == 0) & te_on
    if np.any(no_ke):
        # KE = 0: pick K_E so that the regulator output starts at zero (self-excited field);
        # PST's exc_dc12 divides once more by E_fd0 here, which we reproduce under pst_compat.
        ke = -se / np.abs(efd0) if pst_compat else -se
        p[..., KE] = np.where(no_ke, ke, p[..., KE])
    no_vrmax = dc & (p[..., VRMAX] == 0) & te_on
    if np.any(no_vrmax):
        E2 = np.broadcast_to(case.exc_con.E2, p.shape[:2])
        vrmax = p[..., KE] * E2 + A * np.exp(Bs * np.abs(E2)) * np.sign(E2)
        p[..., VRMAX] = np.where(no_vrmax, vrmax, p[..., VRMAX])
        p[..., VRMIN] = np.where(no_vrmax, -vrmax, p[..., VRMIN])
    vr0 = np.where(dc & te_on, p[..., KE] * efd0 + se * efd0, efd0)
    for k in range(n):
        where = _where(case, k)
        if np.any(p[:, k, KA] == 0):
            raise SimulationError("K_A = 0: the regulator gain must be non-zero", device=where)
        limited = dc[:, k] | (p[:, k, TA] >= T_MIN) | (p[:, k, UNLIMITED_VEX] == 0)
        hi, lo = p[:, k, VRMAX], p[:, k, VRMIN]
        bad = limited & ((vr0[:, k] > hi + 1e-9) | (vr0[:, k] < lo - 1e-9))
        if np.any(bad):
            b = int(np.flatnonzero(bad)[0])
            raise SimulationError(f"the initial regulator output {vr0[b, k]:.4g} pu is outside "
                                  f"its limits [{lo[b]:g}, {hi[b]:g}]: the operating point "
                                  "cannot be held", device=where)
    va0 = vr0 / p[..., KA]
    p[..., VREF] = vt0 + va0
    x[..., VTR] = vt0
    x[..., LL] = leadlag_init(va0, p[..., TC], p[..., TB])
    x[..., VR] = vr0
    x[..., EFD] = efd0
    x[..., RF] = efd0
    return x


@njit(cache=True)
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, vt: float,
             vs: float, vs_vex: float) -> tuple[float, float]:
    """Rates of the exciter whose states start at ``x[o]``; returns (E_fd, field voltage).

    ``vs`` is the supplementary input (PSS output) at this stage; ``vs_vex`` the one that
    PST's simple exciter with T_A = 0 uses for the applied field voltage (the same value
    except under pst_compat at the first stage of a PST step).  Limited states are held
    within their limits by the caller before this is called (non-windup).
    """
    vtr, dx[o + VTR] = lag(x[o + VTR], vt, 1.0, p[TR])
    dx[o + LL] = 0.0
    dx[o + VR] = 0.0
    dx[o + EFD] = 0.0
    dx[o + RF] = 0.0
    if p[TYPE] == SMPEXC:
        err = p[VREF] - vtr + vs
        va, dx[o + LL] = leadlag(x[o + LL], err, p[TC], p[TB])
        if p[TA] >= T_MIN:
            efd = x[o + EFD]
            dx[o + EFD] = nonwindup(efd, (p[KA] * va - efd) / p[TA], p[VRMIN], p[VRMAX])
            return efd, efd
        efd = clip(p[KA] * va, p[VRMIN], p[VRMAX])
        if p[UNLIMITED_VEX] != 0.0:
            va_vex, _ = leadlag(x[o + LL], p[VREF] - vtr + vs_vex, p[TC], p[TB])
            return efd, p[KA] * va_vex
        return efd, efd
    efd = x[o + EFD]
    vfb = 0.0
    if p[TF] >= T_MIN:
        vfb = p[KF] / p[TF] * (efd - x[o + RF])
        dx[o + RF] = (efd - x[o + RF]) / p[TF]
    err = p[VREF] - vtr - vfb + vs
    va, dx[o + LL] = leadlag(x[o + LL], err, p[TC], p[TB])
    if p[TA] >= T_MIN:
        vr = x[o + VR]
        dx[o + VR] = nonwindup(vr, (p[KA] * va - vr) / p[TA], p[VRMIN], p[VRMAX])
    else:
        vr = clip(p[KA] * va, p[VRMIN], p[VRMAX])
    if p[TE] >= T_MIN:
        se = p[ASAT] * np.exp(p[BSAT] * abs(efd)) * np.sign(efd)
        dx[o + EFD] = (vr - (p[KE] + se) * efd) / p[TE]
    else:
        efd = vr
    return efd, efd


def state_limits(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (B, nexc, NS): bounds of the non-windup limited states (+-inf elsewhere)."""
    lo = np.full(p.shape[:2] + (NS,), -np.inf)
    hi = np.full(p.shape[:2] + (NS,), np.inf)
    smp_ta = (p[..., TYPE] == SMPEXC) & (p[..., TA] >= T_MIN)
    dc_ta = (p[..., TYPE] == DC1) & (p[..., TA] >= T_MIN)
    lo[..., EFD] = np.where(smp_ta, p[..., VRMIN], -np.inf)
    hi[..., EFD] = np.where(smp_ta, p[..., VRMAX], np.inf)
    lo[..., VR] = np.where(dc_ta, p[..., VRMIN], -np.inf)
    hi[..., VR] = np.where(dc_ta, p[..., VRMAX], np.inf)
    return lo, hi
