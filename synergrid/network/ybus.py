"""Bus numbering and the sparse bus admittance matrix (PST's ``y_sparse`` convention).

Every branch is a pi section (series admittance ``y = 1/(r + jx)``, total charging ``b``
split ``b/2`` to each end) with an ideal transformer at the FROM end.  PST's ``y_sparse``
builds the branch with the complex coefficient ``a = exp(-j*phi)/t`` (tap ``t``, where a
tap of 0 means 1; phase shift ``phi`` in degrees), so that

    Yff = (y + jb/2) |a|^2,   Yft = -y a,   Ytf = -y conj(a),   Ytt = y + jb/2,

i.e. the from-end charging is seen through the transformer as well.  In the usual
"complex ratio N at the from end" picture (``V_from = N V_internal``) this is
``N = t exp(-j*phi)``: a positive ``phi`` advances the internal voltage and so pushes
active power from the from bus to the to bus.  Bus shunts ``G + jB`` (bus columns 8-9)
sit on the diagonal.
"""

from __future__ import annotations

from typing import Iterable, NamedTuple

import numpy as np
import scipy.sparse as sp

from synergrid.case.model import Case
from synergrid.errors import CaseDataError


class BusIndex:
    """Bus numbers <-> 0-based positions in ``case.bus`` row order.

    ``index.position(n)`` is the row of bus number ``n``; ``index.positions(arr)`` maps an
    array of bus numbers at once.  Unknown numbers raise :class:`CaseDataError` naming
    the table and row that referred to them.
    """

    __slots__ = ("numbers", "_sorted", "_order")

    def __init__(self, numbers: Iterable[float]):
        nums = np.asarray(np.rint(np.asarray(numbers, dtype=float)), dtype=np.int64)
        self.numbers = nums
        self._order = np.argsort(nums, kind="stable")
        self._sorted = nums[self._order]
        dup = self._sorted[1:] == self._sorted[:-1]
        if dup.any():
            number = int(self._sorted[1:][dup][0])
            rows = [int(r) + 1 for r in np.flatnonzero(nums == number)]
            raise CaseDataError(f"bus number {number} appears more than once (rows {rows})",
                                table="bus", row=rows[1])

    @classmethod
    def of(cls, case: Case) -> "BusIndex":
        """The index of the buses of ``case``."""
        return cls(case.bus.number)

    def __len__(self) -> int:
        return self.numbers.size

    def __contains__(self, number: object) -> bool:
        try:
            self.position(number)  # type: ignore[arg-type]
        except CaseDataError:
            return False
        return True

    def position(self, number: float) -> int:
        """The 0-based row of bus ``number``."""
        return int(self.positions(np.array([number]))[0])

    def positions(self, numbers: Iterable[float], *, case: Case | None = None,
                  table: str | None = None) -> np.ndarray:
        """Rows of the buses ``numbers`` (vectorised).

        When ``numbers`` is one column of ``case``'s table ``table`` (one entry per row),
        an unknown bus is reported with that row and its source file and line.
        """
        nums = np.asarray(np.rint(np.asarray(numbers, dtype=float)), dtype=np.int64).ravel()
        k = np.minimum(np.searchsorted(self._sorted, nums), max(self._sorted.size - 1, 0))
        found = self._sorted[k] == nums if self._sorted.size else np.zeros(nums.size, bool)
        if not found.all():
            bad = int(np.flatnonzero(~found)[0])
            located = case is not None and table is not None
            raise CaseDataError(f"bus {int(nums[bad])} does not exist", table=table,
                                row=bad + 1 if located else None,
                                file=case.source if located else None,
                                line=case.line_of(table, bad) if located else None)
        return self._order[k]


class BranchAdmittances(NamedTuple):
    """Two-port admittances of every branch (line rows in order), system base.

    The current injected at the from and to ends is ``I_f = yff V_f + yft V_t`` and
    ``I_t = ytf V_f + ytt V_t``.
    """

    yff: np.ndarray
    yft: np.ndarray
    ytf: np.ndarray
    ytt: np.ndarray


def branch_admittances(case: Case) -> BranchAdmittances:
    """Per-branch pi-model admittances with PST's off-nominal tap and phase shift.

    Implements the branch stamp of the module docstring for every row of ``case.line``.
    """
    line = case.line
    y = 1.0 / (line.r + 1j * line.x)
    half_b = 0.5j * line.b
    tap = np.where(line.tap == 0.0, 1.0, line.tap)
    a = np.exp(-1j * np.deg2rad(line.phase)) / tap
    return BranchAdmittances(yff=(y + half_b) * (a * a.conj()).real, yft=-y * a,
                             ytf=-y * a.conj(), ytt=y + half_b)


def ybus(case: Case, *, lines_out: Iterable[int] = (),
         extra_shunts: np.ndarray | None = None) -> sp.csr_matrix:
    """The complex bus admittance matrix (system base, buses in ``case.bus`` row order).

    ``lines_out`` are 0-based rows of ``case.line`` left out (switching);
    ``extra_shunts`` is an optional complex admittance per bus added to the diagonal
    (e.g. loads converted to constant impedance).  Every diagonal entry is stored, even
    when zero, so matrices of one case share their sparsity pattern on the diagonal.
    """
    index = BusIndex.of(case)
    n = len(index)
    nline = len(case.line)
    keep = np.ones(nline, dtype=bool)
    out = np.asarray(list(lines_out), dtype=np.int64)
    if out.size:
        if out.min() < 0 or out.max() >= nline:
            raise CaseDataError(f"line row {int(out[(out < 0) | (out >= nline)][0])} cannot be "
                                f"left out: the case has {nline} lines (rows 0..{nline - 1})",
                                table="line")
        keep[out] = False
    f = index.positions(case.line.from_bus, case=case, table="line")[keep]
    t = index.positions(case.line.to_bus, case=case, table="line")[keep]
    br = branch_admittances(case)
    diag = case.bus.G + 1j * case.bus.B
    if extra_shunts is not None:
        extra = np.asarray(extra_shunts, dtype=complex).ravel()
        if extra.size != n:
            raise CaseDataError(f"extra_shunts has {extra.size} entries for {n} buses", table="bus")
        diag = diag + extra
    bus = np.arange(n)
    rows = np.concatenate([f, f, t, t, bus])
    cols = np.concatenate([f, t, f, t, bus])
    data = np.concatenate([br.yff[keep], br.yft[keep], br.ytf[keep], br.ytt[keep], diag])
    return sp.csr_matrix((data, (rows, cols)), shape=(n, n))
