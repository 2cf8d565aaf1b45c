"""MATPOWER case files (``function mpc = caseX``) read into PST form for the power flow.

The file is evaluated by the same tokenizer and evaluator as PST files
(:mod:`synergrid.case.mlang`); only the ``function`` header line is accepted beyond
the PST subset, and it is not run.  MATPOWER keeps loads, shunts and generation in
MW/MVAr and puts generators in their own table; PST keeps everything per unit on the
system base in the bus table, so the conversion sums the in-service generators of
each bus into its Pg, Qg, Qmax and Qmin and takes its voltage set point as the bus V.
"""

from __future__ import annotations

import os

import numpy as np

from synergrid.case.mlang import Script, evaluate
from synergrid.case.model import Case, pad_table
from synergrid.case.pst import case_stem, read_text
from synergrid.errors import CaseDataError, CaseFormatError

#: MATPOWER bus type -> PST bus type (3 ref -> 1 swing, 2 PV -> 2, 1 PQ -> 3).
_BUS_TYPE = {3.0: 1.0, 2.0: 2.0, 1.0: 3.0}
#: Columns a MATPOWER matrix must give (through the status column).
_MIN_COLUMNS = {"bus": 13, "gen": 8, "branch": 11}


def read_matpower(path: str | os.PathLike) -> Case:
    """Read a MATPOWER case file (``.m`` or ``.m.gz``) into a PST-form :class:`Case`."""
    return parse_matpower(read_text(path), name=case_stem(path), source=str(path))


def parse_matpower(text: str, name: str = "case", source: str | None = None) -> Case:
    """Parse the text of a MATPOWER case; errors name ``source`` (or ``name``) and the line."""
    file = source if source is not None else name
    script = evaluate(text, file, matpower=True)
    prefix = (script.function_output or "mpc") + "."
    get = {key: _matrix(script, prefix + key, file) for key in ("bus", "gen", "branch")}
    base = script.values.get(prefix + "baseMVA")
    if base is None or base.size != 1 or base.flat[0] <= 0:
        raise CaseFormatError(f"{prefix}baseMVA must be set to a positive number", file)
    basmva = float(base.flat[0])
    case = Case(name=script.function_name or name, basmva=basmva, source=source)
    bus, bus_lines = get["bus"]
    gen, gen_lines = get["gen"]
    branch, branch_lines = get["branch"]
    case.tables["bus"], case.origin["bus"] = _buses(bus, bus_lines, gen, gen_lines, basmva,
                                                    file), bus_lines
    keep = branch[:, 10] != 0
    case.tables["line"] = _branches(branch[keep])
    case.origin["line"] = [ln for ln, k in zip(branch_lines, keep) if k]
    return case


def _matrix(script: Script, var: str, file: str) -> tuple[np.ndarray, list[int]]:
    key = var.rsplit(".", 1)[1]
    if var not in script.values:
        raise CaseFormatError(f"the file does not set {var}", file)
    value, lines = script.values[var], script.lines[var]
    if value.size and value.shape[1] < _MIN_COLUMNS[key]:
        raise CaseFormatError(f"{var} rows have {value.shape[1]} columns; MATPOWER needs at "
                              f"least {_MIN_COLUMNS[key]}", file, lines[0] if lines else None)
    if value.size == 0:
        value = np.zeros((0, _MIN_COLUMNS[key]))
    return value, lines


def _buses(bus: np.ndarray, bus_lines: list[int], gen: np.ndarray, gen_lines: list[int],
           basmva: float, file: str) -> np.ndarray:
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
    for row, kind in enumerate(bus[:, 1]):
        if kind == 4:
            raise CaseDataError(f"bus {bus[row, 0]:g} is isolated (MATPOWER type 4); remove it "
                                "or give it a type", "mpc.bus", row + 1, file, bus_lines[row])
        if kind not in _BUS_TYPE:
            raise CaseDataError(f"bus {bus[row, 0]:g} has MATPOWER type {kind:g} (1 PQ, 2 PV, "
                                "3 ref)", "mpc.bus", row + 1, file, bus_lines[row])
        out[row, 9] = _BUS_TYPE[kind]
    index = {b: k for k, b in enumerate(bus[:, 0].tolist())}
    has_gen = np.zeros(n, dtype=bool)
    generation = np.zeros((n, 4))  # Pg, Qg, Qmax, Qmin summed in MW/MVAr
    for row in range(gen.shape[0]):
        k = index.get(gen[row, 0])
        if k is None:
            raise CaseDataError(f"generator at bus {gen[row, 0]:g}, which is not in mpc.bus",
                                "mpc.gen", row + 1, file, gen_lines[row])
        if gen[row, 7] == 0:
            continue
        generation[k] += gen[row, 1:5]
        if out[k, 9] in (1.0, 2.0) and not has_gen[k]:
            out[k, 1] = gen[row, 5]  # the first generator's set point, as MATPOWER uses
        has_gen[k] = True
    out[:, [3, 4, 10, 11]] = generation / basmva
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
