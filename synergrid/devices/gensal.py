"""PSS/E's GENSAL: the salient-pole machine, saturation of E'_q on the d axis only.

States (machine base, docs/models.md "GENROU and GENSAL"): E'_q and psi_kd on the d axis
(as in :mod:`~synergrid.devices.genrou`) and psi''_q on the q axis, kept in the engine's
PSIKQ slot (E'_d is unused).  The machine is the voltage s (psi''_q, psi''_d) behind
r_a + j X''_d (X''_q = X''_d, as PSS/E requires), ``s`` the speed under the ``"speed"``
torque convention and 1 under ``"power"`` and ``"shaft"``:

    T'_do  dE'_q/dt    = E_fd - X_ad I_fd
    T''_do dpsi_kd/dt  = E'_q - psi_kd - (X'_d - X_l) I_d
    T''_qo dpsi''_q/dt = -psi''_q + (X_q - X''_q) I_q
    X_ad I_fd = E'_q (1 + S_e(E'_q)) + (X_d - X'_d) (g_d1 I_d + g_d2 (E'_q - psi_kd))

with psi''_d, g_d1, g_d2 and S_e as for GENROU (S_e evaluated at E'_q, not |psi''|).
"""

from __future__ import annotations

import numpy as np

from synergrid._jitcache import kernel
from synergrid.devices.genrou import se
from synergrid.devices.machine_columns import (EQP, NS, OMEGA, PSAT_A, PSAT_B, PSIKD, PSIKQ,
                                                RA, TDOP, TDOPP, TORQUE, TORQUE_SPEED, TQOPP,
                                                XD, XDP, XDPP, XL, XQ)


@kernel
def source(p: np.ndarray, x: np.ndarray, i: int) -> tuple[float, float]:
    """Machine-frame source (E_d, E_q) = s (psi''_q, psi''_d) behind r_a + j X''_d."""
    o = NS * i
    gd1 = (p[XDPP] - p[XL]) / (p[XDP] - p[XL])
    psid = gd1 * x[o + EQP] + (1.0 - gd1) * x[o + PSIKD]
    s = x[o + OMEGA] if p[TORQUE] == TORQUE_SPEED else 1.0
    return s * x[o + PSIKQ], s * psid


@kernel
def field_current(p: np.ndarray, x: np.ndarray, i: int, Id: float) -> float:
    """X_ad I_fd of machine ``i`` (machine base)."""
    o = NS * i
    eqp = x[o + EQP]
    gd1 = (p[XDPP] - p[XL]) / (p[XDP] - p[XL])
    gd2 = (p[XDP] - p[XDPP]) / (p[XDP] - p[XL]) ** 2
    return eqp * (1.0 + se(p, eqp)) + (p[XD] - p[XDP]) * (gd1 * Id + gd2 * (eqp - x[o + PSIKD]))


@kernel
def flux_rates(p: np.ndarray, x: np.ndarray, dx: np.ndarray, i: int, Id: float, Iq: float,
               efd: float) -> None:
    """Rates of E'_q, psi_kd and psi''_q of machine ``i``."""
    o = NS * i
    dx[o + EQP] = (efd - field_current(p, x, i, Id)) / p[TDOP]
    dx[o + PSIKD] = (x[o + EQP] - x[o + PSIKD] - (p[XDP] - p[XL]) * Id) / p[TDOPP]
    dx[o + PSIKQ] = (-x[o + PSIKQ] + (p[XQ] - p[XDPP]) * Iq) / p[TQOPP]


def initial_states(p: np.ndarray, V: np.ndarray, Ig: np.ndarray) -> tuple[np.ndarray, ...]:
    """Rotor angle (on V + (r_a + j X_q) I), E'_q, psi_kd, psi''_q and E_fd that make every
    rate zero, from the terminal voltage and current (system frame, machine base)."""
    ra, xl, xd, xdp, xpp, xq = (p[..., k] for k in (RA, XL, XD, XDP, XDPP, XQ))
    delta = np.angle(V + (ra + 1j * xq) * Ig)
    rot = 1j * np.exp(-1j * delta)
    e, cur = (V + (ra + 1j * xpp) * Ig) * rot, Ig * rot
    psiq, psid, Id = e.real, e.imag, cur.real
    eqp = psid + (xdp - xpp) * Id
    psikd = eqp - (xdp - xl) * Id
    a, b = p[..., PSAT_A], p[..., PSAT_B]
    sat = np.where((b != 0) & (eqp > a), b * (eqp - a) ** 2 / np.maximum(eqp, 1e-300), 0.0)
    efd = eqp * (1.0 + sat) + (xd - xdp) * Id
    return delta, eqp, psikd, psiq, efd
