"""The network reduced onto the sources and the retained buses, once per topology.

Sources are Norton equivalents: internal node ``i`` (voltage ``E_i``, system frame) is tied
to its terminal bus through ``y_i = 1/(r_a + j x_net)`` (system base); synchronous
machines and induction motors are both sources.  Loads are constant admittances, the
load-flow generation at buses without a machine is a negative admittance (as PST's
``red_ybus``).  Buses with devices that are not admittances (constant-power and
constant-current loads, SVCs) are *retained*; every other bus is eliminated (Kron
reduction), which gives

    I   = Y11 E + Y12 V_r,          (currents the sources inject into the network)
    I_r = Y21 E + Y22 V_r,          (currents the retained-bus devices inject)
    V_bus = R1 E + R2 V_r,

(docs/models.md, eq. N-1).  With no retained bus this is ``I = Y_red E``.  The matrices
are dense and shared by every batch element of a run; :class:`ReducedNetwork` is built
once per :class:`Topology` (the cache key).  The per-stage work is jitted, without
reference counting (docs/performance.md):
:func:`solve_currents` (no retained bus) and :func:`solve_network` (retained buses: a
small Newton iteration on their voltages); both solve the saliency correction of salient
machines exactly (eq. N-2).

Two solves.  The dense reduced matrices cost n^2 per stage (n sources) and R1 costs
nbus n per recorded row, whatever the sparsity of the grid; at a few hundred machines
that dominates a step.  A network without retained buses can instead be solved with every
bus kept: the bus admittance matrix plus the sources' Norton admittances is factorised
once per topology (SuperLU, a fill-reducing symmetric ordering, diagonal pivots), and each
stage injects y_i E_i at the sources' buses and runs one forward and one backward sweep
(:func:`solve_sparse`), about nnz(L + U) work, near-linear in the buses of a real grid.
Both give the same currents and bus voltages to rounding; ``solve="auto"`` takes the one
:func:`prefer_sparse` counts cheaper (docs/performance.md, "Dense or sparse").

Switching (physical default): a line out is removed (a part of the network it leaves
without a source is de-energised: its buses are held at V = 0); a bolted fault grounds its bus
(the bus is eliminated with V = 0 exactly, rather than approximated by a large shunt); a
fault with impedance Zf adds 1/Zf; a stub fault re-connects the open end of the line
to a dummy bus that carries the fault; a load step adds ``conj(dS)/|V0|^2``.

``pst_compat=True`` reproduces PST's ``y_switch`` instead: a fault sets the bus shunt
susceptance to -1e7 pu (replacing the bus's own B), an opened line keeps its charging
and gets x = 1e7 pu, and the stub is a copy of the line from a new dummy bus to the far
end (tap at the dummy end, no phase shift).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from synergrid._jitcache import guard, kernel
from synergrid.case.model import Case
from synergrid.errors import SimulationError
from synergrid.network.topology import Topology
from synergrid.network.ybus import BusIndex, ybus

#: PST's fault shunt susceptance (pu) and the reactance of an opened line (pu).
PST_FAULT_B = -1.0e7
PST_OPEN_X = 1.0e7


class SparseFactors(NamedTuple):
    """The LU factors of the bus admittance matrix with the sources' Norton admittances,
    every bus kept (nbus x nbus, grounded buses as identity rows), and what the sparse
    solve needs with them (``Network.lu``; n sources, s salient ones), in the
    column-compressed form of :func:`lu_solve`:

    - ``Lp``, ``Li``, ``Lx``: L below its unit diagonal (row indices are buses).
    - ``Up``, ``Ui``, ``Ux``: U above its diagonal (row indices are buses).
    - ``Ud``: 1 / U's diagonal, by elimination step.
    - ``order``: the bus eliminated at each step.
    - ``skip``: (nbus,) bool by elimination step, the columns of U the sources' currents
      do not need (no source below them in the elimination tree; all False with salient
      sources): :func:`solve_sparse` leaves them, and the bus voltages are completed
      only where they are recorded (:func:`lu_solve`, ``mode`` 2).
    - ``src_bus``, ``src_y``: each source's bus row and Norton admittance (system base).
    - ``Ys``: (n, s), ``Rs``: (nbus, s), row-major: the salient sources' columns of Y11
      and R1; ``Yc``: their column numbers in ``Ys``.
    """

    Lp: np.ndarray
    Li: np.ndarray
    Lx: np.ndarray
    Up: np.ndarray
    Ui: np.ndarray
    Ux: np.ndarray
    Ud: np.ndarray
    order: np.ndarray
    skip: np.ndarray
    src_bus: np.ndarray
    src_y: np.ndarray
    Ys: np.ndarray
    Rs: np.ndarray
    Yc: np.ndarray


class Network(NamedTuple):
    """The matrices of one reduced network that the compiled stage reads (eq. N-1), by name;
    the fields are the :class:`ReducedNetwork` attributes of the same names (n sources,
    m retained buses, nbus buses).

    - ``Y``: Y11, (n, n) complex, system base: source currents from source emfs.
    - ``Y12``: (n, m) complex: source currents from retained-bus voltages.
    - ``Y21``: (m, n) complex: retained-bus injections from source emfs.
    - ``Y22``: (m, m) complex: retained-bus injections from retained-bus voltages.
    - ``R``: R1, (nbus, n) complex: bus voltages from source emfs.
    - ``R2``: (nbus, m) complex: bus voltages from retained-bus voltages.
    - ``fixed``: (m,) bool: retained buses held at zero voltage (bolted faults).

    ``Y12``, ``Y21``, ``Y22``, ``R2`` and ``fixed`` are None where there are no retained
    buses (m = 0): the compiled code that reads them tests ``is None`` (the retained-bus
    solve is not compiled then anyway), so that a network without retained buses is not
    passed, stage after stage, as five empty arrays (docs/performance.md).

    - ``sparse``: bool, the network is solved by its sparse factors ``lu`` (module
      docstring, "Two solves") instead of the matrices above.
    - ``grounded``: (nbus,) bool, buses held at zero voltage.
    - ``lu``: :class:`SparseFactors`, the factors of the retained network, or None.

    The choice of solve is a type, made before anything is compiled: a dense network's
    ``lu`` is None (:meth:`ReducedNetwork.arrays`), and the compiled callers that take
    ``lu`` as an argument prune their ``lu is None`` branches, so that a run on dense
    networks neither compiles nor tests anything of the sparse solve.  A run that mixes
    both solves (its networks share one numba type) gives its dense networks empty
    factors instead (``arrays(factors=True)``), and the flag ``sparse`` decides at run
    time; for that, a sparse network carries the dense fields empty, its ``Y`` and ``R``
    as column-major (2, 2) zeros (an empty matrix is typed row-major by numba).
    """

    Y: np.ndarray
    Y12: np.ndarray | None
    Y21: np.ndarray | None
    Y22: np.ndarray | None
    R: np.ndarray
    R2: np.ndarray | None
    fixed: np.ndarray | None
    sparse: bool
    grounded: np.ndarray
    lu: SparseFactors | None


_DENSE_FIELDS = ("Y", "Y12", "Y21", "Y22", "R", "R2", "fixed")
#: The fields of :class:`Network` that couple the retained buses (None without them).
_RETAINED_FIELDS = ("Y12", "Y21", "Y22", "R2", "fixed")
_I0, _C0 = np.zeros(0, np.int64), np.zeros(0, complex)
_NO_FACTORS = SparseFactors(Lp=_I0, Li=_I0, Lx=_C0, Up=_I0, Ui=_I0, Ux=_C0, Ud=_C0,
                            order=_I0, skip=np.zeros(0, dtype=bool), src_bus=_I0, src_y=_C0,
                            Ys=np.zeros((0, 0), complex), Rs=np.zeros((0, 0), complex),
                            Yc=_I0)
#: The dense matrices a sparse network carries in place of Y and R (:class:`Network`).
_NO_MATRIX = np.asfortranarray(np.zeros((2, 2), complex))


@dataclass(frozen=True)
class ReducedNetwork:
    """The network of one topology reduced onto the sources and the retained buses (eq. N-1).

    ``Y`` is ``Y11`` (n x n, n sources), ``R`` is ``R1`` (nbus x n); ``Y12`` (n x m),
    ``Y21`` (m x n), ``Y22`` (m x m) and ``R2`` (nbus x m) couple the m retained buses.
    ``grounded`` flags buses held at zero voltage (bolted faults); their rows of ``R``
    and ``R2`` are zero.  ``fixed`` flags retained buses that are grounded: their voltage
    is zero and their rows and columns of the coupling matrices are zero, except
    ``Y22[k, k] = 1``.  Buses are in ``case.bus`` row order, sources in the order given.
    ``Y``, ``Y12``, ``R`` and ``R2`` are stored column-major, for the compiled products
    (:func:`add_columns`).
    """

    topology: Topology
    Y: np.ndarray
    R: np.ndarray
    grounded: np.ndarray
    Y12: np.ndarray
    Y21: np.ndarray
    Y22: np.ndarray
    R2: np.ndarray
    fixed: np.ndarray
    sparse: SparseFactors | None = None

    @property
    def solve(self) -> str:
        """``"sparse"`` or ``"dense"``: how the compiled stage solves this network."""
        return "dense" if self.sparse is None else "sparse"

    def arrays(self, factors: bool = False) -> Network:
        """The matrices the compiled stage reads (:class:`Network`).  A dense network's
        ``lu`` is None, or with ``factors`` empty :class:`SparseFactors`: the type of a
        sparse network, for a run whose networks mix both solves."""
        if self.sparse is not None:
            lu = self.sparse
        else:
            lu = _NO_FACTORS if factors else None
        retained = self.fixed.size > 0
        return Network(**{name: getattr(self, name) if retained or name not in _RETAINED_FIELDS
                          else None for name in _DENSE_FIELDS},
                       sparse=self.sparse is not None, grounded=self.grounded, lu=lu)


def reduce_network(case: Case, topology: Topology, load_admittance: np.ndarray,
                   source_bus: np.ndarray, source_y: np.ndarray, v0: np.ndarray,
                   pst_compat: bool = False,
                   pst_ghosts: tuple[tuple[int, int], ...] = (),
                   retained: np.ndarray | None = None, solve: str = "dense",
                   salient: np.ndarray | None = None) -> ReducedNetwork:
    """Build and factorise the network of ``topology`` and reduce it onto the sources
    and the ``retained`` buses (0-based bus rows; none by default).

    ``solve`` picks how the compiled stage solves it (module docstring, "Two solves"):
    ``"dense"`` (the reduced matrices), ``"sparse"`` (the LU factors of the retained
    network, every bus kept; no retained buses allowed) or ``"auto"`` (the cheaper by
    :func:`prefer_sparse`, dense whenever there are retained buses).  ``salient``: the
    source rows with a saliency correction (the sparse solve keeps their columns of the
    reduced matrix).

    ``load_admittance`` (nbus, complex) is the constant admittance of loads and negative
    generation, ``source_bus`` the 0-based bus row of each source, ``source_y`` its
    Norton admittance (system base), ``v0`` the pre-disturbance |V| (for load steps).
    ``pst_ghosts`` (pst_compat only): ``(line row, opened bus)`` of lines that carried a
    stub fault earlier and are now out: PST keeps their stub copy (x = 1e7, charging
    still connected at the far end) for the rest of the run.
    """
    index = BusIndex.of(case)
    nbus = len(index)
    bus = case.bus.array.copy()
    line = case.line.array.copy()
    shunt = np.asarray(load_admittance, dtype=complex).copy()
    grounded: list[int] = []
    removed: list[int] = []
    new_bus: list[np.ndarray] = []
    new_line: list[np.ndarray] = []
    new_shunt: list[complex] = []
    top_number = int(np.max(index.numbers)) if nbus else 0

    def fault(pos: int | None, zf: complex) -> None:
        """A shunt fault at an existing bus (``pos``) or at the newest dummy bus (None)."""
        if pst_compat and zf == 0:
            if pos is None:
                new_bus[-1][8] = PST_FAULT_B
            else:
                bus[pos, 8] = PST_FAULT_B
        elif zf == 0:
            grounded.append(nbus + len(new_bus) - 1 if pos is None else pos)
        elif pos is None:
            new_shunt[-1] += 1.0 / zf
        else:
            shunt[pos] += 1.0 / zf

    for number, zf in topology.bus_faults:
        fault(_bus_row(index, number, "fault"), zf)
    for k, (row, opened, zf) in enumerate(topology.stub_faults):
        _check_row(case, row)
        f, t = int(line[row, 0]), int(line[row, 1])
        if opened not in (f, t):
            raise SimulationError(f"bus {opened} is not an end of line {f}-{t} (row {row})")
        far = t if opened == f else f
        dummy = top_number + 10 * (k + 1)
        b = np.zeros(bus.shape[1])
        b[0], b[1], b[9] = dummy, 1.0, 3
        new_bus.append(b)
        new_shunt.append(0j)
        stub = line[row].copy()
        if pst_compat:
            stub[0], stub[1] = dummy, far
            stub[6:] = 0.0
            line[row, 3] = PST_OPEN_X
        else:
            stub[0 if opened == f else 1] = dummy
            removed.append(row)
        new_line.append(stub)
        fault(None, zf)
    for k, (row, opened) in enumerate(pst_ghosts):
        f, t = int(line[row, 0]), int(line[row, 1])
        b = np.zeros(bus.shape[1])
        b[0], b[1], b[9] = top_number + 10 * (len(topology.stub_faults) + k + 1), 1.0, 3
        new_bus.append(b)
        new_shunt.append(0j)
        stub = line[row].copy()
        stub[0], stub[1] = b[0], (t if opened == f else f)
        stub[3] = PST_OPEN_X
        stub[6:] = 0.0
        new_line.append(stub)
    for row in sorted(topology.lines_out):
        _check_row(case, row)
        if pst_compat:
            line[row, 3] = PST_OPEN_X
        else:
            removed.append(row)
    for number, ds in topology.load_steps:
        pos = _bus_row(index, number, "load step")
        shunt[pos] += np.conj(ds) / v0[pos] ** 2
    if new_bus:
        bus = np.vstack([bus] + new_bus)
        line = np.vstack([line] + new_line)
        shunt = np.concatenate([shunt, np.array(new_shunt)])
    net = Case(name=case.name, tables={"bus": bus, "line": line}, basmva=case.basmva,
               sys_freq=case.sys_freq)
    Ybus = ybus(net, lines_out=removed, extra_shunts=shunt).tocsc()
    n_all = bus.shape[0]
    grounded += _dead_buses(Ybus, source_bus).tolist()
    n_src = source_bus.size
    ys = np.asarray(source_y, dtype=complex)
    ret = np.zeros(0, dtype=np.int64) if retained is None else np.asarray(retained, np.int64)
    m = ret.size
    inc = _incidence(source_bus, ys, n_all, n_src).tocsr()
    Ybus = (Ybus + inc @ _incidence(source_bus, np.ones(n_src), n_all, n_src).T).tocsr()
    is_ground = np.zeros(n_all, dtype=bool)
    is_ground[grounded] = True
    if solve not in SOLVES:
        raise SimulationError(f"network solve must be one of {', '.join(SOLVES)}, not {solve!r}")
    if solve != "dense" and m == 0:
        sal = np.zeros(0, np.int64) if salient is None else np.asarray(salient, np.int64)
        lu = _factor_retained(Ybus, is_ground, nbus, topology, case)
        if lu is not None and (solve == "sparse" or prefer_sparse(
                n_src, nbus, lu.L.nnz + lu.U.nnz - nbus, sal.size)):
            net = _sparse_network(lu, source_bus, ys, is_ground[:nbus], sal)
            return replace(net, topology=topology)
        if solve == "sparse":
            raise SimulationError(f"the network of '{topology.describe(case)}' has no "
                                  "symmetric-pivot factorisation; use the dense solve")
    elif solve == "sparse":
        raise SimulationError("the sparse network solve keeps no retained buses (non-conforming "
                              "loads, SVCs): use the dense solve")
    fixed = is_ground[ret]
    live = ret[~fixed]
    elim = np.ones(n_all, dtype=bool)
    elim[grounded] = False
    elim[ret] = False
    O = np.flatnonzero(elim)
    Y_O = Ybus[O]
    rhs = inc[O].toarray()
    if m:
        rhs = np.hstack([rhs, -Y_O[:, live].toarray()])
    try:
        X = _solve_columns(spla.splu(Y_O[:, O].tocsc()), rhs) if O.size else rhs
    except RuntimeError as exc:
        raise SimulationError(f"the network of '{topology.describe(case)}' is singular "
                              f"(an island without a source or load?): {exc}") from None
    free = np.flatnonzero(~fixed)
    R1 = np.zeros((n_all, n_src), dtype=complex)
    R2 = np.zeros((n_all, m), dtype=complex)
    R1[O] = X[:, :n_src]
    Y21 = np.zeros((m, n_src), dtype=complex)
    Y22 = np.zeros((m, m), dtype=complex)
    if m:
        R2[np.ix_(O, free)] = X[:, n_src:]
        R2[live, free] = 1.0
        Y_K = Ybus[live]
        Y_KO = Y_K[:, O]
        Y21[free] = Y_KO @ R1[O] - inc[live].toarray()
        Y22[np.ix_(free, free)] = Y_K[:, live].toarray() + Y_KO @ R2[np.ix_(O, free)]
        Y22[np.flatnonzero(fixed), np.flatnonzero(fixed)] = 1.0
    Y11 = np.diag(ys) - ys[:, None] * R1[source_bus]
    Y12 = -ys[:, None] * R2[source_bus]
    g = np.zeros(nbus, dtype=bool)
    g[[i for i in grounded if i < nbus]] = True
    if not all(np.all(np.isfinite(a)) for a in (Y11, Y12, Y21, Y22)):
        raise SimulationError(f"the network of '{topology.describe(case)}' could not be reduced")
    c, f = np.ascontiguousarray, np.asfortranarray
    return ReducedNetwork(topology=topology, Y=f(Y11), R=f(R1[:nbus]), grounded=g, Y12=f(Y12),
                          Y21=c(Y21), Y22=c(Y22), R2=f(R2[:nbus]), fixed=fixed)


#: The network solves :func:`reduce_network` offers.
SOLVES = ("auto", "dense", "sparse")
#: How many times slower one complex multiply-add of the sparse triangular solves runs
#: than one of the dense column sweeps (indexed against contiguous, vectorised access),
#: measured once on this machine across 9 to 10,000 buses (benchmarks/bench_scale.py
#: prints both costs per step; docs/performance.md, "Dense or sparse").
SPARSE_WEIGHT = 5.0


def prefer_sparse(n_src: int, nbus: int, nnz_lu: int, n_salient: int) -> bool:
    """The rule of ``solve="auto"``: whether the sparse solve of the retained network costs
    less per RK4 step than the dense reduced network (docs/performance.md, "Dense or
    sparse").

    Counted in complex multiply-adds per step (four stages and one recorded row of bus
    voltages): dense ``4 (n^2 + n s) + nbus n`` (Y11 E per stage, R1 E per row); sparse
    ``4 (nnz(L + U) + nbus + 2 n + s (n + nbus)) + nbus`` (the two triangular solves, the
    injections and currents, the salient columns), weighted by :data:`SPARSE_WEIGHT`.
    """
    n, s = n_src, n_salient
    dense = 4 * (n * n + n * s) + nbus * n
    sparse = 4 * (nnz_lu + nbus + 2 * n + s * (n + nbus)) + nbus
    return SPARSE_WEIGHT * sparse < dense


def _factor_retained(Ybus: sp.csr_matrix, is_ground: np.ndarray, nbus: int,
                     topology: Topology, case: Case):
    """SuperLU factors of the retained network (every bus of the case kept, the sources'
    Norton admittances on the diagonal) with symmetric pivoting, or None when SuperLU had
    to pivot off the diagonal.  The dummy buses of stub faults are eliminated exactly
    (a Schur complement onto their neighbours); grounded buses become identity rows."""
    A = Ybus[:nbus][:, :nbus]
    live = nbus + np.flatnonzero(~is_ground[nbus:])
    if live.size:
        X = np.linalg.solve(Ybus[live][:, live].toarray(), Ybus[live][:, :nbus].toarray())
        A = A - Ybus[:nbus][:, live] @ sp.csr_matrix(X)
    g = is_ground[:nbus]
    keep = sp.diags((~g).astype(float))
    A = (keep @ A @ keep + sp.diags(g.astype(float))).tocsc()
    A.eliminate_zeros()
    try:
        lu = spla.splu(A, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                       options={"SymmetricMode": True})
    except RuntimeError as exc:
        raise SimulationError(f"the network of '{topology.describe(case)}' is singular "
                              f"(an island without a source or load?): {exc}") from None
    return lu if np.array_equal(lu.perm_r, lu.perm_c) else None


def _sparse_network(lu, source_bus: np.ndarray, ys: np.ndarray,
                    grounded: np.ndarray, sal: np.ndarray) -> ReducedNetwork:
    """The :class:`ReducedNetwork` of the sparse solve from the factors ``lu``."""
    nbus, n = grounded.size, source_bus.size
    order = np.argsort(lu.perm_r)
    L = sp.tril(lu.L, k=-1, format="csc")
    U = sp.triu(lu.U, k=1, format="csc")
    d = lu.U.diagonal()
    if not (np.allclose(lu.L.diagonal(), 1.0) and np.all(np.isfinite(1.0 / d))):
        raise SimulationError("the retained network could not be factorised (a zero pivot)")
    Ys = np.zeros((n, sal.size), dtype=complex)
    Rs = np.zeros((nbus, sal.size), dtype=complex)
    for b, j in enumerate(sal):
        rhs = np.zeros(nbus, dtype=complex)
        if not grounded[source_bus[j]]:
            rhs[source_bus[j]] = ys[j]
        Rs[:, b] = lu.solve(rhs)
        Ys[:, b] = -ys * Rs[source_bus, b]
        Ys[j, b] += ys[j]
    i64 = np.int64
    factors = SparseFactors(
        Lp=L.indptr.astype(i64), Li=order[L.indices].astype(i64), Lx=L.data.astype(complex),
        Up=U.indptr.astype(i64), Ui=order[U.indices].astype(i64), Ux=U.data.astype(complex),
        Ud=(1.0 / d).astype(complex), order=order.astype(i64),
        skip=_unneeded(lu, source_bus, grounded) if sal.size == 0 else np.zeros(nbus, bool),
        src_bus=np.asarray(source_bus, i64), src_y=np.asarray(ys, complex),
        Ys=np.ascontiguousarray(Ys), Rs=np.ascontiguousarray(Rs),
        Yc=np.arange(sal.size, dtype=i64))
    f = np.asfortranarray
    return ReducedNetwork(topology=None, Y=_NO_MATRIX, R=_NO_MATRIX, grounded=grounded,
                          Y12=f(np.zeros((n, 0), complex)), Y21=np.zeros((0, n), complex),
                          Y22=np.zeros((0, 0), complex), R2=f(np.zeros((nbus, 0), complex)),
                          fixed=np.zeros(0, dtype=bool), sparse=factors)


def _dead_buses(Ybus: sp.spmatrix, source_bus: np.ndarray) -> np.ndarray:
    """The buses of the parts of the network that the switching left without a source
    (a radial branch tripped): de-energised, they are held at zero voltage like a
    grounded bus (their loads drop; a part with no shunt at all would otherwise make the
    network singular)."""
    from scipy.sparse.csgraph import connected_components

    _, labels = connected_components(abs(Ybus) > 0, directed=False)
    return np.flatnonzero(~np.isin(labels, labels[np.asarray(source_bus, dtype=np.int64)]))


def _unneeded(lu, source_bus: np.ndarray, grounded: np.ndarray) -> np.ndarray:
    """By elimination step: True where no source bus lies at or below the step in the
    elimination tree of ``lu`` (the parent of step r is the first column j > r with
    U[r, j] != 0).  The backward sweep reaches a source's voltage only through its
    ancestors, so those columns alone give every source current."""
    U = lu.U.tocsc()
    n = U.shape[0]
    cols = np.repeat(np.arange(n), np.diff(U.indptr))
    above = U.indices < cols
    parent = np.full(n, n)
    np.minimum.at(parent, U.indices[above], cols[above])
    need = np.zeros(n, dtype=bool)
    for b in np.unique(source_bus[~grounded[source_bus]]):
        k = lu.perm_c[b]
        while k < n and not need[k]:
            need[k] = True
            k = parent[k]
    return ~need


def _incidence(rows: np.ndarray, values: np.ndarray, n_rows: int, n_cols: int) -> sp.csc_matrix:
    """The (n_rows x n_cols) matrix with ``values[j]`` at (``rows[j]``, j)."""
    return sp.csc_matrix((values, (rows, np.arange(n_cols))), shape=(n_rows, n_cols))


def _bus_row(index: BusIndex, number: int, what: str) -> int:
    if number not in index:
        raise SimulationError(f"{what} at bus {number}: there is no such bus")
    return index.position(number)


def _check_row(case: Case, row: int) -> None:
    if not 0 <= row < len(case.line):
        raise SimulationError(f"line row {row} does not exist (the case has {len(case.line)} "
                              "lines)")


def _solve_columns(lu, rhs: np.ndarray) -> np.ndarray:
    """``lu.solve(rhs)`` one column at a time: SciPy's SuperLU solves a block of complex
    right-hand sides several times slower than the same columns one by one (ACTIVSg2000,
    334 sources: 2.2 s against 0.31 s, benchmarks/bench_matpower.py)."""
    out = np.empty(rhs.shape, dtype=np.result_type(rhs, complex))
    for k in range(rhs.shape[1]):
        out[:, k] = lu.solve(np.ascontiguousarray(rhs[:, k]))
    return out


#: PST's switch of constant-power and constant-current loads to constant impedance (pu).
LOW_VOLTAGE = 0.5
#: PST's tolerance on the current mismatch of its non-conforming-load iteration (pu).
PST_NC_TOLERANCE = 1e-5
#: Newton iterations of :func:`solve_network` with PST's per-iterate low-voltage switch;
#: the same number again with the switch frozen, before the solution is declared failed.
NEWTON_ITERATIONS = 30


@kernel(_nrt=False)
def dense_solve(M: np.ndarray, rhs: np.ndarray, n: int) -> None:
    """Solve ``M[:n, :n] x = rhs[:n]`` in place (Gaussian elimination, partial pivoting);
    ``rhs`` receives x and ``M`` is overwritten."""
    for col in range(n):
        piv = col
        for r in range(col + 1, n):
            if abs(M[r, col]) > abs(M[piv, col]):
                piv = r
        if piv != col:
            for k in range(n):
                M[col, k], M[piv, k] = M[piv, k], M[col, k]
            rhs[col], rhs[piv] = rhs[piv], rhs[col]
        for r in range(col + 1, n):
            f = M[r, col] / M[col, col]
            for k in range(col, n):
                M[r, k] -= f * M[col, k]
            rhs[r] -= f * rhs[col]
    for r in range(n - 1, -1, -1):
        acc = rhs[r]
        for k in range(r + 1, n):
            acc -= M[r, k] * rhs[k]
        rhs[r] = acc / M[r, r]


@kernel(_nrt=False)
def add_columns(A: np.ndarray, v: np.ndarray, out: np.ndarray) -> None:
    """``out += A v``, one column of ``A`` at a time: each ``out[r]`` still receives its
    terms in column order (the rounding of a row-by-row sum), while the sweep down a
    column of a column-major ``A`` is a contiguous loop the compiler vectorises."""
    n, m = A.shape
    for j in range(m):
        vj = v[j]
        for r in range(n):
            out[r] += A[r, j] * vj


@guard(False)
def sparse_sources(lu, net: Network, E: np.ndarray, sal: np.ndarray, c: np.ndarray,
                   dirs: np.ndarray, I: np.ndarray, M: np.ndarray, rhs: np.ndarray,
                   V: np.ndarray) -> bool:
    """Source currents of a network without retained buses by its sparse solve
    (:func:`solve_sparse`, which also leaves the bus voltages in ``V``), where the network
    is a sparse one; False (nothing done) for a dense one, whose caller then solves with
    :func:`solve_currents`.  ``lu`` is ``net.lu``: None (a dense network) makes the call
    the constant False when the caller compiles (a ``_jitcache.guard``: the sparse solve
    is not compiled, and the dense path has no level of its own)."""
    if net.sparse:
        solve_sparse(net, E, sal, c, dirs, I, M, rhs, V)
        return True
    return False


@kernel(_nrt=False)
def solve_currents(Y: np.ndarray, E: np.ndarray, sal: np.ndarray, c: np.ndarray,
                   dirs: np.ndarray, I: np.ndarray, M: np.ndarray, rhs: np.ndarray) -> None:
    """Source currents ``I = Y_red E_eff`` with the exact saliency correction (eq. N-2).

    Salient source ``sal[k]`` has the extra d-axis emf ``c_k I_q,k`` (``c`` = x_qs - x_net,
    system base; ``dirs`` = exp(j(delta - pi/2)), the d-axis direction), which makes
    the network equations real-linear in the unknown I_q; they are solved here as a
    small dense system (:func:`_saliency`).  ``E`` is updated in place to ``E_eff`` (for
    bus voltages).
    """
    for i in range(E.size):
        I[i] = 0j
    add_columns(Y, E, I)
    _saliency(Y, sal, E, sal, c, dirs, I, M, rhs)


@kernel(_nrt=False)
def _saliency(Y: np.ndarray, cols: np.ndarray, E: np.ndarray, sal: np.ndarray, c: np.ndarray,
              dirs: np.ndarray, I: np.ndarray, M: np.ndarray, rhs: np.ndarray) -> None:
    """The saliency correction of :func:`solve_currents` on currents ``I`` = Y_red E:
    ``Y[:, cols[b]]`` is column ``sal[b]`` of Y_red.  ``rhs[b]`` receives the I_q of
    salient source ``sal[b]``; ``E`` and ``I`` are corrected in place (eq. N-2)."""
    s = sal.size
    if s == 0:
        return
    for a in range(s):
        ia = sal[a]
        back = dirs[ia].conjugate()
        rhs[a] = (I[ia] * back).imag
        for b in range(s):
            M[a, b] = (1.0 if a == b else 0.0) - \
                (back * Y[ia, cols[b]] * dirs[sal[b]]).imag * c[b]
    dense_solve(M, rhs, s)
    for b in range(s):
        ib = sal[b]
        extra = c[b] * rhs[b] * dirs[ib]
        E[ib] += extra
        for i in range(E.size):
            I[i] += Y[i, cols[b]] * extra


@kernel(_nrt=False)
def lu_solve(f: SparseFactors, V: np.ndarray, mode: int) -> None:
    """Solve ``A x = V`` in place with the sparse factors ``f`` (``Pr A Pc = L U``,
    ``Pr = Pc``): the forward sweep column by column of L, then the backward sweep of U,
    both indexed by bus (``f.order[j]`` is the bus of elimination step j), so that
    neither permutation needs a second vector.  ``mode`` 0: the whole solve; 1: the
    forward sweep and the columns of U the sources need (``f.skip`` False: exact there,
    the other buses unfinished); 2, after 1: the rest of the backward sweep.  No column
    left by mode 1 reaches a needed bus (a needed step's ancestors are needed), so the
    two parts together are the whole solve, operation for operation."""
    Lp, Li, Lx, Up, Ui, Ux, Ud, order = f.Lp, f.Li, f.Lx, f.Up, f.Ui, f.Ux, f.Ud, f.order
    skip = f.skip
    n = order.size
    if mode != 2:
        for j in range(n):
            v = V[order[j]]
            if v != 0j:
                for q in range(Lp[j], Lp[j + 1]):
                    V[Li[q]] -= Lx[q] * v
    for j in range(n - 1, -1, -1):
        if (mode == 1 and skip[j]) or (mode == 2 and not skip[j]):
            continue
        o = order[j]
        v = V[o] * Ud[j]
        V[o] = v
        if v != 0j:
            for q in range(Up[j], Up[j + 1]):
                V[Ui[q]] -= Ux[q] * v


@kernel(_nrt=False)
def solve_sparse(net: Network, E: np.ndarray, sal: np.ndarray, c: np.ndarray,
                 dirs: np.ndarray, I: np.ndarray, M: np.ndarray, rhs: np.ndarray,
                 V: np.ndarray) -> None:
    """Source currents and bus voltages ``V`` of the retained network (every bus kept;
    eq. N-1 before reduction): the Norton injections y_i E_i at the sources' buses, one
    sparse solve (:func:`lu_solve`; the voltages of the buses the currents do not need are
    finished only by ``lu_solve(net.lu, V, 2)``), ``I_i = y_i (E_i - V_bus(i))``, then the saliency
    correction on the salient columns ``net.lu.Ys`` and ``net.lu.Rs`` (eq. N-2).  The same
    solution as :func:`solve_currents` with ``V = R1 E_eff``, to rounding."""
    bus, ys, g = net.lu.src_bus, net.lu.src_y, net.grounded
    for r in range(V.size):
        V[r] = 0j
    for i in range(E.size):
        if not g[bus[i]]:
            V[bus[i]] += ys[i] * E[i]
    lu_solve(net.lu, V, 1)
    for i in range(E.size):
        I[i] = ys[i] * (E[i] - V[bus[i]])
    _saliency(net.lu.Ys, net.lu.Yc, E, sal, c, dirs, I, M, rhs)
    Rs = net.lu.Rs
    for b in range(sal.size):
        extra = c[b] * rhs[b] * dirs[sal[b]]
        for r in range(V.size):
            V[r] += Rs[r, b] * extra


@kernel(_nrt=False)
def _ellipse(u: float) -> tuple[float, float]:
    """The quarter ellipse e(u) = sqrt(1 - (u - 1)^2) of PSS/E's low-voltage load currents
    (0 at u = 0, 1 with zero slope at u = 1; docs/models.md eq. L-2) and de/du."""
    e = np.sqrt(u * (2.0 - u))
    return e, (1.0 - u) / e


@kernel(_nrt=False)
def load_injection(V: complex, SP: complex, SI: complex, ylv: complex,
                   low: bool, brk: np.ndarray) -> tuple[complex, complex, complex]:
    """Current a non-conforming load injects at voltage V, and its Wirtinger derivatives.

    Constant power ``SP`` draws conj(SP/V); the constant-current part draws the current
    of magnitude |SI| (``SI`` = S_I/|V0|) in phase with V shifted by the angle of SI.
    ``brk`` = (0, 0) is PST's rule: at or below :data:`LOW_VOLTAGE` (``low``) both
    become the admittance ``ylv`` (PST ``nc_load``, docs/models.md eq. L-1).
    ``brk`` = (PQBRAK, I-break) is PSS/E's (eq. L-2): below ``brk[0]`` the constant-power
    current, below ``brk[1]`` the constant-current one falls along a quarter ellipse
    (:func:`_ellipse`) from its value at the break to zero at V = 0.
    Returns (h, dh/dV, dh/dconj(V)).
    """
    if low:
        return -ylv.conjugate() * V, -ylv.conjugate(), 0j
    mag = abs(V)
    if brk[0] <= 0.0:
        Vc = V.conjugate()
        h = -SP.conjugate() / Vc - SI.conjugate() * V / mag
        hv = -SI.conjugate() / (2.0 * mag)
        hvb = SP.conjugate() / (Vc * Vc) + SI.conjugate() * V / (2.0 * mag * Vc)
        return h, hv, hvb
    if mag < 1e-12:
        return 0j, 0j, 0j
    # the drawn current is q(|V|) V; q and dq/d|V| of each part
    if mag >= brk[0]:
        q = SP.conjugate() / (mag * mag)
        dq = -2.0 * SP.conjugate() / (mag * mag * mag)
    else:
        e, de = _ellipse(mag / brk[0])
        q = SP.conjugate() * e / (brk[0] * mag)
        dq = SP.conjugate() * (de / (brk[0] * brk[0] * mag) - e / (brk[0] * mag * mag))
    if mag >= brk[1]:
        q += SI.conjugate() / mag
        dq -= SI.conjugate() / (mag * mag)
    else:
        e, de = _ellipse(mag / brk[1])
        q += SI.conjugate() * e / mag
        dq += SI.conjugate() * (de / (brk[1] * mag) - e / (mag * mag))
    return -q * V, -q - 0.5 * dq * mag, -0.5 * dq * V * V / mag


@kernel(_nrt=False)
def solve_network(net: Network, E: np.ndarray, sal: np.ndarray, c: np.ndarray,
                  dirs: np.ndarray, Bsh: np.ndarray, Iq: np.ndarray, SP: np.ndarray,
                  SI: np.ndarray, ylv: np.ndarray, V: np.ndarray, I: np.ndarray, J: np.ndarray,
                  z: np.ndarray, F: np.ndarray, Ee: np.ndarray, low: np.ndarray,
                  pst_tol: float, brk: np.ndarray) -> int:
    """Source currents and retained-bus voltages for source emfs ``E`` (eqs. N-1, N-2, L-1).

    Solves, by Newton's method on the real unknowns (Re V, Im V, I_q of the salient
    machines),

        Y21 E_eff + (Y22 + j diag(Bsh)) V - h(V) + j Iq V/|V| = 0,      I = Y11 E_eff + Y12 V,

    with ``h`` the non-conforming load injections (:func:`load_injection`, under the
    low-voltage rule ``brk``: PST's switch, or PSS/E's characteristic), ``Bsh``
    the SVC susceptances at the retained buses and ``Iq`` the reactive currents that
    devices inject there (capacitive > 0, in quadrature with the bus voltage whatever its
    magnitude: a STATCOM's, eq. N-4).  ``V`` is the starting point and receives
    the solution; ``I`` the source currents; ``E`` becomes ``E_eff``.  PST's low-voltage
    switch (``brk[0]`` = 0) is re-decided at every iterate; if that has not converged after
    :data:`NEWTON_ITERATIONS`, the switch is frozen for as many more.  Returns the number
    of iterations, or -1 if the iteration failed.

    ``pst_tol > 0`` reproduces PST's ``nc_load`` instead (pst_compat): the iteration stops
    as soon as the largest current mismatch is at most ``pst_tol`` (PST: 1e-5 pu), the
    low-voltage buses enter its Jacobian with the opposite sign of their admittance (as
    PST writes it), and it fails after :data:`NEWTON_ITERATIONS` steps.
    """
    Y11, Y12, Y21, Y22, fixed = net.Y, net.Y12, net.Y21, net.Y22, net.fixed
    n = E.size
    m = V.size
    s = sal.size
    N = 2 * m + s
    for k in range(m):
        z[k] = V[k].real
        z[m + k] = V[k].imag
    for a in range(s):
        z[2 * m + a] = 0.0
    scale = 1.0
    for k in range(m):
        scale = max(scale, abs(Y22[k, k]) + abs(Bsh[k]))
    tol = pst_tol if pst_tol > 0.0 else 1e-11 * scale
    last = NEWTON_ITERATIONS if pst_tol > 0.0 else 2 * NEWTON_ITERATIONS
    # PSS/E rule: a failed solve is retried once from the solution with every load at
    # its load-flow admittance (the first iterate; linear, so it does not depend on
    # where the failed one ended), then the true characteristic (eq. L-2)
    attempts = 2 if brk[0] > 0.0 and pst_tol <= 0.0 else 1
    for attempt in range(attempts):
        if attempt == 1:
            for q in range(N):
                z[q] = 0.0
        for it in range(last + 1):
            for i in range(n):
                Ee[i] = E[i]
            for b in range(s):
                Ee[sal[b]] += c[b] * z[2 * m + b] * dirs[sal[b]]
            for k in range(m):
                V[k] = complex(z[k], z[m + k])
                if brk[0] > 0.0:
                    low[k] = attempt == 1 and it == 0
                elif it < NEWTON_ITERATIONS or pst_tol > 0.0:
                    low[k] = abs(V[k]) <= LOW_VOLTAGE
            worst = 0.0
            for k in range(m):
                for col in range(N):
                    J[k, col] = 0.0
                    J[m + k, col] = 0.0
                if fixed[k]:
                    g = V[k]
                    J[k, k] = 1.0
                    J[m + k, m + k] = 1.0
                else:
                    g = 0j
                    for j in range(n):
                        g += Y21[k, j] * Ee[j]
                    for l in range(m):
                        y = Y22[k, l]
                        g += y * V[l]
                        J[k, l] = y.real
                        J[m + k, l] = y.imag
                        J[k, m + l] = -y.imag
                        J[m + k, m + l] = y.real
                    h, hv, hvb = load_injection(V[k], SP[k], SI[k], ylv[k], low[k], brk)
                    if low[k] and pst_tol > 0.0:
                        hv = -hv
                    if Iq[k] != 0.0:
                        mag = abs(V[k])
                        if mag > 1e-12:
                            # -j Iq V/|V| injected (eq. N-4): constant current in quadrature
                            jq = 1j * Iq[k]
                            h += -jq * V[k] / mag
                            hv += -jq / (2.0 * mag)
                            hvb += jq * V[k] / (2.0 * mag * V[k].conjugate())
                    g += 1j * Bsh[k] * V[k] - h
                    da = 1j * Bsh[k] - (hv + hvb)
                    db = -Bsh[k] - 1j * (hv - hvb)
                    J[k, k] += da.real
                    J[m + k, k] += da.imag
                    J[k, m + k] += db.real
                    J[m + k, m + k] += db.imag
                    for b in range(s):
                        du = Y21[k, sal[b]] * c[b] * dirs[sal[b]]
                        J[k, 2 * m + b] = du.real
                        J[m + k, 2 * m + b] = du.imag
                F[k] = -g.real
                F[m + k] = -g.imag
                worst = max(worst, abs(g))
            for a in range(s):
                ia = sal[a]
                back = dirs[ia].conjugate()
                cur = 0j
                for j in range(n):
                    cur += Y11[ia, j] * Ee[j]
                for l in range(m):
                    y = back * Y12[ia, l]
                    cur += Y12[ia, l] * V[l]
                    J[2 * m + a, l] = -y.imag
                    J[2 * m + a, m + l] = -y.real
                for b in range(s):
                    J[2 * m + a, 2 * m + b] = (1.0 if a == b else 0.0) - \
                        (back * Y11[ia, sal[b]] * dirs[sal[b]]).imag * c[b]
                r = z[2 * m + a] - (back * cur).imag
                F[2 * m + a] = -r
                worst = max(worst, abs(r))
            if worst <= tol and not (attempt == 1 and it == 0):
                for i in range(n):
                    I[i] = 0j
                    E[i] = Ee[i]
                add_columns(Y11, Ee, I)
                add_columns(Y12, V, I)
                return it + attempt * (last + 1)
            if it == last:
                break
            dense_solve(J, F, N)
            for q in range(N):
                z[q] += F[q]
    return -1
