"""MATPOWER case files (``function mpc = caseX``) read into PST form for the power flow.

The file is evaluated by the same tokenizer and evaluator as PST files
(:mod:`synergrid.case.mlang`; plain numeric blocks and cell arrays of names take its
fast path), with what MATPOWER's case format adds: the ``function`` header (not run),
``mpc.field`` names, string fields (``mpc.version``), cell arrays of names
(``mpc.bus_name``, ``mpc.gentype``, ``mpc.genfuel``), ``Inf`` for an absent limit and
MATPOWER's index constants (``[PQ, PV, ...] = idx_bus``, ``define_constants``).  Both
versions of the format are read: version 2 (``mpc.bus`` ...) and version 1
(``function [baseMVA, bus, gen, branch, areas, gencost] = caseX`` with plain
variables; its tables have the same leading columns).

MATPOWER keeps loads, shunts and generation in MW/MVAr and puts generators in their own
table; PST keeps everything per unit on the system base in the bus table, so the
conversion sums the in-service generators of each bus into its Pg, Qg, Qmax and Qmin
and takes its voltage set point as the bus V.  Where the two conventions differ the
conversion keeps MATPOWER's meaning:

- an infinite reactive limit becomes PST's "no limit" value (9999 pu);
- a reactive limit of exactly zero is a limit in MATPOWER but "no limit" in PST, so a
  bus whose summed limit is 0 gets the smallest positive float instead
  (:data:`ZERO_LIMIT`: Qg is held at zero to within 1e-308 pu once the limit binds);
- isolated buses (type 4) are dropped with the generators at them and the branches to
  them, as MATPOWER's ``ext2int`` does; :class:`MatpowerData` lists them.

Everything else in the file is kept on ``Case.matpower`` (:class:`MatpowerData`): the
generator table as given (one row per unit, with status, MVA base and limits), the
``gencost`` table, the names, and any other matrix field (``areas``, ``dcline`` ...).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np

from synergrid.case.mlang import Script, evaluate
from synergrid.case.model import Case, pad_table
from synergrid.case.pst import case_stem, read_text
from synergrid.errors import CaseDataError, CaseFormatError

#: MATPOWER bus type -> PST bus type (3 ref -> 1 swing, 2 PV -> 2, 1 PQ -> 3).
_BUS_TYPE = {3.0: 1.0, 2.0: 2.0, 1.0: 3.0}
#: MATPOWER's bus type of an isolated bus.
ISOLATED = 4.0
#: Columns a MATPOWER matrix must give (through the status column).
_MIN_COLUMNS = {"bus": 13, "gen": 8, "branch": 11}
#: The name tables and the table each names a row of.
_NAMES = {"bus_name": "bus", "gentype": "gen", "genfuel": "gen"}
#: PST's "no reactive limit" (pu), for a MATPOWER limit of +-Inf.
NO_LIMIT = 9999.0
#: A MATPOWER reactive limit of 0 in PST form (PST reads 0 itself as "no limit").
ZERO_LIMIT = float(np.finfo(float).tiny)


@dataclass
class MatpowerData:
    """What a MATPOWER file gives beyond the PST tables, in MATPOWER's own units.

    ``gen`` is ``mpc.gen`` as read (MW, MVAr, one row per unit, out-of-service units
    included; ``gen_lines`` their source lines), ``gencost`` the cost table (or None),
    ``names`` the cell arrays (``bus_name`` per bus row, ``gentype``/``genfuel`` per
    generator row), ``isolated`` the numbers of the type-4 buses that were dropped,
    ``tables`` every other matrix field (``areas``, ``dcline`` ...).
    """

    version: str
    gen: np.ndarray
    gen_lines: list[int]
    gencost: np.ndarray | None = None
    names: dict[str, list[str]] = field(default_factory=dict)
    isolated: tuple[int, ...] = ()
    tables: dict[str, np.ndarray] = field(default_factory=dict)
    #: (rule, units overridden by a DYR file, that file) once machines were given by
    #: :func:`synergrid.case.typical.with_typical_dynamics`.
    dynamics: tuple | None = None
    #: 0-based row of ``mpc.branch`` of each ``case.line`` row (contingency tables
    #: name branches by their ``mpc.branch`` row); ``branch_count`` rows in all.
    branch_rows: np.ndarray | None = None
    branch_count: int = 0

    def genfuel(self, row: int) -> str | None:
        """The fuel of generator ``row`` (0-based row of ``gen``), or None if not given."""
        fuel = self.names.get("genfuel")
        return fuel[row] if fuel is not None else None

    def notes(self) -> list[str]:
        """One line per thing the conversion changed (for run summaries)."""
        if not self.isolated:
            return []
        shown = ", ".join(str(b) for b in self.isolated[:8])
        more = f" and {len(self.isolated) - 8} more" if len(self.isolated) > 8 else ""
        note = (f"{len(self.isolated)} isolated bus(es) (MATPOWER type 4) dropped with "
                f"their generators and branches, as MATPOWER does: {shown}{more}")
        return [note]


def read_matpower(path: str | os.PathLike) -> Case:
    """Read a MATPOWER case file (``.m`` or ``.m.gz``) into a PST-form :class:`Case`."""
    return parse_matpower(read_text(path), name=case_stem(path), source=str(path))


def parse_matpower(text: str, name: str = "case", source: str | None = None) -> Case:
    """Parse the text of a MATPOWER case; errors name ``source`` (or ``name``) and the line."""
    file = source if source is not None else name
    script = evaluate(text, file, matpower=True)
    prefix = _prefix(script)
    version = script.strings.get(prefix + "version", "1" if not prefix else "2")
    if version not in ("1", "2"):
        raise CaseFormatError(f"{prefix}version is {version!r}; MATPOWER case files are "
                              "version '1' or '2'", file, script.lines.get(prefix + "version",
                                                                            [None])[0])
    get = {key: _matrix(script, prefix + key, file) for key in ("bus", "gen", "branch")}
    base = script.values.get(prefix + "baseMVA")
    if base is None or base.size != 1 or not 0 < base.flat[0] < np.inf:
        raise CaseFormatError(f"{prefix}baseMVA must be set to a positive number", file)
    basmva = float(base.flat[0])
    case = Case(name=script.function_name or name, basmva=basmva, source=source)
    bus, bus_lines = get["bus"]
    gen, gen_lines = get["gen"]
    branch, branch_lines = get["branch"]
    _check_finite(bus, bus_lines, prefix + "bus", file, allowed=())
    _check_finite(gen, gen_lines, prefix + "gen", file, allowed=(3, 4, 8, 9))
    _check_finite(branch, branch_lines, prefix + "branch", file, allowed=(5, 6, 7, 11, 12))
    names = _names(script, prefix, file, {"bus": bus.shape[0], "gen": gen.shape[0]})
    isolated = bus[:, 1] == ISOLATED
    dropped = bus[isolated, 0]
    gen_on_isolated = np.isin(gen[:, 0], dropped)
    kept_bus_lines = _kept(bus_lines, ~isolated)
    case.tables["bus"] = _buses(bus[~isolated], kept_bus_lines, gen, gen_lines, ~gen_on_isolated,
                                basmva, file)
    case.origin["bus"] = kept_bus_lines
    keep = (branch[:, 10] != 0) & ~np.isin(branch[:, 0], dropped) & ~np.isin(branch[:, 1], dropped)
    case.tables["line"] = _branches(branch[keep])
    case.origin["line"] = _kept(branch_lines, keep)
    special = {prefix + k for k in ("bus", "gen", "branch", "baseMVA", "gencost")}
    case.matpower = MatpowerData(
        version=version, gen=gen, gen_lines=gen_lines,
        gencost=script.values.get(prefix + "gencost"), names=names,
        isolated=tuple(int(b) for b in dropped),
        branch_rows=np.flatnonzero(keep), branch_count=branch.shape[0],
        tables={k[len(prefix):]: v for k, v in script.values.items()
                if k.startswith(prefix) and k not in special and "." not in k[len(prefix):]
                and v.size > 1})
    return case


def _kept(lines: list[int], keep: np.ndarray) -> list[int]:
    """The source lines of the rows ``keep`` selects (one numpy pass, not one per row)."""
    if keep.all():
        return list(lines)
    return np.asarray(lines, dtype=np.int64)[keep].tolist()


def _prefix(script: Script) -> str:
    """``mpc.`` (version 2: the function's output struct) or ``""`` (version 1 variables)."""
    if script.function_output:
        return script.function_output + "."
    plain = "bus" in script.values and "mpc.bus" not in script.values
    if "bus" in script.function_outputs or plain:
        return ""
    return "mpc."


def _matrix(script: Script, var: str, file: str) -> tuple[np.ndarray, list[int]]:
    key = var.rsplit(".", 1)[-1]
    if var not in script.values:
        raise CaseFormatError(f"the file does not set {var}", file)
    value, lines = script.values[var], script.lines[var]
    if value.size and value.shape[1] < _MIN_COLUMNS[key]:
        raise CaseFormatError(f"{var} rows have {value.shape[1]} columns; MATPOWER needs at "
                              f"least {_MIN_COLUMNS[key]}", file, lines[0] if lines else None)
    if value.size == 0:
        value = np.zeros((0, _MIN_COLUMNS[key]))
    return value, lines


def _check_finite(table: np.ndarray, lines: list[int], var: str, file: str,
                  allowed: tuple[int, ...]) -> None:
    """Inf only in the 0-based columns where MATPOWER allows it (limits and ratings)."""
    bad = ~np.isfinite(table)
    bad[:, [c for c in allowed if c < table.shape[1]]] = False
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise CaseDataError(f"column {col + 1} is {table[row, col]:g}; MATPOWER allows Inf "
                            "only for limits and ratings", var, int(row) + 1, file,
                            lines[row] if row < len(lines) else None)


def _names(script: Script, prefix: str, file: str, rows: dict[str, int]) -> dict[str, list[str]]:
    """The cell arrays of names, each checked to have one name per row of its table."""
    out = {}
    for key, table in _NAMES.items():
        names = script.cells.get(prefix + key)
        if names is None:
            continue
        if len(names) != rows[table]:
            line = script.lines[prefix + key]
            raise CaseFormatError(f"{prefix}{key} has {len(names)} names for the "
                                  f"{rows[table]} rows of {prefix}{table}", file,
                                  line[0] if line else None)
        out[key] = names
    return out


def _buses(bus: np.ndarray, bus_lines: list[int], gen: np.ndarray, gen_lines: list[int],
           gen_kept: np.ndarray, basmva: float, file: str) -> np.ndarray:
    """The PST bus table: loads, shunts and summed in-service generation per unit."""
    n = bus.shape[0]
    out = np.zeros((n, 15))
    out[:, 0] = bus[:, 0]
    out[:, 1] = bus[:, 7]
    out[:, 2] = bus[:, 8]
    out[:, 5:9] = bus[:, 2:6] / basmva  # Pd, Qd, Gs, Bs: MW/MVAr at 1 pu voltage
    out[:, 12] = bus[:, 9]
    out[:, 13] = bus[:, 11]
    out[:, 14] = bus[:, 12]
    bad = np.flatnonzero(~np.isin(bus[:, 1], list(_BUS_TYPE)))
    if bad.size:
        row = int(bad[0])
        raise CaseDataError(f"bus {bus[row, 0]:g} has MATPOWER type {bus[row, 1]:g} (1 PQ, 2 PV, "
                            "3 ref, 4 isolated)", "mpc.bus", row + 1, file, bus_lines[row])
    out[:, 9] = np.select([bus[:, 1] == 3, bus[:, 1] == 2], [1.0, 2.0], 3.0)
    order = np.argsort(bus[:, 0], kind="stable")
    pos = np.minimum(np.searchsorted(bus[order, 0], gen[:, 0]), max(n - 1, 0))
    k = order[pos] if n else np.zeros(gen.shape[0], dtype=int)
    unknown = np.flatnonzero(gen_kept & ((bus[k, 0] != gen[:, 0]) if n else True))
    if unknown.size:
        row = int(unknown[0])
        raise CaseDataError(f"generator at bus {gen[row, 0]:g}, which is not in mpc.bus",
                            "mpc.gen", row + 1, file, gen_lines[row])
    on = np.flatnonzero(gen_kept & (gen[:, 7] > 0))
    generation = np.zeros((n, 4))  # Pg, Qg, Qmax, Qmin summed in MW/MVAr
    np.add.at(generation, k[on], gen[on, 1:5])
    has_gen = np.zeros(n, dtype=bool)
    has_gen[k[on]] = True
    buses, first = np.unique(k[on], return_index=True)   # each bus's first generator
    regulated = np.isin(out[buses, 9], (1.0, 2.0))
    out[buses[regulated], 1] = gen[on[first[regulated]], 5]  # its set point, as MATPOWER uses
    limits = generation[:, 2:4] / basmva
    limits[np.isinf(limits)] = np.sign(limits[np.isinf(limits)]) * NO_LIMIT
    limits[limits == 0.0] = ZERO_LIMIT * np.array([1.0, -1.0])[np.nonzero(limits == 0.0)[1]]
    limits[~has_gen] = 0.0
    out[:, [3, 4]] = generation[:, :2] / basmva
    out[:, [10, 11]] = limits
    # MATPOWER treats a PV bus without an in-service generator as PQ.
    out[(out[:, 9] == 2.0) & ~has_gen, 9] = 3.0
    return pad_table("bus", out)


def _branches(branch: np.ndarray) -> np.ndarray:
    """The PST line table: r, x, b on the system base, tap (0 means 1) and phase shift."""
    out = np.zeros((branch.shape[0], 10))
    out[:, 0:5] = branch[:, 0:5]
    out[:, 5] = np.where(branch[:, 8] == 0, 1.0, branch[:, 8])
    # MATPOWER's complex ratio is t e^{+j SHIFT} with Y_ft = -y/conj(ratio); PST's stamp
    # (network.ybus) has Y_ft = -y e^{-j phase}/t: the same branch has phase = -SHIFT.
    out[:, 6] = -branch[:, 9]
    return pad_table("line", out)
