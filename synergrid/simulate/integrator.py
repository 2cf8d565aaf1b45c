"""Fixed-step integrators over the whole batch, compiled: PST's modified Euler, Heun, RK4.

:func:`run_segment` advances every live batch element through ``nsteps`` steps of one
segment (constant topology) in a single compiled call; Python only loops over segments.
Methods (docs/models.md, "Integration"):

- ``pst``: Euler predictor, trapezoidal corrector, the network solved at both stages,
  exactly as PST's ``s_simu``; the corrector of the last step of a segment is evaluated
  with the NEXT segment's network (PST's "the step ending at a switching time already
  uses the post-switching network").  With ``pst_compat`` the simple exciters with
  T_A = 0 see, at the first stage of a step, the PSS output of the previous step's
  predicted state (PST evaluates the exciter interface before the PSS there).
- ``heun``: the same two-stage formula with every stage on the segment's own network.
- ``rk4``: the classical fourth-order Runge-Kutta method.

After each step an element is checked: non-finite states or |omega - 1| > 0.5 mark it
diverged; a rotor angle further than ``angle_limit`` from the reference (the centre of
inertia, or the infinite bus when there is one) marks it out of step.  Its status and
time are recorded and it is no longer integrated; its outputs stay NaN from then on.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from synergrid.dynamics import exciters, machines
from synergrid.dynamics.blocks import T_MIN
from synergrid.dynamics.system import EFD, NSIG, PE, PM, QE, VEX, VT, evaluate

METHODS = {"pst": 0, "heun": 1, "rk4": 2}
RUNNING, LOST_SYNCHRONISM, DIVERGED = 0, 1, 2
#: Machine output columns of ``out_m``: delta, omega, Efd, vex, Vt, Pe, Qe.
OUT_SIGNALS = ("delta", "omega", "Efd", "vex", "Vt", "Pe", "Qe")
N_OUT = len(OUT_SIGNALS)


@njit(cache=True)
def _record(k: int, b: int, x: np.ndarray, sig: np.ndarray, vs: np.ndarray, E: np.ndarray,
            R: np.ndarray, out_m: np.ndarray, out_v: np.ndarray, out_pss: np.ndarray,
            out_pm: np.ndarray) -> None:
    nmac = sig.shape[0]
    for i in range(nmac):
        out_m[k, b, i, 0] = x[machines.NS * i + machines.DELTA]
        out_m[k, b, i, 1] = x[machines.NS * i + machines.OMEGA]
        out_m[k, b, i, 2] = sig[i, EFD]
        out_m[k, b, i, 3] = sig[i, VEX]
        out_m[k, b, i, 4] = sig[i, VT]
        out_m[k, b, i, 5] = sig[i, PE]
        out_m[k, b, i, 6] = sig[i, QE]
        out_pm[k, b, i] = sig[i, PM]
    for q in range(vs.size):
        out_pss[k, b, q] = vs[q]
    for r in range(R.shape[0]):
        acc = 0j
        for i in range(nmac):
            acc += R[r, i] * E[i]
        out_v[k, b, r] = acc


@njit(cache=True)
def _check(x: np.ndarray, nmac: int, ref: int, weights: np.ndarray, angle_limit: float) -> int:
    """RUNNING, DIVERGED (non-finite, |omega - 1| > 0.5) or LOST_SYNCHRONISM."""
    for k in range(x.size):
        if not np.isfinite(x[k]):
            return DIVERGED
    for i in range(nmac):
        if abs(x[machines.NS * i + machines.OMEGA] - 1.0) > 0.5:
            return DIVERGED
    if ref >= 0:
        center = x[machines.NS * ref + machines.DELTA]
    else:
        acc = 0.0
        tot = 0.0
        for i in range(nmac):
            acc += weights[i] * x[machines.NS * i + machines.DELTA]
            tot += weights[i]
        center = acc / tot
    for i in range(nmac):
        if weights[i] > 0.0 and abs(x[machines.NS * i + machines.DELTA] - center) > angle_limit:
            return LOST_SYNCHRONISM
    return RUNNING


@njit(cache=True)
def _pst_final_efd(S: tuple, exc_p: np.ndarray, x: np.ndarray, k: int, b: int,
                   out_m: np.ndarray) -> None:
    """PST's reported E_fd in its last row: the corrected state where E_fd is a state,
    else the value of the previous row (PST's corrector overwrites the algebraic E_fd)."""
    exc_mac, off_exc = S[1], S[5][0]
    for q in range(exc_mac.size):
        i = exc_mac[q]
        p = exc_p[q]
        state = p[exciters.TE] >= T_MIN if p[exciters.TYPE] == exciters.DC1 \
            else p[exciters.TA] >= T_MIN
        if state:
            out_m[k, b, i, 2] = x[off_exc + exciters.NS * q + exciters.EFD]
        else:
            out_m[k, b, i, 2] = out_m[k - 1, b, i, 2]


@njit(cache=True)
def run_segment(method: int, S: tuple, mac_p: np.ndarray, exc_p: np.ndarray,
                pss_p: np.ndarray, tg_p: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                sal_c: np.ndarray, Y: np.ndarray, Y_next: np.ndarray, R: np.ndarray,
                dpm: np.ndarray, dpm_next: np.ndarray, x: np.ndarray, h: float, nsteps: int,
                t0: float, k0: int, fresh_first: bool, compat_hold: bool, record_end: bool,
                alive: np.ndarray, status: np.ndarray, t_stop: np.ndarray,
                vs_hold: np.ndarray, ref: int, weights: np.ndarray, angle_limit: float,
                out_m: np.ndarray, out_v: np.ndarray, out_pss: np.ndarray,
                out_pm: np.ndarray) -> None:
    """Advance every live element of ``x`` (B, nx) by ``nsteps`` steps of length ``h``.

    Records the state and signals at the start of each step into row ``k0 + step`` of
    the outputs (and, with ``record_end``, the state after the last step into the next
    row; under pst_compat its signals are those of the last predictor stage, as PST
    reports them).  ``Y_next``/``dpm_next`` are the network and mechanical-power offsets of the
    following segment (used by ``pst`` for the last corrector stage).
    """
    B, nx = x.shape
    nmac = S[0].size
    npss = S[3].size
    s = S[6].size
    d1 = np.empty(nx)
    d2 = np.empty(nx)
    d3 = np.empty(nx)
    d4 = np.empty(nx)
    xt = np.empty(nx)
    sig = np.empty((nmac, NSIG))
    vs = np.zeros(npss)
    E = np.empty(nmac, dtype=np.complex128)
    I = np.empty(nmac, dtype=np.complex128)
    dirs = np.empty(nmac, dtype=np.complex128)
    M = np.empty((s, s))
    rhs = np.empty(s)
    for b in range(B):
        if not alive[b]:
            continue
        xb = x[b]
        mp, ep, pp, tp = mac_p[b], exc_p[b], pss_p[b], tg_p[b]
        lb, hb, cb, hold = lo[b], hi[b], sal_c[b], vs_hold[b]
        for step in range(nsteps):
            k = k0 + step
            use_hold = compat_hold and (step > 0 or not fresh_first)
            evaluate(S, mp, ep, pp, tp, lb, hb, cb, Y, dpm, xb, d1, sig, vs, hold, use_hold,
                     E, I, dirs, M, rhs)
            _record(k, b, xb, sig, vs, E, R, out_m, out_v, out_pss, out_pm)
            if method == 2:
                for j in range(nx):
                    xt[j] = xb[j] + 0.5 * h * d1[j]
                evaluate(S, mp, ep, pp, tp, lb, hb, cb, Y, dpm, xt, d2, sig, vs, hold, False,
                         E, I, dirs, M, rhs)
                for j in range(nx):
                    xt[j] = xb[j] + 0.5 * h * d2[j]
                evaluate(S, mp, ep, pp, tp, lb, hb, cb, Y, dpm, xt, d3, sig, vs, hold, False,
                         E, I, dirs, M, rhs)
                for j in range(nx):
                    xt[j] = xb[j] + h * d3[j]
                evaluate(S, mp, ep, pp, tp, lb, hb, cb, Y, dpm, xt, d4, sig, vs, hold, False,
                         E, I, dirs, M, rhs)
                for j in range(nx):
                    xb[j] += h / 6.0 * (d1[j] + 2.0 * d2[j] + 2.0 * d3[j] + d4[j])
            else:
                last = method == 0 and step == nsteps - 1
                for j in range(nx):
                    xt[j] = xb[j] + h * d1[j]
                evaluate(S, mp, ep, pp, tp, lb, hb, cb, Y_next if last else Y,
                         dpm_next if last else dpm, xt, d2, sig, vs, hold, False,
                         E, I, dirs, M, rhs)
                for q in range(npss):
                    hold[q] = vs[q]
                for j in range(nx):
                    xb[j] += 0.5 * h * (d1[j] + d2[j])
            code = _check(xb, nmac, ref, weights, angle_limit)
            if code != RUNNING:
                alive[b] = False
                status[b] = code
                t_stop[b] = t0 + (step + 1) * h
                break
        if record_end and alive[b]:
            if not (compat_hold and nsteps > 0):
                evaluate(S, mp, ep, pp, tp, lb, hb, cb, Y, dpm, xb, d1, sig, vs, hold, False,
                         E, I, dirs, M, rhs)
            _record(k0 + nsteps, b, xb, sig, vs, E, R, out_m, out_v, out_pss, out_pm)
            if compat_hold and nsteps > 0:
                _pst_final_efd(S, ep, xb, k0 + nsteps, b, out_m)
