"""The controller laws as jitted functions of ONE device's local measurements.

Every law has the same shape, ``law(p, m, z, dz) -> (output, phi)``:

- ``p`` is the controller's own parameter row (:data:`NP` floats; the column meaning
  depends on the kind, see the index constants below),
- ``m`` is the local measurement vector of the one generator (or SVC site) the
  controller is attached to (:data:`NM` floats, columns ``M_*``),
- ``z`` are the controller's own states (:data:`NZ`), ``dz`` receives their rates,
- ``output`` is what the controller drives (the exciter's supplementary input, the
  field voltage, or the SVC's supplementary input), ``phi`` the macro-variable (0 for
  the lead-lag controllers).

Nothing else reaches a law: decentralisation is a property of these signatures, not a
convention.  Equation numbers are the dissertation's, restated in ``docs/theory.md``; its §10
states the decisions on the open points (M1-M11) and ``docs/control.md`` their switches.
"""

from __future__ import annotations

import numpy as np

from synergrid._jitcache import kernel
from synergrid.devices.pss import conventional  # the lead-lag law is the PSS device's kernel

# ---------------------------------------------------------------------------------------
# Local measurements of one generator (machine base, per unit; angle in rad).
#: rotor angle (synchronous frame), speed, electrical power, terminal reactive power,
#: d- and q-axis currents, terminal voltage, q-axis transient emf, the susceptance of an
#: SVC at the generator's own station (chapter-4 SMIB+SVC form), the input signal of
#: a lead-lag controller (speed, power, tie-line power or bus voltage, as configured), and
#: the terminal voltage as the machine's own exciter measures it (its transducer output
#: V_TR; V_t where it has none).
M_DELTA, M_OMEGA, M_PE, M_QE, M_ID, M_IQ, M_VT, M_EQP, M_BSVC, M_SIGNAL, M_VTR = range(11)
NM = 11
MEASUREMENT_NAMES = ("delta", "omega", "Pe", "Qe", "Id", "Iq", "Vt", "Eqp", "Bsvc", "signal",
                     "Vtr")

# ---------------------------------------------------------------------------------------
# Controller kinds: the faithful synergetic (and sliding-mode) law, the lead-lag
# controllers, and the robust adaptive synergetic law (docs/theory.md §2.7).
SYNERGETIC, LEADLAG, ROBUST = 0, 1, 2

# Parameter row of the synergetic / sliding-mode exciter controller.
(ALPHA, K, KC, GAMMA1, GAMMA2, ETA, EPS, REACH, VARIANT, SIGMA, OUTPUT, IQMIN, OUTMIN,
 OUTMAX, ANGLE, H, D, TDOP, XD, XDP, W0, PM0, DELTA0, BII, X1N, X2N, SVC, UF0, BIAS,
 ADAPT) = range(30)
# The robust variant's row adds: the projection bounds of c1^, c2^ (R.3), the terminal
# voltage below which the fault is taken to be on (R.5), the pre-disturbance terminal
# voltage about which its output range moves and the share of the deviation it follows
# (R.2), and the reactive-power term of its macro-variable (R.9): its weight kappa_Q, the
# time constant T_Q of its filter and the pre-disturbance Q_e.
C1MAX, C2MAX, VFAULT, VT0, TRACK, QDAMP, QTIME, QE0 = range(30, 38)
NP = 38
#: Relative width of the band inside the projection bound where an outward rate is
#: scaled down to zero at the bound (the smooth projection of docs/theory.md eq R.4).
PROJECTION_LAYER = 0.1
#: Time constant (s) with which an estimate that an integration step carried past its
#: bound is pulled back onto it (R.4; zero inside the bound, so the continuous-time law is
#: unchanged).
PROJECTION_TIME = 0.01

#: Reaching laws: K phi' + phi = 0 (synergetic), phi' = -eta sgn(phi) (sliding mode),
#: phi' = -eta sat(phi/eps) (sliding mode with a boundary layer).
REACH_SYNERGETIC, REACH_SIGN, REACH_BOUNDARY = 0.0, 1.0, 2.0
#: Variant A: physical Q_e (3.43); variant B: pseudo reactive power Q~_e (4.20).
VARIANT_A, VARIANT_B = 0.0, 1.0
#: Output mode A: E_fd = k_c u_f (+ bias); mode B: V_s = u_f - u_f0 at the AVR junction.
OUTPUT_A, OUTPUT_B = 0.0, 1.0
#: x1 from the rotor angle (delta - delta0) or from the integral of omega0 (omega - 1).
ANGLE_DELTA, ANGLE_INTEGRAL = 0.0, 1.0
#: Adaptation law: the seed's printed c_k^' = Gamma_k phi x3^k whatever sigma is, or the
#: law that makes V' = -phi^2/K for the sigma in use (docs/theory.md §2.4; the two agree at
#: sigma = -1).
ADAPT_LITERAL, ADAPT_LYAPUNOV = 0.0, 1.0

# States of the synergetic controller.  The robust law keeps x1 = delta - delta0 and uses
# the third state for the filtered reactive-power deviation z_Q of its macro-variable (R.9).
Z_C1, Z_C2, Z_X1 = range(3)
Z_QF = Z_X1
NZ = 3

# The lead-lag controllers (PSS, SVC damping) fill their row with the columns of the
# pss_con device (synergrid.devices.pss.columns) and run its kernel.


@kernel
def macro_variable(alpha: float, D: float, H: float, w0: float, x1: float, x2: float,
                   x3: float) -> float:
    """phi = (d/dt + alpha)^2 x1 along (3.40)-(3.41), docs/theory.md eq (3.47)/(5.12)."""
    return alpha * alpha * x1 + w0 * (2.0 * alpha - D / (2.0 * H)) * x2 - w0 / (2.0 * H) * x3


@kernel
def reaching(phi: float, K: float, eta: float, eps: float, mode: float) -> float:
    """The rate -phi' the law imposes: phi/K (2.2), eta sgn(phi) (3.24) or eta sat(phi/eps)."""
    if mode == REACH_SYNERGETIC:
        return phi / K
    if mode == REACH_BOUNDARY:
        s = phi / eps
        return eta * (1.0 if s > 1.0 else (-1.0 if s < -1.0 else s))
    if phi > 0.0:
        return eta
    if phi < 0.0:
        return -eta
    return 0.0


@kernel
def pseudo_reactive_power(qe: float, eqp: float, bii: float) -> float:
    """Q~_e = -Q_e - B_ii E'_q^2, docs/theory.md §1.4 (variant B)."""
    return -qe - bii * eqp * eqp


@kernel
def svc_driving_point(x1n: float, x2n: float, bsvc: float) -> float:
    """B_11 of the SMIB+SVC network, -(1 - X2 B)/x'_ds with x'_ds = X1 + X2 - X1 X2 B (§3.1)."""
    xds = x1n + x2n - x1n * x2n * bsvc
    return -(1.0 - x2n * bsvc) / xds


@kernel
def field_law(p: np.ndarray, m: np.ndarray, x1: float, dhat: float, extra: float = 0.0,
              extra_rate: float = 0.0) -> tuple[float, float]:
    """u_f of the synergetic (or sliding-mode) law for given x1 and estimate d^: (u_f, phi).

    x2 = omega - 1, x3 = P_e - P_m0 (1.5); phi (3.47); v_f from K phi' + phi = 0 with
    the coupling estimate d^ (2.3; sliding mode replaces phi/K by the reaching law);
    inversion to u_f (3.59 variant A, 4.22 variant B) with the I_q guard (M11).
    ``extra`` is a term added to phi whose rate ``extra_rate`` the law knows (the robust
    law's reactive-power term, R.9-R.10; zero for the faithful law).
    """
    h, dmp, tdo, w0 = p[H], p[D], p[TDOP], p[W0]
    a = p[ALPHA]
    x2 = m[M_OMEGA] - 1.0
    x3 = m[M_PE] - p[PM0]
    phi = macro_variable(a, dmp, h, w0, x1, x2, x3) + extra
    r = reaching(phi, p[K], p[ETA], p[EPS], p[REACH]) + extra_rate
    vf = (x3 + 2.0 * h * tdo * a * a * x2 - tdo * (2.0 * a - dmp / (2.0 * h)) * (dmp * x2 + x3)
          + 2.0 * h * tdo / w0 * r - p[SIGMA] * tdo * dhat)
    eqp, idm, iqm = m[M_EQP], m[M_ID], m[M_IQ]
    qe = eqp * idm
    if p[VARIANT] == VARIANT_A:
        qterm = tdo * w0 * qe * x2
    else:
        bii = svc_driving_point(p[X1N], p[X2N], m[M_BSVC]) if p[SVC] != 0.0 else p[BII]
        qterm = -tdo * w0 * pseudo_reactive_power(qe, eqp, bii) * x2
    iq = iqm
    if abs(iq) < p[IQMIN]:
        iq = p[IQMIN] if iq >= 0.0 else -p[IQMIN]
    uf = ((vf + p[PM0] + qterm) / iq + (p[XD] - p[XDP]) * idm) / p[KC]
    return uf, phi


@kernel
def synergetic(p: np.ndarray, m: np.ndarray, z: np.ndarray, dz: np.ndarray) -> tuple[float, float]:
    """The adaptive synergetic (or sliding-mode) exciter law: (u_f, phi), adaptation rates in dz.

    x1 = delta - delta0, or the controller's own integral of omega0 x2; the estimate
    d^ = c1^ x3 + c2^ x3^2 enters v_f as -sigma T'do d^.  Its adaptation law (M3): the
    seed's printed c_k^' = Gamma_k phi x3^k (3.55/3.56), or the Lyapunov law of 2.4 for
    this sigma, which is the same for sigma = -1 (omega0/2H absorbed into Gamma) and
    c_k^' = -Gamma_k (omega0/2H) phi x3^k for sigma = +1.
    """
    if p[ANGLE] == ANGLE_INTEGRAL:
        x1 = z[Z_X1]
    else:
        x1 = m[M_DELTA] - p[DELTA0]
    x3 = m[M_PE] - p[PM0]
    uf, phi = field_law(p, m, x1, z[Z_C1] * x3 + z[Z_C2] * x3 * x3)
    g = 1.0 if p[SIGMA] < 0.0 or p[ADAPT] == ADAPT_LITERAL else -p[W0] / (2.0 * p[H])
    dz[Z_C1] = g * p[GAMMA1] * phi * x3
    dz[Z_C2] = g * p[GAMMA2] * phi * x3 * x3
    dz[Z_X1] = p[W0] * (m[M_OMEGA] - 1.0)
    return uf, phi


@kernel
def requested_output(p: np.ndarray, uf: float) -> float:
    """Mode A: E_fd = k_c u_f + bias; mode B: V_s = u_f - u_f0 (before the limits, 2.6)."""
    if p[OUTPUT] == OUTPUT_A:
        return p[KC] * uf + p[BIAS]
    return uf - p[UF0]


@kernel
def clip(y: float, lo: float, hi: float) -> float:
    return hi if y > hi else max(y, lo)


@kernel
def synergetic_output(p: np.ndarray, uf: float) -> float:
    """The requested output (:func:`requested_output`) limited to [OUTMIN, OUTMAX]."""
    return clip(requested_output(p, uf), p[OUTMIN], p[OUTMAX])


@kernel
def projected_rate(c: float, rate: float, bound: float) -> float:
    """The rate of an estimate kept in [-bound, bound], docs/theory.md eq (R.4).

    Inside (1 - PROJECTION_LAYER) bound, or pointing inwards, the rate is unchanged; an
    outward rate in the outer band is scaled linearly to zero at the bound.  Beyond it (an
    integration step's overshoot) the estimate is pulled back onto the bound with the time
    constant PROJECTION_TIME.  A zero bound freezes the estimate.
    """
    if bound <= 0.0:
        return 0.0
    if c > bound:
        return (bound - c) / PROJECTION_TIME
    if c < -bound:
        return (-bound - c) / PROJECTION_TIME
    edge = (1.0 - PROJECTION_LAYER) * bound
    if c > edge and rate > 0.0:
        return rate * max(0.0, (bound - c) / (PROJECTION_LAYER * bound))
    if c < -edge and rate < 0.0:
        return rate * max(0.0, (bound + c) / (PROJECTION_LAYER * bound))
    return rate


@kernel
def deliverable(p: np.ndarray, m: np.ndarray) -> tuple[float, float]:
    """The output range of the robust law, docs/theory.md eq (R.2): [OUTMIN, OUTMAX] in
    mode A; in mode B the same shifted by TRACK (V_TR - V_T0), V_TR the exciter's own
    transducer output.  At TRACK = 1 the type-0 exciter's field E_fd0 + K_A (V_T0 - V_TR +
    V_s), estimated from local data alone, stays
    within the fractions of its range that OUTMIN, OUTMAX hold at the pre-disturbance
    voltage, whatever the voltage; at TRACK = 0 the range is that of the pre-disturbance
    voltage, and the regulator's own response to the voltage is left alone."""
    if p[OUTPUT] == OUTPUT_A:
        return p[OUTMIN], p[OUTMAX]
    shift = p[TRACK] * (m[M_VTR] - p[VT0])
    return p[OUTMIN] + shift, p[OUTMAX] + shift


@kernel
def robust(p: np.ndarray, m: np.ndarray, z: np.ndarray, dz: np.ndarray) -> tuple[float, float]:
    """The robust adaptive synergetic law, docs/theory.md §2.7: (output, phi), rates in dz.

    The law of :func:`synergetic` (x1 = delta - delta0) with the macro-variable extended by
    the filtered reactive-power deviation of the machine (R.9-R.10: phi_R = phi -
    kappa_Q (omega0/2H) z_Q, T_Q z_Q' = Q_e - Q_e0 - z_Q, its rate known to the law), the
    estimates read through their bounds (R.3), the Lyapunov adaptation of 2.4 for the sigma
    in use (R.1) projected onto the bounds (R.4), the output limited to what the exciter
    can deliver (:func:`deliverable`, R.2), and the adaptation stopped (R.6) while the
    requested output lies outside that range (the exciter at its ceiling, or at the
    fraction of it allowed) or while the terminal voltage is below VFAULT (a fault on,
    seen from the machine's own terminals).  While the fault is on the output is withdrawn
    (R.11): V_s = 0 in mode B (the AVR's own field forcing acts alone), the ceiling in
    mode A.
    """
    x1 = m[M_DELTA] - p[DELTA0]
    x3 = m[M_PE] - p[PM0]
    c1 = clip(z[Z_C1], -p[C1MAX], p[C1MAX])
    c2 = clip(z[Z_C2], -p[C2MAX], p[C2MAX])
    zq = z[Z_QF]
    dzq = (m[M_QE] - p[QE0] - zq) / p[QTIME]
    wq = p[QDAMP] * p[W0] / (2.0 * p[H])
    uf, phi = field_law(p, m, x1, c1 * x3 + c2 * x3 * x3, -wq * zq, -wq * dzq)
    y = requested_output(p, uf)
    lo, hi = deliverable(p, m)
    out = clip(y, lo, hi)
    fault = m[M_VT] < p[VFAULT]
    if fault:
        out = 0.0 if p[OUTPUT] == OUTPUT_B else hi
    frozen = y != out or fault
    g = -p[SIGMA]
    r1 = 0.0 if frozen else g * p[GAMMA1] * phi * x3
    r2 = 0.0 if frozen else g * p[GAMMA2] * phi * x3 * x3
    dz[Z_C1] = projected_rate(z[Z_C1], r1, p[C1MAX])
    dz[Z_C2] = projected_rate(z[Z_C2], r2, p[C2MAX])
    dz[Z_QF] = dzq
    return out, phi


@kernel
def leadlag(p: np.ndarray, m: np.ndarray, z: np.ndarray, dz: np.ndarray) -> tuple[float, float]:
    """Gain, washout and two lead-lag stages on the configured input (docs/theory.md §5.1, §3.4)."""
    return conventional.evaluate(p, z, dz, 0, m[M_SIGNAL]), 0.0


@kernel
def evaluate(kind: int, p: np.ndarray, m: np.ndarray, z: np.ndarray,
             dz: np.ndarray) -> tuple[float, float]:
    """Dispatch one controller of ``kind``: (output, phi)."""
    if kind == SYNERGETIC:
        uf, phi = synergetic(p, m, z, dz)
        return synergetic_output(p, uf), phi
    if kind == ROBUST:
        return robust(p, m, z, dz)
    return leadlag(p, m, z, dz)


def raw_field_input(p: np.ndarray, m: np.ndarray) -> float:
    """u_f of the synergetic law at x1 = 0 with no estimate (the set-point u_f0, 2.3)."""
    return float(field_law(np.asarray(p, dtype=float), np.asarray(m, dtype=float), 0.0, 0.0)[0])


def lyapunov(phi: np.ndarray, c_err: np.ndarray, gamma: np.ndarray, sigma: float,
             w0: float, H: float) -> np.ndarray:
    """V = phi^2/2 + w sum_k c~_k^2/(2 Gamma_k), w = omega0/2H for sigma = -1, else 1 (2.4).

    ``c_err`` (..., 2) are the estimation errors c_k - c^_k; a zero gain's term is left
    out (that estimate does not move).
    """
    w = w0 / (2.0 * H) if sigma < 0 else 1.0
    gamma = np.asarray(gamma, dtype=float)
    terms = np.where(gamma > 0, np.asarray(c_err) ** 2 / (2.0 * np.where(gamma > 0, gamma, 1.0)),
                     0.0)
    return 0.5 * np.asarray(phi) ** 2 + w * terms.sum(axis=-1)
