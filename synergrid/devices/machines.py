"""Synchronous machines: classical, one-axis flux-decay, two-axis transient, subtransient.

Every machine is a voltage source ``E_src`` (machine frame, ``d + jq``) behind
``r_a + j x_net`` at its terminal bus, plus an exact saliency term: the stator equations
of all four models have the common form (machine base, docs/models.md eq. M-1)

    v_d = E_d,src - r_a I_d + x_qs I_q,      v_q = E_q,src - r_a I_q - x_net I_d,

so the network sees a Norton source ``E_src + (x_qs - x_net) I_q`` (on the d axis)
behind ``x_net``.  ``x_qs = x_net`` (a round rotor) needs no correction; otherwise the
network solution (:func:`synergrid.network.reduction.solve_currents`) solves for the
q-axis currents of the salient machines exactly.

============  =================  ===========  ============  ==========================
model         source             x_net        x_qs          states used
============  =================  ===========  ============  ==========================
classical     (0, E'_q)          x'_d         x'_d          delta, omega
one_axis      (0, E'_q)          x'_d         x_q           + E'_q  (docs/theory.md §1.1, M6)
two_axis      (E'_d, E'_q)       x'_d         x'_q          + E'_d
subtransient  (-psi''_q, psi''_d) x''_d       x''_q         + psi_kd, psi_kq
============  =================  ===========  ============  ==========================

With ``pst_compat`` the two-axis and subtransient machines use ``x_qs = x_net`` (PST's
``mac_tra`` puts E' behind x'_d on both axes; PST 3.0's ``mac_sub`` forces
x''_q = x''_d) and the classical machine ignores r_a in its initialisation and stator
(PST's ``mac_em``).  States are stored six per machine (delta, omega, E'_q, E'_d,
psi_kd, psi_kq); states a model does not use keep a zero rate.
"""

from __future__ import annotations

import numpy as np

from synergrid._jitcache import guard, kernel
from synergrid.devices import genrou, gensal
from synergrid.devices.machine_columns import (  # noqa: F401 (the layout, re-exported)
    CLASSICAL, D, D1, DELTA, EDP, EQP, GENROU, GENSAL, H, INF, MODEL_CODES, MODEL_NAMES, MPOT,
    NP, NS, OMEGA, ONE_AXIS, PM0, PSAT_A, PSAT_B, PSIKD, PSIKQ, RA, SAT_A, SAT_B, SAT_C,
    SAT_MODE, STATE_NAMES, SUBTRANSIENT, TDOP, TDOPP, TORQUE, TORQUE_CODES, TORQUE_POWER,
    TORQUE_SHAFT, TORQUE_SPEED, TQOP, TQOPP, TWO_AXIS, WB, XD, XDP, XDPP, XL, XNET, XQ, XQP,
    XQPP, XQS)
from synergrid.devices.machine_columns import PSSE_PARAMS, column_param
from synergrid.devices.spec import ModelSpec
from synergrid.errors import SimulationError

#: ``params`` keys ``mac_con.<name>`` that may vary over the batch (they leave the network alone).
BATCH_COLUMNS = {"H": H, "D": D, "D1": D1, "xd": XD, "xq": XQ, "xqp": XQP, "xqpp": XQPP,
                 "Tdop": TDOP, "Tdopp": TDOPP, "Tqop": TQOP, "Tqopp": TQOPP, "S10": -1, "S12": -2}

#: Saturation modes: quadratic above E'_q = 0.8 (checked at each evaluation), always
#: linear, always quadratic (the last two are PST's choice fixed by the initial E'_q).
SAT_BY_VALUE, SAT_LINEAR, SAT_QUADRATIC = 0.0, 1.0, 2.0


def torque_code(torque: str) -> float:
    """The ``TORQUE`` column value of a convention name (a SimulationError otherwise)."""
    if torque not in TORQUE_CODES:
        raise SimulationError(f"torque={torque!r}: choose 'power' (P treated as torque, PST), "
                              "'speed' (T = P/omega, PSS/E) or 'shaft' (T_m = P_m/omega, "
                              "stator at rated speed: PowerFactory)")
    return TORQUE_CODES[torque]


def default_models(case) -> np.ndarray:
    """The model of each machine: the one its DYR record names (a case read from PSS/E
    files), else PST's rule: x_d = 0 classical; x''_d = 0 two-axis; else subtransient."""
    mac = case.mac_con
    named = getattr(getattr(getattr(case, "psse", None), "dyr", None), "machine_models", None)
    if named is not None and len(named) == len(mac):
        return np.array([MODEL_CODES[m] for m in named], dtype=np.int64)
    return np.where(mac.xd == 0.0, CLASSICAL, np.where(mac.xdpp == 0.0, TWO_AXIS, SUBTRANSIENT))


def uniform_models(case, model: str) -> dict[int, str]:
    """``build(models=...)`` giving ``model`` to every machine that has a field winding
    (x_d > 0) and is not an infinite bus; the others keep their classical model."""
    mac = case.mac_con
    ib = case.ibus_con.astype(bool) if case.has("ibus_con") else np.zeros(len(mac), bool)
    return {int(n): model for n, xd, fixed in zip(mac.number, mac.xd, ib) if xd > 0 and not fixed}


def saturation_coefficients(S10: np.ndarray, S12: np.ndarray) -> tuple[np.ndarray, ...]:
    """PST's saturation quadratic A e^2 + B e + C through (0.8, 0.8), (1, 1+S10),
    (1.2, 1.2(1+S12))."""
    M = np.array([[0.64, 0.8, 1.0], [1.0, 1.0, 1.0], [1.44, 1.2, 1.0]])
    inv = np.linalg.inv(M)
    b = np.stack([np.full_like(S10, 0.8), 1.0 + S10, 1.2 * (1.0 + S12)], axis=-1)
    return b @ inv[0], b @ inv[1], b @ inv[2]


def machine_parameters(case, models: np.ndarray, ib: np.ndarray, overrides: dict,
                       batch: int, pst_compat: bool, torque: str = "power") -> np.ndarray:
    """The (B, nmac, NP) parameter array, PST's data defaults applied.

    ``overrides`` maps ``mac_con`` column names to (B, nmac) arrays; ``torque`` is the
    swing equation's convention (:data:`TORQUE_CODES`).
    """
    mac = case.mac_con
    n = len(mac)

    def col(name: str) -> np.ndarray:
        v = overrides.get(name)
        return np.broadcast_to(mac[name], (batch, n)).copy() if v is None else v.copy()

    p = np.zeros((batch, n, NP))
    p[..., MPOT] = case.basmva / mac.mva
    p[..., RA] = mac.ra
    p[..., XL] = mac.xl
    p[..., XD] = col("xd")
    p[..., XDP] = mac.xdp
    p[..., XDPP] = mac.xdpp
    p[..., XQ] = col("xq")
    xqp = col("xqp")
    xqpp = col("xqpp")
    tqop = col("Tqop")
    tqopp = col("Tqopp")
    sub = models == SUBTRANSIENT
    psse = (models == GENROU) | (models == GENSAL)
    # PST 3.0 mac_sub: x''_q = x''_d; a zero T''_qo means 999 s and x'_q = x''_q.
    # PSS/E's GENROU and GENSAL: x''_q = x''_d always.
    xqpp = np.where((sub & (pst_compat | (xqpp == 0.0))) | psse, mac.xdpp, xqpp)
    xqp = np.where(sub & (tqopp == 0.0), xqpp, xqp)
    tqopp = np.where(tqopp == 0.0, 999.0, tqopp)
    tqop = np.where(tqop == 0.0, 999.0, tqop)
    p[..., XQP] = xqp
    p[..., XQPP] = xqpp
    p[..., TDOP] = col("Tdop")
    p[..., TDOPP] = col("Tdopp")
    p[..., TQOP] = tqop
    p[..., TQOPP] = tqopp
    p[..., H] = col("H")
    p[..., D] = col("D")
    p[..., D1] = col("D1")
    p[..., XNET] = np.where(sub | psse, mac.xdpp, mac.xdp)
    if pst_compat:
        xqs = p[..., XNET]
    else:
        xqs = np.select([models == ONE_AXIS, models == TWO_AXIS, sub],
                        [p[..., XQ], xqp, xqpp], default=p[..., XNET])
    p[..., XQS] = xqs
    if pst_compat:
        p[..., RA] = np.where(models == CLASSICAL, 0.0, p[..., RA])
    a, b, c = saturation_coefficients(col("S10"), col("S12"))
    p[..., SAT_A], p[..., SAT_B], p[..., SAT_C] = a, b, c
    p[..., PSAT_A], p[..., PSAT_B] = genrou.saturation_ab(col("S10"), col("S12"))
    p[..., WB] = case.basrad
    p[..., INF] = ib.astype(float)
    p[..., TORQUE] = torque_code(torque)
    _check(case, models, p)
    return p


#: The time constants whose slot the build checks, by ``mac_con`` column.
_TIME_SLOTS = {"Tdop": TDOP, "Tdopp": TDOPP, "Tqop": TQOP, "Tqopp": TQOPP}


def _check(case, models: np.ndarray, p: np.ndarray) -> None:
    """Reject data that the chosen models cannot use: a time constant its declaration
    (:data:`SPECS`) says must be > 0, the inertia, the reactances' order."""
    needs = {spec.code: tuple((_TIME_SLOTS[q.stored], q.name) for q in spec.params
                              if q.positive and q.stored in _TIME_SLOTS) for spec in SPECS}
    for i, m in enumerate(models):
        where = _where(case, i)
        if p[0, i, INF] == 0 and np.any(p[:, i, H] <= 0):
            raise SimulationError("inertia H must be > 0", device=where)
        for k, name in needs.get(int(m), ()):
            if np.any(p[:, i, k] <= 0):
                raise SimulationError(f"the {MODEL_NAMES[int(m)]} model needs {name} > 0 "
                                      f"(got {p[0, i, k]:g})", device=where)
        if m == SUBTRANSIENT and not (p[0, i, XL] < p[0, i, XDPP] < p[0, i, XDP]):
            raise SimulationError("the subtransient model needs x_l < x''_d < x'_d", device=where)
        if m in (GENROU, GENSAL) and not (p[0, i, XL] < p[0, i, XDPP] < p[0, i, XDP]
                                          and p[0, i, XDP] < p[0, i, XD]):
            raise SimulationError(f"{MODEL_NAMES[int(m)].upper()} needs Xl < X''d < X'd < Xd",
                                  device=where)
        # X'q = Xq is allowed (PSS/E data use it): the q-axis transient circuit then
        # carries no current, and no GENROU term divides by Xq - X'q.
        if m == GENROU and not (p[0, i, XDPP] < p[0, i, XQP] <= p[0, i, XQ]):
            raise SimulationError("GENROU needs X''d < X'q <= Xq", device=where)


def _where(case, i: int) -> str:
    return f"machine {int(case.mac_con.number[i])} {case.where('mac_con', i)}"


def init_machines(case, op, models: np.ndarray, p: np.ndarray,
                  pst_compat: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Initial machine states (B, nmac, NS) and field voltages (B, nmac) from the power flow.

    The rotor angle is that of ``V + (r_a + j x_q) I`` (the q axis), the flux states make
    every rate zero (docs/models.md, "Initialisation"); also sets ``p[..., PM0]`` and
    ``p[..., SAT_MODE]``.
    """
    mac = case.mac_con
    bus = op.index.positions(mac.bus, case=case, table="mac_con")
    V = op.V[bus] * np.exp(1j * op.theta[bus])
    P, Q = op.P_mach, op.Q_mach         # bus generation x fractions (PST's 0-0 rule)
    mpot = p[..., MPOT]
    Ig = np.conj((P + 1j * Q) / V) * mpot                      # machine base, system frame
    ra, xd, xdp, xq = p[..., RA], p[..., XD], p[..., XDP], p[..., XQ]
    classical = models == CLASSICAL
    x_axis = np.where(classical, xdp, xq)
    ei = V + (ra + 1j * x_axis) * Ig
    delta = np.angle(ei)
    rot = 1j * np.exp(-1j * delta)
    Im, Vm = Ig * rot, V * rot
    Id, Iq, vd, vq = Im.real, Im.imag, Vm.real, Vm.imag
    x = np.zeros(p.shape[:2] + (NS,))
    x[..., DELTA] = delta
    x[..., OMEGA] = 1.0
    xqs = p[..., XQS]
    eqp = vq + ra * Iq + xdp * Id
    edp = vd + ra * Id - xqs * Iq
    # subtransient (PST mac_sub): flux linkages behind x_l and x''.
    eqra, edra = vq + ra * Iq, -vd - ra * Id
    sub = models == SUBTRANSIENT
    x[..., EQP] = np.where(classical, np.abs(ei), eqp)
    x[..., EDP] = np.where(sub, edra + p[..., XQP] * Iq,
                           np.where(models == TWO_AXIS, edp, 0.0))
    x[..., PSIKD] = np.where(sub, eqra + p[..., XL] * Id, 0.0)
    x[..., PSIKQ] = np.where(sub, edra + p[..., XL] * Iq, 0.0)
    pe = P * mpot
    p[..., PM0] = pe + np.where(classical & pst_compat, 0.0, ra * np.abs(Ig) ** 2)
    eq0 = x[..., EQP]
    if pst_compat:
        p[..., SAT_MODE] = np.where(eq0 < 0.8, SAT_LINEAR, SAT_QUADRATIC)
    else:
        p[..., SAT_MODE] = SAT_BY_VALUE
    esat = np.where(p[..., SAT_MODE] == SAT_LINEAR, eq0,
                    np.where((p[..., SAT_MODE] == SAT_BY_VALUE) & (eq0 < 0.8), eq0,
                             p[..., SAT_A] * eq0 ** 2 + p[..., SAT_B] * eq0 + p[..., SAT_C]))
    k8 = xdp - p[..., XL]
    k9 = np.where(sub, (p[..., XDPP] - p[..., XL]) / np.where(sub, k8, 1.0), 0.0)
    k10 = np.where(sub, (xdp - p[..., XDPP]) / np.where(sub, k8, 1.0), 0.0)
    vex_sub = esat + (xd - xdp) / np.where(sub, k8, 1.0) * k10 * (eq0 - x[..., PSIKD]) \
        + (xd - xdp) * k9 * Id
    vex = np.select([classical, models == ONE_AXIS, models == TWO_AXIS],
                    [eq0, eq0 + (xd - xdp) * Id, esat + (xd - xdp) * Id], default=vex_sub)
    _init_psse(models, p, V, Ig, x, vex)
    return x, vex, np.abs(V) * np.ones_like(mpot)


def _init_psse(models: np.ndarray, p: np.ndarray, V: np.ndarray, Ig: np.ndarray,
               x: np.ndarray, vex: np.ndarray) -> None:
    """Overwrite the states and field voltages of the GENROU and GENSAL machines with their
    own backward initialisation (:func:`genrou.initial_states`, :func:`gensal.initial_states`)."""
    for code, slots in ((GENROU, (DELTA, EQP, EDP, PSIKD, PSIKQ)),
                        (GENSAL, (DELTA, EQP, PSIKD, PSIKQ))):
        rows = np.flatnonzero(models == code)
        if rows.size == 0:
            continue
        model = genrou if code == GENROU else gensal
        *states, efd = model.initial_states(p[:, rows], V[rows], Ig[:, rows])
        for slot, value in zip(slots, states):
            x[:, rows, slot] = value
        if code == GENSAL:
            x[:, rows, EDP] = 0.0
        vex[:, rows] = efd


# Stage kernels: compiled without reference counting (docs/performance.md).
@kernel(_nrt=False)
def source(model: int, p: np.ndarray, x: np.ndarray, i: int,
           psse=True, sub=True) -> tuple[float, float]:
    """Machine-frame source (E_d,src, E_q,src) behind x_net of machine ``i`` (eq. M-1).

    ``psse`` None: the case has no GENROU or GENSAL machine, and their code is not
    compiled (numba drops the branch; ``Static.psse_models``); ``sub`` None: no
    subtransient machine, likewise (``Static.subtransient``)."""
    if psse is not None:
        if model == GENROU:
            return genrou.source(p, x, i)
        if model == GENSAL:
            return gensal.source(p, x, i)
    o = NS * i
    if model == SUBTRANSIENT:
        return _subtransient_source(sub, p, x, o)
    if model == TWO_AXIS:
        return x[o + EDP], x[o + EQP]
    return 0.0, x[o + EQP]


@guard((0.0, 0.0))
def _subtransient_source(on, p: np.ndarray, x: np.ndarray, o: int) -> tuple[float, float]:
    """:func:`source` of a subtransient machine whose states start at ``x[o]``."""
    k = p[XDP] - p[XL]
    psidpp = ((p[XDPP] - p[XL]) * x[o + EQP] + (p[XDP] - p[XDPP]) * x[o + PSIKD]) / k
    kq = p[XQP] - p[XL]
    psiqpp = ((p[XQPP] - p[XL]) * x[o + EDP] + (p[XQP] - p[XQPP]) * x[o + PSIKQ]) / kq
    return -psiqpp, psidpp


@kernel(_nrt=False)
def esat(p: np.ndarray, eqp: float) -> float:
    """PST's saturated E'_q: quadratic through (0.8, 0.8), (1, 1+S10), (1.2, 1.2(1+S12))
    (eq. M-6)."""
    mode = p[SAT_MODE]
    if mode == SAT_LINEAR or (mode == SAT_BY_VALUE and eqp < 0.8):
        return eqp
    return p[SAT_A] * eqp * eqp + p[SAT_B] * eqp + p[SAT_C]


@kernel(_nrt=False)
def field_current(model: int, p: np.ndarray, x: np.ndarray, i: int, Id: float,
                  pst_st3: bool, psse=True, sub=True) -> float:
    """Field current of machine ``i`` (machine base): the term E_fd balances in (M-3)..(M-5).

    ``pst_st3`` gives the value PST's ``exc_st3`` computes for its rectifier load, with
    the saturated E'_q taken as max(E'_q, A E'_q^2 + B E'_q + C) at every stage.
    ``psse`` and ``sub`` as in :func:`source`.
    """
    if psse is not None:
        if model == GENROU:
            return genrou.field_current(p, x, i, Id)
        if model == GENSAL:
            return gensal.field_current(p, x, i, Id)
    o = NS * i
    eqp = x[o + EQP]
    if model == CLASSICAL:
        return eqp
    if model == ONE_AXIS:
        return eqp + (p[XD] - p[XDP]) * Id
    if pst_st3:
        sat = max(eqp, p[SAT_A] * eqp * eqp + p[SAT_B] * eqp + p[SAT_C])
    else:
        sat = esat(p, eqp)
    if model == TWO_AXIS:
        return sat + (p[XD] - p[XDP]) * Id
    return _subtransient_field(sub, p, x, o, eqp, sat, Id)


@guard(0.0)
def _subtransient_field(on, p: np.ndarray, x: np.ndarray, o: int, eqp: float, sat: float,
                        Id: float) -> float:
    """:func:`field_current` of a subtransient machine, from its saturated E'_q ``sat``."""
    k8 = p[XDP] - p[XL]
    k9 = (p[XDPP] - p[XL]) / k8
    k10 = (p[XDP] - p[XDPP]) / k8
    return sat + (p[XD] - p[XDP]) / k8 * k10 * (eqp - x[o + PSIKD]) + (p[XD] - p[XDP]) * k9 * Id


@kernel(_nrt=False)
def rates(model: int, p: np.ndarray, x: np.ndarray, dx: np.ndarray, i: int,
          Id: float, Iq: float, Te: float, vex: float, pm: float, psse=True,
          sub=True) -> None:
    """Rates of machine ``i`` (eqs. M-2..M-5) given machine-base currents, air-gap power
    ``Te``, field voltage and mechanical power (machine base).

    Under the ``"speed"`` torque convention both powers are divided by the speed before
    they enter the swing equation, under ``"shaft"`` the mechanical power only (the
    air-gap power of a stator at rated speed is the electrical torque): docs/theory.md
    eq (11.1)-(11.3), docs/models.md "Torque convention".  ``psse`` and ``sub`` as in
    :func:`source`."""
    o = NS * i
    if p[INF] != 0.0:
        for k in range(NS):
            dx[o + k] = 0.0
        return
    # A run-time False: the literal would compile field_current a second time, once for
    # the constant and once for the exciters' run-time flag.
    pst_st3 = bool(False)
    dw = x[o + OMEGA] - 1.0
    dx[o + DELTA] = p[WB] * dw
    damp = p[D] * dw
    if model == SUBTRANSIENT:
        damp += p[D1] * dw
    if p[TORQUE] == TORQUE_SPEED:
        dx[o + OMEGA] = ((pm - Te) / x[o + OMEGA] - damp) / (2.0 * p[H])
    elif p[TORQUE] == TORQUE_SHAFT:
        dx[o + OMEGA] = (pm / x[o + OMEGA] - Te - damp) / (2.0 * p[H])
    else:
        dx[o + OMEGA] = (pm - Te - damp) / (2.0 * p[H])
    dx[o + EQP] = 0.0
    dx[o + EDP] = 0.0
    dx[o + PSIKD] = 0.0
    dx[o + PSIKQ] = 0.0
    if psse is not None:
        if model == GENROU:
            genrou.flux_rates(p, x, dx, i, Id, Iq, vex)
        elif model == GENSAL:
            gensal.flux_rates(p, x, dx, i, Id, Iq, vex)
    if model == ONE_AXIS or model == TWO_AXIS:
        dx[o + EQP] = (vex - field_current(model, p, x, i, Id, pst_st3, psse, sub)) / p[TDOP]
    if model == TWO_AXIS:
        dx[o + EDP] = (-x[o + EDP] + (p[XQ] - p[XQP]) * Iq) / p[TQOP]
    elif model == SUBTRANSIENT:
        _subtransient_rates(sub, p, x, dx, i, Id, Iq, vex, pst_st3, psse)


@guard()
def _subtransient_rates(on, p: np.ndarray, x: np.ndarray, dx: np.ndarray, i: int, Id: float,
                        Iq: float, vex: float, pst_st3: bool, psse) -> None:
    """The flux rates of :func:`rates` for a subtransient machine ``i``."""
    o = NS * i
    eqp = x[o + EQP]
    dx[o + EQP] = (vex - field_current(SUBTRANSIENT, p, x, i, Id, pst_st3, psse, on)) / p[TDOP]
    dx[o + PSIKD] = (-x[o + PSIKD] + eqp - (p[XDP] - p[XL]) * Id) / p[TDOPP]
    k13 = p[XQP] - p[XL]
    k14 = (p[XQPP] - p[XL]) / k13
    k15 = (p[XQP] - p[XQPP]) / k13
    edp = x[o + EDP]
    psikq = x[o + PSIKQ]
    dx[o + EDP] = (-edp - (p[XQ] - p[XQP]) / k13 * k15 * (edp - psikq)
                   - (p[XQ] - p[XQP]) * k14 * Iq) / p[TQOP]
    dx[o + PSIKQ] = (edp - psikq - k13 * Iq) / p[TQOPP]


#: The declaration of PSS/E's GENCLS, read onto PST's classical machine (constant E'
#: behind X'_d, which the RAW record's ZSORCE gives; docs/models.md, "PSS/E models").
GENCLS_SPEC = ModelSpec(
    "classical", "machine", "mac_con", CLASSICAL, "classical machine: constant voltage "
    "behind ZSORCE", (PSSE_PARAMS["H"], PSSE_PARAMS["D"]), states=STATE_NAMES,
    equations='docs/models.md, "Machines"', pst="mac_em", dyr="GENCLS", dyr_record=("H", "D"),
    initialise=init_machines, kernel=rates)


def _pst_spec(name: str, code: int, pst: str, equations: str, meaning: str,
              columns: tuple[str, ...], positive: tuple[str, ...]) -> ModelSpec:
    """The declaration of one of PST's machine models: the ``mac_con`` columns it reads
    (:func:`~synergrid.devices.machine_columns.column_param`), those its model needs > 0
    (``positive``, as the build refuses them otherwise); no DYR record (PSS/E's data
    read onto GENCLS, GENROU, GENSAL)."""
    return ModelSpec(name, "machine", "mac_con", code, meaning,
                     tuple(column_param(c, positive=c in positive) for c in columns),
                     states=STATE_NAMES, equations=equations, pst=pst,
                     initialise=init_machines, kernel=rates)


#: PST's one-axis, two-axis and subtransient models (docs/models.md, "Synchronous
#: machines"): the ``mac_con`` columns each reads.
PST_SPECS = (
    _pst_spec("one_axis", ONE_AXIS, "", "docs/models.md M-1...M-3",
              "one-axis flux-decay machine (theory.md §1.1, M6), no saturation",
              ("mva", "ra", "xd", "xdp", "Tdop", "xq", "H", "D"), ("Tdop",)),
    _pst_spec("two_axis", TWO_AXIS, "mac_tra", "docs/models.md M-1, M-2, M-4, M-6",
              "two-axis transient machine",
              ("mva", "ra", "xd", "xdp", "Tdop", "xq", "xqp", "Tqop", "H", "D", "S10",
               "S12"), ("Tdop",)),
    _pst_spec("subtransient", SUBTRANSIENT, "mac_sub", "docs/models.md M-1, M-2, M-5, M-6",
              "subtransient machine (after R. P. Schulz)",
              ("mva", "ra", "xl", "xd", "xdp", "xdpp", "Tdop", "Tdopp", "xq", "xqp", "xqpp",
               "Tqop", "Tqopp", "H", "D", "D1", "S10", "S12"), ("Tdop", "Tdopp")),
)
#: The machine declarations: PSS/E's GENCLS (PST's classical), GENROU and GENSAL, then
#: PST's three others.
SPECS = (GENCLS_SPEC, genrou.SPEC, gensal.SPEC, *PST_SPECS)
