"""The network reduced onto the machine internal nodes, once per topology.

Machines are Norton sources: internal node ``i`` (voltage ``E_i``, system frame) is tied
to its terminal bus through ``y_i = 1/(r_a + j x_net)`` (system base).  Loads are
constant admittances, the load-flow generation at buses without a machine is a negative
admittance (as PST's ``red_ybus``).  Eliminating every bus (Kron reduction) gives

    I = Y_red E,          V_bus = R E,

with ``I`` the currents the machines inject into the network and ``R`` the bus-voltage
recovery matrix (docs/models.md, "Network").  Both are dense and shared by every batch
element of a run; :class:`ReducedNetwork` is built once per :class:`Topology` (the cache
key) and the per-stage work is the jitted :func:`solve_currents`, which also solves the
saliency correction of salient machines exactly (a small dense system per stage).

Switching (physical default): a line out is removed; a bolted fault grounds its bus
(the bus is eliminated with V = 0 exactly, rather than approximated by a large shunt); a
fault with impedance Zf adds 1/Zf; a stub fault re-connects the open end of the line
to a dummy bus that carries the fault; a load step adds ``conj(dS)/|V0|^2``.

``pst_compat=True`` reproduces PST's ``y_switch`` instead: a fault sets the bus shunt
susceptance to -1e7 pu (replacing the bus's own B), an opened line keeps its charging
and gets x = 1e7 pu, and the stub is a copy of the line from a new dummy bus to the far
end (tap at the dummy end, no phase shift).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from numba import njit

from synergrid.case.model import Case
from synergrid.errors import SimulationError
from synergrid.network.topology import Topology
from synergrid.network.ybus import BusIndex, ybus

#: PST's fault shunt susceptance (pu) and the reactance of an opened line (pu).
PST_FAULT_B = -1.0e7
PST_OPEN_X = 1.0e7


@dataclass(frozen=True)
class ReducedNetwork:
    """Internal-node admittance ``Y`` (n x n) and bus-voltage recovery ``R`` (nbus x n).

    ``grounded`` flags buses held at zero voltage (bolted faults); their rows of ``R``
    are zero.  Buses are in ``case.bus`` row order, sources in machine order.
    """

    topology: Topology
    Y: np.ndarray
    R: np.ndarray
    grounded: np.ndarray


def reduce_network(case: Case, topology: Topology, load_admittance: np.ndarray,
                   source_bus: np.ndarray, source_y: np.ndarray, v0: np.ndarray,
                   pst_compat: bool = False,
                   pst_ghosts: tuple[tuple[int, int], ...] = ()) -> ReducedNetwork:
    """Build and factorise the network of ``topology`` and reduce it onto the sources.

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
    n_src = source_bus.size
    ys = np.asarray(source_y, dtype=complex)
    Ybus = Ybus + _incidence(source_bus, ys, n_all, n_src) @ _incidence(
        source_bus, np.ones(n_src), n_all, n_src).T
    keep = np.ones(n_all, dtype=bool)
    keep[grounded] = False
    kept = np.flatnonzero(keep)
    Yd = Ybus[kept][:, kept].tocsc()
    inj = _incidence(source_bus, ys, n_all, n_src).tocsr()[kept].toarray()
    try:
        Rk = spla.splu(Yd).solve(inj) if kept.size else np.zeros((0, n_src), complex)
    except RuntimeError as exc:
        raise SimulationError(f"the network of '{topology.describe(case)}' is singular "
                              f"(an island without a source or load?): {exc}") from None
    Rall = np.zeros((n_all, n_src), dtype=complex)
    Rall[kept] = Rk
    Y = np.diag(ys) - ys[:, None] * Rall[source_bus]
    g = np.zeros(nbus, dtype=bool)
    g[[i for i in grounded if i < nbus]] = True
    if not np.all(np.isfinite(Y)):
        raise SimulationError(f"the network of '{topology.describe(case)}' could not be reduced")
    return ReducedNetwork(topology=topology, Y=np.ascontiguousarray(Y),
                          R=np.ascontiguousarray(Rall[:nbus]), grounded=g)


def _incidence(rows: np.ndarray, values: np.ndarray, n_rows: int, n_cols: int) -> sp.csc_matrix:
    """The (n_rows x n_cols) matrix with ``values[j]`` at (``rows[j]``, j)."""
    return sp.csc_matrix((values, (rows, np.arange(n_cols))), shape=(n_rows, n_cols))


def _bus_row(index: BusIndex, number: int, what: str) -> int:
    if number not in index:
        raise SimulationError(f"{what} at bus {number}: there is no such bus")
    return index.position(number)


def _check_row(case: Case, row: int) -> None:
    if not 0 <= row < len(case.line):
        raise SimulationError(f"line row {row} does not exist (the case has {len(case.line)} lines)")


@njit(cache=True)
def solve_currents(Y: np.ndarray, E: np.ndarray, sal: np.ndarray, c: np.ndarray,
                   dirs: np.ndarray, I: np.ndarray, M: np.ndarray, rhs: np.ndarray) -> None:
    """Source currents ``I = Y_red E_eff`` with the exact saliency correction (eq. N-2).

    Salient source ``sal[k]`` has the extra d-axis emf ``c_k I_q,k`` (``c`` = x_qs - x_net,
    system base; ``dirs`` = exp(j(delta - pi/2)), the d-axis direction), which makes
    the network equations real-linear in the unknown I_q; they are solved here as a
    small dense system.  ``E`` is updated in place to ``E_eff`` (for bus voltages).
    """
    n = E.size
    for i in range(n):
        acc = 0j
        for j in range(n):
            acc += Y[i, j] * E[j]
        I[i] = acc
    s = sal.size
    if s == 0:
        return
    for a in range(s):
        ia = sal[a]
        back = dirs[ia].conjugate()
        rhs[a] = (I[ia] * back).imag
        for b in range(s):
            ib = sal[b]
            M[a, b] = (1.0 if a == b else 0.0) - (back * Y[ia, ib] * dirs[ib]).imag * c[b]
    for col in range(s):
        piv = col
        for r in range(col + 1, s):
            if abs(M[r, col]) > abs(M[piv, col]):
                piv = r
        if piv != col:
            for k in range(s):
                M[col, k], M[piv, k] = M[piv, k], M[col, k]
            rhs[col], rhs[piv] = rhs[piv], rhs[col]
        for r in range(col + 1, s):
            f = M[r, col] / M[col, col]
            for k in range(col, s):
                M[r, k] -= f * M[col, k]
            rhs[r] -= f * rhs[col]
    for r in range(s - 1, -1, -1):
        acc = rhs[r]
        for k in range(r + 1, s):
            acc -= M[r, k] * rhs[k]
        rhs[r] = acc / M[r, r]
    for b in range(s):
        ib = sal[b]
        extra = c[b] * rhs[b] * dirs[ib]
        E[ib] += extra
        for i in range(n):
            I[i] += Y[i, ib] * extra
