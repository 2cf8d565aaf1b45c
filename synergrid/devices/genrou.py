"""PSS/E's GENROU: the round-rotor machine with saturation of the air-gap flux.

States (machine base, docs/models.md "GENROU and GENSAL"): E'_q and psi_kd on the d axis,
E'_d and psi_kq on the q axis, in PSS/E's signs (E'_d grows with (X_q - X'_q) I_q).  The
subtransient flux linkages are the fixed blends

    psi''_d = g_d1 E'_q + (1 - g_d1) psi_kd,     g_d1 = (X''_d - X_l) / (X'_d - X_l),
    psi''_q = g_q1 E'_d + (1 - g_q1) psi_kq,     g_q1 = (X''_q - X_l) / (X'_q - X_l),

and the machine is the voltage s (psi''_q, psi''_d) (d + jq, the engine's frame) behind
r_a + j X''_d, with X''_q = X''_d as PSS/E requires, so the network sees no saliency.
``s`` is the per-unit speed under the ``"speed"`` torque convention (PSS/E's speed effect
on the stator voltage: the air-gap torque is then psi'' x I, the air-gap power omega times
it) and 1 under ``"power"`` (ANDES's GENROU) and ``"shaft"`` (the stator at rated speed,
PowerFactory's RMS machine).  Saturation S_e(|psi''|) = B (|psi''| - A)^2
/ |psi''| (zero below A) through S(1.0) and S(1.2) adds psi''_d S_e to the d-axis field
reaction and psi''_q S_e (X_q - X_l)/(X_d - X_l) to the q-axis one:

    T'_do  dE'_q/dt   = E_fd - X_ad I_fd
    T'_qo  dE'_d/dt   = -X_aq I_kq
    T''_do dpsi_kd/dt = E'_q - psi_kd - (X'_d - X_l) I_d
    T''_qo dpsi_kq/dt = E'_d - psi_kq + (X'_q - X_l) I_q
    X_ad I_fd = E'_q + (X_d - X'_d) (g_d1 I_d + g_d2 (E'_q - psi_kd)) + psi''_d S_e
    X_aq I_kq = E'_d + (X_q - X'_q) (g_q2 (E'_d - psi_kq) - g_q1 I_q) + psi''_q S_e g_qd

with g_d2 = (X'_d - X''_d)/(X'_d - X_l)^2, g_q2 likewise and g_qd = (X_q - X_l)/(X_d - X_l).
"""

from __future__ import annotations

import math

import numpy as np

from synergrid._jitcache import kernel
from synergrid.devices.machine_columns import (EDP, EQP, NS, OMEGA, PSAT_A, PSAT_B, PSIKD,
                                                PSIKQ, RA, TDOP, TDOPP, TORQUE, TORQUE_SPEED,
                                                TQOP, TQOPP, XD, XDP, XDPP, XL, XQ, XQP)


def saturation_ab(S10: np.ndarray, S12: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """PSS/E's quadratic saturation S_e(psi) = B (psi - A)^2 / psi through S_e(1.0) = S10
    and S_e(1.2) = S12: A and B (B = 0, no saturation, when S10 = 0 or S12 = 0)."""
    S10, S12 = np.asarray(S10, float), np.asarray(S12, float)
    on = (S10 > 0) & (S12 > 0)
    r = np.sqrt(np.where(on, 1.2 * S12, 1.0) / np.where(on, S10, 1.0))
    same = on & (np.abs(r - 1.0) < 1e-12)      # 1.2 S12 = S10 has no finite A
    ok = on & ~same
    A = np.where(ok, (1.2 - r) / np.where(ok, 1.0 - r, 1.0), 0.0)
    B = np.where(ok, S10 / np.where(ok, (1.0 - A) ** 2, 1.0), 0.0)
    return A, B


# Stage kernels: compiled without reference counting (docs/performance.md).
@kernel(_nrt=False)
def se(p: np.ndarray, psi: float) -> float:
    """S_e(psi) = B (psi - A)^2 / psi above A, else 0 (PSS/E's quadratic)."""
    a = p[PSAT_A]
    if p[PSAT_B] == 0.0 or psi <= a or psi <= 0.0:
        return 0.0
    return p[PSAT_B] * (psi - a) ** 2 / psi


@kernel(_nrt=False)
def fluxes(p: np.ndarray, x: np.ndarray, o: int) -> tuple[float, float]:
    """(psi''_d, psi''_q) of the machine whose states start at ``o``."""
    gd1 = (p[XDPP] - p[XL]) / (p[XDP] - p[XL])
    gq1 = (p[XDPP] - p[XL]) / (p[XQP] - p[XL])
    return (gd1 * x[o + EQP] + (1.0 - gd1) * x[o + PSIKD],
            gq1 * x[o + EDP] + (1.0 - gq1) * x[o + PSIKQ])


@kernel(_nrt=False)
def source(p: np.ndarray, x: np.ndarray, i: int) -> tuple[float, float]:
    """Machine-frame source (E_d, E_q) behind r_a + j X''_d: speed times (psi''_q, psi''_d)
    under the ``"speed"`` convention, (psi''_q, psi''_d) under ``"power"``."""
    o = NS * i
    psid, psiq = fluxes(p, x, o)
    s = x[o + OMEGA] if p[TORQUE] == TORQUE_SPEED else 1.0
    return s * psiq, s * psid


@kernel(_nrt=False)
def field_current(p: np.ndarray, x: np.ndarray, i: int, Id: float) -> float:
    """X_ad I_fd of machine ``i`` (machine base): what E_fd balances in steady state."""
    o = NS * i
    psid, psiq = fluxes(p, x, o)
    sat = se(p, math.sqrt(psid * psid + psiq * psiq))
    gd1 = (p[XDPP] - p[XL]) / (p[XDP] - p[XL])
    gd2 = (p[XDP] - p[XDPP]) / (p[XDP] - p[XL]) ** 2
    eqp = x[o + EQP]
    return eqp + (p[XD] - p[XDP]) * (gd1 * Id + gd2 * (eqp - x[o + PSIKD])) + psid * sat


@kernel(_nrt=False)
def flux_rates(p: np.ndarray, x: np.ndarray, dx: np.ndarray, i: int, Id: float, Iq: float,
               efd: float) -> None:
    """Rates of E'_q, E'_d, psi_kd, psi_kq of machine ``i`` (the four equations above)."""
    o = NS * i
    psid, psiq = fluxes(p, x, o)
    sat = se(p, math.sqrt(psid * psid + psiq * psiq))
    gq1 = (p[XDPP] - p[XL]) / (p[XQP] - p[XL])
    gq2 = (p[XQP] - p[XDPP]) / (p[XQP] - p[XL]) ** 2
    gqd = (p[XQ] - p[XL]) / (p[XD] - p[XL])
    edp = x[o + EDP]
    xaq_ikq = edp + (p[XQ] - p[XQP]) * (gq2 * (edp - x[o + PSIKQ]) - gq1 * Iq) + psiq * sat * gqd
    dx[o + EQP] = (efd - field_current(p, x, i, Id)) / p[TDOP]
    dx[o + EDP] = -xaq_ikq / p[TQOP]
    dx[o + PSIKD] = (x[o + EQP] - x[o + PSIKD] - (p[XDP] - p[XL]) * Id) / p[TDOPP]
    dx[o + PSIKQ] = (edp - x[o + PSIKQ] + (p[XQP] - p[XL]) * Iq) / p[TQOPP]


def initial_states(p: np.ndarray, V: np.ndarray, Ig: np.ndarray) -> tuple[np.ndarray, ...]:
    """Rotor angle, flux states and E_fd that make every rate zero, from the terminal
    voltage ``V`` and current ``Ig`` (system frame, machine base; arrays of any shape).

    The stator-frame E'' = V + (r_a + j X''_d) I fixes |psi''| and so S_e; the q-axis
    balance then puts the rotor on V + (r_a + j X_e) I with X_e = X''_d + (X_q - X''_d) /
    (1 + S_e g_qd) (X_e = X_q unsaturated).  Returns delta, E'_q, E'_d, psi_kd, psi_kq, E_fd.
    """
    ra, xl, xd, xdp, xpp, xq, xqp = (p[..., k] for k in (RA, XL, XD, XDP, XDPP, XQ, XQP))
    epp = V + (ra + 1j * xpp) * Ig
    mag = np.abs(epp)
    a, b = p[..., PSAT_A], p[..., PSAT_B]
    sat = np.where((b != 0) & (mag > a), b * (mag - a) ** 2 / np.maximum(mag, 1e-300), 0.0)
    gqd = (xq - xl) / (xd - xl)
    xe = xpp + (xq - xpp) / (1.0 + sat * gqd)
    delta = np.angle(V + (ra + 1j * xe) * Ig)
    rot = 1j * np.exp(-1j * delta)
    e, cur = epp * rot, Ig * rot
    psiq, psid, Id, Iq = e.real, e.imag, cur.real, cur.imag
    eqp = psid + (xdp - xpp) * Id
    psikd = eqp - (xdp - xl) * Id
    edp = (xq - xqp) * Iq - sat * gqd * psiq
    psikq = edp + (xqp - xl) * Iq
    efd = psid * (1.0 + sat) + (xd - xpp) * Id
    return delta, eqp, edp, psikd, psikq, efd
