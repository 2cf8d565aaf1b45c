"""Exciters: PST's simple static exciter (type 0), IEEE DC1/DC2 (types 1, 2) and ST3 (type 3).

All share one front end (docs/models.md, "Exciters"): transducer lag T_R on the terminal
voltage and a summing junction ``V_ref - V_TR + V_s`` (V_s: the PSS output plus the
exciter's supplementary input).  The simple exciter and the DC types follow it with the
transient gain reduction lead-lag (T_C, T_B) and the regulator K_A/(1 + s T_A) with
limits [V_Rmin, V_Rmax]; the DC types add the exciter field (K_E, T_E, PST's saturation
function) and the rate feedback K_F s/(1 + s T_F); the DC2 multiplies its regulator
limits by the terminal voltage (bus-fed).  The ST3 limits V_I, passes it through K_J and
the lead-lag, and multiplies the regulator output V_R by the rectifier supply
V_B = V_E F_EX(I_N) of its compound source (PST ``exc_st3``, eqs. E-7..E-9).

Limits are physical by default: limited states are held within their limits before a
stage and their outward rates are zeroed (non-windup); with T_A = 0 the regulator output
is clipped.  ``pst_compat`` reproduces PST's ordering and quirks instead (docs/models.md,
"PST 3.0 behaviours"): rates are computed from the unlimited states and the stored state
is clamped afterwards (:func:`~synergrid.dynamics.blocks.pst_limit`), so the field
voltage given to the machine comes from the unlimited state; the simple exciter with
T_A > 0 never zeroes its rate (PST's misspelt ``dEFD``); with T_A = 0 it applies the
unlimited K_A V_A while only the reported E_fd is clipped.

States, five per exciter: V_TR, the lead-lag state, V_R (DC and ST3 regulators),
E_fd (simple exciter with T_A > 0; DC with T_E > 0), R_f (DC rate feedback).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from synergrid.dynamics.blocks import (T_MIN, clip, lag, leadlag, leadlag_init, nonwindup,
                                       pst_limit)
from synergrid.dynamics.parameters import fill_columns
from synergrid.errors import SimulationError

SMPEXC, DC1, DC2, ST3 = 0, 1, 2, 3
NS = 5
VTR, LL, VR, EFD, RF = range(NS)
STATE_NAMES = ("V_TR", "V_LL", "V_R", "Efd", "R_f")

(TYPE, TR, KA, TA, TB, TC, VRMAX, VRMIN, KE, TE, ASAT, BSAT, KF, TF, VREF, COMPAT,
 VIMAX, VIMIN, KJ, KPR, KPI, KI, XL, KC, EFDMAX, KG, VGMAX) = range(27)
NP = 27
#: ``params`` keys ``exc_con.<name>`` that may vary over the batch.
BATCH_COLUMNS = {"TR": TR, "KA": KA, "TA": TA, "TB": TB, "TC": TC, "VRmax": VRMAX,
                 "VRmin": VRMIN, "KE": KE, "TE": TE, "KF": KF, "TF": TF}
#: ST3 parameters: slot -> 0-based ``exc_con`` column (PST ``exc_st3``).
ST3_COLUMNS = {VIMAX: 9, VIMIN: 10, KJ: 11, KI: 14, XL: 15, KC: 16, EFDMAX: 17, KG: 18,
               VGMAX: 19}
#: Rectifier regulation F_EX(I_N) breakpoints (IEEE 421.5, PST ``exc_st3``).
IN_LOW, IN_HIGH = 0.433, 0.75


def exciter_parameters(case, overrides: dict, batch: int, pst_compat: bool) -> np.ndarray:
    """The (B, nexc, NP) parameter array (V_ref and saturation are set by :func:`init_exciters`)."""
    exc = case.exc_con
    n = len(exc)
    types = np.rint(exc.type).astype(int)
    for k, t in enumerate(types):
        if t not in (SMPEXC, DC1, DC2, ST3):
            name = {4: "smppi"}.get(int(t), f"type {t}")
            raise SimulationError(f"exciter {name} (exc_con type {t}) is not supported; "
                                  "supported: 0 (smpexc), 1 (IEEE DC1), 2 (IEEE DC2), 3 (ST3)",
                                  device=_where(case, k))
    p = np.zeros((batch, n, NP))
    p[..., TYPE] = types
    fill_columns(p, exc, BATCH_COLUMNS, overrides)
    p[..., COMPAT] = 1.0 if pst_compat else 0.0
    st3 = types == ST3
    if np.any(st3):
        raw = exc.array
        for slot, col in ST3_COLUMNS.items():
            p[..., slot] = np.where(st3, raw[:, col], 0.0)
        kp, theta = raw[:, 12], np.deg2rad(raw[:, 13])
        p[..., KPR] = np.where(st3, kp * np.cos(theta), 0.0)
        p[..., KPI] = np.where(st3, kp * np.sin(theta), 0.0)
        for k in np.flatnonzero(st3):
            if np.any(p[:, k, TA] < T_MIN):
                raise SimulationError("the ST3 regulator needs T_A > 0 (PST divides by it)",
                                      device=_where(case, k))
            if raw[k, 11] == 0:
                raise SimulationError("the ST3 needs K_J (column 12) != 0", device=_where(case, k))
    return p


def _where(case, k: int) -> str:
    return f"exciter of machine {int(case.exc_con.machine[k])} {case.where('exc_con', k)}"


def dc_saturation(case, p: np.ndarray) -> None:
    """PST's DC exciter saturation ``S_E(E) = A exp(B |E|) sign(E)`` (eq. E-6), set in place.

    With E_2 given, A and B follow PST's fit through (E_1, S_E1) and (E_2, S_E2); with
    E_2 = 0 the S_E1 and S_E2 columns hold A and B directly; no saturation without T_E
    (and none for the simple exciter and the ST3, whose columns 12-15 mean other things).
    """
    exc = case.exc_con
    E1, S1, E2, S2 = exc.E1, exc.SE1, exc.E2, exc.SE2
    fit = (E2 != 0) & (S1 > 0) & (S2 > 0) & (E1 > 0) & (E2 != E1)
    with np.errstate(divide="ignore", invalid="ignore"):
        B = np.where(fit, np.log(np.where(fit, S2 * E2 / (E1 * S1), 1.0)) /
                     np.where(fit, E2 - E1, 1.0), np.where(E2 == 0, S2, 0.0))
        A = np.where(fit, S1 / np.exp(B * E1), np.where(E2 == 0, S1, 0.0))
    dc = (p[..., TYPE] == DC1) | (p[..., TYPE] == DC2)
    on = dc & (p[..., TE] >= T_MIN)
    p[..., ASAT] = np.where(on, A, 0.0)
    p[..., BSAT] = np.where(on, B, 0.0)


def rectifier_factor(i_n: np.ndarray, pst_init: bool = False) -> np.ndarray:
    """F_EX(I_N) of the ST3's rectifier (eq. E-9); ``pst_init`` gives PST 3.0's
    initialisation with its two typos (exponent 0.2 for 2 in the middle branch, 1.708 for
    1.732 in the top branch)."""
    i_n = np.asarray(i_n, dtype=float)
    mid = np.sqrt(np.maximum(0.75 - (i_n ** 0.2 if pst_init else i_n ** 2), 0.0))
    top = np.maximum((1.708 if pst_init else 1.732) * (1.0 - i_n), 0.0)
    return np.where(i_n < IN_LOW, 1.0 - 0.5771 * i_n, np.where(i_n < IN_HIGH, mid, top))


def supply_voltage(p: np.ndarray, vt: np.ndarray, it: np.ndarray) -> np.ndarray:
    """|K_P e^{j theta_P} V_t + j (K_I + K_P e^{j theta_P} X_L) I_t| of the ST3 (eq. E-8);
    ``vt``, ``it`` complex phasors in one frame, I_t on the machine base."""
    kp = p[..., KPR] + 1j * p[..., KPI]
    return np.abs(kp * vt + 1j * (p[..., KI] + kp * p[..., XL]) * it)


def init_exciters(case, p: np.ndarray, efd0: np.ndarray, vt0: np.ndarray,
                  pst_compat: bool, vt_ph: np.ndarray | None = None,
                  it_ph: np.ndarray | None = None) -> np.ndarray:
    """Initial states (B, nexc, NS) from each machine's field voltage and terminal voltage.

    Backward through the chain: E_fd -> V_R (exciter field balance; for the ST3,
    V_R = E_fd/V_B) -> V_A -> lead-lag state (steady input V_A) -> V_ref; sets
    ``p[..., VREF]``.  ``vt_ph``, ``it_ph`` are the terminal voltage and current phasors
    (machine base) the ST3's compound source needs; the field current is E_fd at rest.
    """
    n = p.shape[1]
    x = np.zeros(p.shape[:2] + (NS,))
    dc_saturation(case, p)
    dc = (p[..., TYPE] == DC1) | (p[..., TYPE] == DC2)
    st3 = p[..., TYPE] == ST3
    bus_fed = np.where(p[..., TYPE] == DC2, vt0, 1.0)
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
        vrmax = (p[..., KE] * E2 + A * np.exp(Bs * np.abs(E2)) * np.sign(E2)) / bus_fed
        p[..., VRMAX] = np.where(no_vrmax, vrmax, p[..., VRMAX])
        p[..., VRMIN] = np.where(no_vrmax, -vrmax, p[..., VRMIN])
    vr0 = np.where(dc & te_on, p[..., KE] * efd0 + se * efd0, efd0)
    va0 = np.zeros_like(vr0)
    if np.any(st3):
        vb0 = supply_voltage(p, vt_ph, it_ph)
        i_n = p[..., KC] * efd0 / np.where(vb0 > 1e-6, vb0, 1.0)
        vb0 = vb0 * rectifier_factor(i_n, pst_init=pst_compat)
        vr0 = np.where(st3, efd0 / np.where(st3 & (vb0 > 0), vb0, 1.0), vr0)
        va0 = np.where(st3, vr0 / p[..., KA] + np.minimum(p[..., VGMAX], p[..., KG] * efd0), 0.0)
    for k in range(n):
        where = _where(case, k)
        if np.any(p[:, k, KA] == 0):
            raise SimulationError("K_A = 0: the regulator gain must be non-zero", device=where)
        if st3[0, k]:
            if np.any(vb0[:, k] <= 0):
                raise SimulationError("the ST3's rectifier supply V_B is zero at the operating "
                                      "point (I_N too large): check K_C, K_P, K_I", device=where)
            if np.any(efd0[:, k] > p[:, k, EFDMAX] + 1e-9):
                raise SimulationError(f"the initial field voltage {efd0[0, k]:.4g} pu exceeds "
                                      f"E_fdmax = {p[0, k, EFDMAX]:g}", device=where)
            vi0 = va0[:, k] / p[:, k, KJ]
            if np.any((vi0 > p[:, k, VIMAX] + 1e-9) | (vi0 < p[:, k, VIMIN] - 1e-9)):
                raise SimulationError(f"the initial ST3 input V_I = {vi0[0]:.4g} pu is outside "
                                      f"[{p[0, k, VIMIN]:g}, {p[0, k, VIMAX]:g}]", device=where)
        limited = dc[:, k] | st3[:, k] | (p[:, k, TA] >= T_MIN) | (p[:, k, COMPAT] == 0)
        hi, lo = p[:, k, VRMAX] * bus_fed[:, k], p[:, k, VRMIN] * bus_fed[:, k]
        bad = limited & ((vr0[:, k] > hi + 1e-9) | (vr0[:, k] < lo - 1e-9))
        if np.any(bad):
            b = int(np.flatnonzero(bad)[0])
            raise SimulationError(f"the initial regulator output {vr0[b, k]:.4g} pu is outside "
                                  f"its limits [{lo[b]:g}, {hi[b]:g}]: the operating point "
                                  "cannot be held", device=where)
    va0 = np.where(st3, va0, vr0 / p[..., KA])
    p[..., VREF] = vt0 + np.where(st3, va0 / np.where(st3, p[..., KJ], 1.0), va0)
    x[..., VTR] = vt0
    x[..., LL] = leadlag_init(va0, p[..., TC], p[..., TB])
    x[..., VR] = vr0
    x[..., EFD] = efd0
    x[..., RF] = efd0
    return x


@njit(cache=True)
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, vt: float,
             vs: float, vs_vex: float, vd: float, vq: float, idg: float, iqg: float,
             ifd: float) -> tuple[float, float]:
    """Rates of the exciter whose states start at ``x[o]``; returns (E_fd, field voltage).

    ``vs`` is the supplementary input (PSS output plus any controller signal) at this
    stage; ``vs_vex`` the one that PST's simple exciter with T_A = 0 uses for the applied
    field voltage (the same value except under pst_compat at the first stage of a PST
    step).  ``vd, vq, idg, iqg`` (machine frame, machine base) and the field current
    ``ifd`` feed the ST3's compound source.  By default the caller has held the limited
    states within their limits (non-windup); under pst_compat they are clamped here,
    after their rates (PST's order).
    """
    compat = p[COMPAT] != 0.0
    vtr, dx[o + VTR] = lag(x[o + VTR], vt, 1.0, p[TR])
    dx[o + LL] = 0.0
    dx[o + VR] = 0.0
    dx[o + EFD] = 0.0
    dx[o + RF] = 0.0
    kind = p[TYPE]
    if kind == SMPEXC:
        err = p[VREF] - vtr + vs
        va, dx[o + LL] = leadlag(x[o + LL], err, p[TC], p[TB])
        if p[TA] >= T_MIN:
            raw = x[o + EFD]
            rate = (p[KA] * va - raw) / p[TA]
            if compat:
                efd, dx[o + EFD] = pst_limit(x, o + EFD, rate, p[VRMIN], p[VRMAX], False, False)
                return efd, raw
            dx[o + EFD] = nonwindup(raw, rate, p[VRMIN], p[VRMAX])
            return raw, raw
        efd = clip(p[KA] * va, p[VRMIN], p[VRMAX])
        if compat:
            va_vex, _ = leadlag(x[o + LL], p[VREF] - vtr + vs_vex, p[TC], p[TB])
            return efd, p[KA] * va_vex
        return efd, efd
    if kind == ST3:
        vi = clip(p[VREF] - vtr + vs, p[VIMIN], p[VIMAX])
        va, dx[o + LL] = leadlag(x[o + LL], p[KJ] * vi, p[TC], p[TB])
        kr, ki = p[KPR], p[KPI]
        kx = p[KI] + kr * p[XL]
        re = kr * vd - ki * vq - (kx * iqg + ki * p[XL] * idg)
        im = kr * vq + ki * vd + (kx * idg - ki * p[XL] * iqg)
        ve = np.sqrt(re * re + im * im)
        i_n = p[KC] * ifd / ve if ve > 1e-6 else 2.0
        if i_n < IN_LOW:
            fex = 1.0 - 0.5771 * i_n
        elif i_n < IN_HIGH:
            fex = np.sqrt(0.75 - i_n * i_n)
        else:
            fex = max(1.732 * (1.0 - i_n), 0.0)
        raw = x[o + VR]
        efd = min(raw * ve * fex, p[EFDMAX])
        rate = (p[KA] * (va - min(p[VGMAX], p[KG] * efd)) - raw) / p[TA]
        if compat:
            _, dx[o + VR] = pst_limit(x, o + VR, rate, p[VRMIN], p[VRMAX], True, True)
        else:
            dx[o + VR] = nonwindup(raw, rate, p[VRMIN], p[VRMAX])
        return efd, efd
    mult = vt if kind == DC2 else 1.0
    lo, hi = p[VRMIN] * mult, p[VRMAX] * mult
    efd = x[o + EFD]
    vfb = 0.0
    if p[TF] >= T_MIN:
        vfb = p[KF] / p[TF] * (efd - x[o + RF])
        dx[o + RF] = (efd - x[o + RF]) / p[TF]
    err = p[VREF] - vtr - vfb + vs
    va, dx[o + LL] = leadlag(x[o + LL], err, p[TC], p[TB])
    if p[TA] >= T_MIN:
        if not compat:
            x[o + VR] = clip(x[o + VR], lo, hi)
        rate = (p[KA] * va - x[o + VR]) / p[TA]
        if compat:
            vr, dx[o + VR] = pst_limit(x, o + VR, rate, lo, hi, True, True)
        else:
            vr = x[o + VR]
            dx[o + VR] = nonwindup(vr, rate, lo, hi)
    else:
        vr = clip(p[KA] * va, lo, hi)
    if p[TE] >= T_MIN:
        se = p[ASAT] * np.exp(p[BSAT] * abs(efd)) * np.sign(efd)
        dx[o + EFD] = (vr - (p[KE] + se) * efd) / p[TE]
    else:
        efd = vr
    return efd, efd


def efd_is_state(p: np.ndarray) -> np.ndarray:
    """Whether E_fd is a state (simple exciter with T_A > 0; DC with T_E > 0), per exciter."""
    dc = (p[..., TYPE] == DC1) | (p[..., TYPE] == DC2)
    return np.where(dc, p[..., TE] >= T_MIN, (p[..., TYPE] == SMPEXC) & (p[..., TA] >= T_MIN))


def state_limits(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (B, nexc, NS): fixed bounds of the non-windup limited states (+-inf
    elsewhere; the DC2's bounds move with V_t and are applied by :func:`evaluate`)."""
    lo = np.full(p.shape[:2] + (NS,), -np.inf)
    hi = np.full(p.shape[:2] + (NS,), np.inf)
    smp_ta = (p[..., TYPE] == SMPEXC) & (p[..., TA] >= T_MIN)
    vr_ta = ((p[..., TYPE] == DC1) & (p[..., TA] >= T_MIN)) | (p[..., TYPE] == ST3)
    lo[..., EFD] = np.where(smp_ta, p[..., VRMIN], -np.inf)
    hi[..., EFD] = np.where(smp_ta, p[..., VRMAX], np.inf)
    lo[..., VR] = np.where(vr_ta, p[..., VRMIN], -np.inf)
    hi[..., VR] = np.where(vr_ta, p[..., VRMAX], np.inf)
    return lo, hi
