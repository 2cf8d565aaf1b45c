"""Fixed-step integrators over the whole batch, compiled: PST's modified Euler, Heun, RK4.

:func:`run_segment` advances every live batch element through ``nsteps`` steps of one
segment (constant topology) in a single compiled call; Python only loops over segments.
Its arguments are the structures of :mod:`synergrid.engine.protocol` (``StepControl``,
``SegmentData``, ``BatchState``), read by name.
Methods (docs/models.md, "Integration"):

- ``pst``: Euler predictor, trapezoidal corrector, the network solved at both stages,
  exactly as PST's ``s_simu``; the corrector of the last step of a segment is evaluated
  with the NEXT segment's network (PST's "the step ending at a switching time already
  uses the post-switching network").  With ``pst_compat`` the simple exciters with
  T_A = 0 see, at the first stage of a step, the PSS output of the previous step's
  predicted state (PST evaluates the exciter interface before the PSS there), and the
  limited states are clamped after their rates except at the first stage of a segment
  (PST recomputes that step from clamped states).
- ``heun``: the same two-stage formula with every stage on the segment's own network.
- ``rk4``: the classical fourth-order Runge-Kutta method.

After each step an element is checked: non-finite states or |omega - 1| > 0.5 mark it
diverged; a rotor angle further than ``angle_limit`` from the reference (the centre of
inertia, or the infinite bus when there is one) marks it out of step; a network solution
with non-conforming loads that does not converge marks it failed.  Its status and time
are recorded and it is no longer integrated; its outputs stay NaN from then on.
"""

from __future__ import annotations

import operator

import numpy as np
from numba import njit
from numba.core import types
from numba.core.imputils import lower_builtin
from numba.core.typing.templates import AbstractTemplate, infer_global, signature

from synergrid._jitcache import kernel
from synergrid.devices import exciters, induction, machines, svc
from synergrid.engine.protocol import (EFD, IND_P, IND_Q, MAX_STAGES, NSIG, PE, PM, QE, VEX, VT,
                                       SHARED, BatchState, Method, Out, Outputs, SegmentData,
                                       Static, StatusCode, StepControl, StepScratch, Work)
from synergrid.engine.stage import evaluate
from synergrid.network.reduction import add_columns, lu_solve


@kernel(_nrt=False)
def _record(k: int, b: int, x: np.ndarray, sig: np.ndarray, vs: np.ndarray,
            O: Outputs) -> None:
    """Row ``k`` of element ``b`` of the machine and PSS outputs of ``O``.  It and its
    two companions (:func:`_record_devices`, :func:`_record_voltages`) take the few arrays
    they read rather than the whole Static, Element, Work and Network structures: every
    array of a structure argument is passed as some ten scalars, and the step loop runs
    faster with the smaller calls (docs/performance.md)."""
    out_m = O.machine
    nmac = sig.shape[0]
    for i in range(nmac):
        out_m[k, b, i, Out.DELTA] = x[machines.NS * i + machines.DELTA]
        out_m[k, b, i, Out.OMEGA] = x[machines.NS * i + machines.OMEGA]
        out_m[k, b, i, Out.EFD] = sig[i, EFD]
        out_m[k, b, i, Out.VEX] = sig[i, VEX]
        out_m[k, b, i, Out.VT] = sig[i, VT]
        out_m[k, b, i, Out.PE] = sig[i, PE]
        out_m[k, b, i, Out.QE] = sig[i, QE]
        O.pm[k, b, i] = sig[i, PM]
    for q in range(vs.size):
        O.pss[k, b, q] = vs[q]


@kernel(_nrt=False)
def _record_devices(k: int, b: int, x: np.ndarray, ind_sig: np.ndarray, ctl_out: np.ndarray,
                    svc_p: np.ndarray, svc_ret, off_svc: int, off_ind: int, rec,
                    O: Outputs) -> None:
    """Row ``k`` of element ``b`` of the SVC, induction-machine and controller outputs
    (``W.ind_sig``, ``W.ctl.out``, ``P.svc``, ``S.svc_ret`` and the two offsets) and of
    the states recorded as device outputs (``S.rec``, any device type's); ``svc_ret`` is
    None in a case without SVCs, ``rec`` in a case without recorded states."""
    out_svc, out_ind, out_ctl = O.svc, O.ind, O.ctl
    if rec is not None:
        out_states = O.states
        for j in range(rec.size):
            out_states[k, b, j] = x[rec[j]]
    if svc_ret is not None:             # None: no SVCs, and no SVC code compiled
        for q in range(out_svc.shape[2]):
            out_svc[k, b, q] = svc.susceptance(svc_p[q], x, off_svc + svc.NS * q)
    for q in range(out_ind.shape[2]):
        out_ind[k, b, q, 0] = x[off_ind + induction.NS * q + induction.SLIP]
        out_ind[k, b, q, 1] = ind_sig[q, IND_P]
        out_ind[k, b, q, 2] = ind_sig[q, IND_Q]
    for c in range(ctl_out.shape[0]):
        out_ctl[k, b, c, 0] = ctl_out[c, 0]
        out_ctl[k, b, c, 1] = ctl_out[c, 1]


@kernel(_nrt=False)
def _record_voltages(k: int, b: int, E: np.ndarray, Vr: np.ndarray, Vb: np.ndarray,
                     sparse: bool, lu, R1: np.ndarray, R2: np.ndarray, O: Outputs) -> None:
    """Row ``k`` of element ``b`` of the bus voltages (from ``W.E``, ``W.Vr``, ``net.R``,
    ``net.R2``, or those of the sparse solve of the stage just evaluated, ``W.Vb``,
    completed here with ``net.lu``), unless ``O.V`` has no bus columns (voltages not
    recorded).  ``lu`` None (a dense network) prunes the sparse branch at compile time,
    ``R2`` None (no retained buses) the retained-bus term."""
    out_v = O.V
    if out_v.shape[2]:
        v = out_v[k, b]
        if lu is not None:
            if sparse:
                lu_solve(lu, Vb, 2)
                _copy(v, Vb)
                return
        for r in range(v.size):
            v[r] = 0j
        add_columns(R1, E, v)
        if R2 is not None:
            add_columns(R2, Vr, v)


@kernel(_nrt=False)
def _check(x: np.ndarray, nmac: int, ref: int, weights: np.ndarray, angle_limit: float) -> int:
    """RUNNING, DIVERGED (non-finite, |omega - 1| > 0.5) or LOST_SYNCHRONISM (StatusCode)."""
    for k in range(x.size):
        if not np.isfinite(x[k]):
            return StatusCode.DIVERGED
    for i in range(nmac):
        if abs(x[machines.NS * i + machines.OMEGA] - 1.0) > 0.5:
            return StatusCode.DIVERGED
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
            return StatusCode.LOST_SYNCHRONISM
    return StatusCode.RUNNING


@njit(cache=True, _nrt=False)
def _pst_final_efd(S: Static, exc_p: np.ndarray, x: np.ndarray, k: int, b: int,
                   out_m: np.ndarray) -> None:
    """PST's reported E_fd in its last row: the corrected state where E_fd is a state,
    else the value of the previous row (PST's corrector overwrites the algebraic E_fd)."""
    exc_mac, off_exc = S.exc_mac, S.offsets.exc
    for q in range(exc_mac.size):
        i = exc_mac[q]
        if exciters.efd_state(exc_p[q]):
            out_m[k, b, i, Out.EFD] = x[off_exc + exciters.NS * q + exciters.EFD]
        else:
            out_m[k, b, i, Out.EFD] = out_m[k - 1, b, i, Out.EFD]


@kernel(_nrt=False)
def _copy(dst: np.ndarray, src: np.ndarray) -> None:
    """``dst[:] = src`` for arrays of one size, as a plain loop: the slice assignment's
    shape check compiles an error-message formatter that costs seconds of JIT."""
    for j in range(src.size):
        dst[j] = src[j]


def element(A, b: int):
    """Batch element ``b`` of the ``BatchParams`` ``A`` (what ``System.element(b)``
    gives), for compiled code, which calls it without leaving it: its typing and
    lowering below write the ``Element`` of ``A``'s fields out in the caller, one field
    per registry device type (``protocol.batch_params_type``), with no function of its
    own to compile (an overload was one more compilation at every cold start)."""
    cls = type(A).element
    return cls(**{f: getattr(A, f) if f in SHARED else getattr(A, f)[b] for f in cls._fields})


def _element_parts(typing, A, b):
    """Per field of ``Element``: its position in ``A`` and the signature of ``A.f[b]``
    (None for a field every element shares); and the Element's numba type."""
    cls = A.instance_class.element
    names = A.instance_class._fields
    parts, fields = [], []
    for f in cls._fields:
        t = A.types[names.index(f)]
        sig = None if f in SHARED else typing.resolve_function_type(operator.getitem, (t, b), {})
        parts.append((names.index(f), sig))
        fields.append(t if sig is None else sig.return_type)
    return parts, types.NamedTuple(fields, cls)


@infer_global(element)
class _ElementTyping(AbstractTemplate):
    def generic(self, args, kws):
        A, b = args
        if not (isinstance(A, types.NamedTuple) and hasattr(A.instance_class, "element")
                and isinstance(b, types.Integer)):
            return None
        return signature(_element_parts(self.context, A, b)[1], A, b)


@lower_builtin(element, types.NamedTuple, types.Integer)
def _element_lowered(context, builder, sig, args):
    A, b = sig.args
    parts, out = _element_parts(context.typing_context, A, b)
    values = []
    for (k, get), ty in zip(parts, out.types):
        field = builder.extract_value(args[0], k)
        if get is None:
            if context.enable_nrt:
                context.nrt.incref(builder, ty, field)
            values.append(field)
        else:
            values.append(context.get_function(operator.getitem, get)(builder, (field, args[1])))
    return context.make_tuple(builder, out, values)


def run_segment(S: Static, A, seg: SegmentData, ctl: StepControl, state: BatchState, W: Work,
                b_lo: int, b_hi: int, O: Outputs) -> None:
    """Advance every live element ``b_lo <= b < b_hi`` of ``state`` by ``ctl.nsteps`` steps
    of length ``ctl.h`` on the network ``seg``, with the scratch arrays ``W`` (one set per
    concurrent caller: the compiled step loop releases the GIL, and
    :class:`~synergrid.engine.threads.BatchStepper` runs slices of the batch side by side).

    ``S`` is ``System.static()``; ``A`` holds the full-batch parameter arrays
    (``System.batch_arrays()``, a ``BatchParams``); ``ctl`` says what the call does
    (:class:`~synergrid.engine.protocol.StepControl`), ``seg`` the networks of this segment
    and of the next one (used by ``pst`` for the last corrector stage,
    :class:`~synergrid.engine.protocol.SegmentData`), and ``state`` holds what is advanced
    in place (:class:`~synergrid.engine.protocol.BatchState`; ``state.vr`` the retained-bus
    voltages of the latest first stage, from which every network solution starts, PST's
    warm start, carried across calls).  Records the state and signals at the start of
    each step into row ``ctl.k0 + step`` of the outputs ``O`` (and, with
    ``ctl.record_end``, the state after the last step into the next row; under
    pst_compat its signals are those of the last predictor stage, as PST reports them).
    An element that stops gets its :class:`StatusCode` in ``state.status`` and its time in
    ``state.t_stop``.

    Python allocates the loop's scratch arrays and calls the compiled loop
    (:func:`_advance`): a compiled wrapper would be one more layer over which LLVM
    optimises the whole engine again, seconds of a cold start (docs/performance.md).
    """
    nx = state.x.shape[1]
    T = StepScratch(d=np.empty((MAX_STAGES, nx)), xt=np.empty(nx),
                    sig=np.empty((S.models.size, NSIG)), vs=np.zeros(S.pss_mac.size),
                    first=np.empty(W.Vr.size, dtype=np.complex128))
    _advance(S, A, seg, ctl, state, W, b_lo, b_hi, O, T)
    if ctl.record_end and ctl.compat_hold and ctl.nsteps > 0:
        # PST's end-row E_fd, here rather than in the loop: only pst_compat runs compile it.
        for b in range(b_lo, b_hi):
            if state.alive[b]:
                _pst_final_efd(S, A.exc[b], state.x[b], ctl.k0 + ctl.nsteps, b, O.machine)


# No reference counting in the step loop and the kernels it calls (docs/performance.md):
# every array it touches is owned by run_segment's caller for the whole call.
@njit(cache=True, nogil=True, _nrt=False)
def _advance(S: Static, A, seg: SegmentData, ctl: StepControl, state: BatchState, W: Work,
             b_lo: int, b_hi: int, O: Outputs, T: StepScratch) -> None:
    """The step loop of :func:`run_segment`, with its scratch arrays ``T``.

    Every stage of every method, and the evaluation of the end state (``record_end``), goes
    through the one call of ``evaluate`` in the stage loop: LLVM inlines a callee at each
    of its call sites, and one site instead of six cuts the loop's optimisation time
    several-fold (docs/performance.md, "Cold start").  Stage s > 0 is evaluated at
    x + c_s h d_{s-1} (rk4: c = 1/2, 1/2, 1; pst and heun: c = 1); the step then combines
    the stage rates as before.  The end state is one more first stage (row ``k0 +
    nsteps``) after which the loop stops (:func:`run_segment` then sets PST's E_fd of that
    row under pst_compat).
    """
    method, h, nsteps, t0, k0 = ctl.method, ctl.h, ctl.nsteps, ctl.t0, ctl.k0
    fresh_first, compat, compat_hold, record_end = ctl.fresh_first, ctl.compat, \
        ctl.compat_hold, ctl.record_end
    ref, weights, angle_limit = ctl.ref, ctl.weights, ctl.angle_limit
    net, net_next, dpm, dpm_next = seg.net, seg.net_next, seg.dpm, seg.dpm_next
    x, vr, alive, status, t_stop, vs_hold = state.x, state.vr, state.alive, state.status, \
        state.t_stop, state.vs_hold
    nx = x.shape[1]
    nmac = S.models.size
    npss = S.pss_mac.size
    d, xt, sig, vs, first = T.d, T.xt, T.sig, T.vs, T.first
    Vr = W.Vr
    early = not compat
    rk4 = method == Method.RK4
    stages = 4 if rk4 else 2
    # Flags passed to evaluate as run-time booleans: a literal True/False argument would
    # compile evaluate once more per combination of constants.
    off, on = bool(False), bool(True)
    for b in range(b_lo, b_hi):
        if not alive[b]:
            continue
        xb = x[b]
        P = element(A, b)
        hold = vs_hold[b]
        for j in range(Vr.size):
            first[j] = vr[b, j]
        for step in range(nsteps + 1):
            end = step == nsteps        # the end state's evaluation and row, if asked
            if end and not record_end:
                break
            k = k0 + step
            failed = stage0_failed = False
            for s in range(stages):
                if s == 0:
                    xs, net_s, dpm_s = xb, net, dpm
                    use_hold = off if end else (compat_hold and (step > 0 or not fresh_first))
                    early_s = on if end else (early or (step == 0 and fresh_first))
                else:
                    c = 0.5 if rk4 and s < 3 else 1.0
                    for j in range(nx):
                        xt[j] = xb[j] + c * h * d[s - 1, j]
                    # PST's corrector of a segment's last step sees the next network.
                    last = method == Method.PST and step == nsteps - 1
                    xs = xt
                    net_s = net_next if last else net
                    dpm_s = dpm_next if last else dpm
                    use_hold, early_s = off, early
                # Under pst_compat the end row keeps the last predictor stage's signals.
                if not (end and compat_hold and nsteps > 0):
                    _copy(Vr, first)
                    if evaluate(S, P, net_s, dpm_s, xs, d[s], sig, vs, hold, use_hold,
                                early_s, W) < 0:
                        failed = True
                if s == 0:
                    if not end:
                        _copy(first, Vr)
                    _record(k, b, xb, sig, vs, O)
                    _record_devices(k, b, xb, W.ind_sig, W.ctl.out, P.svc, S.svc_ret,
                                    S.offsets.svc, S.offsets.ind, S.rec, O)
                    _record_voltages(k, b, W.E, W.Vr, W.Vb, net.sparse, net.lu, net.R, net.R2, O)
                    stage0_failed = failed
                    if end or failed:
                        break
            if end:
                break
            if not stage0_failed:
                if rk4:
                    for j in range(nx):
                        xb[j] += h / 6.0 * (d[0, j] + 2.0 * d[1, j] + 2.0 * d[2, j] + d[3, j])
                else:
                    for q in range(npss):
                        hold[q] = vs[q]
                    for j in range(nx):
                        xb[j] += 0.5 * h * (d[0, j] + d[1, j])
            code = StatusCode.NETWORK_FAILED if failed else \
                _check(xb, nmac, ref, weights, angle_limit)
            if code != StatusCode.RUNNING:
                alive[b] = False
                status[b] = code
                t_stop[b] = t0 + (step + 1) * h
                break
        for j in range(Vr.size):
            vr[b, j] = first[j]
