"""Consistency checks of a Case, each failure a CaseDataError naming table, row and file line.

The value checks come from the column declarations in :mod:`synergrid.case.tables`
(``positive``, ``nonnegative``, ``integer``); the structural ones are what a power
flow and a dynamic model need to be well posed: unique bus numbers, every device
pointing at a bus or machine that exists, no zero-impedance branch, a swing bus, and
every bus connected to one.
"""

from __future__ import annotations

import numpy as np

from synergrid.case.model import Case
from synergrid.case.tables import SPECS
from synergrid.errors import CaseDataError, SimulationError

#: (table, column, table it points at, column there): device references checked by number.
_REFERENCES: tuple[tuple[str, str, str, str], ...] = (
    ("line", "from_bus", "bus", "number"),
    ("line", "to_bus", "bus", "number"),
    ("mac_con", "bus", "bus", "number"),
    ("exc_con", "machine", "mac_con", "number"),
    ("pss_con", "machine", "mac_con", "number"),
    ("tg_con", "machine", "mac_con", "number"),
    ("svc_con", "bus", "bus", "number"),
    ("shc_con", "bus", "bus", "number"),
    ("ind_con", "bus", "bus", "number"),
    ("mld_con", "bus", "bus", "number"),
    ("mld_con", "number", "ind_con", "number"),
    ("load_con", "bus", "bus", "number"),
)

_BUS_TYPES = (1.0, 2.0, 3.0)


def validate(case: Case) -> Case:
    """Check ``case``; return it unchanged, or raise the first problem as a CaseDataError."""
    _check_values(case)
    _check_buses(case)
    _check_references(case)
    _check_branches(case)
    _check_fault_buses(case)
    _check_load_fractions(case)
    _check_connected(case)
    return case


def _fail(case: Case, table: str, row: int, message: str) -> CaseDataError:
    """An error at 0-based ``row`` of ``table``, located in the source file when known."""
    return CaseDataError(message, table, row + 1, case.source, case.line_of(table, row))


#: Sign checks a MATPOWER case is exempt from: network equivalents (the PEGASE and
#: Polish cases) carry negative series resistance and charging, which MATPOWER solves.
_MATPOWER_SIGNED = {("line", "r"), ("line", "b")}


def _check_values(case: Case) -> None:
    signed = _MATPOWER_SIGNED if case.matpower is not None else set()
    for name, array in case.tables.items():
        spec = SPECS[name]
        bad = ~np.isfinite(array)
        if bad.any():
            row, col = np.argwhere(bad)[0]
            label = spec.columns[col].name if col < spec.width else f"column {col + 1}"
            raise _fail(case, name, row, f"{label} (column {col + 1}) is {array[row, col]}")
        for k, column in enumerate(spec.columns):
            values = array[:, k]
            nonnegative = column.nonnegative and (name, column.name) not in signed
            for applies, wrong, rule in ((column.positive, values <= 0, "must be > 0"),
                                         (nonnegative, values < 0, "must be >= 0"),
                                         (column.integer, values != np.round(values),
                                          "must be a whole number")):
                if applies and wrong.any():
                    row = int(np.flatnonzero(wrong)[0])
                    raise _fail(case, name, row, f"{column.name} (column {k + 1}, "
                                f"{column.meaning}) = {values[row]:g} {rule}")
    for name, array in case.extra.items():
        if not np.all(np.isfinite(array)):
            row = int(np.argwhere(~np.isfinite(array))[0][0])
            raise CaseDataError(f"non-finite value in {name}", name, row + 1, case.source,
                                case.line_of(name, row) if name in case.origin else None)


def _check_buses(case: Case) -> None:
    bus = case.bus
    if len(bus) == 0:
        raise CaseDataError("the case has no buses", "bus", None, case.source)
    numbers = bus.number
    _, first, counts = np.unique(numbers, return_index=True, return_counts=True)
    if (counts > 1).any():
        dup = numbers[first[counts > 1][0]]
        rows = np.flatnonzero(numbers == dup)
        raise _fail(case, "bus", int(rows[1]), f"duplicate bus number {dup:g} "
                    f"(also row {rows[0] + 1})")
    for row, kind in enumerate(bus.type):
        if kind not in _BUS_TYPES:
            raise _fail(case, "bus", row, f"bus {numbers[row]:g} has type {kind:g}; "
                        "PST bus types are 1 (swing), 2 (PV) and 3 (PQ)")
    if not (bus.type == 1).any():
        which = ("no bus has IDE = 3 (a PSS/E swing bus) in service"
                 if getattr(case, "psse", None) is not None else "no bus has type 1")
        raise CaseDataError(f"no swing bus: {which}", "bus", None, case.source)


def _check_references(case: Case) -> None:
    for table, column, target, key in _REFERENCES:
        if not case.has(table):
            continue
        values = np.asarray(case.table(table)[column])
        for row in np.flatnonzero(~np.isin(values, case.table(target)[key]))[:1]:
            value = values[row]
            kind = "bus" if target == "bus" else target
            raise _fail(case, table, int(row), f"{column} {value:g} is not a known {kind} "
                        f"(not in {target} column {key})")
    if "ibus_con" in case.tables:
        flags = case.tables["ibus_con"].ravel()
        if flags.size > len(case.mac_con):
            raise _fail(case, "ibus_con", 0, f"{flags.size} infinite-bus flags for "
                        f"{len(case.mac_con)} machines")


def _check_branches(case: Case) -> None:
    line = case.line
    for row in np.flatnonzero((line.r == 0) & (line.x == 0)):
        raise _fail(case, "line", int(row), f"branch {line.from_bus[row]:g}-{line.to_bus[row]:g}"
                    " has zero impedance (r = x = 0)")
    for row in np.flatnonzero(line.from_bus == line.to_bus):
        raise _fail(case, "line", int(row), f"branch from bus {line.from_bus[row]:g} to itself")


def _check_fault_buses(case: Case) -> None:
    if not case.has("sw_con"):
        return
    known = set(case.bus.number.tolist())
    sw = case.sw_con
    for column in ("bus", "far_bus"):
        for row, value in enumerate(sw[column]):
            if value != 0 and value not in known:
                raise _fail(case, "sw_con", row, f"{column} {value:g} is not a known bus")


def _check_load_fractions(case: Case) -> None:
    if not case.has("load_con"):
        return
    lc = case.load_con
    for name in ("p_const_P", "q_const_P", "p_const_I", "q_const_I"):
        for row in np.flatnonzero(lc[name] > 1):
            raise _fail(case, "load_con", int(row), f"{name} = {lc[name][row]:g} is a fraction "
                        "of the bus load and must lie in [0, 1]")
    for part in ("p", "q"):
        total = lc[f"{part}_const_P"] + lc[f"{part}_const_I"]
        for row in np.flatnonzero(total > 1):
            raise _fail(case, "load_con", int(row), f"{part}_const_P + {part}_const_I = "
                        f"{total[row]:g} exceeds 1 (the whole bus load)")


def _check_connected(case: Case) -> None:
    """Every bus must reach a swing bus through the branches (SciPy's connected
    components of the branch graph)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    numbers = case.bus.number
    order = np.argsort(numbers, kind="stable")
    ends = [order[np.searchsorted(numbers, b, sorter=order)]
            for b in (case.line.from_bus, case.line.to_bus)]
    n = len(numbers)
    graph = coo_matrix((np.ones(ends[0].size), (ends[0], ends[1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    seen = np.isin(label, label[case.bus.type == 1])
    if not seen.all():
        island = np.flatnonzero(~seen)
        listed = ", ".join(f"{numbers[k]:g}" for k in island[:20])
        more = f" and {island.size - 20} more" if island.size > 20 else ""
        raise _fail(case, "bus", int(island[0]), f"islanded network: bus(es) {listed}{more} "
                    "are not connected to any swing bus")


def check_runnable(case: Case) -> None:
    """Refuse a case that carries records its reader kept aside as not yet supported by
    the engine (a PSS/E reader's ``case.psse.dyr.pending``), naming each record
    (called by ``build``)."""
    pending = getattr(getattr(getattr(case, "psse", None), "dyr", None), "pending", None)
    if not pending:
        return
    first = pending[0]
    more = "; also " + ", ".join(r.where() for r in pending[1:6]) if len(pending) > 1 else ""
    extra = f" (and {len(pending) - 6} more)" if len(pending) > 6 else ""
    raise SimulationError(f"{first.where()}: not yet supported by the engine{more}{extra}; "
                          "read the case with unsupported='drop' or 'classical' "
                          "(CLI: --unsupported drop|classical) to simulate without them",
                          device=f"case {case.name}")
