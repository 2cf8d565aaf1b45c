"""Induction machines (``ind_con`` with the load torque of ``mld_con``): PST's single-cage model.

The machine is a source behind its transient impedance r_s + j X' (X' = x_s + X_m x_r/(X_m +
x_r)) at its bus, like a synchronous machine in the reduced network; its internal voltage
v' = v'_d + j v'_q is in the system frame and follows the model of Brereton, Lewis and
Young that PST's ``mac_ind`` uses (docs/models.md eqs. I-1..I-3):

    dv'_d/dt = -(v'_d + (X - X') i_q) / T'_o + s omega0 v'_q
    dv'_q/dt = -(v'_q - (X - X') i_d) / T'_o - s omega0 v'_d
    ds/dt    = (T_L(s) - T_e) / (2H),        T_e = v'_d i_d + v'_q i_q,
    T_L(s)   = f1 s^i1 + f2 (1 - s)^i2,

with X = x_s + X_m, T'_o = (x_r + X_m)/(omega0 r_r), s the slip and i = i_d + j i_q the
current into the machine, all on the machine base (``ind_con`` column 3).  A machine with
a positive load share (column 15) runs as a motor, a negative share (a negative bus load)
makes it a generator (s < 0); it is initialised as PST does: the slip that draws that
share of the bus active load, its reactive power then taken off the bus load, and f1, f2
scaled so that T_L equals T_e at that slip.  Column 15 = 0 means a motor being started
(s = 1, v' = 0, unscaled load torque).

States, three per machine: v'_d, v'_q, s.  The model is declared once, as :data:`SPEC`
(its ``ind_con`` and ``mld_con`` layouts, :data:`IND_CON` and :data:`MLD_CON`, and its
parameter slots, :data:`SLOTS`, derive from it).
"""

from __future__ import annotations

import math

import numpy as np

from synergrid._jitcache import kernel
from synergrid.devices.spec import (Column, DeviceOutput, ModelSpec, Param, derived_table,
                                    slot_map)
from synergrid.errors import SimulationError

NS = 3
VDP, VQP, SLIP = range(NS)
STATE_NAMES = ("vdp", "vqp", "slip")


def _ind(name, unit, meaning, **flags) -> Param:
    return Param(name, unit, meaning, dyr=None, **flags)


def _mld(name, unit, meaning) -> Param:
    return Param(name, unit, meaning, dyr=None, table="mld_con")


#: The machine's parameters (declared once: :data:`SPEC`): ``ind_con`` columns 3 on,
#: then its load torque's ``mld_con`` columns 3 on, in order.
_PARAMS = (
    _ind("mva", "MVA", "motor base", positive=True),
    _ind("rs", "pu", "stator resistance", nonnegative=True),
    _ind("xs", "pu", "stator leakage reactance", positive=True),
    _ind("Xm", "pu", "magnetising reactance", positive=True),
    _ind("rr", "pu", "rotor resistance", positive=True),
    _ind("xr", "pu", "rotor leakage reactance", positive=True),
    _ind("H", "s", "motor plus load inertia constant", positive=True),
    _ind("rr2", "pu", "second cage rotor resistance", nonnegative=True),
    _ind("xr2", "pu", "second cage rotor reactance", nonnegative=True),
    _ind("dbf", "-", "deep-bar factor", nonnegative=True),
    _ind("isat", "pu", "saturation current", nonnegative=True),
    _ind("c14", "-", "not used"),
    _ind("frac", "-", "fraction of the bus load taken by the motor", nonnegative=True),
    _mld("f1", "pu", "stiction load"),
    _mld("i1", "-", "stiction load exponent"),
    _mld("f2", "pu", "external load"),
    _mld("i2", "-", "external load exponent"))
#: The columns of the double-cage, deep-bar and saturated-leakage variants (must be 0).
_VARIANTS = ("rr2", "xr2", "dbf", "isat")

#: Parameter slots, by name: the declared parameters the kernel reads (the load torque's
#: f1, f2 scaled to the machine's torque at the initial slip), then those the builder
#: derives: S_sys/S_mot, X' (x_s + X_m x_r/(X_m + x_r)), X - X', 1/T'_o and omega0.
SLOTS = slot_map(_PARAMS, ("rs", "H", "f1", "i1", "f2", "i2"),
                 ("mpot", "xsp", "xsd", "rtr", "wb"))
(RS, H, F1, I1, F2, I2, MPOT, XSP, XSD, RTR, WB) = SLOTS.values()
NP = len(SLOTS)
#: The signals recorded for every machine (``Outputs.ind`` columns).
OUTPUTS = (DeviceOutput("slip_ind", "ind", 0, "pu"),
           DeviceOutput("P_ind", "ind", 1, "pu (system base, drawn)"),
           DeviceOutput("Q_ind", "ind", 2, "pu (system base, drawn)"))


def _where(case, k: int) -> str:
    return (f"induction machine {int(case.ind_con.number[k])} at bus {int(case.ind_con.bus[k])} "
            f"{case.where('ind_con', k)}")


def impedance(s, rs, xs, Xm, rr, xr):
    """Steady-state input impedance r_s + j x_s + j X_m || (r_r/s + j x_r) (machine base)."""
    return rs + 1j * xs + 1j * Xm * (rr + 1j * xr * s) / (rr + 1j * (xr + Xm) * s)


def motor_parameters(case, op, batch: int):
    """Parameters (B, nind, NP), initial states (B, nind, NS), bus rows, the power each
    machine takes from its bus load (nind, complex, system base), and the Norton
    admittances (system base)."""
    ind = case.ind_con
    n = len(ind)
    pos = op.index.positions(ind.bus, case=case, table="ind_con")
    mld = case.mld_con.array if case.has("mld_con") else np.zeros((0, MLD_CON.width))
    torque = [MLD_CON.names[c] for c in ("f1", "i1", "f2", "i2")]
    variants = [IND_CON.names[c] for c in _VARIANTS]
    p = np.zeros((n, NP))
    x = np.zeros((n, NS))
    taken = np.zeros(n, dtype=complex)
    wb = case.basrad
    raw, col = ind.array, IND_CON.names
    for k in range(n):
        w = _where(case, k)
        if np.any(raw[k, variants] != 0):
            raise SimulationError(
                "double-cage, deep-bar and saturated-leakage motors (ind_con columns "
                f"{min(variants) + 1}-{max(variants) + 1}) are not modelled", device=w)
        number = raw[k, col["number"]]
        rows = np.flatnonzero(mld[:, MLD_CON.names["number"]] == number)
        if rows.size != 1:
            raise SimulationError(f"needs exactly one mld_con row (load torque) with motor "
                                  f"number {int(number)}; found {rows.size}", device=w)
        f1, i1, f2, i2 = mld[rows[0], torque]
        rs, xs, Xm, rr, xr = (raw[k, col[c]] for c in ("rs", "xs", "Xm", "rr", "xr"))
        frac = raw[k, col["frac"]]
        mpot = case.basmva / raw[k, col["mva"]]
        Xs, Xr = xs + Xm, xr + Xm
        xsp = xs + Xm * xr / Xr
        p[k, MPOT], p[k, RS], p[k, XSP], p[k, XSD] = mpot, rs, xsp, Xs - xsp
        p[k, RTR], p[k, H], p[k, WB] = wb * rr / Xr, raw[k, col["H"]], wb
        V = op.V[pos[k]] * np.exp(1j * op.theta[pos[k]])
        if frac == 0:
            x[k, SLIP] = 1.0
            p[k, F1], p[k, I1], p[k, F2], p[k, I2] = f1, i1, f2, i2
            continue
        demand = op.Pl[pos[k]] * frac * mpot          # machine base
        s = _running_slip(abs(V), demand, rs, xs, Xm, rr, xr, w)
        im = V / impedance(s, rs, xs, Xm, rr, xr)
        vp = V - (rs + 1j * xsp) * im
        x[k] = vp.real, vp.imag, s
        taken[k] = V * np.conj(im) / mpot
        te = vp.real * im.real + vp.imag * im.imag
        tl = f1 * _spow(s, i1) + f2 * _spow(1.0 - s, i2)
        if tl == 0:
            raise SimulationError("the load torque of mld_con is zero at the initial slip; "
                                  "it cannot be scaled to the machine's torque", device=w)
        p[k, F1], p[k, I1], p[k, F2], p[k, I2] = f1 * te / tl, i1, f2 * te / tl, i2
    y = 1.0 / ((p[:, RS] + 1j * p[:, XSP]) * p[:, MPOT])
    P = np.broadcast_to(p, (batch,) + p.shape).copy()
    X0 = np.broadcast_to(x, (batch,) + x.shape).copy()
    return P, X0, np.asarray(pos, dtype=np.int64), taken, y


def _spow(base: float, e: float) -> float:
    """base^e, with a negative base raised as sign(base) |base|^e (generator slips)."""
    return math.copysign(abs(base) ** e, base) if base < 0 else base ** e


def _running_slip(v: float, demand: float, rs, xs, Xm, rr, xr, where: str) -> float:
    """The slip at which the machine draws ``demand`` (machine base) at voltage ``v``, on
    the stable side of its power-slip curve (the root nearest s = 0, which PST's Newton
    iteration from s = 0 finds): a bracketed root between s = 0 and the slip of peak
    power (motor) or of peak generated power (generator)."""
    from scipy.optimize import brentq, minimize_scalar

    def power(s: float) -> float:
        return float(v * v * (1.0 / impedance(s, rs, xs, Xm, rr, xr)).real)

    if demand == 0:
        return 0.0
    sign = 1.0 if demand > 0 else -1.0
    peak = minimize_scalar(lambda s: -sign * power(sign * s), bounds=(0.0, 1.0),
                           method="bounded", options={"xatol": 1e-12}).x
    if sign * power(sign * peak) < sign * demand:
        kind = "motor" if sign > 0 else "generator"
        raise SimulationError(f"no slip draws the load share {demand:.4g} pu (machine base) "
                              f"at |V| = {v:.4g}: it exceeds the {kind}'s breakdown power "
                              f"{abs(power(sign * peak)):.4g} pu", device=where)
    return float(brentq(lambda s: power(s) - demand, 0.0, sign * peak, xtol=1e-15, rtol=1e-15))


@kernel
def rates(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, cur: complex) -> tuple:
    """Rates of the machine whose states start at ``x[o]`` (eqs. I-1..I-3); ``cur`` is the
    current it injects into the network (system base).  Returns (T_e, P, Q) with P + jQ
    the power it draws (system base)."""
    im = -cur * p[MPOT]
    idm, iqm = im.real, im.imag
    vdp, vqp, s = x[o + VDP], x[o + VQP], x[o + SLIP]
    dx[o + VDP] = -(iqm * p[XSD] + vdp) * p[RTR] + vqp * s * p[WB]
    dx[o + VQP] = (idm * p[XSD] - vqp) * p[RTR] - vdp * s * p[WB]
    te = vdp * idm + vqp * iqm
    b1 = s if s >= 0.0 else -s
    b2 = 1.0 - s
    t1 = b1 ** p[I1] if s >= 0.0 else -(b1 ** p[I1])
    t2 = b2 ** p[I2] if b2 >= 0.0 else -((-b2) ** p[I2])
    dx[o + SLIP] = (p[F1] * t1 + p[F2] * t2 - te) / (2.0 * p[H])
    v = complex(vdp, vqp) + complex(p[RS], p[XSP]) * im
    sm = v * im.conjugate() / p[MPOT]
    return te, sm.real, sm.imag


#: The induction machine's one declaration: its parameters (unit, range, default,
#: ``ind_con``/``mld_con`` column; PST's model, not read from DYR files), states,
#: equations, functions (its builder makes the states with the parameters, as PST's
#: ``mac_ind`` does) and recorded signals.
SPEC = ModelSpec(
    "induction", "induction", "ind_con", 0, "single-cage induction machine (Brereton, "
    "Lewis and Young), motor or generator", _PARAMS, states=STATE_NAMES,
    equations="docs/models.md I-1...I-3", pst="mac_ind", parameters=motor_parameters,
    initialise=motor_parameters, kernel=rates, outputs=OUTPUTS)


def _key(name: str, meaning: str) -> Column:
    return Column(name, "-", meaning, integer=True, positive=True)


#: ``ind_con`` and ``mld_con``, derived from :data:`SPEC`: motor and bus number, then
#: the declared parameters' columns in order.
IND_CON = derived_table("ind_con", "induction machines (motor base)",
                        (_key("number", "motor number"), _key("bus", "bus number")), (SPEC,),
                        min_columns=9)
MLD_CON = derived_table(
    "mld_con", "induction-motor load torque: T = f1 s^i1 + f2 (1 - s)^i2 (motor base)",
    (_key("number", "motor number"), _key("bus", "bus number")), (SPEC,), min_columns=6)
