"""The Case data model: the PST matrices of one power system, with named columns.

A :class:`Case` stores each PST matrix as a float array padded to the full declared
width (:mod:`synergrid.case.tables`), so that ``case.mac_con.xdp`` is column 7 of
``mac_con`` whatever the file gave.  It records where every row came from (file and
line) so that later checks can point at the offending line.  Matrices synergrid does
not model (``lmod_con``, ``tcsc_con``, ...) are kept verbatim in ``extra`` so that a
read-write round trip loses nothing.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from synergrid.case.tables import SPECS, TableSpec


class Table:
    """A read-only, named-column view of one PST matrix.

    ``t.xd`` (or ``t["xd"]``) is a column as a 1-D array; ``t.array`` is the whole
    matrix (rows x columns, PST column order); ``len(t)`` is the number of rows.
    """

    __slots__ = ("spec", "array")

    def __init__(self, spec: TableSpec, array: np.ndarray):
        self.spec = spec
        self.array = array

    def __len__(self) -> int:
        return self.array.shape[0]

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.array[:, self.spec.names[name]]
        except KeyError:
            raise KeyError(f"{self.spec.name} has no column {name!r}; "
                           f"columns are {list(self.spec.names)}") from None

    def __getattr__(self, name: str) -> np.ndarray:
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self[name]
        except KeyError as exc:
            raise AttributeError(str(exc)) from None

    def row(self, i: int) -> dict[str, float]:
        """Row ``i`` (0-based) as ``{column name: value}``."""
        return {c.name: float(self.array[i, k]) for k, c in enumerate(self.spec.columns)}

    def __repr__(self) -> str:
        return f"<Table {self.spec.name}: {len(self)} rows x {self.array.shape[1]} columns>"


def empty_table(name: str) -> np.ndarray:
    """An array with no rows and the declared width of PST matrix ``name``."""
    return np.zeros((0, SPECS[name].width))


@dataclass
class Case:
    """One power system in PST form.

    Attributes
    ----------
    name : str
        Short name (the file stem or built-in case name).
    tables : dict[str, ndarray]
        PST matrices by variable name, each padded to its declared width.  A table a
        file does not define is absent (see :meth:`table`, which returns an empty one).
    basmva : float
        System base in MVA (PST ``basmva``); network data are per unit on it.
    sys_freq : float
        Nominal frequency in Hz (60 unless the file sets ``sys_freq``).
    source : str or None
        The file the case was read from.
    origin : dict[str, list[int]]
        For each table, the 1-based source line of each row (0 where unknown).
    extra : dict[str, ndarray]
        Matrices that synergrid reads but does not model, kept verbatim.
    psse : PsseNetwork or None
        For a case read from PSS/E RAW/DYR files, the map from PSS/E identifiers (circuit
        IDs, generator IDs, DYR records) to the tables (:mod:`synergrid.case.psse`).
    sources : the file of a table's ``origin`` lines where it is not ``source`` (the DYR
        file for the machine and controller tables of a PSS/E case).
    matpower : MatpowerData or None
        For a case read from a MATPOWER file, what the file gives beyond the PST tables:
        the generator table per unit, ``gencost``, the names (:mod:`synergrid.case.matpower`).
    taps : bool or None
        Whether the power flow steps the taps of lines with a tap range (PST's ``lftap``,
        :mod:`synergrid.network.taps`).  None (the default) follows the program the case
        comes from (:func:`synergrid.network.taps.default_taps`: on for PST files, as PST's
        ``s_simu``; off for PSS/E files); every power flow of the case (simulation,
        modes, CCT, tuning, studies, environments) reads it, so one setting gives them
        all one operating point.
    """

    name: str
    tables: dict[str, np.ndarray] = field(default_factory=dict)
    basmva: float = 100.0
    sys_freq: float = 60.0
    source: str | None = None
    origin: dict[str, list[int]] = field(default_factory=dict)
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    psse: object | None = None
    sources: dict[str, str] = field(default_factory=dict)
    matpower: object | None = None
    taps: bool | None = None

    @property
    def basrad(self) -> float:
        """Synchronous speed in rad/s (PST ``basrad`` = 2 pi f)."""
        return 2.0 * math.pi * self.sys_freq

    def table(self, name: str) -> Table:
        """The named-column view of PST matrix ``name`` (empty if the case has none)."""
        spec = SPECS[name]
        arr = self.tables.get(name)
        if arr is None:
            arr = empty_table(name)
        return Table(spec, arr)

    def has(self, name: str) -> bool:
        """Whether the case defines matrix ``name`` with at least one row."""
        arr = self.tables.get(name)
        return arr is not None and arr.shape[0] > 0

    def line_of(self, name: str, row: int) -> int | None:
        """Source line (1-based) of row ``row`` (0-based) of table ``name``, if known."""
        lines = self.origin.get(name)
        if lines is None or row >= len(lines) or lines[row] <= 0:
            return None
        return lines[row]

    def where(self, name: str, row: int) -> str:
        """``"(table row N (file:line))"`` for messages about row ``row`` (0-based) of ``name``."""
        line = self.line_of(name, row)
        file = self.sources.get(name, self.source)
        src = f" ({file}:{line})" if file and line else ""
        return f"({name} row {row + 1}{src})"

    # Named shortcuts for the matrices everyone uses.
    @property
    def bus(self) -> Table:
        return self.table("bus")

    @property
    def line(self) -> Table:
        return self.table("line")

    @property
    def mac_con(self) -> Table:
        return self.table("mac_con")

    @property
    def exc_con(self) -> Table:
        return self.table("exc_con")

    @property
    def pss_con(self) -> Table:
        return self.table("pss_con")

    @property
    def tg_con(self) -> Table:
        return self.table("tg_con")

    @property
    def svc_con(self) -> Table:
        return self.table("svc_con")

    @property
    def shc_con(self) -> Table:
        return self.table("shc_con")

    @property
    def ind_con(self) -> Table:
        return self.table("ind_con")

    @property
    def mld_con(self) -> Table:
        return self.table("mld_con")

    @property
    def load_con(self) -> Table:
        return self.table("load_con")

    @property
    def sw_con(self) -> Table:
        return self.table("sw_con")

    @property
    def ibus_con(self) -> np.ndarray:
        """Infinite-bus flag per machine (zeros when the case has no ``ibus_con``)."""
        arr = self.tables.get("ibus_con")
        n = self.tables.get("mac_con", empty_table("mac_con")).shape[0]
        flags = np.zeros(n)
        if arr is not None:
            v = arr.ravel()[:n]
            flags[: v.size] = v
        return flags

    def power_fractions(self) -> tuple[np.ndarray, np.ndarray]:
        """Each machine's share of its bus's active and reactive generation.

        ``mac_con`` columns 22-23, with PST's rule that a row giving 0 for both means the
        whole bus generation (1, 1) — data50m.m and the seed's 50-machine data rely on it.
        """
        mac = self.mac_con
        p = mac.p_frac.copy()
        q = mac.q_frac.copy()
        both_zero = (p == 0) & (q == 0)
        p[both_zero] = 1.0
        q[both_zero] = 1.0
        return p, q

    def copy(self) -> "Case":
        """A deep copy (arrays included).  The lists of source lines (``origin``, a
        MATPOWER file's ``gen_lines``) hold only integers, so a list copy of each is already
        a deep one: they are handed to :func:`copy.deepcopy` as done (a 70,000-bus case
        has a quarter of a million line numbers, which deepcopy would walk one by one)."""
        memo: dict = {}
        lists = list(self.origin.values())
        if self.matpower is not None:
            lists.append(getattr(self.matpower, "gen_lines", None))
        for lines in lists:
            if isinstance(lines, list) and all(type(x) is int for x in lines):
                memo[id(lines)] = list(lines)
        return copy.deepcopy(self, memo)

    def with_table(self, name: str, array: np.ndarray) -> "Case":
        """A copy of the case with matrix ``name`` replaced (padded to full width)."""
        new = self.copy()
        new.tables[name] = pad_table(name, np.atleast_2d(np.asarray(array, dtype=float)))
        new.origin.pop(name, None)
        return new

    def machine_labels(self) -> list[str]:
        """A label per ``mac_con`` row for figures and tables: ``machine N`` (its number), or
        for a case read from PSS/E files ``gen BUS 'ID'`` (PSS/E's bus number and ID)."""
        if not self.has("mac_con"):
            return []
        keys = getattr(getattr(self.psse, "dyr", None), "machine_keys", None)
        if keys and len(keys) == len(self.mac_con):
            return [f"gen {bus} '{gid}'" for bus, gid in keys]
        return [f"machine {int(n)}" for n in self.mac_con.number]

    def summary(self) -> dict[str, int]:
        """Counts of the main device types."""
        return {
            "buses": len(self.bus),
            "branches": len(self.line),
            "machines": len(self.mac_con),
            "exciters": len(self.exc_con),
            "pss": len(self.pss_con),
            "governors": len(self.tg_con),
            "svc": len(self.svc_con) + len(self.shc_con),
            "induction": len(self.ind_con),
        }

    def __eq__(self, other: object) -> bool:
        """Cases are equal when their data are: tables, extras and settings."""
        if not isinstance(other, Case):
            return NotImplemented
        if (self.basmva, self.sys_freq, self.taps) != (other.basmva, other.sys_freq, other.taps):
            return False
        return _same_arrays(self.tables, other.tables) and _same_arrays(self.extra, other.extra)


def _same_arrays(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    if set(a) != set(b):
        return False
    return all(a[k].shape == b[k].shape and np.array_equal(a[k], b[k]) for k in a)


def pad_table(name: str, array: np.ndarray) -> np.ndarray:
    """Pad the rows of PST matrix ``name`` to the declared width with column defaults.

    Extra columns beyond the declaration are kept.  ``ibus_con`` (a flag vector) is
    stored as a single row.
    """
    spec = SPECS[name]
    if spec.vector:
        return np.asarray(array, dtype=float).reshape(1, -1)
    rows, cols = array.shape
    width = max(cols, spec.width)
    out = np.empty((rows, width))
    out[:, :cols] = array
    for k in range(cols, width):
        out[:, k] = spec.columns[k].default
    return out
