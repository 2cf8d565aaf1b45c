"""Radau IIA of order 5, error-controlled, per batch element: the stiff-stable method.

``simulate(..., method="radau", rtol=, atol=, h_max=)``.  The method, its error estimate,
its step-size control and its simplified Newton are docs/theory.md §13 (eq (13.1) to
eq (13.15)); what follows is how the code maps onto them.

- Every batch element takes its own steps (the step loop runs one element after another)
  and keeps, between calls, its last step length, its Jacobian and whether that Jacobian
  is still valid (:class:`Memory`): a break (an environment step, a parameter schedule)
  continues with them, a new segment (an event: a topology change, a mechanical-power
  step) starts afresh with a short step and a new Jacobian.
- The stage is the engine's own ``evaluate`` with the physical limits (the limited states
  held within their bounds before the rates, non-windup rates): the network stays solved
  inside every evaluation, warm-started from the latest accepted state's voltages.
  An accepted state is held within its limits (as the next explicit stage would hold it).
- The Jacobian (docs/theory.md eq (13.6)) is taken by forward differences of the stage and
  refreshed when
  Newton converges slowly or fails, after a rejected step, at an event, and when the set
  of states sitting on a limit changes.
- The clipped field voltages of PST's simple exciter with T_A = 0 are integrated with
  the clip frozen in a mode (on its band, or held at a limit), and a switching of a mode
  is located on the step's collocation polynomial: the step ends there, the mode
  changes, the Jacobian of the new mode follows from the linear-band one without new
  evaluations, and the next step starts (docs/theory.md §13.3a, eq (13.12) to
  eq (13.15)), so that no step straddles the clip's kink.
- Steps end exactly at the end of every interval (events and breaks are interval ends);
  rows of the recording grid inside a step are filled from the collocation polynomial
  (docs/theory.md eq (13.10)) and one evaluation there for the recorded signals.
- The objectives' integrals (J, ITAE) are integrated by the method at its own stages
  (docs/theory.md eq (13.11)), into ``Outputs.quad`` (``Result.integrals``).

``lin`` (a matrix A, or None) integrates dx/dt = A x instead of the system: the same code
path, used by the tests of the method's order and stability.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from synergrid.devices import exciters, machines
from synergrid.devices.exciters import smpexc
from synergrid.engine.integrator import (_check, _copy, _record, _record_devices,
                                         _record_voltages, element)
from synergrid.engine.protocol import EFD, NSIG, PE, VT, Out, StatusCode
from synergrid.engine.result import INTEGRALS
from synergrid.engine.stage import evaluate
from synergrid.errors import SimulationError

# ------------------------------------- the tableau, docs/theory.md eq (13.1) to eq (13.4)
_S6 = np.sqrt(6.0)
#: Collocation nodes c_i (docs/theory.md eq (13.1)).
C = np.array([(4.0 - _S6) / 10.0, (4.0 + _S6) / 10.0, 1.0])
#: The Radau IIA coefficient matrix a_ij (docs/theory.md eq (13.1)).
A_RADAU = np.array([
    [(88.0 - 7.0 * _S6) / 360.0, (296.0 - 169.0 * _S6) / 1800.0, (-2.0 + 3.0 * _S6) / 225.0],
    [(296.0 + 169.0 * _S6) / 1800.0, (88.0 + 7.0 * _S6) / 360.0, (-2.0 - 3.0 * _S6) / 225.0],
    [(16.0 - _S6) / 36.0, (16.0 + _S6) / 36.0, 1.0 / 9.0]])


def _transformation():
    """T, T^-1, the real eigenvalue gamma and the complex one alpha - i beta of A^-1 with
    T^-1 A^-1 T = diag(gamma, [[alpha, beta], [-beta, alpha]]) (docs/theory.md eq (13.4))."""
    lam, vec = np.linalg.eig(np.linalg.inv(A_RADAU))
    r = int(np.argmin(np.abs(lam.imag)))
    p = int(np.argmax(lam.imag))
    T = np.column_stack([vec[:, r].real, vec[:, p].real, vec[:, p].imag])
    return T, np.linalg.inv(T), float(lam[r].real), complex(lam[p].conjugate())


T_RADAU, TI_RADAU, MU_REAL, MU_COMPLEX = _transformation()


def _error_weights() -> np.ndarray:
    """E of the error estimate (docs/theory.md eq (13.8)): the embedded third-order solution with
    weight
    gamma0 = 1/MU_REAL on f(x_n), written on the stage increments z_i and scaled by MU_REAL."""
    g0 = 1.0 / MU_REAL
    V = np.vander(C, 3, increasing=True).T          # row k: c_i^k
    rhs = np.array([1.0 - g0, 1.0 / 2.0, 1.0 / 3.0])
    b_hat = np.linalg.solve(V, rhs)
    b = A_RADAU[2]
    return MU_REAL * np.linalg.solve(A_RADAU.T, b_hat - b)


E_RADAU = _error_weights()
#: Coefficients of the collocation polynomial on the stage increments (docs/theory.md
#: eq (13.10)): row k
#: of P_DENSE @ z is the coefficient of s^(k+1), s = (t - t_n)/h.
P_DENSE = np.linalg.inv(np.column_stack([C, C ** 2, C ** 3]))

#: Contraction of an accepted step's Newton above which the Jacobian is refreshed
#: (docs/theory.md §13.2; RADAU5's THET, raised from its 0.001 for a Jacobian that costs
#: n_x stage evaluations).
THETA = 0.1
#: Newton iterations before a step is given up (docs/theory.md eq (13.7)).
NEWTON_MAXITER = 6
#: Largest growth and shrink of the step per accepted / rejected step.
MAX_FACTOR, MIN_FACTOR = 10.0, 0.2
#: Relative step of the forward differences of the Jacobian.
FD_STEP = 1.5e-8
#: Statistics columns of :attr:`Memory.stats`.
STATS = ("steps", "rejected", "jacobians", "evaluations", "forced", "switches",
         "factorizations")
STEPS, REJECTED, JACOBIANS, EVALUATIONS, FORCED, SWITCHES, FACTORIZATIONS = range(7)
#: The shortest step (s) the error control and Newton may ask for: a step of this length
#: that still fails is taken by explicit Euler and counted as ``forced`` (a discontinuous
#: stage, such as a law that divides by a current crossing its guard, docs/theory.md §13.3).
H_MIN = 1e-6

#: The first step after an event (s).
H_START = 1e-4

#: Modes of a clipped field voltage (docs/theory.md §13.3a): on the linear band, held at
#: the upper or the lower limit, no clip to track (another exciter type, T_A > 0, or the
#: machine's field driven by a controller), or chattering (the model's own clip in the
#: stage, its switchings not located: eq (13.15)).
LINEAR, UPPER, LOWER, UNTRACKED, CHATTER = 0, 1, -1, 2, 3
#: The shortest time (s) between two located switchings of one clip; a clip that would
#: switch again sooner chatters, and is tracked again once its argument has kept one side
#: of its limits this long (docs/theory.md eq (13.15)).
H_DWELL = 1e-4
#: The width (s) to which a switching time is bracketed (docs/theory.md eq (13.14)).
EVENT_TOL = 1e-9
#: Iterations of the bracketing before the bracket's upper end is taken as it is.
EVENT_MAXITER = 60
#: Relative step of the difference in the field voltage (eq (13.13)): the rates are
#: linear in it, so the step only has to stay clear of rounding.
EFD_STEP = 1e-6

DEFAULT_RTOL = 1e-6
DEFAULT_ATOL = 1e-8

#: Columns of the objectives' integrals (``Result.integrals``, docs/theory.md eq (13.11)).
NQ = len(INTEGRALS)
#: Integration weights of the cubic through the integrand at s = 0, c_1, c_2, 1 of a step:
#: column m of row k is the coefficient of s^(m+1)/(m+1) in the integral from 0 to s of
#: the k-th Lagrange polynomial (docs/theory.md eq (13.11)), for the rows inside a step.
_NODES = np.r_[0.0, C]
#: Row m, column k: the coefficient of s^m in the k-th Lagrange polynomial on those nodes.
LAGRANGE = np.linalg.inv(np.vander(_NODES, 4, increasing=True))
QUAD_ROWS = LAGRANGE.T / np.arange(1.0, 5.0)
#: The integrals' columns kept as signed values at the nodes and integrated as |.|
#: (INTEGRALS from "t_dPe" on), and the Simpson intervals of a step where one changes sign.
ABS_FROM = 3
KINK_INTERVALS = 64


class Memory(NamedTuple):
    """What every batch element keeps between calls (arrays over the batch B).

    - ``h``: (B,) the next step length (0: none yet, start afresh).
    - ``jac``: (B, nx, nx) the Jacobian of the stage.
    - ``jac_ok``: (B,) whether ``jac`` may be used (0: refresh it before the next step).
    - ``limits``: (B,) a signature of the states sitting on a limit.
    - ``stats``: (B, 7) steps, rejected steps, Jacobian evaluations, stage evaluations,
      forced steps, located switchings and LU factorisations (columns :data:`STATS`).
    - ``qref``: (B, nmac, 3) each machine's angle, V_T and P_e at t = 0, from which the
      integrands of the objectives' integrals deviate; ``qsum``: (B, nmac, NQ) those
      integrals from t = 0 to the element's time; ``qset``: (B,) whether ``qref`` is set
      (docs/theory.md eq (13.11)).
    - ``inert``: (B, nx) the states the element's last Jacobian left uncoupled.
    - ``mode``: (B, nclip) each tracked clip's mode (LINEAR, UPPER, LOWER, UNTRACKED),
      ``arg``: (B, nclip) its argument at the element's state, ``mode_set``: (B,)
      whether they are set (0: set them from the state at the next call);
      ``jac_lin``: (B, nx, nx) the Jacobian with every clip on its linear band,
      ``garg``: (B, nclip, nx) the gradients of the clips' arguments, ``gefd``:
      (B, nclip, nx) the rates' derivatives in each clipped field voltage
      (docs/theory.md eq (13.12), eq (13.13); ``jac`` is the current modes' Jacobian);
      ``switched``: (B, nclip) the time of each clip's latest switching (NaN: none yet).
    - ``poly``: (B, 3, nx) the collocation polynomial of the element's last accepted step
      (eq (13.10)), ``poly_h``: (B,) that step's length (0: none), ``poly_s``: (B,) where
      it ended (s = 1, or a switching's s*): the starting guess of the first step of the
      next call (after a break), as within a call (docs/theory.md §13.2).
    """

    h: np.ndarray
    jac: np.ndarray
    jac_ok: np.ndarray
    limits: np.ndarray
    stats: np.ndarray
    qref: np.ndarray
    qsum: np.ndarray
    qset: np.ndarray
    inert: np.ndarray
    mode: np.ndarray
    arg: np.ndarray
    mode_set: np.ndarray
    jac_lin: np.ndarray
    garg: np.ndarray
    gefd: np.ndarray
    switched: np.ndarray
    poly: np.ndarray
    poly_h: np.ndarray
    poly_s: np.ndarray

    @classmethod
    def empty(cls, B: int, nx: int, nmac: int = 0, nclip: int = 0) -> Memory:
        nl = nx if nclip else 0
        return cls(h=np.zeros(B), jac=np.zeros((B, nx, nx)), jac_ok=np.zeros(B, np.int64),
                   limits=np.zeros(B, np.int64), stats=np.zeros((B, len(STATS)), np.int64),
                   qref=np.zeros((B, nmac, 3)), qsum=np.zeros((B, nmac, NQ)),
                   qset=np.zeros(B, np.int64), inert=np.zeros((B, nx), np.int64),
                   mode=np.full((B, nclip), UNTRACKED, np.int64), arg=np.zeros((B, nclip)),
                   mode_set=np.zeros(B, np.int64), jac_lin=np.zeros((B, nl, nl)),
                   garg=np.zeros((B, nclip, nx)), gefd=np.zeros((B, nclip, nx)),
                   switched=np.full((B, nclip), np.nan), poly=np.zeros((B, 3, nx)),
                   poly_h=np.zeros(B), poly_s=np.ones(B))


class Tolerances(NamedTuple):
    """``rtol``, ``atol`` of the error norm (docs/theory.md eq (13.8)) and the longest step
    ``h_max`` (s)."""

    rtol: float
    atol: float
    h_max: float


class Scratch(NamedTuple):
    """One thread's scratch arrays (allocated by :func:`run_interval`)."""

    Z: np.ndarray        # (3, nx) stage increments z_i
    Wt: np.ndarray       # (3, nx) transformed increments w = T^-1 z
    F: np.ndarray        # (3, nx) stage rates
    Q: np.ndarray        # (3, nx) collocation polynomial coefficients of the last step
    f0: np.ndarray       # (nx,) rate at the step's start
    fx: np.ndarray       # (nx,) a further rate
    xs: np.ndarray       # (nx,) the state handed to the stage (it clamps in place)
    xn: np.ndarray       # (nx,) the new state
    err: np.ndarray      # (nx,) the error estimate
    scale: np.ndarray    # (nx,) atol + rtol |x|
    dr: np.ndarray       # (nx,) real Newton right-hand side
    dc: np.ndarray       # (nx,) complex Newton right-hand side
    LR: np.ndarray       # (nx, nx) LU of MU_REAL/h - J
    LC: np.ndarray       # (nx, nx) complex LU of MU_COMPLEX/h - J
    pr: np.ndarray       # (nx,) pivots of LR
    pc: np.ndarray       # (nx,) pivots of LC
    cols: np.ndarray     # (nx,) the nonzero columns of a pivot row (:func:`_lu`)
    ptr_r: np.ndarray    # (2, nx + 1) the nonzero pattern of LR's factors: row pointers
    idx_r: np.ndarray    # (2, nx nx) and columns
    ptr_c: np.ndarray    # (2, nx + 1) those of LC
    idx_c: np.ndarray    # (2, nx nx)
    sig: np.ndarray      # (nmac, NSIG)
    vs: np.ndarray       # (npss,)
    hold: np.ndarray     # (npss,) unused hold of PST's ordering (always off here)
    first: np.ndarray    # (m,) complex warm start of the network solution
    live: np.ndarray     # (nx,) bool: a state with dynamics (False: a padding slot)
    tol: Tolerances      # the tolerances and the longest step
    order: np.ndarray    # (nx,) the elimination order of the LUs (machine states last)
    act: np.ndarray      # (nx,) that order, the states J couples first (:func:`_factor`)
    active: np.ndarray   # (1,) how many states J couples
    tr: np.ndarray       # (nx,) real scratch of the permuted solves
    tc: np.ndarray       # (nx,) complex scratch of the permuted solves
    G: np.ndarray        # (3, nmac, NQ) the integrands at the stages of the last step
    G0: np.ndarray       # (nmac, NQ) the integrands at the step's start
    clip_exc: np.ndarray  # (nclip,) the exciters whose clipped E_fd may be tracked
    clip_mac: np.ndarray  # (nclip,) their machines
    clo: np.ndarray      # (nclip,) the element's own lower limits of those clips
    chi: np.ndarray      # (nclip,) and upper limits
    on: np.ndarray       # (nclip,) bool: tracked for this element
    cneg: np.ndarray     # (nclip,) -inf (the linear band's limits)
    cpos: np.ndarray     # (nclip,) +inf
    cv: np.ndarray       # (nclip,) a held field voltage (the difference of eq (13.13))
    ga: np.ndarray       # (nclip,) arguments at the bracket's lower end (eq (13.14))
    gb: np.ndarray       # (nclip,) at its upper end
    gm: np.ndarray       # (nclip,) at a trial point
    fa: np.ndarray       # (nclip,) switching functions at the lower end
    fb: np.ndarray       # (nclip,) at the upper end
    fl: np.ndarray       # (nx,) the rate with every clip on its linear band
    signals: bool        # the rows evaluate the stage for its signals (else states only)
    nan_ind: np.ndarray  # (nind, 3) NaN: the induction machines' signals of such a row
    nan_ctl: np.ndarray  # (nctl, 2) NaN: the controllers' outputs of such a row


# ---------------------------------------------------------------- dense linear algebra
@njit(cache=True, _nrt=False)
def _lu(M, piv, n, cols, ptr, idx) -> bool:
    """LU factorisation of the leading ``n`` x ``n`` block of ``M`` in place, partial
    pivoting; False if singular.  Only the nonzero entries of each pivot row take part in
    the elimination (``cols`` scratch: their columns), and the factors' nonzero pattern
    goes to ``ptr``, ``idx`` for :func:`_lu_solve` (row i of L: columns
    ``idx[0, ptr[0, i]:ptr[0, i + 1]]``, of U above the diagonal: the same in row 1).
    A product with an exact zero changes no sum, so the factors and the solutions are
    those of the dense elimination, at the cost of the factors' fill (docs/theory.md
    §13.2)."""
    for k in range(n):
        p = k
        big = abs(M[k, k].real) + abs(M[k, k].imag)     # |re| + |im|: enough to pivot
        for i in range(k + 1, n):
            a = abs(M[i, k].real) + abs(M[i, k].imag)
            if a > big:
                big = a
                p = i
        piv[k] = p
        if big == 0.0:
            return False
        if p != k:
            for j in range(n):
                tmp = M[k, j]
                M[k, j] = M[p, j]
                M[p, j] = tmp
        nnz = 0
        for j in range(k + 1, n):
            if M[k, j] != 0.0:
                cols[nnz] = j
                nnz += 1
        inv = 1.0 / M[k, k]
        for i in range(k + 1, n):
            if M[i, k] != 0.0:
                M[i, k] *= inv
                m = M[i, k]
                for jj in range(nnz):
                    j = cols[jj]
                    M[i, j] -= m * M[k, j]
    nl = nu = 0
    for i in range(n):
        ptr[0, i] = nl
        ptr[1, i] = nu
        for j in range(i):
            if M[i, j] != 0.0:
                idx[0, nl] = j
                nl += 1
        for j in range(i + 1, n):
            if M[i, j] != 0.0:
                idx[1, nu] = j
                nu += 1
    ptr[0, n] = nl
    ptr[1, n] = nu
    return True


@njit(cache=True, _nrt=False)
def _lu_solve(M, piv, ptr, idx, b, n) -> None:
    """Solve ``M x = b`` (the leading ``n`` entries) in place with the factors of
    :func:`_lu` and their nonzero pattern ``ptr``, ``idx``."""
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        s = b[i]
        for jj in range(ptr[0, i], ptr[0, i + 1]):
            j = idx[0, jj]
            s -= M[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for jj in range(ptr[1, i], ptr[1, i + 1]):
            j = idx[1, jj]
            s -= M[i, j] * b[j]
        b[i] = s / M[i, i]


@njit(cache=True, _nrt=False)
def _factor(J, h, R: Scratch, couple: bool) -> bool:
    """LR = MU_REAL/h I - J and LC = MU_COMPLEX/h I - J, factorised (docs/theory.md
    eq (13.5)), their rows and columns in the order ``R.order`` with the states that J
    leaves uncoupled (their row and column zero: padding, unused model slots, states held
    on a limit, algebraic slots) moved out: for those the matrices are diagonal, and the
    LUs cover only the ``R.active[0]`` coupled ones (``R.act``, docs/theory.md §13.2).
    ``couple``: J is new since the last call (the coupled states are found again; else
    those of the last call are kept)."""
    n = J.shape[0]
    mr = MU_REAL / h
    mc = MU_COMPLEX / h
    order, act = R.order, R.act
    if couple:
        m = 0
        k = n
        for i in range(n):
            oi = order[i]
            coupled = False
            for j in range(n):
                if J[oi, j] != 0.0 or J[j, oi] != 0.0:
                    coupled = True
                    break
            if coupled:
                act[m] = oi
                m += 1
            else:
                k -= 1
                act[k] = oi
        R.active[0] = m
    m = R.active[0]
    for i in range(m):
        oi = act[i]
        for j in range(m):
            R.LR[i, j] = -J[oi, act[j]]
            R.LC[i, j] = -J[oi, act[j]]
        R.LR[i, i] += mr
        R.LC[i, i] += mc
    return _lu(R.LR, R.pr, m, R.cols, R.ptr_r, R.idx_r) and \
        _lu(R.LC, R.pc, m, R.cols, R.ptr_c, R.idx_c)


@njit(cache=True, _nrt=False)
def _solve(M, piv, ptr, idx, R: Scratch, d, b, tmp) -> None:
    """Solve in place with a factorisation of :func:`_factor` (``b`` in state order; ``d``
    the diagonal, MU/h, of the uncoupled states; ``ptr``, ``idx`` the factors' pattern)."""
    act = R.act
    m = R.active[0]
    for i in range(m):
        tmp[i] = b[act[i]]
    _lu_solve(M, piv, ptr, idx, tmp, m)
    for i in range(m):
        b[act[i]] = tmp[i]
    for i in range(m, b.size):
        b[act[i]] = b[act[i]] / d


# ---------------------------------------------------------------- the stage
@njit(cache=True, _nrt=False)
def _stage(S, P, seg, x, dx, W, R: Scratch, lin) -> int:
    """dx = f(x): the engine's stage with physical limits (x is not changed: the stage
    clamps a copy), warm-started from ``R.first``; or A x when ``lin`` is a matrix A.
    Returns the network's iterations, -1 if it failed."""
    return _f(S, P, seg, x, dx, W, R.xs, R.first, R.sig, R.vs, R.hold, lin)


@njit(cache=True, _nrt=False)
def _f(S, P, seg, x, dx, W, xs, first, sig, vs, hold, lin) -> int:
    """:func:`_stage` with only the scratch arrays it uses (every array of a structure
    argument is passed as some ten values: docs/performance.md, "Argument lists")."""
    if lin is not None:
        n = x.size
        for i in range(n):
            s = 0.0
            for j in range(n):
                s += lin[i, j] * x[j]
            dx[i] = s
        return 0
    _copy(xs, x)
    _copy(W.Vr, first)
    return evaluate(S, P, seg.net, seg.dpm, xs, dx, sig, vs, hold, False, True, W)


@njit(cache=True, _nrt=False)
def _rms(v, scale) -> float:
    s = 0.0
    for j in range(v.size):
        q = v[j] / scale[j]
        s += q * q
    return np.sqrt(s / max(v.size, 1))


@njit(cache=True, _nrt=False)
def _integrand(t, x, sig, ref, g) -> None:
    """g (nmac, NQ): the integrands of ``Result.integrals`` at time ``t``, state ``x``
    with the signals ``sig`` of its stage (docs/theory.md eq (13.11))."""
    for i in range(g.shape[0]):
        dd = x[machines.NS * i + machines.DELTA] - ref[i, 0]
        dw = x[machines.NS * i + machines.OMEGA] - 1.0
        dv = sig[i, VT] - ref[i, 1]
        dp = sig[i, PE] - ref[i, 2]
        g[i, 0] = dd * dd
        g[i, 1] = dw * dw
        g[i, 2] = dv * dv
        g[i, 6] = dp                # signed: integrated as |.| (see _integral)
        g[i, 7] = dw
        g[i, 8] = dv
        g[i, 3] = t * dp
        g[i, 4] = t * dw
        g[i, 5] = t * dv


@njit(cache=True, _nrt=False)
def _integral(s, h, i, c, G0, G, full) -> float:
    """The integral over [0, s] of a step (length h) of column c of machine i: the cubic
    through the node values G0, G (docs/theory.md eq (13.11)); ``full`` (s = 1) with the
    Radau weights.  A column from ABS_FROM on is a signed deviation integrated as its
    absolute value: where the node values keep one sign, |integral|; where they change
    sign (the deviation crosses zero inside the step), composite Simpson on
    KINK_INTERVALS intervals of |cubic|, so the kink is resolved."""
    g0, g1, g2, g3 = G0[i, c], G[0, i, c], G[1, i, c], G[2, i, c]
    absolute = c >= ABS_FROM
    if not absolute or (g0 >= 0.0 and g1 >= 0.0 and g2 >= 0.0 and g3 >= 0.0) or \
            (g0 <= 0.0 and g1 <= 0.0 and g2 <= 0.0 and g3 <= 0.0):
        if full:
            v = h * (A_RADAU[2, 0] * g1 + A_RADAU[2, 1] * g2 + A_RADAU[2, 2] * g3)
        else:
            v = 0.0
            for k in range(4):
                wk = 0.0
                sp = s
                for m in range(4):
                    wk += QUAD_ROWS[k, m] * sp
                    sp *= s
                v += wk * (g0 if k == 0 else G[k - 1, i, c])
            v *= h
        return abs(v) if absolute else v
    a0 = LAGRANGE[0, 0] * g0 + LAGRANGE[0, 1] * g1 + LAGRANGE[0, 2] * g2 + LAGRANGE[0, 3] * g3
    a1 = LAGRANGE[1, 0] * g0 + LAGRANGE[1, 1] * g1 + LAGRANGE[1, 2] * g2 + LAGRANGE[1, 3] * g3
    a2 = LAGRANGE[2, 0] * g0 + LAGRANGE[2, 1] * g1 + LAGRANGE[2, 2] * g2 + LAGRANGE[2, 3] * g3
    a3 = LAGRANGE[3, 0] * g0 + LAGRANGE[3, 1] * g1 + LAGRANGE[3, 2] * g2 + LAGRANGE[3, 3] * g3
    n = KINK_INTERVALS
    d = s / n
    acc = 0.0
    for j in range(n + 1):
        x = j * d
        w = 1.0 if j == 0 or j == n else (4.0 if j % 2 else 2.0)
        acc += w * abs(a0 + x * (a1 + x * (a2 + x * a3)))
    return h * acc * d / 3.0


@njit(cache=True, _nrt=False)
def _quad_row(out, qsum, s, h, G0, G) -> None:
    """out (nmac, NQ): the integrals at s = (t - t_n)/h inside the step just taken, from
    those at its start ``qsum`` and the step's integrands ``G0``, ``G`` (:func:`_integral`,
    docs/theory.md eq (13.11))."""
    for i in range(out.shape[0]):
        for c in range(out.shape[1]):
            out[i, c] = qsum[i, c] + (_integral(s, h, i, c, G0, G, False) if s > 0.0 else 0.0)


@njit(cache=True, _nrt=False)
def _limit_signature(x, lo, hi) -> int:
    """A number that changes when the set of states on a limit changes."""
    sig = 0
    for k in range(x.size):
        if x[k] <= lo[k]:
            sig += (k + 1) * 2654435761 % 1000003
        elif x[k] >= hi[k]:
            sig += (k + 1) * 40503 % 999983 + 7
    return sig


# ------------------------------------------ clipped field voltages: modes and switchings
@njit(cache=True, _nrt=False)
def _clip_limits(exc_p, R: Scratch, lo_c, hi_c) -> None:
    """The tracked clips' limits in the element's exciter rows set to ``lo_c``, ``hi_c``
    (the element's own ``R.clo``, ``R.chi``: the clips as the model has them)."""
    for c in range(R.clip_exc.size):
        if R.on[c]:
            k = R.clip_exc[c]
            exc_p[k, exciters.VRMIN] = lo_c[c]
            exc_p[k, exciters.VRMAX] = hi_c[c]


@njit(cache=True, _nrt=False)
def _clip_modes(exc_p, R: Scratch, mode) -> None:
    """The tracked clips frozen in their modes (docs/theory.md eq (13.12)): LINEAR has the
    limits (-inf, inf), UPPER (hi, hi), LOWER (lo, lo), CHATTER the model's own."""
    for c in range(R.clip_exc.size):
        if R.on[c]:
            k = R.clip_exc[c]
            m = mode[c]
            if m == LINEAR:
                lo, hi = -np.inf, np.inf
            elif m == UPPER:
                lo = hi = R.chi[c]
            elif m == LOWER:
                lo = hi = R.clo[c]
            else:
                lo, hi = R.clo[c], R.chi[c]
            exc_p[k, exciters.VRMIN] = lo
            exc_p[k, exciters.VRMAX] = hi


@njit(cache=True, _nrt=False)
def _clip_stage(S, P, seg, x, dx, W, R: Scratch, lin, lo_c, hi_c, args) -> int:
    """The stage at ``x`` with the tracked clips' limits ``lo_c``, ``hi_c`` (left set),
    into ``dx``; ``args`` receives each clip's field voltage (its argument where the
    limits are infinite).  Returns the network's iterations, -1 if it failed."""
    _clip_limits(P.exc, R, lo_c, hi_c)
    n = _stage(S, P, seg, x, dx, W, R, lin)
    for c in range(R.clip_exc.size):
        args[c] = R.sig[R.clip_mac[c], EFD]
    return n


@njit(cache=True, _nrt=False)
def _switching(m: int, a: float, lo: float, hi: float) -> float:
    """The switching function of a clip in mode ``m`` whose argument is ``a``
    (docs/theory.md eq (13.14)): negative while the mode holds, positive once it no
    longer does."""
    if m == LINEAR:
        return max(a - hi, lo - a)
    if m == UPPER:
        return hi - a
    if m == LOWER:
        return a - lo
    return -1.0


@njit(cache=True, _nrt=False)
def _mode_of(a: float, lo: float, hi: float) -> int:
    """The mode of a clip whose argument is ``a`` (on a limit: LINEAR)."""
    if a > hi:
        return UPPER
    if a < lo:
        return LOWER
    return LINEAR


@njit(cache=True, _nrt=False)
def _mode_jacobian(Jl, J, garg, gefd, mode, args, R: Scratch) -> None:
    """J of the current modes from the linear-band Jacobian ``Jl`` (docs/theory.md
    eq (13.13)): J = Jl - sum over held clips of (df/dE_fd) (grad arg)^T; a chattering
    clip counts as held where its argument ``args`` lies beyond a limit."""
    n = J.shape[0]
    for i in range(n):
        for j in range(n):
            J[i, j] = Jl[i, j]
    for c in range(R.clip_exc.size):
        held = mode[c] == UPPER or mode[c] == LOWER or \
            (mode[c] == CHATTER and _mode_of(args[c], R.clo[c], R.chi[c]) != LINEAR)
        if R.on[c] and held:
            i0 = machines.NS * R.clip_mac[c]
            for r in range(i0, i0 + machines.NS):
                e = gefd[c, r]
                if e != 0.0:
                    for j in range(n):
                        J[r, j] -= e * garg[c, j]


@njit(cache=True, _nrt=False)
def _locate(S, P, seg, xb, Q, hs, W, R: Scratch, lin, mode, a0) -> tuple:
    """The first switching of a tracked clip inside the step just taken (docs/theory.md
    eq (13.14)): the switching functions along the step's collocation polynomial
    (eq (13.10), the clips in the modes the step was taken in, so the functions are
    smooth across their roots), bracketed by the Illinois method to EVENT_TOL.  ``a0``:
    the arguments at the step's start; ``R.gb`` holds those at its end and receives those
    at the bracket's upper end.  Returns (s, evaluations), s = (t_switch - t_n)/h the
    upper end (-1: an evaluation failed)."""
    nc = R.clip_exc.size
    for c in range(nc):
        R.ga[c] = a0[c]
        R.fa[c] = _switching(mode[c], a0[c], R.clo[c], R.chi[c]) if R.on[c] else -1.0
        R.fb[c] = _switching(mode[c], R.gb[c], R.clo[c], R.chi[c]) if R.on[c] else -1.0
    sa, sb = 0.0, 1.0
    side = 0
    evals = 0
    for _ in range(EVENT_MAXITER):
        w = sb - sa
        if w * hs <= EVENT_TOL:
            break
        s = sb
        for c in range(nc):
            if R.fb[c] > 0.0:               # the earliest secant root among those crossed
                fa = min(R.fa[c], 0.0)
                s = min(s, sa + w * (-fa) / (R.fb[c] - fa))
        s = min(max(s, sa + 1e-3 * w), sb - 1e-3 * w)
        _dense(xb, Q, s, R.err)
        evals += 1
        if _clip_stage(S, P, seg, R.err, R.fx, W, R, lin, R.cneg, R.cpos, R.gm) < 0:
            return -1.0, evals
        crossed = False
        for c in range(nc):
            if R.on[c] and _switching(mode[c], R.gm[c], R.clo[c], R.chi[c]) > 0.0:
                crossed = True
        if crossed:
            sb = s
            for c in range(nc):
                R.gb[c] = R.gm[c]
                R.fb[c] = _switching(mode[c], R.gm[c], R.clo[c], R.chi[c]) if R.on[c] \
                    else -1.0
                if side == -1:
                    R.fa[c] *= 0.5          # Illinois: the lower end kept twice
            side = -1
        else:
            sa = s
            for c in range(nc):
                R.ga[c] = R.gm[c]
                R.fa[c] = _switching(mode[c], R.gm[c], R.clo[c], R.chi[c]) if R.on[c] \
                    else -1.0
                if side == 1:
                    R.fb[c] *= 0.5
            side = 1
    return sb, evals


@njit(cache=True, _nrt=False)
def _column(S, P, seg, x, f0, J, W, R: Scratch, lin, j, garg) -> int:
    """Column j of the forward-difference Jacobian (docs/theory.md eq (13.6)) and of the
    tracked clips' argument gradients ``garg`` (their arguments at x: ``R.ga``,
    eq (13.13)); 1, or -1 if the evaluation failed."""
    n = x.size
    hi, a0 = P.hi, R.ga
    xj = R.xn
    dj = FD_STEP * max(1.0, abs(x[j]))
    if x[j] + dj > hi[j]:
        dj = -dj
    xj[j] = x[j] + dj
    dj = xj[j] - x[j]
    if _stage(S, P, seg, xj, R.fx, W, R, lin) < 0:
        return -1
    for i in range(n):
        J[i, j] = (R.fx[i] - f0[i]) / dj
    for c in range(R.clip_exc.size):
        garg[c, j] = (R.sig[R.clip_mac[c], EFD] - a0[c]) / dj if R.on[c] else 0.0
    xj[j] = x[j]
    return 1


@njit(cache=True, _nrt=False)
def _jacobian(S, P, seg, x, f0, J, W, R: Scratch, lin, inert, garg) -> int:
    """Forward-difference Jacobian of the stage at ``x`` (docs/theory.md eq (13.6); a state
    near its upper limit is stepped downwards, one held on a limit gets a zero column,
    §13.2).  A state that the element's previous Jacobian left uncoupled (``inert``: its
    row and column zero) and whose rate is zero gets its column only if its row is no
    longer zero (it moves with the others); ``inert`` is then updated.  The tracked clips'
    argument gradients go to ``garg`` (:func:`_column`).  Returns the evaluations made, -1
    if one failed.  The limits are the element's own (``P.lo``, ``P.hi``)."""
    n = x.size
    lo, hi = P.lo, P.hi
    _copy(R.xn, x)
    evals = 0
    deferred = R.tr                     # scratch flags (the solves' scratch, free here)
    for j in range(n):
        deferred[j] = 0.0
        if not R.live[j] or (f0[j] == 0.0 and (x[j] >= hi[j] or x[j] <= lo[j])) or \
                (inert[j] != 0 and f0[j] == 0.0):
            # a padding slot (no rate, read by nothing); a state held on a limit (a
            # non-windup rate pushing outwards: the held mode's column, zero, since a
            # difference into the interior would mix in the free mode's rate); or an
            # uncoupled state at rest (decided below)
            for i in range(n):
                J[i, j] = 0.0
            for c in range(R.clip_exc.size):
                garg[c, j] = 0.0
            if R.live[j] and inert[j] != 0 and f0[j] == 0.0:
                deferred[j] = 1.0
            continue
        evals += 1
        if _column(S, P, seg, x, f0, J, W, R, lin, j, garg) < 0:
            return -1
    for j in range(n):
        if deferred[j] != 0.0:
            for k in range(n):
                if J[j, k] != 0.0:
                    evals += 1
                    if _column(S, P, seg, x, f0, J, W, R, lin, j, garg) < 0:
                        return -1
                    break
    for j in range(n):
        coupled = False
        for k in range(n):
            if J[j, k] != 0.0 or J[k, j] != 0.0:
                coupled = True
                break
        inert[j] = 0 if coupled else 1
    return evals


@njit(cache=True, _nrt=False)
def _clip_jacobian(S, P, seg, x, f0, M: Memory, b: int, W, R: Scratch, lin,
                   tracked: bool) -> int:
    """The element's Jacobian at ``x`` (rate ``f0`` in the current modes) into
    ``M.jac[b]``.  With ``tracked`` clips: the linear-band Jacobian with the arguments'
    gradients (one sweep of :func:`_jacobian` with every clip on its linear band), the
    rates' derivatives in each clipped E_fd (one more evaluation, every clip held at its
    argument plus a step: E_fd enters only its own machine's rates), and from them the
    current modes' Jacobian (docs/theory.md eq (13.13)).  Returns the evaluations, -1 if
    one failed."""
    if not tracked:
        return _jacobian(S, P, seg, x, f0, M.jac[b], W, R, lin, M.inert[b], M.garg[b])
    garg, gefd = M.garg[b], M.gefd[b]
    if _clip_stage(S, P, seg, x, R.fl, W, R, lin, R.cneg, R.cpos, R.ga) < 0:
        return -1
    n = _jacobian(S, P, seg, x, R.fl, M.jac_lin[b], W, R, lin, M.inert[b], garg)
    if n < 0:
        return -1
    for c in range(R.clip_exc.size):
        R.cv[c] = R.ga[c] + EFD_STEP * max(1.0, abs(R.ga[c]))
    if _clip_stage(S, P, seg, x, R.fx, W, R, lin, R.cv, R.cv, R.gm) < 0:
        return -1
    for c in range(R.clip_exc.size):
        for r in range(x.size):
            gefd[c, r] = 0.0
        if R.on[c]:
            d = R.cv[c] - R.ga[c]
            i0 = machines.NS * R.clip_mac[c]
            for r in range(i0, i0 + machines.NS):
                gefd[c, r] = (R.fx[r] - R.fl[r]) / d
    _clip_modes(P.exc, R, M.mode[b])
    _mode_jacobian(M.jac_lin[b], M.jac[b], garg, gefd, M.mode[b], R.ga, R)
    return n + 2


@njit(cache=True, _nrt=False)
def _newton(S, P, seg, x, h, tol, W, R: Scratch, lin, t, qref, quad) -> tuple:
    """Simplified Newton on the stage increments in the transformed variables
    (docs/theory.md eq (13.3), eq (13.5), eq (13.7)),
    from the starting guess in ``R.Z``; the step starts at time ``t``.  With ``quad`` the
    integrands of the objectives' integrals (deviations from ``qref``) at the stages go to
    ``R.G`` (docs/theory.md eq (13.11)).  Returns (converged, iterations, rate, evaluations)."""
    n = x.size
    Z, Wt, F = R.Z, R.Wt, R.F
    mr = MU_REAL / h
    mc = MU_COMPLEX / h
    for i in range(3):
        for j in range(n):
            Wt[i, j] = TI_RADAU[i, 0] * Z[0, j] + TI_RADAU[i, 1] * Z[1, j] + \
                TI_RADAU[i, 2] * Z[2, j]
    old = -1.0
    rate = 1.0
    evals = 0
    for it in range(NEWTON_MAXITER):
        for i in range(3):
            for j in range(n):
                R.xn[j] = x[j] + Z[i, j]
            evals += 1
            if _stage(S, P, seg, R.xn, F[i], W, R, lin) < 0:
                return False, it + 1, rate, evals
            if quad:
                _integrand(t + C[i] * h, R.xs, R.sig, qref, R.G[i])
        acc = 0.0
        for j in range(n):
            fr = TI_RADAU[0, 0] * F[0, j] + TI_RADAU[0, 1] * F[1, j] + TI_RADAU[0, 2] * F[2, j]
            fa = TI_RADAU[1, 0] * F[0, j] + TI_RADAU[1, 1] * F[1, j] + TI_RADAU[1, 2] * F[2, j]
            fb = TI_RADAU[2, 0] * F[0, j] + TI_RADAU[2, 1] * F[1, j] + TI_RADAU[2, 2] * F[2, j]
            R.dr[j] = fr - mr * Wt[0, j]
            R.dc[j] = complex(fa, fb) - mc * complex(Wt[1, j], Wt[2, j])
        _solve(R.LR, R.pr, R.ptr_r, R.idx_r, R, mr, R.dr, R.tr)
        _solve(R.LC, R.pc, R.ptr_c, R.idx_c, R, mc, R.dc, R.tc)
        for j in range(n):
            a = R.dr[j] / R.scale[j]
            b = R.dc[j].real / R.scale[j]
            c = R.dc[j].imag / R.scale[j]
            acc += a * a + b * b + c * c
        norm = np.sqrt(acc / (3 * n))
        if old >= 0.0:
            rate = norm / old
            if rate >= 1.0 or rate ** (NEWTON_MAXITER - it) / (1.0 - rate) * norm > tol:
                return False, it + 1, rate, evals
        for j in range(n):
            Wt[0, j] += R.dr[j]
            Wt[1, j] += R.dc[j].real
            Wt[2, j] += R.dc[j].imag
        for i in range(3):
            for j in range(n):
                Z[i, j] = T_RADAU[i, 0] * Wt[0, j] + T_RADAU[i, 1] * Wt[1, j] + \
                    T_RADAU[i, 2] * Wt[2, j]
        if norm == 0.0 or (old >= 0.0 and rate / (1.0 - rate) * norm < tol):
            return True, it + 1, rate, evals
        old = norm
    return False, NEWTON_MAXITER, rate, evals


@njit(cache=True, _nrt=False)
def _error(S, P, seg, x, h, improve, W, R: Scratch, lin) -> tuple:
    """The error estimate's norm (docs/theory.md eq (13.8)), from ``R.f0`` and ``R.Z``; with
    ``improve``
    the estimate is passed once more through the stage (the first step, after a
    rejection).  Returns (norm, evaluations)."""
    n = x.size
    Z, err = R.Z, R.err
    for j in range(n):
        err[j] = R.f0[j] + (E_RADAU[0] * Z[0, j] + E_RADAU[1] * Z[1, j]
                            + E_RADAU[2] * Z[2, j]) / h
    _solve(R.LR, R.pr, R.ptr_r, R.idx_r, R, MU_REAL / h, err, R.tr)
    norm = _rms(err, R.scale)
    evals = 0
    if improve and norm > 1.0:
        for j in range(n):
            R.xn[j] = x[j] + err[j]
        evals = 1
        if _stage(S, P, seg, R.xn, R.fx, W, R, lin) < 0:
            return np.inf, evals
        for j in range(n):
            err[j] = R.fx[j] + (E_RADAU[0] * Z[0, j] + E_RADAU[1] * Z[1, j]
                                + E_RADAU[2] * Z[2, j]) / h
        _solve(R.LR, R.pr, R.ptr_r, R.idx_r, R, MU_REAL / h, err, R.tr)
        norm = _rms(err, R.scale)
    return norm, evals


@njit(cache=True, _nrt=False)
def _dense(x, Q, s, out) -> None:
    """The collocation polynomial at s = (t - t_n)/h (docs/theory.md eq (13.10))."""
    for j in range(x.size):
        out[j] = x[j] + s * (Q[0, j] + s * (Q[1, j] + s * Q[2, j]))


@njit(cache=True, _nrt=False)
def _row(k: int, b: int, S, P, net, W, R: Scratch, O) -> None:
    """Row ``k`` of element ``b`` from the stage just evaluated (at ``R.xs``)."""
    _record(k, b, R.xs, R.sig, R.vs, O)
    _record_devices(k, b, R.xs, W.ind_sig, W.ctl.out, P.svc, S.svc_ret, S.offsets.svc,
                    S.offsets.ind, S.rec, O)
    _record_voltages(k, b, W.E, W.Vr, W.Vb, net.sparse, net.lu, net.R, net.R2, O)


@njit(cache=True, _nrt=False)
def _row_states(k: int, b: int, x, S, P, R: Scratch, O) -> None:
    """Row ``k`` of element ``b`` without the stage's signals (``simulate(...,
    signals=False)``): what the state ``x`` gives (angles, speeds, the states recorded as
    device outputs, the SVCs' susceptances, the induction machines' slips), every signal
    NaN; no evaluation of the stage (docs/theory.md §13.4)."""
    out_m = O.machine
    for i in range(out_m.shape[2]):
        for c in range(out_m.shape[3]):
            out_m[k, b, i, c] = np.nan
        out_m[k, b, i, Out.DELTA] = x[machines.NS * i + machines.DELTA]
        out_m[k, b, i, Out.OMEGA] = x[machines.NS * i + machines.OMEGA]
        O.pm[k, b, i] = np.nan
    for q in range(O.pss.shape[2]):
        O.pss[k, b, q] = np.nan
    for r in range(O.V.shape[2]):
        O.V[k, b, r] = complex(np.nan, np.nan)
    _record_devices(k, b, x, R.nan_ind, R.nan_ctl, P.svc, S.svc_ret, S.offsets.svc,
                    S.offsets.ind, S.rec, O)


@njit(cache=True, nogil=True, _nrt=False)
def _advance(S, A, seg, ctl, state, W, b_lo: int, b_hi: int, O, M: Memory, R: Scratch,
             lin) -> None:
    """Every live element ``b_lo <= b < b_hi`` of ``state`` from ``t0 = ctl.t0`` to
    ``t1 = t0 + ctl.nsteps ctl.h`` (one interval of constant network ``seg``), recording
    rows ``k0 + r`` at ``t0 + r ctl.h`` for r < ``ctl.nsteps`` and, with
    ``ctl.record_end``, row ``k0 + nsteps`` at ``t1`` (``ctl.k0 < 0``: no rows);
    ``ctl.fresh_first``: an event at t0 (a new step length and Jacobian).

    The loop alternates an evaluation block (the recorded rows inside the step just taken,
    from its collocation polynomial, then the rate at the new state; before the first
    step: row 0 and the rate at the start) and the attempts of the next step.  The block
    holds the loop's one direct call of the stage, so that the compiler inlines the whole
    stage at few places (docs/performance.md, "Cold start")."""
    net = seg.net
    x, vr, alive, status, t_stop = state.x, state.vr, state.alive, state.status, state.t_stop
    t0, dt, k0, fresh = ctl.t0, ctl.h, ctl.k0, ctl.fresh_first
    ref, weights, angle_limit = ctl.ref, ctl.weights, ctl.angle_limit
    keep = k0 >= 0
    nrec = ctl.nsteps if keep else 0
    record_end = ctl.record_end and keep
    t1 = t0 + ctl.nsteps * dt
    nx = x.shape[1]
    nmac = S.models.size
    tol = R.tol
    rtol, atol, h_max = tol.rtol, tol.atol, tol.h_max
    newton_tol = max(10.0 * 2.2e-16 / rtol, min(0.03, np.sqrt(rtol)))
    span = t1 - t0
    tiny = 1e-12 * max(1.0, abs(t1))
    Z, Q, xn = R.Z, R.Q, R.xn
    quad = lin is None and O.quad.shape[3] > 0     # the objectives' integrals kept
    signals = R.signals
    for b in range(b_lo, b_hi):
        if not alive[b]:
            continue
        xb = x[b]
        qref, qsum = M.qref[b], M.qsum[b]
        P = element(A, b)
        lo, hi = P.lo, P.hi
        J = M.jac[b]
        st = M.stats[b]
        for j in range(R.first.size):
            R.first[j] = vr[b, j]
        if fresh or M.h[b] <= 0.0:
            M.jac_ok[b] = 0
            h = min(h_max, H_START)
        else:
            h = min(M.h[b], h_max)
        # the clipped field voltages tracked for this element, frozen in their modes
        # (docs/theory.md §13.3a); set from the state after an event or new parameters
        mode, arg = M.mode[b], M.arg[b]
        tracked = False
        for c in range(R.clip_exc.size):
            p_exc = P.exc[R.clip_exc[c]]
            R.clo[c] = p_exc[exciters.VRMIN]
            R.chi[c] = p_exc[exciters.VRMAX]
            R.on[c] = lin is None and p_exc[exciters.TYPE] == exciters.SMPEXC and \
                not smpexc.efd_is_state(p_exc) and p_exc[exciters.COMPAT] == 0.0 and \
                (np.isfinite(R.clo[c]) or np.isfinite(R.chi[c]))
            R.cneg[c] = -np.inf
            R.cpos[c] = np.inf
            tracked = tracked or R.on[c]
        if tracked and (fresh or M.h[b] <= 0.0 or M.mode_set[b] == 0):
            st[EVALUATIONS] += 1
            if _clip_stage(S, P, seg, xb, R.fx, W, R, lin, R.cneg, R.cpos, arg) < 0:
                _clip_limits(P.exc, R, R.clo, R.chi)
                alive[b] = False
                status[b] = StatusCode.NETWORK_FAILED
                t_stop[b] = t0
                continue
            for c in range(R.clip_exc.size):
                mode[c] = _mode_of(arg[c], R.clo[c], R.chi[c]) if R.on[c] else UNTRACKED
            M.mode_set[b] = 1
            M.jac_ok[b] = 0
        if tracked:
            _clip_modes(P.exc, R, mode)
        s_end = 1.0                                 # where the step just taken ended
        # "the step just taken" before the first: of length 0 (its polynomial is read at
        # s = 0 only); after a break the last call's last step's, for the starting guess
        have_q = not (fresh or M.h[b] <= 0.0) and M.poly_h[b] > 0.0
        h_old = M.poly_h[b] if have_q else h
        if have_q:
            s_end = M.poly_s[b]
        for j in range(nx):
            xn[j] = xb[j]
            for k in range(3):
                Q[k, j] = M.poly[b, k, j] if have_q else 0.0
        t = t_new = t0
        hs = 1.0
        r_next = 0                                  # next row to record
        jac_new = False                             # the Jacobian was taken at this step's x
        h_lu = -1.0                                 # the step length of the factorisation
        improve = True
        iters = 0
        rate = 0.0
        err = 0.0
        reuse = False                               # R.fl is the rate at the new state
        while alive[b]:
            # ---- evaluation block: rows in [t, t_new), then the rate at the new state
            done = t1 - t_new <= tiny
            failed = False
            while True:
                row = r_next < nrec and t0 + r_next * dt < t_new - tiny or \
                    (r_next == 0 and nrec > 0)
                s_row = (t0 + r_next * dt - t) / hs
                if row:
                    _dense(xb, Q, s_row, R.fx)
                    if signals:
                        st[EVALUATIONS] += 1
                        if tracked:                 # a row: the clips as the model has them
                            _clip_limits(P.exc, R, R.clo, R.chi)
                        _stage(S, P, seg, R.fx, R.F[0], W, R, lin)
                        if tracked:
                            _clip_modes(P.exc, R, mode)
                        reuse = False               # the work arrays hold the row's now
                    else:
                        for j in range(nx):         # as the stage would hold it
                            R.fx[j] = min(max(R.fx[j], lo[j]), hi[j])
                else:
                    for j in range(nx):             # the new state, held within its limits
                        xn[j] = min(max(xn[j], lo[j]), hi[j])
                    if reuse:                       # the clips' check evaluated it (13.14)
                        _copy(R.f0, R.fl)
                    else:
                        st[EVALUATIONS] += 1
                        if _stage(S, P, seg, xn, R.f0, W, R, lin) < 0:
                            failed = True
                    reuse = False
                if quad and not row and not failed:
                    if M.qset[b] == 0:              # t = 0: the references of the integrands
                        for i in range(nmac):
                            qref[i, 0] = R.xs[machines.NS * i + machines.DELTA]
                            qref[i, 1] = R.sig[i, VT]
                            qref[i, 2] = R.sig[i, PE]
                            for c in range(NQ):
                                qsum[i, c] = 0.0
                        M.qset[b] = 1
                    elif t_new > t:                 # the step just taken, eq (13.11)
                        for i in range(nmac):
                            for c in range(NQ):
                                qsum[i, c] += _integral(s_end, hs, i, c, R.G0, R.G,
                                                        s_end >= 1.0)
                    _integrand(t_new, R.xs, R.sig, qref, R.G0)
                if lin is None and (row or (done and record_end)):
                    k_row = k0 + (r_next if row else nrec)
                    if signals:
                        _row(k_row, b, S, P, net, W, R, O)
                    else:
                        _row_states(k_row, b, R.fx if row else xn, S, P, R, O)
                    if quad:
                        _quad_row(O.quad[k_row, b], qsum, s_row if row else 0.0, hs, R.G0,
                                  R.G)
                if not row:
                    break
                r_next += 1
            _copy(xb, xn)
            t = t_new
            if failed:
                alive[b] = False
                status[b] = StatusCode.NETWORK_FAILED
                t_stop[b] = t
                break
            if t > t0:
                # the warm start follows accepted states only (a call without a step,
                # a row recorded at a stop, leaves it as the explicit methods do)
                _copy(R.first, W.Vr)
                if lin is None:
                    code = _check(xb, nmac, ref, weights, angle_limit)
                    if code != StatusCode.RUNNING:
                        alive[b] = False
                        status[b] = code
                        t_stop[b] = t
                        break
                sig = _limit_signature(xb, lo, hi)
                if sig != M.limits[b]:
                    M.limits[b] = sig
                    M.jac_ok[b] = 0                 # a limiter changed: a fresh Jacobian
                elif iters > 2 and rate > THETA:
                    M.jac_ok[b] = 0                 # slow convergence: a fresh Jacobian
                jac_new = False
                improve = False
                have_q = True
                h_old = hs
                factor = min(MAX_FACTOR, safety_factor(iters) *
                             (err ** -0.25 if err > 0.0 else MAX_FACTOR))
                if M.jac_ok[b] != 0 and 1.0 <= factor < 1.2:
                    factor = 1.0                    # keep the factorisation
                if hs == h or factor < 1.0:         # a step cut to end the interval
                    h = min(hs * factor, h_max)     # leaves the proposal as it was
            else:
                M.limits[b] = _limit_signature(xb, lo, hi)
            if done:
                break
            # ---- attempts of the next step, until one is accepted
            while True:
                hs = h                              # this step: h, cut to end at t1
                if t + 1.05 * hs > t1:
                    hs = t1 - t
                if M.jac_ok[b] == 0:
                    n_ev = _clip_jacobian(S, P, seg, xb, R.f0, M, b, W, R, lin, tracked)
                    st[JACOBIANS] += 1
                    if n_ev < 0:
                        alive[b] = False
                        status[b] = StatusCode.NETWORK_FAILED
                        t_stop[b] = t
                        break
                    st[EVALUATIONS] += n_ev
                    M.jac_ok[b] = 1
                    jac_new = True
                    h_lu = -1.0
                if hs != h_lu:
                    st[FACTORIZATIONS] += 1
                    if not _factor(J, hs, R, h_lu < 0.0):
                        h = 0.5 * hs
                        h_lu = -1.0
                        continue
                    h_lu = hs
                for j in range(nx):
                    R.scale[j] = atol + rtol * abs(xb[j])
                # starting guess: the last step's collocation polynomial, else zero
                for j in range(nx):
                    q1 = s_end * (Q[0, j] + s_end * (Q[1, j] + s_end * Q[2, j]))
                    for i in range(3):
                        sx = s_end + C[i] * hs / h_old
                        Z[i, j] = sx * (Q[0, j] + sx * (Q[1, j] + sx * Q[2, j])) - q1 \
                            if have_q else 0.0
                ok, iters, rate, n_ev = _newton(S, P, seg, xb, hs, newton_tol, W, R, lin, t,
                                                qref, quad)
                st[EVALUATIONS] += n_ev
                if not ok and hs <= H_MIN:
                    # the shortest step still fails: explicit Euler, a fresh Jacobian
                    for i in range(3):
                        for j in range(nx):
                            Z[i, j] = C[i] * hs * R.f0[j]
                        if quad:                    # the integrands: those at the start
                            for q in range(nmac):
                                for c in range(NQ):
                                    R.G[i, q, c] = R.G0[q, c]
                    st[FORCED] += 1
                    M.jac_ok[b] = 0
                    err = 1.0 / 16.0
                    break
                if not ok:
                    if not jac_new and rate < 1.0:
                        M.jac_ok[b] = 0             # slow convergence: a fresh Jacobian
                    h = max(0.5 * hs, H_MIN)
                    st[REJECTED] += 1
                    improve = True
                    have_q = False
                    if h < 1e-12 * max(1.0, span):
                        alive[b] = False
                        status[b] = StatusCode.DIVERGED
                        t_stop[b] = t
                        break
                    continue
                for j in range(nx):
                    xn[j] = xb[j] + Z[2, j]
                    R.scale[j] = atol + rtol * max(abs(xb[j]), abs(xn[j]))
                err, n_ev = _error(S, P, seg, xb, hs, improve, W, R, lin)
                st[EVALUATIONS] += n_ev
                if hs <= H_MIN and (err > 1.0 or not np.isfinite(err)):
                    st[FORCED] += 1                 # the shortest step: taken as it is
                    M.jac_ok[b] = 0
                    err = 1.0
                    break
                if err > 1.0 or not np.isfinite(err):
                    factor = MIN_FACTOR if not np.isfinite(err) else \
                        max(MIN_FACTOR, safety_factor(iters) * err ** -0.25)
                    h = max(hs * factor, H_MIN)
                    st[REJECTED] += 1
                    improve = True
                    have_q = False
                    if not jac_new and iters > 2:
                        M.jac_ok[b] = 0             # a rejected step: a fresh Jacobian
                    continue
                break
            if not alive[b]:
                break
            # accepted: the step's collocation polynomial; the new state is in xn
            for k in range(3):
                for j in range(nx):
                    Q[k, j] = P_DENSE[k, 0] * Z[0, j] + P_DENSE[k, 1] * Z[1, j] + \
                        P_DENSE[k, 2] * Z[2, j]
            # _error and _newton leave xn as scratch: the new state again
            for j in range(nx):
                xn[j] = xb[j] + Z[2, j]
            st[STEPS] += 1
            t_new = t + hs if t1 - (t + hs) > tiny else t1
            s_end = 1.0
            if tracked:
                # a clip's switching inside the step: the step ends there (eq (13.14))
                st[EVALUATIONS] += 1
                if _clip_stage(S, P, seg, xn, R.fl, W, R, lin, R.cneg, R.cpos, R.gb) < 0:
                    alive[b] = False
                    status[b] = StatusCode.NETWORK_FAILED
                    t_stop[b] = t
                    break
                crossed = False
                for c in range(R.clip_exc.size):
                    if R.on[c] and _switching(mode[c], R.gb[c], R.clo[c], R.chi[c]) > 0.0:
                        crossed = True
                if crossed:
                    s_end, n_ev = _locate(S, P, seg, xb, Q, hs, W, R, lin, mode, arg)
                    st[EVALUATIONS] += n_ev
                    if s_end < 0.0:
                        alive[b] = False
                        status[b] = StatusCode.NETWORK_FAILED
                        t_stop[b] = t
                        break
                    t_sw = t + s_end * hs if s_end < 1.0 else t_new
                    for c in range(R.clip_exc.size):
                        if R.on[c] and _switching(mode[c], R.gb[c], R.clo[c], R.chi[c]) > 0.0:
                            st[SWITCHES] += 1
                            if t_sw - M.switched[b, c] < H_DWELL:
                                mode[c] = CHATTER   # switching again at once, eq (13.15)
                            elif mode[c] != LINEAR:
                                mode[c] = LINEAR
                            else:
                                mode[c] = _mode_of(R.gb[c], R.clo[c], R.chi[c])
                            M.switched[b, c] = t_sw
                    if s_end < 1.0:
                        _dense(xb, Q, s_end, xn)
                        t_new = t + s_end * hs
                    improve = True
                relinearise = crossed
                for c in range(R.clip_exc.size):
                    if R.on[c] and mode[c] == CHATTER:
                        side = _mode_of(R.gb[c], R.clo[c], R.chi[c])
                        if side != _mode_of(arg[c], R.clo[c], R.chi[c]):
                            M.switched[b, c] = t_new    # it chatters on
                            relinearise = True
                        elif t_new - M.switched[b, c] >= H_DWELL:
                            mode[c] = side          # quiet again: tracked, eq (13.15)
                            relinearise = True
                    arg[c] = R.gb[c]
                if relinearise and M.jac_ok[b] != 0:    # the new modes' Jacobian, (13.13)
                    _mode_jacobian(M.jac_lin[b], J, M.garg[b], M.gefd[b], mode, arg, R)
                    h_lu = -1.0
                _clip_modes(P.exc, R, mode)
                # the check's evaluation is the new state's rate where it ended the step
                # and every tracked clip is on its band (whose limits it was taken with)
                reuse = s_end >= 1.0
                for c in range(R.clip_exc.size):
                    if R.on[c] and mode[c] != LINEAR:
                        reuse = False
        if tracked:
            _clip_limits(P.exc, R, R.clo, R.chi)    # the element's own limits again
        M.h[b] = h
        M.poly_h[b] = h_old if have_q else 0.0
        M.poly_s[b] = s_end
        for k in range(3):
            for j in range(nx):
                M.poly[b, k, j] = Q[k, j]
        for j in range(R.first.size):
            vr[b, j] = R.first[j]


@njit(cache=True, _nrt=False)
def safety_factor(iters: int) -> float:
    """The safety factor s of eq (13.9) for a step whose Newton took ``iters`` iterations
    (docs/theory.md eq (13.9))."""
    return 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + iters)


def clip_sites(system) -> np.ndarray:
    """The exciters whose clipped field voltage the method tracks as switchings
    (docs/theory.md §13.3a): PST's simple exciter (smpexc; per element only where
    T_A = 0 and the limits are finite, decided in the step loop) on a machine whose field
    voltage no controller drives (output mode A replaces E_fd, and the clip with it)."""
    from synergrid.engine.controllers import DEST_FIELD

    driven = {int(r[1]) for r in system.ctl.route if r[0] == DEST_FIELD}
    types = system.exc_p[:, :, exciters.TYPE]
    return np.array([k for k in range(system.exc_mac.size)
                     if np.any(types[:, k] == exciters.SMPEXC)
                     and int(system.exc_mac[k]) not in driven], dtype=np.int64)


def scratch(system, tol: Tolerances, clips: np.ndarray | None = None,
            signals: bool = True) -> Scratch:
    """One thread's scratch arrays for ``system``, with the tolerances ``tol``, the
    tracked clips ``clips`` (:func:`clip_sites`; None: none) and whether the rows record
    the stage's signals (``signals``; False: states and integrals only, no evaluation)."""
    nx = system.n_states
    clips = np.zeros(0, np.int64) if clips is None else clips
    nc = clips.size
    return Scratch(Z=np.zeros((3, nx)), Wt=np.zeros((3, nx)), F=np.zeros((3, nx)),
                   Q=np.zeros((3, nx)), f0=np.zeros(nx), fx=np.zeros(nx), xs=np.zeros(nx),
                   xn=np.zeros(nx), err=np.zeros(nx), scale=np.ones(nx), dr=np.zeros(nx),
                   dc=np.zeros(nx, dtype=np.complex128), LR=np.zeros((nx, nx)),
                   LC=np.zeros((nx, nx), dtype=np.complex128), pr=np.zeros(nx, np.int64),
                   pc=np.zeros(nx, np.int64), cols=np.zeros(nx, np.int64),
                   ptr_r=np.zeros((2, nx + 1), np.int64), idx_r=np.zeros((2, nx * nx), np.int64),
                   ptr_c=np.zeros((2, nx + 1), np.int64), idx_c=np.zeros((2, nx * nx), np.int64),
                   sig=np.zeros((system.models.size, NSIG)),
                   vs=np.zeros(system.pss_mac.size), hold=np.zeros(system.pss_mac.size),
                   first=np.zeros(system.retained.size, dtype=np.complex128),
                   live=np.array(["unused" not in n for n in system.state_names()]),
                   tol=tol,
                   order=elimination_order(system), act=np.zeros(nx, np.int64),
                   active=np.zeros(1, np.int64), tr=np.zeros(nx),
                   tc=np.zeros(nx, dtype=np.complex128),
                   G=np.zeros((3, system.models.size, NQ)), G0=np.zeros((system.models.size, NQ)),
                   clip_exc=clips, clip_mac=system.exc_mac[clips].astype(np.int64),
                   clo=np.zeros(nc), chi=np.zeros(nc), on=np.zeros(nc, dtype=bool),
                   cneg=np.full(nc, -np.inf), cpos=np.full(nc, np.inf), cv=np.zeros(nc),
                   ga=np.zeros(nc), gb=np.zeros(nc), gm=np.zeros(nc), fa=np.zeros(nc),
                   fb=np.zeros(nc), fl=np.zeros(nx), signals=bool(signals),
                   nan_ind=np.full((system.ind_bus.size, 3), np.nan),
                   nan_ctl=np.full((len(system.controllers), 2), np.nan))


def elimination_order(system) -> np.ndarray:
    """The LUs' order of the states: every device state (exciters, PSSs, governors,
    controllers, SVCs, induction machines) before the machines' own states.  A device
    state is coupled to its own machine's states only, while the machine states are coupled
    to each other through the network: eliminating the device states first keeps the
    factors sparse (the dense part is the machine states' block)."""
    n_mac = system.models.size * machines.NS
    return np.r_[np.arange(n_mac, system.n_states), np.arange(n_mac)].astype(np.int64)


def check_tolerances(rtol, atol, h_max) -> Tolerances:
    """The tolerances checked (positive, finite; ``h_max`` None: no limit)."""
    rtol = DEFAULT_RTOL if rtol is None else rtol
    atol = DEFAULT_ATOL if atol is None else atol
    h_max = np.inf if h_max is None else h_max
    for name, v in (("rtol", rtol), ("atol", atol), ("h_max", h_max)):
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not v > 0 \
                or (name != "h_max" and not np.isfinite(v)):
            raise SimulationError(f"method radau: {name} must be a positive number, got {v!r}")
    if rtol < 1e-12:
        raise SimulationError(f"method radau: rtol = {rtol:g} is below 1e-12, beyond what "
                              "the stage's rounding allows")
    return Tolerances(float(rtol), float(atol), float(h_max))


class RadauStepper:
    """The radau method over a batch: every element's :class:`Memory`, the tolerances and
    one :class:`Scratch` per thread of ``stepper`` (a
    :class:`~synergrid.simulate.threads.BatchStepper`)."""

    def __init__(self, system, stepper, tol: Tolerances, signals: bool = True):
        if system.pst_compat:
            raise SimulationError("method radau integrates the physical formulation; build "
                                  "the system without pst_compat")
        self.tol = tol
        clips = clip_sites(system)
        self.memory = Memory.empty(system.batch_size, system.n_states, system.models.size,
                                   clips.size)
        self._stepper = stepper
        self._scratch = [scratch(system, tol, clips, signals) for _ in range(stepper.threads)]

    def run(self, S, A, seg, ctl, state, O) -> None:
        """What ``BatchStepper.run`` does for the explicit methods, by this method (see
        :func:`_advance`; ``ctl.k0 < 0``: nothing recorded)."""

        def advance(i: int, lo: int, hi: int) -> None:
            _advance(S, A, seg, ctl, state, self._stepper.work(i), lo, hi, O, self.memory,
                     self._scratch[i], None)

        self._stepper.each(advance, state.alive)

    def invalidate(self, changed: np.ndarray) -> None:
        """New parameters for the elements ``changed`` (a (B,) mask): each takes a fresh
        Jacobian and sets its clips' modes from its state at the next call."""
        self.memory.jac_ok[changed] = 0
        self.memory.mode_set[changed] = 0

    def stats(self) -> dict:
        """Per element: steps, rejected steps, Jacobian and stage evaluations, forced steps
        and clip switchings (:data:`STATS`)."""
        return {name: self.memory.stats[:, j].copy() for j, name in enumerate(STATS)}


def linear_run(system, A: np.ndarray, x0: np.ndarray, t_end: float, *, h: float | None = None,
               rtol: float = DEFAULT_RTOL, atol: float = DEFAULT_ATOL) -> tuple:
    """dx/dt = A x from ``x0`` over [0, ``t_end``] by the method's own compiled step loop
    (the ``lin`` path of :func:`_advance`; ``system`` only supplies argument types and
    must have ``A.shape[0]`` states): with ``h`` every step is ``h`` long (no error
    control: the tolerances are made loose), else the error control of ``rtol``, ``atol``
    chooses them.  Returns (x(t_end), the stats row of :data:`STATS`)."""
    from synergrid.engine.protocol import AngleReference, Outputs
    from synergrid.network.topology import Topology

    nx = system.n_states
    A = np.ascontiguousarray(A, dtype=float)
    if A.shape != (nx, nx):
        raise SimulationError(f"linear_run: A must be {nx} x {nx} for this system")
    x = np.array(x0, dtype=float).reshape(1, nx)
    M = Memory.empty(1, nx)
    if h is not None:
        M.h[:] = h
        tol = Tolerances(1e12, 1e12, float(h))
    else:
        tol = Tolerances(float(rtol), float(atol), np.inf)
    from synergrid.engine.protocol import BatchState, SegmentData, StepControl

    net = system.network(Topology()).arrays()
    dpm = np.zeros(system.models.size)
    ctl = StepControl.make(method=3, h=float(t_end), nsteps=1, t0=0.0, k0=-1,
                           fresh_first=h is None, compat=False, compat_hold=False,
                           record_end=False, reference=AngleReference.of(system),
                           angle_limit=np.pi)
    state = BatchState(x=x, vr=np.zeros((1, system.retained.size), complex),
                       alive=np.ones(1, dtype=bool), status=np.zeros(1, np.int64),
                       t_stop=np.full(1, np.nan), vs_hold=np.zeros((1, system.pss_mac.size)))
    _advance(system.static(), system.batch_arrays(),
             SegmentData(net=net, net_next=net, dpm=dpm, dpm_next=dpm), ctl, state,
             system.work_arrays(), 0, 1, Outputs.empty(system, 1, voltages=False), M,
             scratch(system, tol)._replace(live=np.ones(nx, dtype=bool),
                                           order=np.arange(nx, dtype=np.int64)), A)
    return x[0], M.stats[0].copy()
