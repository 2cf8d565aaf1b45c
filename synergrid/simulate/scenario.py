"""Scenarios: disturbances on a timeline, and the intervals of constant topology they imply.

A :class:`Scenario` is an end time, a requested time step (optionally a schedule of
steps, as PST's ``sw_con`` gives) and a list of :class:`Event` objects in time order:
faults, line switching, load and mechanical-power steps.  :meth:`Scenario.segments`
checks the events against a case and cuts the run into :class:`Segment` intervals within
which the network topology is constant; the integrator hits every segment boundary
exactly.  Scenarios are read from and written to TOML (``docs/scenarios.md``), and a
PST file's own ``sw_con`` is turned into one by :func:`scenario_from_sw_con`.

Conventions: times in s; buses and machines by their NUMBERS in the case; a line by
``(from bus, to bus, circuit)`` with the two buses in either order and ``circuit`` the
1-based position among the rows joining them, in file order; impedances and load powers
per unit on the system base, mechanical power per unit on the machine base.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

from synergrid import _toml
from synergrid.errors import SimulationError
from synergrid.network.topology import Topology

#: Event kinds and the fields (besides ``t`` and ``kind``) each one takes.
EVENT_FIELDS: dict[str, tuple[str, ...]] = {
    "fault": ("bus", "line", "at", "impedance"),
    "clear_fault": ("bus", "line"),
    "open_line": ("line", "end", "at"),
    "trip_line": ("line",),
    "reclose_line": ("line",),
    "load_step": ("bus", "value"),
    "pm_step": ("machine", "value"),
}

#: Fields an event kind cannot do without.
_REQUIRED: dict[str, tuple[str, ...]] = {
    "open_line": ("line",),
    "trip_line": ("line",),
    "reclose_line": ("line",),
    "load_step": ("bus", "value"),
    "pm_step": ("machine", "value"),
}

_ALL_FIELDS = ("bus", "line", "at", "end", "impedance", "machine", "value")
_ENDS = ("near", "far", "both")

#: Step PST uses for an ``sw_con`` row whose time step is 0.
PST_DEFAULT_DT = 0.01

#: sw_con fault types, by PST's numbering.
_SW_TYPES = {0: "three-phase fault", 1: "line-to-ground fault", 2: "line-to-line-to-ground fault",
             3: "line-to-line fault", 4: "loss of line", 5: "loss of load", 6: "no fault",
             7: "three-phase fault without loss of line"}


class _FieldError(ValueError):
    """A bad event field; the caller adds where the event came from."""

    def __init__(self, message: str, name: str | None = None):
        super().__init__(f"field '{name}': {message}" if name else message)


@dataclass(frozen=True)
class Event:
    """One disturbance at time ``t`` (s).

    ``kind`` and its fields:

    - ``"fault"``: three-phase fault to ground, either at ``bus`` or on ``line`` at the end
      ``at`` (a bus number; default the first bus of ``line``); ``impedance`` Zf in pu
      (default 0, bolted).
    - ``"clear_fault"``: removes the fault at ``bus`` or on ``line`` (all faults if
      neither is given) without switching anything.
    - ``"open_line"``: opens ``line`` at one end: ``end="near"`` is the bus ``at`` or, if
      ``at`` is not given, the end where the line's fault is; ``"far"`` the other end;
      ``"both"`` (default) both ends.  A fault stays on the line after its own end is
      opened, fed from the far end (PST's semantics).
    - ``"trip_line"``: opens both ends of ``line``.
    - ``"reclose_line"``: puts ``line`` back in service; a fault on it is gone.
    - ``"load_step"``: adds ``value`` = dP + j dQ (pu, system base) of constant-impedance
      load at ``bus``.
    - ``"pm_step"``: adds ``value`` = dPm (pu, machine base) to the mechanical power input
      of ``machine`` (a machine number).

    ``line`` may be given as ``(from, to)`` or ``(from, to, circuit)``; it is stored as
    three integers.  Complex values may be given as ``[real, imag]``.
    """

    t: float
    kind: str
    bus: int | None = None
    line: tuple[int, int, int] | None = None
    at: int | None = None
    end: str | None = None
    impedance: complex | None = None
    machine: int | None = None
    value: complex | float | None = None

    def __post_init__(self) -> None:
        given = {name: getattr(self, name) for name in _ALL_FIELDS if getattr(self, name) is not None}
        try:
            t = _time(self.t, "t")
            fields = _check_event(self.kind, given)
        except _FieldError as exc:
            raise SimulationError(str(exc), device=f"{self.kind} event") from None
        object.__setattr__(self, "t", t)
        for name in _ALL_FIELDS:
            object.__setattr__(self, name, fields.get(name))

    def fields(self) -> dict[str, Any]:
        """The fields this event sets, besides ``t`` and ``kind``."""
        return {name: getattr(self, name) for name in _ALL_FIELDS if getattr(self, name) is not None}

    def describe(self) -> str:
        """A short sentence: what happens, and where."""
        line = f"line {self.line[0]}-{self.line[1]} (circuit {self.line[2]})" if self.line else ""
        if self.kind == "fault":
            z = "bolted" if self.impedance == 0 else f"Zf = {_cstr(self.impedance)} pu"
            where = f"at bus {self.bus}" if self.bus is not None else f"on {line} at bus {self.at}"
            return f"three-phase fault {where}, {z}"
        if self.kind == "clear_fault":
            what = (f"at bus {self.bus}" if self.bus is not None
                    else f"on {line}" if self.line else "everywhere")
            return f"fault cleared {what}, nothing switched"
        if self.kind == "open_line":
            end = {"both": "at both ends", "near": "at its near end", "far": "at its far end"}[self.end]
            return f"{line} opened {end}" + (f" (near end = bus {self.at})" if self.at else "")
        if self.kind == "trip_line":
            return f"{line} tripped (both ends opened)"
        if self.kind == "reclose_line":
            return f"{line} reclosed"
        if self.kind == "load_step":
            return f"load step {_cstr(self.value)} pu at bus {self.bus}"
        return f"mechanical power step {self.value:+g} pu at machine {self.machine}"


@dataclass(frozen=True)
class Segment:
    """An interval ``[t0, t1)`` with constant topology and one requested time step."""

    t0: float
    t1: float
    topology: Topology
    dt_requested: float

    def steps(self) -> tuple[float, int]:
        """``(h, n)``: the step length and number of steps PST's rule gives (:func:`pst_steps`)."""
        return pst_steps(self.t0, self.t1, self.dt_requested)


@dataclass(frozen=True)
class Scenario:
    """A simulation run: end time, time step(s) and events in time order.

    ``dt_schedule`` rows ``(t_from, dt)`` change the requested step from ``t_from`` on
    (before the first row, and when there are none, ``dt`` applies).  ``source`` names the
    file the scenario was read from, for error messages; it does not take part in
    comparisons.
    """

    t_end: float
    events: tuple[Event, ...] = ()
    dt: float = 0.01
    dt_schedule: tuple[tuple[float, float], ...] = ()
    name: str = ""
    source: str | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        where = f"{self.source}" if self.source else None
        try:
            t_end = _time(self.t_end, "t_end")
            if t_end <= 0:
                raise _FieldError(f"must be > 0, got {t_end:g}", "t_end")
            dt = _step(self.dt, "dt")
            schedule = _schedule(self.dt_schedule, t_end)
        except _FieldError as exc:
            raise SimulationError(str(exc), device=where) from None
        events = tuple(self.events)
        last = 0.0
        for i, ev in enumerate(events, start=1):
            if not isinstance(ev, Event):
                raise SimulationError(f"event {i} is a {type(ev).__name__}, not an Event",
                                      device=where)
            ctx = _context(self.source, i, ev.kind)
            if ev.t < last:
                raise SimulationError(f"events out of time order: this event is at "
                                      f"t = {ev.t:g} s, after one at t = {last:g} s", ev.t, ctx)
            if ev.t >= t_end:
                raise SimulationError(f"the event is not before the end time "
                                      f"t_end = {t_end:g} s", ev.t, ctx)
            last = ev.t
        object.__setattr__(self, "t_end", t_end)
        object.__setattr__(self, "dt", dt)
        object.__setattr__(self, "dt_schedule", schedule)
        object.__setattr__(self, "events", events)
        object.__setattr__(self, "name", str(self.name))

    # ------------------------------------------------------------------ timeline
    def dt_at(self, t: float) -> float:
        """The requested time step in force at time ``t``."""
        dt = self.dt
        for t_from, step in self.dt_schedule:
            if t_from <= t:
                dt = step
        return dt

    def boundaries(self) -> list[float]:
        """Sorted distinct times where a segment starts or ends: 0, events, step changes, t_end."""
        times = {0.0, self.t_end}
        times.update(ev.t for ev in self.events)
        times.update(t for t, _ in self.dt_schedule)
        return sorted(times)

    def segments(self, case) -> list[Segment]:
        """The intervals of constant topology, checked against ``case``.

        Events at one time are applied in the order given; the network of a segment is
        the one after all events at its start time.  Raises :class:`SimulationError`
        naming the event (index from 1, time, file) for an unknown line, bus or machine
        or an impossible switching sequence.
        """
        rows = self._resolve(case)
        state = _NetworkState(case)
        bounds = self.boundaries()
        segments = []
        k = 0
        for t0, t1 in zip(bounds[:-1], bounds[1:]):
            while k < len(self.events) and self.events[k].t <= t0:
                ev = self.events[k]
                try:
                    state.apply(ev, rows[k])
                except _FieldError as exc:
                    raise SimulationError(str(exc), ev.t, _context(self.source, k + 1, ev.kind)) from None
                k += 1
            segments.append(Segment(t0, t1, state.topology(), self.dt_at(t0)))
        return segments

    def pm_steps(self, case) -> list[tuple[float, int, float]]:
        """``(t, machine row (0-based), dPm)`` of every ``pm_step`` event, checked against ``case``."""
        rows = self._resolve(case)
        return [(ev.t, rows[k], float(ev.value))
                for k, ev in enumerate(self.events) if ev.kind == "pm_step"]

    def validate(self, case) -> "Scenario":
        """Check every event against ``case`` (lines, buses, machines, switching order)."""
        self.segments(case)
        return self

    def _resolve(self, case) -> list[int | None]:
        """The line row or machine row each event refers to (None where it has none)."""
        rows: list[int | None] = []
        for i, ev in enumerate(self.events, start=1):
            try:
                rows.append(_resolve_event(case, ev))
            except _FieldError as exc:
                raise SimulationError(str(exc), ev.t, _context(self.source, i, ev.kind)) from None
        return rows

    # ------------------------------------------------------------------ variants
    def until(self, t_end: float) -> "Scenario":
        """The same scenario ending at ``t_end``; events and step changes from ``t_end`` on dropped."""
        return replace(self, t_end=t_end, events=tuple(e for e in self.events if e.t < t_end),
                       dt_schedule=tuple(r for r in self.dt_schedule if r[0] < t_end))

    def with_dt(self, dt: float) -> "Scenario":
        """The same scenario with one requested step ``dt`` everywhere (schedule dropped)."""
        return replace(self, dt=dt, dt_schedule=())

    def describe(self) -> str:
        """The timeline as text, one event per line."""
        head = f"{self.name or 'scenario'}: 0 to {self.t_end:g} s"
        lines = [head] + [f"  t = {ev.t:g} s: {ev.describe()}" for ev in self.events]
        if not self.events:
            lines.append("  no events (flat run)")
        return "\n".join(lines)

    # ------------------------------------------------------------------ dict / TOML
    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str | None = None) -> "Scenario":
        """Build a scenario from the TOML layout (``docs/scenarios.md``), with clear errors.

        Errors name the file (``source``), the event index (from 1) and the field.
        """
        where = source
        if not isinstance(data, Mapping):
            raise SimulationError("a scenario must be a table of fields", device=where)
        allowed = ("name", "t_end", "dt", "dt_schedule", "event")
        for key in data:
            if key not in allowed:
                raise SimulationError(f"unknown field '{key}'; a scenario has the fields "
                                      f"{', '.join(allowed)}", device=where)
        if "t_end" not in data:
            raise SimulationError("missing field 't_end' (end time in s)", device=where)
        name = data.get("name", "")
        if not isinstance(name, str):
            raise SimulationError("field 'name' must be a string", device=where)
        raw_events = data.get("event", [])
        if not isinstance(raw_events, list):
            raise SimulationError("'event' must be a list of tables ([[event]] in TOML)",
                                  device=where)
        events = []
        for i, raw in enumerate(raw_events, start=1):
            events.append(_event_from_dict(raw, source, i))
        try:
            schedule = tuple(_pair(r, "dt_schedule") for r in data.get("dt_schedule", ()))
        except _FieldError as exc:
            raise SimulationError(str(exc), device=where) from None
        return cls(t_end=data["t_end"], events=tuple(events), dt=data.get("dt", 0.01),
                   dt_schedule=schedule, name=name, source=source)

    def to_dict(self) -> dict[str, Any]:
        """The TOML layout as plain Python data (complex values as ``[real, imag]``)."""
        out: dict[str, Any] = {}
        if self.name:
            out["name"] = self.name
        out["t_end"] = self.t_end
        out["dt"] = self.dt
        if self.dt_schedule:
            out["dt_schedule"] = [list(r) for r in self.dt_schedule]
        out["event"] = []
        for ev in self.events:
            row: dict[str, Any] = {"t": ev.t, "kind": ev.kind}
            for name, value in ev.fields().items():
                if isinstance(value, complex):
                    value = [value.real, value.imag]
                elif isinstance(value, tuple):
                    value = list(value)
                row[name] = value
            out["event"].append(row)
        return out

    def to_toml(self) -> str:
        """The scenario as TOML text that :func:`load_scenario` reads back to an equal scenario."""
        return _toml.dumps(self.to_dict())


# ---------------------------------------------------------------------- public functions
def pst_steps(t0: float, t1: float, dt_requested: float) -> tuple[float, int]:
    """PST's step rule for one interval: ``n = max(1, fix((t1 - t0)/dt))``, ``h = (t1 - t0)/n``.

    Computed in the same floating-point order as PST, so that e.g. (0.15 - 0.1)/0.005
    = 9.999999999999998 gives 9 steps of 0.0055556 s, as PST takes.
    """
    if not (dt_requested > 0 and math.isfinite(dt_requested)):
        raise SimulationError(f"the time step must be a positive number, got {dt_requested!r}")
    span = t1 - t0
    if not span > 0:
        raise SimulationError(f"empty interval [{t0:g}, {t1:g}]")
    n = max(1, math.trunc(span / dt_requested))
    return span / n, n


def uniform_steps(t0: float, t1: float, dt_requested: float) -> tuple[float, int]:
    """The fewest equal steps of at most ``dt_requested`` that span ``[t0, t1]`` exactly.

    The rule for ``rk4`` and ``heun``: unlike :func:`pst_steps` it never stretches the step
    when ``(t1 - t0)/dt`` falls a rounding error short of a whole number ((0.24 - 0.19)/0.01
    gives 5 steps of 0.01 s, not 4 of 0.0125 s).
    """
    pst_steps(t0, t1, dt_requested)  # same argument checks
    ratio = (t1 - t0) / dt_requested
    n = max(1, math.ceil(ratio - 1e-9 * max(ratio, 1.0)))
    return (t1 - t0) / n, n


def scenario_from_sw_con(case) -> Scenario:
    """The scenario PST's ``s_simu`` runs for the case's ``sw_con`` matrix.

    Row 1 is the start (t = 0) and its time step; row 2 applies the disturbance; row 3
    opens the near end of the faulted line (the fault stays on the line, fed from the far
    end); row 4 opens the far end, and the line stays out; every row sets the step
    requested until the next row (0 means PST's default 0.01 s); the last row is the end
    time.  Fault types: 0 three-phase fault at ``bus`` on the line ``bus``-``far_bus``
    (first such row in the file); 7 three-phase fault at ``bus`` with no loss of line (the
    network returns to pre-fault at row 3); 4 loss of the line ``bus``-``far_bus`` at row 2
    with no fault; 6 no disturbance.  Unbalanced faults (1-3) and loss of load (5) raise
    :class:`SimulationError` naming the row.
    """
    if not case.has("sw_con"):
        raise SimulationError(f"case {case.name} has no sw_con (switching) matrix; "
                              "give a scenario file")
    sw = case.sw_con
    n = len(sw)

    def where(row: int) -> str:
        line = case.line_of("sw_con", row)
        loc = f" ({Path(case.source).name}:{line})" if case.source and line else ""
        return f"sw_con row {row + 1}{loc}"

    if n < 2:
        raise SimulationError("needs a start row and an end row", device=where(0))
    times = [float(x) for x in sw.t]
    if times[0] != 0.0:
        raise SimulationError(f"the first row must start at t = 0, not {times[0]:g} s",
                              device=where(0))
    for k in range(1, n):
        if times[k] < times[k - 1]:
            raise SimulationError(f"time {times[k]:g} s is before the previous row's "
                                  f"{times[k - 1]:g} s", device=where(k))
    if times[-1] <= 0:
        raise SimulationError("the last row (the end time) must be after t = 0", device=where(n - 1))

    schedule: dict[float, float] = {}
    for k in range(n - 1):
        step = float(sw.dt[k])
        schedule[times[k]] = step if step > 0 else PST_DEFAULT_DT

    events: list[Event] = []
    summary = "no disturbance"
    if n >= 3:
        ftype = int(sw.fault_type[1])
        near, far = int(sw.bus[1]), int(sw.far_bus[1])
        kind = _SW_TYPES.get(ftype, f"type {ftype}")
        if ftype in (1, 2, 3):
            raise SimulationError(f"{kind} (fault type {ftype}) is not modelled: synergrid "
                                  "simulates balanced three-phase networks only", times[1], where(1))
        if ftype == 5:
            raise SimulationError("loss of load (fault type 5) is not read from sw_con; write "
                                  "it as a load_step event in a scenario file", times[1], where(1))
        if ftype not in _SW_TYPES:
            raise SimulationError(f"unknown fault type {ftype} (PST knows 0-7)", times[1], where(1))
        if near not in set(int(b) for b in case.bus.number) and ftype != 6:
            raise SimulationError(f"bus {near} is not in the bus table", times[1], where(1))
        line = (near, far, 1)
        if ftype in (0, 4):
            try:
                _line_row(case, line)
            except _FieldError as exc:
                raise SimulationError(str(exc), times[1], where(1)) from None
        if ftype == 0:
            events.append(Event(times[1], "fault", line=line, at=near))
            summary = f"three-phase fault at bus {near} on line {near}-{far} at {times[1]:g} s"
            if n >= 4:
                events.append(Event(times[2], "open_line", line=line, end="near"))
                summary += f", near end opened at {times[2]:g} s"
            if n >= 5:
                events.append(Event(times[3], "open_line", line=line, end="far"))
                summary += f", far end at {times[3]:g} s"
        elif ftype == 7:
            events.append(Event(times[1], "fault", bus=near))
            summary = f"three-phase fault at bus {near} at {times[1]:g} s"
            if n >= 4:
                events.append(Event(times[2], "clear_fault", bus=near))
                summary += f", cleared without loss of line at {times[2]:g} s"
        elif ftype == 4:
            events.append(Event(times[1], "trip_line", line=line))
            summary = f"line {near}-{far} lost at {times[1]:g} s"
    t_end = times[-1]
    return Scenario(t_end=t_end, events=tuple(e for e in events if e.t < t_end),
                    dt=schedule[0.0], dt_schedule=tuple(sorted(schedule.items())),
                    name=f"{case.name} sw_con: {summary}",
                    source=f"{case.source or case.name} sw_con")


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario TOML file (``docs/scenarios.md``)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise SimulationError(f"cannot read scenario file: {exc.strerror}", device=str(p)) from None
    except UnicodeDecodeError:
        raise SimulationError("not a text (UTF-8) file; a scenario is TOML text", device=str(p)) from None
    try:
        data = _toml.loads(text)
    except _toml.TOMLDecodeError as exc:
        raise SimulationError(f"not valid TOML: {exc}", device=str(p)) from None
    return Scenario.from_dict(data, source=str(p))


def dump_scenario(scenario: Scenario, path: str | Path) -> None:
    """Write ``scenario`` as TOML to ``path``."""
    Path(path).write_text(scenario.to_toml(), encoding="utf-8")


# ---------------------------------------------------------------------- event checks
def _event_from_dict(raw: Any, source: str | None, index: int) -> Event:
    if not isinstance(raw, Mapping):
        raise SimulationError("an event must be a table of fields", device=_context(source, index, "?"))
    kind = raw.get("kind")
    ctx = _context(source, index, kind if isinstance(kind, str) else "?")
    t = raw.get("t")
    try:
        if "t" not in raw:
            raise _FieldError("missing (event time in s)", "t")
        t = _time(t, "t")
        if not isinstance(kind, str):
            raise _FieldError(f"missing or not a string; one of {', '.join(EVENT_FIELDS)}", "kind")
        fields = {k: v for k, v in raw.items() if k not in ("t", "kind")}
        fields = _check_event(kind, fields)
    except _FieldError as exc:
        raise SimulationError(str(exc), t if isinstance(t, float) else None, ctx) from None
    return Event(t, kind, **fields)


def _check_event(kind: str, given: dict[str, Any]) -> dict[str, Any]:
    """Check and normalise the fields of one event; raises :class:`_FieldError`."""
    if kind not in EVENT_FIELDS:
        raise _FieldError(f"unknown kind {kind!r}; the kinds are {', '.join(EVENT_FIELDS)}", "kind")
    allowed = EVENT_FIELDS[kind]
    for name in given:
        if name not in allowed:
            raise _FieldError(f"not a field of a {kind} event (its fields: "
                              f"{', '.join(allowed) or 'none'})", name)
    for name in _REQUIRED.get(kind, ()):
        if name not in given:
            raise _FieldError(f"missing (a {kind} event needs {', '.join(_REQUIRED[kind])})", name)
    out: dict[str, Any] = {}
    if "bus" in given:
        out["bus"] = _number(given["bus"], "bus")
    if "machine" in given:
        out["machine"] = _number(given["machine"], "machine")
    if "line" in given:
        out["line"] = _line(given["line"])
    if kind in ("fault", "clear_fault") and "bus" in out and "line" in out:
        raise _FieldError(f"a {kind} event takes either 'bus' or 'line', not both", "line")
    if "at" in given:
        at = _number(given["at"], "at")
        if "line" not in out:
            raise _FieldError("only goes with 'line' (it names one of the line's ends)", "at")
        if at not in out["line"][:2]:
            raise _FieldError(f"must be one of the buses of 'line', {out['line'][0]} or "
                              f"{out['line'][1]}; got {at}", "at")
        out["at"] = at
    if kind == "fault":
        if "line" not in out and "bus" not in out:
            raise _FieldError("a fault needs 'bus' (bus fault) or 'line' (line fault, with 'at')",
                              "bus")
        if "line" in out and "at" not in out:
            out["at"] = out["line"][0]
        z = _complex(given.get("impedance", 0.0), "impedance")
        if z.real < 0:
            raise _FieldError(f"the fault resistance must not be negative, got {z.real:g}",
                              "impedance")
        out["impedance"] = z
    if kind == "open_line":
        end = given.get("end", "both")
        if end not in _ENDS:
            raise _FieldError(f"must be one of {', '.join(_ENDS)}, got {end!r}", "end")
        out["end"] = end
    if kind == "load_step":
        out["value"] = _complex(given["value"], "value")
    if kind == "pm_step":
        v = _complex(given["value"], "value")
        if v.imag != 0:
            raise _FieldError("a mechanical power step is a real number", "value")
        out["value"] = v.real
    return out


def _time(x: Any, name: str) -> float:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise _FieldError(f"must be a number (s), got {x!r}", name)
    t = float(x)
    if not math.isfinite(t) or t < 0:
        raise _FieldError(f"must be a finite time >= 0, got {t:g}", name)
    return t


def _step(x: Any, name: str) -> float:
    dt = _time(x, name)
    if dt <= 0:
        raise _FieldError(f"must be > 0, got {dt:g}", name)
    return dt


def _pair(row: Any, name: str) -> tuple[float, float]:
    if not isinstance(row, (list, tuple)) or len(row) != 2:
        raise _FieldError(f"rows must be [t_from, dt] pairs, got {row!r}", name)
    return (_time(row[0], name), _step(row[1], name))


def _schedule(rows: Sequence, t_end: float) -> tuple[tuple[float, float], ...]:
    out = tuple(_pair(r, "dt_schedule") for r in rows)
    for k, (t, _) in enumerate(out):
        if k and t <= out[k - 1][0]:
            raise _FieldError(f"times must increase: {t:g} s after {out[k - 1][0]:g} s", "dt_schedule")
        if t >= t_end:
            raise _FieldError(f"row at {t:g} s is not before t_end = {t_end:g} s", "dt_schedule")
    return out


def _number(x: Any, name: str) -> int:
    if isinstance(x, bool) or not isinstance(x, (int, float)) or x != int(x) or x <= 0:
        raise _FieldError(f"must be a positive whole number, got {x!r}", name)
    return int(x)


def _line(x: Any) -> tuple[int, int, int]:
    if isinstance(x, (str, bytes)) or not isinstance(x, Sequence) or len(x) not in (2, 3):
        raise _FieldError(f"must be [from_bus, to_bus] or [from_bus, to_bus, circuit], got {x!r}",
                          "line")
    f, t = _number(x[0], "line"), _number(x[1], "line")
    c = _number(x[2], "line") if len(x) == 3 else 1
    if f == t:
        raise _FieldError(f"the two buses must differ, got {f} twice", "line")
    return (f, t, c)


def _complex(x: Any, name: str) -> complex:
    if isinstance(x, (list, tuple)):
        if len(x) != 2 or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in x):
            raise _FieldError(f"must be a number or [real, imag], got {x!r}", name)
        z = complex(float(x[0]), float(x[1]))
    elif isinstance(x, (int, float, complex)) and not isinstance(x, bool):
        z = complex(x)
    else:
        raise _FieldError(f"must be a number or [real, imag], got {x!r}", name)
    if not (math.isfinite(z.real) and math.isfinite(z.imag)):
        raise _FieldError(f"must be finite, got {x!r}", name)
    return z


# ---------------------------------------------------------------------- case resolution
def _line_row(case, line: tuple[int, int, int]) -> int:
    """0-based row of circuit ``line[2]`` between buses ``line[0]`` and ``line[1]``."""
    f, t, c = line
    buses = set(int(b) for b in case.bus.number)
    for b in (f, t):
        if b not in buses:
            raise _FieldError(f"bus {b} is not in the bus table of case {case.name}", "line")
    lf, lt = case.line.from_bus, case.line.to_bus
    rows = [r for r in range(len(lf)) if {int(lf[r]), int(lt[r])} == {f, t}]
    if not rows:
        raise _FieldError(f"case {case.name} has no line between buses {f} and {t}", "line")
    if c > len(rows):
        raise _FieldError(f"case {case.name} has {len(rows)} circuit(s) between buses {f} and {t}, "
                          f"not {c}", "line")
    return rows[c - 1]


def _resolve_event(case, ev: Event) -> int | None:
    if ev.bus is not None and ev.bus not in set(int(b) for b in case.bus.number):
        raise _FieldError(f"bus {ev.bus} is not in the bus table of case {case.name}", "bus")
    if ev.machine is not None:
        numbers = [int(m) for m in case.mac_con.number]
        if ev.machine not in numbers:
            raise _FieldError(f"case {case.name} has no machine {ev.machine} "
                              f"(machines: {', '.join(map(str, numbers)) or 'none'})", "machine")
        return numbers.index(ev.machine)
    if ev.line is not None:
        return _line_row(case, ev.line)
    return None


class _NetworkState:
    """The switching state while events are applied in order: which line ends are open,
    which faults are on, how much load has been added."""

    def __init__(self, case):
        self.ends = {r: (int(case.line.from_bus[r]), int(case.line.to_bus[r]))
                     for r in range(len(case.line))}
        self.opened: dict[int, set[int]] = {}
        self.line_faults: dict[int, tuple[int, complex]] = {}
        self.bus_faults: dict[int, complex] = {}
        self.loads: dict[int, complex] = {}

    def apply(self, ev: Event, row: int | None) -> None:
        kind = ev.kind
        if kind == "fault":
            if ev.bus is not None:
                if ev.bus in self.bus_faults:
                    raise _FieldError(f"bus {ev.bus} is already faulted", "bus")
                self.bus_faults[ev.bus] = ev.impedance
            else:
                if row in self.opened:
                    raise _FieldError("the line is not in service at both ends", "line")
                if row in self.line_faults:
                    raise _FieldError("the line already carries a fault", "line")
                self.line_faults[row] = (ev.at, ev.impedance)
        elif kind == "clear_fault":
            if ev.bus is not None:
                if self.bus_faults.pop(ev.bus, None) is None:
                    raise _FieldError(f"there is no fault at bus {ev.bus} to clear", "bus")
            elif ev.line is not None:
                if self.line_faults.pop(row, None) is None:
                    raise _FieldError("there is no fault on this line to clear", "line")
            else:
                if not (self.bus_faults or self.line_faults):
                    raise _FieldError("there is no fault to clear")
                self.bus_faults.clear()
                self.line_faults.clear()
        elif kind in ("open_line", "trip_line"):
            ends = set(self.ends[row])
            if kind == "open_line" and ev.end != "both":
                near = ev.at if ev.at is not None else self.line_faults.get(row, (None,))[0]
                if near is None:
                    raise _FieldError("'near'/'far' needs 'at' or a fault on the line to say "
                                      "which end is near", "end")
                ends = {near} if ev.end == "near" else ends - {near}
            already = self.opened.setdefault(row, set())
            if ends <= already:
                raise _FieldError(f"the line is already open at bus "
                                  f"{' and '.join(map(str, sorted(ends)))}", "line")
            already.update(ends)
        elif kind == "reclose_line":
            if row not in self.opened and row not in self.line_faults:
                raise _FieldError("the line is already in service", "line")
            self.opened.pop(row, None)
            self.line_faults.pop(row, None)
        elif kind == "load_step":
            self.loads[ev.bus] = self.loads.get(ev.bus, 0j) + ev.value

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
                bus_faults[at] = _parallel(bus_faults[at], z) if at in bus_faults else z
        stub_rows = {s[0] for s in stubs}
        out = frozenset(r for r in self.opened if r not in stub_rows)
        return Topology(lines_out=out, bus_faults=tuple(bus_faults.items()),
                        stub_faults=tuple(stubs), load_steps=tuple(self.loads.items()))


def _parallel(z1: complex, z2: complex) -> complex:
    """Two fault impedances at one bus, in parallel (a bolted one wins)."""
    if z1 == 0 or z2 == 0:
        return 0j
    return z1 * z2 / (z1 + z2)


# ---------------------------------------------------------------------- text helpers
def _context(source: str | None, index: int, kind: str) -> str:
    return f"{source + ': ' if source else ''}event {index} ({kind})"


def _cstr(z: complex) -> str:
    return f"{z.real:g}{z.imag:+g}j"
