"""The switching state of a case while events are applied in order, and its Topology.

:class:`SwitchingState` records which line ends are open, which faults are on and how much
load has been added; each event type changes it (``Event.apply``), and
:meth:`SwitchingState.topology` turns it into the :class:`~synergrid.network.topology.Topology`
that the reduced network of a segment is cached on.  :func:`line_row` and
:func:`check_bus` resolve the bus numbers and line triples of events against a case.
"""

from __future__ import annotations

import numpy as np

from synergrid.network.topology import Topology
from synergrid.simulate.scenario.fields import FieldError


def check_bus(case, bus: int, name: str = "bus") -> None:
    """Raise :class:`FieldError` unless ``bus`` is a bus number of ``case``."""
    if not np.any(case.bus.number == bus):
        raise FieldError(f"bus {bus} is not in the bus table of case {case.name}", name)


def line_row(case, line: tuple[int, int, int]) -> int:
    """0-based row of circuit ``line[2]`` between buses ``line[0]`` and ``line[1]``."""
    f, t, c = line
    for b in (f, t):
        check_bus(case, b, "line")
    lf, lt = case.line.from_bus, case.line.to_bus
    rows = np.flatnonzero(((lf == f) & (lt == t)) | ((lf == t) & (lt == f))).tolist()
    if not rows:
        raise FieldError(f"case {case.name} has no line between buses {f} and {t}", "line")
    if c > len(rows):
        raise FieldError(f"case {case.name} has {len(rows)} circuit(s) between buses {f} and "
                         f"{t}, not {c}", "line")
    return rows[c - 1]


def machine_row(case, machine: int) -> int:
    """0-based ``mac_con`` row of machine number ``machine``."""
    numbers = [int(m) for m in case.mac_con.number]
    if machine not in numbers:
        raise FieldError(f"case {case.name} has no machine {machine} "
                         f"(machines: {', '.join(map(str, numbers)) or 'none'})", "machine")
    return numbers.index(machine)


class SwitchingState:
    """Which line ends are open, which faults are on, how much load has been added.

    ``opened[row]`` holds the bus numbers of the open ends of line ``row``;
    ``line_faults[row] = (bus of the faulted end, Zf)``; ``bus_faults[bus] = Zf``;
    ``loads[bus] = dS`` (pu, system base).
    """

    def __init__(self, case):
        line = case.line
        self.ends = dict(enumerate(zip(line.from_bus.astype(int).tolist(),
                                       line.to_bus.astype(int).tolist())))
        self.opened: dict[int, set[int]] = {}
        self.line_faults: dict[int, tuple[int, complex]] = {}
        self.bus_faults: dict[int, complex] = {}
        self.loads: dict[int, complex] = {}

    def open_ends(self, row: int, ends: set[int]) -> None:
        """Open line ``row`` at the buses ``ends``; opening an open end again is an error."""
        already = self.opened.setdefault(row, set())
        if ends <= already:
            raise FieldError(f"the line is already open at bus "
                             f"{' and '.join(map(str, sorted(ends)))}", "line")
        already.update(ends)

    def topology(self) -> Topology:
        """The Topology of the current state.

        A line fault with both ends closed is a fault at the bus of its end; with only
        that end open it is a stub fault fed from the other end; with the other end open
        the fault is still at the bus.  A line open at one end and carrying no fault there
        is taken out entirely: the charging of a line energised from one end is neglected.
        """
        bus_faults = dict(self.bus_faults)
        stubs = []
        for row, (at, z) in self.line_faults.items():
            open_ends = self.opened.get(row, set())
            if open_ends == {at}:
                stubs.append((row, at, z))
            elif at not in open_ends:
                bus_faults[at] = parallel(bus_faults[at], z) if at in bus_faults else z
        stub_rows = {s[0] for s in stubs}
        out = frozenset(r for r in self.opened if r not in stub_rows)
        return Topology(lines_out=out, bus_faults=tuple(bus_faults.items()),
                        stub_faults=tuple(stubs), load_steps=tuple(self.loads.items()))


def parallel(z1: complex, z2: complex) -> complex:
    """Two fault impedances at one bus, in parallel (a bolted one wins)."""
    if z1 == 0 or z2 == 0:
        return 0j
    return z1 * z2 / (z1 + z2)
