"""The compiled stage: one evaluation of every device and the network, in PST's order.

:func:`evaluate` is one stage of any integrator for one batch element: sources, network
solution (eqs. N-1, N-2, L-1), machine outputs, PSS, controllers, exciters, governors,
SVCs, induction machines and every state rate, in the order PST evaluates them
(docs/models.md, "Evaluation order").  That order lives here and only here, written out
device type by device type; the structures it reads are those of
:mod:`synergrid.engine.protocol`, and the controllers of :mod:`synergrid.control` are
hosted by :mod:`synergrid.engine.controllers`.
"""

from __future__ import annotations

import math

import numpy as np

from synergrid._jitcache import guard, kernel
from synergrid.devices import exciters, governors, induction, machines, pss, statcom, svc
from synergrid.engine import controllers as ctlhost
from synergrid.engine.protocol import (EFD, ID, IND_P, IND_Q, IND_TE, IQ, PE, PM, QE, VD, VEX,
                                       VEX0, VQ, VT, Element, Network, Static, Work)
from synergrid.network.reduction import solve_network, solve_sources


@kernel(_nrt=False)
def evaluate(S: Static, P: Element, net: Network, dpm: np.ndarray, x: np.ndarray, dx: np.ndarray,
             sig: np.ndarray, vs: np.ndarray, vs_hold: np.ndarray, use_hold: bool,
             early: bool, W: Work) -> int:
    """One stage for one batch element: rates ``dx`` and signals ``sig`` at state ``x``.

    ``S`` is :meth:`System.static` (:class:`Static`), ``P`` :meth:`System.element`
    (:class:`Element`), ``net`` :meth:`ReducedNetwork.arrays` (:class:`Network`).  With
    ``early`` the limited states are first held within their limits (in place; the
    physical default, and PST's first stage after a switching time); otherwise the
    devices clamp them after their rates (pst_compat).  ``vs`` receives the PSS outputs;
    with ``use_hold`` the simple exciters with T_A = 0 apply ``vs_hold`` to their field
    voltage instead (PST's ordering at the first stage of a step, pst_compat).  ``W``
    holds the work arrays (:class:`Work`; ``W.E`` receives the effective source emfs,
    ``W.Vr`` holds the warm start of the retained-bus voltages and receives their
    solution).  Returns the network's Newton iterations, or -1 if it failed.
    Compiled without reference counting (docs/performance.md): nothing in a stage may
    allocate an array.

    The order of evaluation, PST's (docs/models.md, "Evaluation order"), lives here and
    only here, written out device type by device type; where each device's states sit
    (``S.offsets``) is the registry's (:mod:`synergrid.devices.registry`).
    """
    models, exc_mac, exc_pss, pss_mac, tg_mac = S.models, S.exc_mac, S.exc_pss, S.pss_mac, \
        S.tg_mac
    sal, svc_ret, nind, C, psse, sub = S.salient, S.svc_ret, S.n_ind, S.ctl, S.psse_models, \
        S.subtransient
    mac_p, exc_p, pss_p, tg_p, svc_p, ind_p = P.mac, P.exc, P.pss, P.tg, P.svc, P.ind
    lo, hi, sal_c, u_exc, u_svc = P.lo, P.hi, P.salient_c, P.u_exc, P.u_svc
    E, I, dirs, Vr, ind_sig, CW = W.E, W.I, W.dirs, W.Vr, W.ind_sig, W.ctl
    nmac = models.size
    off = S.offsets
    off_exc, off_pss, off_tg, off_svc, off_ind = off.exc, off.pss, off.tg, off.svc, off.ind
    if early:
        for k in range(x.size):
            if x[k] > hi[k]:
                x[k] = hi[k]
            elif x[k] < lo[k]:
                x[k] = lo[k]
    for i in range(nmac):
        ed, eq = machines.source(models[i], mac_p[i], x, i, psse, sub)
        sig[i, VD] = ed         # kept for the terminal voltage below (one source per stage)
        sig[i, VQ] = eq
        d = x[machines.NS * i + machines.DELTA]
        dirs[i] = complex(math.sin(d), -math.cos(d))
        E[i] = complex(ed, eq) * dirs[i]
    _induction_sources(nind, off_ind, x, E, nmac)
    iterations = 0
    if Vr.size == 0:
        solve_sources(net, net.lu, E, sal, sal_c, dirs, I, W.M, W.rhs, W.Vb)
    else:
        iterations = _retained_solve(S.nc_tolerance, S, net, E, sal, sal_c, dirs, x, P, W)
        if iterations < 0:
            return -1
    for i in range(nmac):
        p = mac_p[i]
        im = I[i] * dirs[i].conjugate()
        ed, eq = sig[i, VD], sig[i, VQ]
        mpot = p[machines.MPOT]
        idg, iqg = im.real * mpot, im.imag * mpot
        vd = ed - p[machines.RA] * idg + p[machines.XQS] * iqg
        vq = eq - p[machines.RA] * iqg - p[machines.XNET] * idg
        sig[i, PE] = vd * im.real + vq * im.imag
        sig[i, QE] = vq * im.real - vd * im.imag
        sig[i, VT] = math.sqrt(vd * vd + vq * vq)
        sig[i, ID] = idg
        sig[i, IQ] = iqg
        sig[i, VD] = vd
        sig[i, VQ] = vq
        sig[i, EFD] = p[VEX0]
        sig[i, VEX] = p[VEX0]
        sig[i, PM] = p[machines.PM0]
    for k in range(pss_mac.size):
        i = pss_mac[k]
        vs[k] = pss.evaluate(pss_p[k], x, dx, off_pss + pss.NS * k,
                             x[machines.NS * i + machines.OMEGA],
                             sig[i, PE] * mac_p[i, machines.MPOT], sig[i, VT], psse,
                             S.user_pss)
    # Without controllers the supplementary inputs are the constant ones and no field
    # voltage is overridden; skipping the host call saves a fifth of a classical stage.
    has_ctl = _controllers(C, P.ctl, x, dx, sig, mac_p, svc_p, net, W, u_exc, u_svc)
    if has_ctl:
        u_exc, u_svc = CW.u_exc, CW.u_svc
    for k in range(exc_mac.size):
        i = exc_mac[k]
        q = exc_pss[k]
        v = (vs[q] if q >= 0 else 0.0) + u_exc[k]
        v_vex = (vs_hold[q] + u_exc[k]) if (q >= 0 and use_hold) else v
        p = exc_p[k]
        ifd = _field_current(S.exc_ifd, p, models[i], mac_p[i], x, i, sig[i, ID], psse, sub)
        efd, vex = exciters.evaluate(p, x, dx, o=off_exc + exciters.NS * k, vt=sig[i, VT],
                                     vs=v, vs_vex=v_vex, vd=sig[i, VD], vq=sig[i, VQ],
                                     idg=sig[i, ID], iqg=sig[i, IQ], ifd=ifd,
                                     kinds=S.exc_kinds, user=S.user_exc)
        sig[i, EFD] = efd
        sig[i, VEX] = vex
    if has_ctl:
        field = CW.field
        for i in range(nmac):
            if not np.isnan(field[i]):
                sig[i, EFD] = field[i]
                sig[i, VEX] = field[i]
    for k in range(tg_mac.size):
        i = tg_mac[k]
        sig[i, PM] = governors.evaluate(tg_p[k], x, dx, off_tg + governors.NS * k,
                                        x[machines.NS * i + machines.OMEGA], psse, S.user_tg)
    for i in range(nmac):
        p = mac_p[i]
        mpot = p[machines.MPOT]
        te = sig[i, PE] * mpot + p[machines.RA] * (sig[i, ID] ** 2 + sig[i, IQ] ** 2)
        machines.rates(models[i], p, x, dx, i, sig[i, ID], sig[i, IQ], te, sig[i, VEX],
                       sig[i, PM] + dpm[i], psse, sub)
    _svc_rates(svc_ret, svc_p, x, dx, off_svc, Vr, u_svc)
    _induction_rates(nind, ind_p, x, dx, off_ind, I, nmac, ind_sig)
    statcom.stage(S.statcom_ret, P.statcom, x, dx, off.statcom, Vr, u_svc, S.bus_inputs.statcom)
    return iterations


# The device types a case may lack, each behind an argument that is None when it does
# (Static): each is a ``guard``, whose body is chosen by that argument's type when
# evaluate compiles and inlined into it, so a case without them compiles none of their
# kernels and no dispatcher of their own.

@guard(0.0)
def _field_current(on, p: np.ndarray, model: int, mp: np.ndarray, x: np.ndarray, i: int,
                   idg: float, psse, sub) -> float:
    """The field current machine ``i``'s exciter (parameter row ``p``) feeds on, 0 for a
    type that does not; ``on`` (``Static.exc_ifd``) None: no exciter of the case does,
    and the field-current kernels are not compiled."""
    if exciters.uses_field_current(p):
        # PST's field-current reading only for PST's own exciter types (their COMPAT
        # slot is set under pst_compat), never for a PSS/E exciter.
        return machines.field_current(model, mp, x, i, idg, p[exciters.COMPAT] != 0.0, psse,
                                      sub)
    return 0.0


@guard()
def _induction_sources(nind, off_ind: int, x: np.ndarray, E: np.ndarray, nmac: int) -> None:
    """The induction machines' emfs, sources ``nmac`` on, from their states."""
    for k in range(nind):
        o = off_ind + induction.NS * k
        E[nmac + k] = complex(x[o + induction.VDP], x[o + induction.VQP])


@guard(0)
def _retained_solve(tolerance, S: Static, net: Network, E: np.ndarray, sal: np.ndarray,
                    sal_c: np.ndarray, dirs: np.ndarray, x: np.ndarray, P: Element,
                    W: Work) -> int:
    """The Newton solve of a network with retained buses (eq. L-1): the SVC susceptances
    and the devices' reactive-current injections (``S.inj_state``, any device type's;
    eq. N-4) at their buses, then the source currents ``W.I`` and the retained-bus
    voltages ``W.Vr``.  Returns the iterations, or -1 if it failed; without retained buses
    (``tolerance`` None) nothing is compiled."""
    _svc_shunts(S.svc_ret, P.svc, x, S.offsets.svc, W.Bsh)
    _injections(S.inj_state, S.inj_ret, x, W.Iq)
    return solve_network(net, E, sal, sal_c, dirs, W.Bsh, W.Iq, P.SP, P.SI, P.ylv, W.Vr, W.I,
                         W.J, W.z, W.F, W.Ee, W.low, tolerance, P.brk)


@kernel(_nrt=False)
def _svc_shunts(svc_ret, svc_p: np.ndarray, x: np.ndarray, off_svc: int,
                Bsh: np.ndarray) -> None:
    """Each retained bus's SVC susceptance (``svc_ret`` None: no SVCs, none compiled)."""
    for r in range(Bsh.size):
        Bsh[r] = 0.0
    if svc_ret is not None:
        for k in range(svc_ret.size):
            Bsh[svc_ret[k]] += svc.susceptance(svc_p[k], x, off_svc + svc.NS * k)


@kernel(_nrt=False)
def _injections(inj_state, inj_ret, x: np.ndarray, Iq: np.ndarray) -> None:
    """Each retained bus's injected reactive current, read from the states that are one
    (``Static.inj_state``; None: no device injects one, nothing compiled)."""
    for r in range(Iq.size):
        Iq[r] = 0.0
    if inj_state is not None:
        for k in range(inj_state.size):
            Iq[inj_ret[k]] += x[inj_state[k]]


@guard(False)
def _controllers(C, p: np.ndarray, x: np.ndarray, dx: np.ndarray, sig: np.ndarray,
                 mac_p: np.ndarray, svc_p: np.ndarray, net: Network, W: Work,
                 u_exc: np.ndarray, u_svc: np.ndarray) -> bool:
    """The controllers' stage (:func:`~synergrid.engine.controllers.run`) and whether
    there was one; ``C`` None (no controllers) compiles to ``False``, so a case without
    controllers never compiles the host."""
    ctlhost.run(C, p, x, dx, sig, mac_p, svc_p, net, W, u_exc, u_svc)
    return True


@guard()
def _svc_rates(svc_ret, svc_p: np.ndarray, x: np.ndarray, dx: np.ndarray, off_svc: int,
               Vr: np.ndarray, u_svc: np.ndarray) -> None:
    """The SVCs' state rates, if the case has SVCs (``svc_ret`` not None)."""
    for k in range(svc_ret.size):
        svc.evaluate(svc_p[k], x, dx, off_svc + svc.NS * k, abs(Vr[svc_ret[k]]), u_svc[k])


@guard()
def _induction_rates(nind, ind_p: np.ndarray, x: np.ndarray, dx: np.ndarray, off_ind: int,
                     I: np.ndarray, nmac: int, ind_sig: np.ndarray) -> None:
    """The induction machines' state rates and signals, if the case has any (``nind``
    not None)."""
    for k in range(nind):
        te, pm, qm = induction.rates(ind_p[k], x, dx, off_ind + induction.NS * k,
                                     I[nmac + k])
        ind_sig[k, IND_TE] = te
        ind_sig[k, IND_P] = pm
        ind_sig[k, IND_Q] = qm
