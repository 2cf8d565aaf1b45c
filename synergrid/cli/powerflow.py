"""``synergrid powerflow CASE_OR_FILE [--csv OUT]``: solve and print the bus table.

For a PSS/E case, ``--circuits`` also lists how scenarios name its branches.
"""

from __future__ import annotations

import argparse

from synergrid.cli.caseargs import (
    add_case_arguments,
    case_notes,
    load_case_from,
    powerflow_options,
)


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("powerflow", help="solve the power flow of a case and print the bus table")
    add_case_arguments(p)
    p.add_argument("--circuits", action="store_true", help="PSS/E case: list each branch "
                   "(I, J, CKT) with the line = [I, J, n] a scenario names it by")
    p.add_argument("--csv", metavar="OUT", help="also write the bus table as CSV "
                   "(the columns of PST reference load flows)")
    p.add_argument("--tol", type=float, default=1e-8,
                   help="mismatch tolerance in pu (default 1e-8)")
    p.add_argument("--max-iter", type=int, default=30, help="iteration limit (default 30)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from synergrid.network import powerflow

    case = load_case_from(args)
    for note in case_notes(case):
        print(note)
    op = powerflow(case, tol=args.tol, max_iter=args.max_iter, **powerflow_options(args))
    print(format_bus_table(op))
    for line in q_limit_switches(op):
        print(line)
    for change in op.tap_changes:
        print(change.describe())
    if args.circuits:
        print(format_circuits(case))
    print(f"\n{case.name}: converged in {op.iterations} iterations, "
          f"largest mismatch {op.max_mismatch:.2e} pu, losses {op.losses.real:.4f} pu "
          f"(base {case.basmva:g} MVA)")
    if args.csv:
        op.to_csv(args.csv)
        print(f"bus table written to {args.csv}")
    return 0


def format_circuits(case) -> str:
    """The PSS/E branches of ``case`` and their scenario names (docs/scenarios.md)."""
    from synergrid.errors import SynergridError

    if case.psse is None:
        raise SynergridError("--circuits: the case was not read from a PSS/E file")
    lines = [f"{'I':>6} {'J':>6} {'CKT':>4}  scenario line"]
    for key in case.psse.circuits:
        if len(key) == 3:
            i, j, n = case.psse.circuit_number(case, *key)
            lines.append(f"{i:>6} {j:>6} {key[2]:>4}  [{i}, {j}, {n}]")
    return "\n".join(lines)


def switched_buses(op) -> list[int]:
    """0-based rows of the generator (PV) buses the power flow switched to PQ at a
    reactive limit."""
    import numpy as np

    return np.flatnonzero((op.case.bus.type == 2) & (op.bus_type == 3)).tolist()


def q_limit_switches(op) -> list[str]:
    """One line per generator bus held at a reactive limit (PV switched to PQ)."""
    from synergrid.network.powerflow import effective_q_limits

    qmax, qmin = effective_q_limits(op.case)
    out = []
    for k in switched_buses(op):
        name, value = ("Qmax", qmax[k]) if abs(op.Qg[k] - qmax[k]) <= abs(op.Qg[k] - qmin[k]) \
            else ("Qmin", qmin[k])
        out.append(f"bus {int(op.bus_numbers[k])}: generator bus switched PV -> PQ at its "
                   f"reactive limit, Qg held at {name} = {value:.4f} pu (PQ* above; "
                   "--no-q-limits keeps it PV)")
    return out


def format_bus_table(op) -> str:
    """The solved bus table as fixed-width text (system base, angles in degrees); a
    generator bus switched to PQ at a reactive limit is typed ``PQ*``."""
    import numpy as np

    kinds = {1: "swing", 2: "PV", 3: "PQ"}
    switched = set(switched_buses(op))
    lines = [f"{'bus':>6} {'type':>5} {'V (pu)':>9} {'angle (deg)':>12} {'Pg':>9} {'Qg':>9} "
             f"{'Pl':>9} {'Ql':>9}"]
    for k, n in enumerate(op.bus_numbers):
        kind = "PQ*" if k in switched else kinds.get(int(op.bus_type[k]), "?")
        lines.append(
            f"{int(n):>6} {kind:>5} {op.V[k]:>9.5f} "
            f"{np.degrees(op.theta[k]):>12.5f} {op.Pg[k]:>9.4f} {op.Qg[k]:>9.4f} "
            f"{op.Pl[k]:>9.4f} {op.Ql[k]:>9.4f}")
    return "\n".join(lines)
