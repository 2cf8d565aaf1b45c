"""The switching state of a network: lines out, faults, load changes.

A :class:`Topology` describes how the network of a case differs from its pre-disturbance
state during one interval of a simulation.  It is what the reduced network is cached on:
two intervals with equal topologies share one reduced, factorised network.  Its fields are
kept in a canonical order, so that reclosing a line after a fault gives back exactly the
pre-fault key, ``Topology()``.

Conventions: lines are 0-based rows of ``case.line``; buses are bus NUMBERS (``bus``
column 1); impedances and powers are per unit on the system base.
"""

from __future__ import annotations

from dataclasses import dataclass

from synergrid.errors import SimulationError


@dataclass(frozen=True)
class Topology:
    """Network state of one interval, relative to the pre-disturbance network.

    Attributes
    ----------
    lines_out : frozenset[int]
        Line rows (0-based) disconnected at both ends.
    bus_faults : tuple[tuple[int, complex], ...]
        ``(bus number, Zf)``: three-phase shunt faults to ground at a bus, with fault
        impedance ``Zf`` (``0`` = bolted).
    stub_faults : tuple[tuple[int, int, complex], ...]
        ``(line row, bus number of the OPENED end, Zf)``: the line is disconnected from
        that bus and the fault stays on the open line end, fed from the other end
        (PST's "near end opened": a dummy bus at the line end carries the fault).
    load_steps : tuple[tuple[int, complex], ...]
        ``(bus number, dS = dP + j dQ)``: cumulative constant-impedance load changes,
        converted to an admittance with the pre-disturbance bus voltage magnitude.
    """

    lines_out: frozenset[int] = frozenset()
    bus_faults: tuple[tuple[int, complex], ...] = ()
    stub_faults: tuple[tuple[int, int, complex], ...] = ()
    load_steps: tuple[tuple[int, complex], ...] = ()

    def __post_init__(self) -> None:
        lines_out = frozenset(int(r) for r in self.lines_out)
        bus_faults = tuple(sorted(((int(b), complex(z)) for b, z in self.bus_faults),
                                  key=lambda f: f[0]))
        stub_faults = tuple(sorted(((int(r), int(b), complex(z)) for r, b, z in self.stub_faults),
                                   key=lambda f: f[:2]))
        load_steps = tuple(sorted(((int(b), complex(s)) for b, s in self.load_steps
                                   if complex(s) != 0), key=lambda f: f[0]))
        _no_repeats("bus fault at bus", [b for b, _ in bus_faults])
        _no_repeats("stub fault on line row", [r for r, _, _ in stub_faults])
        _no_repeats("load step at bus", [b for b, _ in load_steps])
        both = lines_out.intersection(r for r, _, _ in stub_faults)
        if both:
            raise SimulationError(f"line row {min(both)} is both out of service and carrying "
                                  "a stub fault")
        object.__setattr__(self, "lines_out", lines_out)
        object.__setattr__(self, "bus_faults", bus_faults)
        object.__setattr__(self, "stub_faults", stub_faults)
        object.__setattr__(self, "load_steps", load_steps)

    @property
    def is_intact(self) -> bool:
        """Whether this is the pre-disturbance network (nothing switched, no fault)."""
        return not (self.lines_out or self.bus_faults or self.stub_faults or self.load_steps)

    @property
    def faulted(self) -> bool:
        """Whether any fault (at a bus or on an open line end) is present."""
        return bool(self.bus_faults or self.stub_faults)

    def lines_disconnected(self) -> frozenset[int]:
        """Line rows whose original branch is not in the network (out, or open at one end)."""
        return self.lines_out | frozenset(r for r, _, _ in self.stub_faults)

    def describe(self, case=None) -> str:
        """A one-line human-readable description; with ``case``, lines are named by bus pair."""
        def line_name(row: int) -> str:
            if case is None or row >= len(case.line):
                return f"row {row}"
            return f"{int(case.line.from_bus[row])}-{int(case.line.to_bus[row])} (row {row})"

        parts = []
        parts += [f"fault at bus {b}{_z(z)}" for b, z in self.bus_faults]
        parts += [f"line {line_name(r)} open at bus {b}, fault on the open end{_z(z)}"
                  for r, b, z in self.stub_faults]
        parts += [f"line {line_name(r)} out" for r in sorted(self.lines_out)]
        parts += [f"load step {s.real:+g}{s.imag:+g}j pu at bus {b}" for b, s in self.load_steps]
        return "; ".join(parts) if parts else "pre-disturbance network"


def _z(z: complex) -> str:
    return " (bolted)" if z == 0 else f" (Zf = {z.real:g}{z.imag:+g}j pu)"


def _no_repeats(what: str, keys: list[int]) -> None:
    seen: set[int] = set()
    for k in keys:
        if k in seen:
            raise SimulationError(f"{what} {k} given twice in one topology")
        seen.add(k)
