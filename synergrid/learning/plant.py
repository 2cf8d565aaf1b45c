"""The chapter-5 plant: the two-area system's operating conditions and the Table 5.2
synergetic controllers the agents re-tune (docs/theory.md §9.1-§9.2).

Shared by the chapter-5 study, the environments and ``synergrid learn``.  The controllers
are the demo's readings (docs/control.md): variant A, output mode B, sigma = +1 with the
literal adaptation law.  Operating condition 2 has one 13-101 circuit out before the
fault, with the power flow solved on that network (docs/scenarios.md).
"""

from __future__ import annotations

import numpy as np

from synergrid.control import SynergeticExciterController
from synergrid.errors import SynergridError

#: Table 5.2 (chapter 5, printed as plain text): generator -> (alpha, Gamma1, Gamma2, K, k_c).
CHAPTER5_GAINS: dict[int, dict[str, float]] = {
    2: {"alpha": 21.95, "gamma1": 32.74, "gamma2": 31.75, "K": 0.578, "kc": 3.341},
    3: {"alpha": 32.47, "gamma1": 21.65, "gamma2": 17.96, "K": 0.706, "kc": 8.962},
}
#: Operating conditions: 1 (both 13-101 circuits) and 2 (one out before the fault).
OPERATING_CONDITIONS = ("oc1", "oc2")
#: Machine models of the plant: one-axis with x_q (M6) or the case file's two-axis model.
PLANTS = ("one_axis", "two_axis")


def oc2_case(case=None):
    """Operating condition 2: the kundur case without its second 13-101 circuit."""
    from synergrid import cases

    case = cases.load("kundur") if case is None else case
    rows = [r for r in range(len(case.line))
            if {int(case.line.from_bus[r]), int(case.line.to_bus[r])} == {13, 101}]
    if len(rows) < 2:
        raise SynergridError("operating condition 2 needs a case with two 13-101 circuits")
    return case.with_table("line", np.delete(case.line.array, rows[1], axis=0))


def operating_condition(oc: str, *, with_pss: bool = False):
    """The kundur case of operating condition ``oc`` (without its PSS unless asked)."""
    from synergrid import cases

    if oc not in OPERATING_CONDITIONS:
        raise SynergridError(f"unknown operating condition {oc!r}; one of "
                             f"{', '.join(OPERATING_CONDITIONS)}")
    case = oc2_case() if oc == "oc2" else cases.load("kundur")
    if not with_pss:
        case = case.copy()
        case.tables.pop("pss_con", None)
    return case


def table52_controllers(machines=None) -> tuple:
    """The Table 5.2 synergetic controllers (of ``machines``; None: generators 2 and 3)."""
    machines = tuple(CHAPTER5_GAINS) if machines is None else tuple(machines)
    for n in machines:
        if n not in CHAPTER5_GAINS:
            raise SynergridError(f"no Table 5.2 gains for generator {n} (they exist for "
                                 f"generators {', '.join(map(str, CHAPTER5_GAINS))})")
    return tuple(SynergeticExciterController(machine=n, variant="A", output="B",
                                             **CHAPTER5_GAINS[n]) for n in machines)


def machine_models(case, plant: str) -> dict | None:
    """The ``models=`` of :func:`~synergrid.dynamics.build` for ``plant``."""
    if plant not in PLANTS:
        raise SynergridError(f"plant must be one of {', '.join(PLANTS)}, got {plant!r}")
    return None if plant == "two_axis" else {int(n): plant for n in case.mac_con.number}


__all__ = ["CHAPTER5_GAINS", "OPERATING_CONDITIONS", "PLANTS", "oc2_case",
           "operating_condition", "table52_controllers", "machine_models"]
