"""Sparse LU of a fixed sparsity pattern: ordered and analysed once, refactorised in numba.

A Newton power flow factorises matrices of one sparsity pattern again and again.
SuperLU (``scipy.sparse.linalg.splu``) orders and analyses the pattern at every call;
:class:`StaticLU` does that once: the pattern is symmetrised, ordered by reverse
Cuthill-McKee, and the patterns of L and U come from its elimination tree (for a
structurally symmetric matrix, the pattern of U is that of L transposed).  Each
:meth:`StaticLU.solve` is then one numeric left-looking factorisation without pivoting
plus two triangular solves, all compiled.

Without pivoting a small pivot is unsafe, so a pivot smaller than ``pivot_tol`` times
the largest entry of its column, or a non-finite result, makes :meth:`solve` return
``None``; the caller then uses a pivoting solver.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit
from scipy.sparse.csgraph import reverse_cuthill_mckee


class StaticLU:
    """LU solver for matrices with the nonzero pattern ``(rows, cols)`` (size ``n``).

    Values are passed to :meth:`solve` in the order of ``rows``/``cols``; every
    (row, col) pair must appear once.
    """

    def __init__(self, rows: np.ndarray, cols: np.ndarray, n: int, *, pivot_tol: float = 1e-8):
        self.n = n
        self.pivot_tol = pivot_tol
        rows = np.asarray(rows, dtype=np.int64)
        cols = np.asarray(cols, dtype=np.int64)
        ptr, idx = _symmetric_pattern(rows, cols, n)
        pattern = sp.csr_matrix((np.ones(idx.size), idx, ptr), shape=(n, n))
        self.perm = reverse_cuthill_mckee(pattern, symmetric_mode=True).astype(np.int64)
        inv = np.empty(n, dtype=np.int64)
        inv[self.perm] = np.arange(n)
        self.Bp, self.Bi = _symmetric_pattern(inv[rows], inv[cols], n)   # B = P'AP
        self.slot = _slots(self.Bp, self.Bi, inv[rows], inv[cols])      # value k -> B slot
        self.Rp, self.Ri, self.Lp, self.Li = _symbolic(self.Bp, self.Bi, n)
        self.Lx = np.empty(self.Li.size)
        self.Ux = np.empty(self.Ri.size)
        self.Ud = np.empty(n)
        self.work = np.zeros(n)

    @property
    def fill(self) -> int:
        """Stored entries of L and U (diagonal included)."""
        return int(self.Li.size + self.Ri.size + self.n)

    def solve(self, values: np.ndarray, rhs: np.ndarray) -> np.ndarray | None:
        """Solve A x = rhs for the matrix A with these ``values``; ``None`` on a bad pivot."""
        Bx = np.zeros(self.Bi.size)
        Bx[self.slot] = values
        ok = _factor(self.Bp, self.Bi, Bx, self.Rp, self.Ri, self.Lp, self.Li,
                     self.Lx, self.Ux, self.Ud, self.work, self.pivot_tol)
        if not ok:
            return None
        y = _triangular_solves(self.Rp, self.Ri, self.Lp, self.Li, self.Lx, self.Ux, self.Ud,
                               np.asarray(rhs, dtype=float)[self.perm])
        if not np.all(np.isfinite(y)):
            return None
        x = np.empty(self.n)
        x[self.perm] = y
        return x


@njit(cache=True)
def _bucket(keys, values, n):
    """Counting sort: ``values`` grouped by ``keys`` (0..n-1), stable; returns pointers, values."""
    ptr = np.zeros(n + 1, np.int64)
    for k in keys:
        ptr[k + 1] += 1
    ptr = np.cumsum(ptr)
    out = np.empty(keys.size, np.int64)
    fill = ptr[:n].copy()
    for t in range(keys.size):
        out[fill[keys[t]]] = values[t]
        fill[keys[t]] += 1
    return ptr, out


@njit(cache=True)
def _owners(ptr):
    """The group of each entry of a pointer-compressed array."""
    owner = np.empty(ptr[-1], np.int64)
    for j in range(ptr.size - 1):
        owner[ptr[j]:ptr[j + 1]] = j
    return owner


@njit(cache=True)
def _symmetric_pattern(rows, cols, n):
    """CSC pointers and sorted row indices of the pattern, its transpose and the diagonal.

    Entries are grouped by row, then regrouped by column taking rows in ascending order,
    so each column comes out sorted and repeats sit next to each other.
    """
    diag = np.arange(n)
    row_ptr, by_row = _bucket(np.concatenate((diag, rows, cols)),
                              np.concatenate((diag, cols, rows)), n)
    col_ptr, by_col = _bucket(by_row, _owners(row_ptr), n)
    ptr = np.zeros(n + 1, np.int64)
    out = np.empty(by_col.size, np.int64)
    top = 0
    for j in range(n):
        for p in range(col_ptr[j], col_ptr[j + 1]):
            if p == col_ptr[j] or by_col[p] != by_col[p - 1]:
                out[top] = by_col[p]
                top += 1
        ptr[j + 1] = top
    return ptr, out[:top].copy()


@njit(cache=True)
def _slots(Bp, Bi, rows, cols):
    """Position in B's data of each entry (rows[k], cols[k])."""
    slot = np.empty(rows.size, np.int64)
    for k in range(rows.size):
        c = cols[k]
        slot[k] = Bp[c] + np.searchsorted(Bi[Bp[c]:Bp[c + 1]], rows[k])
    return slot


@njit(cache=True)
def _symbolic(Bp, Bi, n):
    """Row patterns of L (= column patterns of U, off the diagonal) and column patterns of L.

    Elimination tree with path compression, then for each row j the nodes reached from
    the entries B[i, j], i < j, by walking up the tree (the "row subtree" of j).
    """
    parent = np.full(n, -1, np.int64)
    ancestor = np.full(n, -1, np.int64)
    for j in range(n):
        for p in range(Bp[j], Bp[j + 1]):
            i = Bi[p]
            while i != -1 and i < j:
                nxt = ancestor[i]
                ancestor[i] = j
                if nxt == -1:
                    parent[i] = j
                i = nxt
    mark = np.full(n, -1, np.int64)
    none = np.empty(0, np.int64)
    Rp = np.zeros(n + 1, np.int64)
    for j in range(n):
        Rp[j + 1] = Rp[j] + _row_subtree(j, Bp, Bi, parent, mark, none, 0)
    Ri = np.empty(Rp[n], np.int64)
    mark[:] = -1
    for j in range(n):
        _row_subtree(j, Bp, Bi, parent, mark, Ri, Rp[j + 1])
    Lp, Li = _bucket(Ri, _owners(Rp), n)    # L[j, k] != 0: row j in column k, ascending
    return Rp, Ri, Lp, Li


@njit(cache=True)
def _row_subtree(j, Bp, Bi, parent, mark, out, end):
    """Nodes k < j with L[j, k] != 0, listed so that tree descendants come first.

    Each entry B[i, j], i < j, starts a walk up the elimination tree that stops at a
    node already seen.  A walk is in descendant-first order, and a later walk ends below
    nodes of earlier ones, so the walks are stacked from ``end`` backwards in ``out``
    (CSparse's ``cs_ereach``); with ``out`` empty they are only counted.  Returns the count.
    """
    mark[j] = j
    total = 0
    for p in range(Bp[j], Bp[j + 1]):
        length = 0
        k = Bi[p]
        while k < j and mark[k] != j:
            mark[k] = j
            length += 1
            k = parent[k]
        if out.size:
            k = Bi[p]
            for t in range(end - total - length, end - total):
                out[t] = k
                k = parent[k]
        total += length
    return total


@njit(cache=True)
def _factor(Bp, Bi, Bx, Rp, Ri, Lp, Li, Lx, Ux, Ud, x, pivot_tol):
    """Left-looking LU without pivoting: column j of U from the earlier columns of L.

    On a refused pivot the work vector is left all zero, ready for the next call.
    """
    n = Bp.size - 1
    for j in range(n):
        colmax = 0.0
        for p in range(Bp[j], Bp[j + 1]):
            x[Bi[p]] = Bx[p]
            colmax = max(colmax, abs(Bx[p]))
        for t in range(Rp[j], Rp[j + 1]):
            k = Ri[t]
            ukj = x[k]
            Ux[t] = ukj
            x[k] = 0.0
            for q in range(Lp[k], Lp[k + 1]):
                x[Li[q]] -= Lx[q] * ukj
        d = x[j]
        x[j] = 0.0
        if not abs(d) > pivot_tol * colmax:
            for q in range(Lp[j], Lp[j + 1]):
                x[Li[q]] = 0.0
            return False
        Ud[j] = d
        for q in range(Lp[j], Lp[j + 1]):
            Lx[q] = x[Li[q]] / d
            x[Li[q]] = 0.0
    return True


@njit(cache=True)
def _triangular_solves(Rp, Ri, Lp, Li, Lx, Ux, Ud, y):
    """Solve L U y_out = y in place: forward with unit L, backward with U (by columns)."""
    n = Ud.size
    for j in range(n):
        yj = y[j]
        for q in range(Lp[j], Lp[j + 1]):
            y[Li[q]] -= Lx[q] * yj
    for j in range(n - 1, -1, -1):
        y[j] /= Ud[j]
        yj = y[j]
        for t in range(Rp[j], Rp[j + 1]):
            y[Ri[t]] -= Ux[t] * yj
    return y
