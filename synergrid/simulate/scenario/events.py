"""Events as types: one frozen dataclass per kind of disturbance.

Each event type owns, in one place, its fields and their validation (:meth:`Event.check`),
its one-line description (:meth:`Event.describe`) and its network effect: what it does to
the :class:`~synergrid.simulate.scenario.switching.SwitchingState` from which the
Topology of a segment is built (:meth:`Event.apply`).  :data:`EVENT_TYPES` is the
registry, kind name → type; nothing outside this module branches on the kind.

Fields and units (docs/scenarios.md): ``t`` in s; ``bus`` and ``machine`` are NUMBERS in
the case; ``line`` is ``(from bus, to bus, circuit)``, the buses in either order,
``circuit`` (default 1) the 1-based position among the rows joining them; impedances and
load powers in pu on the system base, mechanical power in pu on the machine base.

``Event(t, kind, **fields)`` still builds an event from the kind's name (the form the
single ``Event`` class of earlier versions took) and returns an instance of the kind's
type, so ``Event(0.1, "fault", bus=3) == Fault(0.1, bus=3)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

from synergrid.errors import SimulationError
from synergrid.simulate.scenario import fields as fld
from synergrid.simulate.scenario.fields import FieldError
from synergrid.simulate.scenario.switching import (SwitchingState, check_bus, line_row,
                                                   machine_row)

#: Every field name an event type may have (besides ``t``).
ALL_FIELDS = ("bus", "line", "at", "end", "impedance", "machine", "value")
_ENDS = ("near", "far", "both")


class _ByKindName(type):
    """Lets ``Event(t, kind, **fields)`` build the event type registered for ``kind``."""

    def __call__(cls, *args, **kwargs):
        if cls is Event:
            return _from_kind_name(*args, **kwargs)
        return super().__call__(*args, **kwargs)


@dataclass(frozen=True)
class Event(metaclass=_ByKindName):
    """One disturbance at time ``t`` (s); the base of the event types of :data:`EVENT_TYPES`.

    A subclass declares ``kind`` (its name in scenario files), ``FIELDS`` (its dataclass
    fields besides ``t``, all defaulting to None) and ``REQUIRED``, and implements
    :meth:`describe` and :meth:`apply`; it may add checks in :meth:`_check_more`.
    Fields another type has read as ``None`` (as on the single Event class of old).
    """

    t: float

    kind: ClassVar[str] = ""
    FIELDS: ClassVar[tuple[str, ...]] = ()
    REQUIRED: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self) -> None:
        try:
            t = fld.time(self.t, "t")
            checked = self.check(self.fields())
        except FieldError as exc:
            raise SimulationError(str(exc), device=f"{self.kind} event") from None
        object.__setattr__(self, "t", t)
        for name in self.FIELDS:
            object.__setattr__(self, name, checked.get(name))

    def __getattr__(self, name: str) -> Any:
        if name in ALL_FIELDS:  # a field of another event type
            return None
        raise AttributeError(f"{type(self).__name__!r} event has no attribute {name!r}")

    # ------------------------------------------------------------------ fields
    @classmethod
    def check(cls, given: Mapping[str, Any]) -> dict[str, Any]:
        """The fields ``given`` (without ``t``), checked and normalised; :class:`FieldError`."""
        for name in given:
            if name not in cls.FIELDS:
                raise FieldError(f"not a field of a {cls.kind} event (its fields: "
                                 f"{', '.join(cls.FIELDS) or 'none'})", name)
        for name in cls.REQUIRED:
            if name not in given:
                raise FieldError(f"missing (a {cls.kind} event needs "
                                 f"{', '.join(cls.REQUIRED)})", name)
        out: dict[str, Any] = {}
        for name in ("bus", "machine"):
            if name in given:
                out[name] = fld.number(given[name], name)
        if "line" in given:
            out["line"] = fld.line(given["line"])
        cls._check_more(given, out)
        if "at" in given:
            at = fld.number(given["at"], "at")
            if "line" not in out:
                raise FieldError("only goes with 'line' (it names one of the line's ends)", "at")
            if at not in out["line"][:2]:
                raise FieldError(f"must be one of the buses of 'line', {out['line'][0]} or "
                                 f"{out['line'][1]}; got {at}", "at")
            out["at"] = at
        cls._defaults(given, out)
        return out

    @classmethod
    def _check_more(cls, given: Mapping[str, Any], out: dict[str, Any]) -> None:
        """Checks of one type that come before ``at`` (none by default)."""

    @classmethod
    def _defaults(cls, given: Mapping[str, Any], out: dict[str, Any]) -> None:
        """The type's own fields and defaults, after the shared ones (none by default)."""

    def fields(self) -> dict[str, Any]:
        """The fields this event sets, besides ``t`` and ``kind``."""
        return {name: getattr(self, name) for name in self.FIELDS
                if getattr(self, name) is not None}

    def to_dict(self) -> dict[str, Any]:
        """The event as a row of the TOML layout (complex values as ``[real, imag]``)."""
        row: dict[str, Any] = {"t": self.t, "kind": self.kind}
        for name, value in self.fields().items():
            if isinstance(value, complex):
                value = [value.real, value.imag]
            elif isinstance(value, tuple):
                value = list(value)
            row[name] = value
        return row

    # ------------------------------------------------------------------ meaning
    def resolve(self, case) -> int | None:
        """The line row or machine row (0-based) the event refers to in ``case``, checking
        its bus, machine and line exist; None where it names no line or machine."""
        if self.bus is not None:
            check_bus(case, self.bus)
        if self.machine is not None:
            return machine_row(case, self.machine)
        if self.line is not None:
            return line_row(case, self.line)
        return None

    def describe(self) -> str:
        """A short sentence: what happens, and where."""
        raise NotImplementedError

    def apply(self, state: SwitchingState, row: int | None) -> None:
        """The network effect: change ``state`` as the event does (``row`` from
        :meth:`resolve`); :class:`FieldError` when the switching is impossible."""

    def _line_name(self) -> str:
        return f"line {self.line[0]}-{self.line[1]} (circuit {self.line[2]})"


def _bus_or_line(kind: str, out: Mapping[str, Any]) -> None:
    if "bus" in out and "line" in out:
        raise FieldError(f"a {kind} event takes either 'bus' or 'line', not both", "line")


@dataclass(frozen=True)
class Fault(Event):
    """Three-phase fault to ground at ``bus``, or on ``line`` at its end ``at`` (a bus
    number, default the line's first bus), with impedance ``impedance`` Zf (pu, default 0:
    bolted)."""

    bus: int | None = None
    line: tuple[int, int, int] | None = None
    at: int | None = None
    impedance: complex | None = None

    kind: ClassVar[str] = "fault"
    FIELDS: ClassVar[tuple[str, ...]] = ("bus", "line", "at", "impedance")

    @classmethod
    def _check_more(cls, given, out):
        _bus_or_line(cls.kind, out)

    @classmethod
    def _defaults(cls, given, out):
        if "line" not in out and "bus" not in out:
            raise FieldError("a fault needs 'bus' (bus fault) or 'line' (line fault, with 'at')",
                             "bus")
        if "line" in out and "at" not in out:
            out["at"] = out["line"][0]
        z = fld.complex_value(given.get("impedance", 0.0), "impedance")
        if z.real < 0:
            raise FieldError(f"the fault resistance must not be negative, got {z.real:g}",
                             "impedance")
        out["impedance"] = z

    def describe(self) -> str:
        z = "bolted" if self.impedance == 0 else f"Zf = {fld.cstr(self.impedance)} pu"
        where = (f"at bus {self.bus}" if self.bus is not None
                 else f"on {self._line_name()} at bus {self.at}")
        return f"three-phase fault {where}, {z}"

    def apply(self, state, row):
        if self.bus is not None:
            if self.bus in state.bus_faults:
                raise FieldError(f"bus {self.bus} is already faulted", "bus")
            state.bus_faults[self.bus] = self.impedance
            return
        if row in state.opened:
            raise FieldError("the line is not in service at both ends", "line")
        if row in state.line_faults:
            raise FieldError("the line already carries a fault", "line")
        state.line_faults[row] = (self.at, self.impedance)


@dataclass(frozen=True)
class ClearFault(Event):
    """Removes the fault at ``bus`` or on ``line`` (every fault if neither is given)
    without switching anything."""

    bus: int | None = None
    line: tuple[int, int, int] | None = None

    kind: ClassVar[str] = "clear_fault"
    FIELDS: ClassVar[tuple[str, ...]] = ("bus", "line")

    @classmethod
    def _check_more(cls, given, out):
        _bus_or_line(cls.kind, out)

    def describe(self) -> str:
        what = (f"at bus {self.bus}" if self.bus is not None
                else f"on {self._line_name()}" if self.line else "everywhere")
        return f"fault cleared {what}, nothing switched"

    def apply(self, state, row):
        if self.bus is not None:
            if state.bus_faults.pop(self.bus, None) is None:
                raise FieldError(f"there is no fault at bus {self.bus} to clear", "bus")
        elif self.line is not None:
            if state.line_faults.pop(row, None) is None:
                raise FieldError("there is no fault on this line to clear", "line")
        else:
            if not (state.bus_faults or state.line_faults):
                raise FieldError("there is no fault to clear")
            state.bus_faults.clear()
            state.line_faults.clear()


@dataclass(frozen=True)
class OpenLine(Event):
    """Opens ``line`` at one end: ``end="near"`` is the bus ``at`` or, without ``at``, the
    end where the line's fault is; ``"far"`` the other end; ``"both"`` (default) both.  A
    fault stays on the line after its own end is opened, fed from the far end (PST)."""

    line: tuple[int, int, int] | None = None
    end: str | None = None
    at: int | None = None

    kind: ClassVar[str] = "open_line"
    FIELDS: ClassVar[tuple[str, ...]] = ("line", "end", "at")
    REQUIRED: ClassVar[tuple[str, ...]] = ("line",)

    @classmethod
    def _defaults(cls, given, out):
        end = given.get("end", "both")
        if end not in _ENDS:
            raise FieldError(f"must be one of {', '.join(_ENDS)}, got {end!r}", "end")
        out["end"] = end

    def describe(self) -> str:
        end = {"both": "at both ends", "near": "at its near end", "far": "at its far end"}[self.end]
        return f"{self._line_name()} opened {end}" + (
            f" (near end = bus {self.at})" if self.at else "")

    def apply(self, state, row):
        ends = set(state.ends[row])
        if self.end != "both":
            near = self.at if self.at is not None else state.line_faults.get(row, (None,))[0]
            if near is None:
                raise FieldError("'near'/'far' needs 'at' or a fault on the line to say "
                                 "which end is near", "end")
            ends = {near} if self.end == "near" else ends - {near}
        state.open_ends(row, ends)


@dataclass(frozen=True)
class TripLine(Event):
    """Opens both ends of ``line``."""

    line: tuple[int, int, int] | None = None

    kind: ClassVar[str] = "trip_line"
    FIELDS: ClassVar[tuple[str, ...]] = ("line",)
    REQUIRED: ClassVar[tuple[str, ...]] = ("line",)

    def describe(self) -> str:
        return f"{self._line_name()} tripped (both ends opened)"

    def apply(self, state, row):
        state.open_ends(row, set(state.ends[row]))


@dataclass(frozen=True)
class RecloseLine(Event):
    """Puts ``line`` back in service at both ends; a fault on it is gone."""

    line: tuple[int, int, int] | None = None

    kind: ClassVar[str] = "reclose_line"
    FIELDS: ClassVar[tuple[str, ...]] = ("line",)
    REQUIRED: ClassVar[tuple[str, ...]] = ("line",)

    def describe(self) -> str:
        return f"{self._line_name()} reclosed"

    def apply(self, state, row):
        if row not in state.opened and row not in state.line_faults:
            raise FieldError("the line is already in service", "line")
        state.opened.pop(row, None)
        state.line_faults.pop(row, None)


@dataclass(frozen=True)
class LoadStep(Event):
    """Adds ``value`` = dP + j dQ (pu, system base) of constant-impedance load at ``bus``."""

    bus: int | None = None
    value: complex | None = None

    kind: ClassVar[str] = "load_step"
    FIELDS: ClassVar[tuple[str, ...]] = ("bus", "value")
    REQUIRED: ClassVar[tuple[str, ...]] = ("bus", "value")

    @classmethod
    def _defaults(cls, given, out):
        out["value"] = fld.complex_value(given["value"], "value")

    def describe(self) -> str:
        return f"load step {fld.cstr(self.value)} pu at bus {self.bus}"

    def apply(self, state, row):
        state.loads[self.bus] = state.loads.get(self.bus, 0j) + self.value


@dataclass(frozen=True)
class PmStep(Event):
    """Adds ``value`` = dPm (pu, machine base) to the mechanical power of ``machine`` (a
    machine number).  No network effect: the driver applies it to the machine
    (``Scenario.pm_steps``)."""

    machine: int | None = None
    value: float | None = None

    kind: ClassVar[str] = "pm_step"
    FIELDS: ClassVar[tuple[str, ...]] = ("machine", "value")
    REQUIRED: ClassVar[tuple[str, ...]] = ("machine", "value")

    @classmethod
    def _defaults(cls, given, out):
        v = fld.complex_value(given["value"], "value")
        if v.imag != 0:
            raise FieldError("a mechanical power step is a real number", "value")
        out["value"] = v.real

    def describe(self) -> str:
        return f"mechanical power step {self.value:+g} pu at machine {self.machine}"


#: The registry: kind name (as in scenario files) → event type.
EVENT_TYPES: dict[str, type[Event]] = {
    cls.kind: cls for cls in (Fault, ClearFault, OpenLine, TripLine, RecloseLine, LoadStep, PmStep)
}
#: Event kinds and the fields (besides ``t`` and ``kind``) each one takes.
EVENT_FIELDS: dict[str, tuple[str, ...]] = {k: cls.FIELDS for k, cls in EVENT_TYPES.items()}


def event_type(kind: Any) -> type[Event]:
    """The event type registered for ``kind``; :class:`FieldError` naming the kinds."""
    if not isinstance(kind, str):
        raise FieldError(f"missing or not a string; one of {', '.join(EVENT_TYPES)}", "kind")
    if kind not in EVENT_TYPES:
        raise FieldError(f"unknown kind {kind!r}; the kinds are {', '.join(EVENT_TYPES)}", "kind")
    return EVENT_TYPES[kind]


def build_event(t: Any, kind: Any, given: Mapping[str, Any]) -> Event:
    """The event of type ``kind`` at ``t`` with the fields ``given``; :class:`FieldError`."""
    t = fld.time(t, "t")
    cls = event_type(kind)
    return cls(t, **cls.check(given))


def _from_kind_name(t: Any = None, kind: Any = None, **given: Any) -> Event:
    """``Event(t, kind, **fields)``: errors as :class:`SimulationError` naming the kind."""
    try:
        return build_event(t, kind, given)
    except FieldError as exc:
        raise SimulationError(str(exc), device=f"{kind} event") from None


def event_from_dict(raw: Any, source: str | None, index: int) -> Event:
    """Event ``index`` (from 1) of a scenario file, from its TOML table; errors name the
    file, the index, the kind and the time."""
    if not isinstance(raw, Mapping):
        raise SimulationError("an event must be a table of fields",
                              device=fld.context(source, index, "?"))
    kind = raw.get("kind")
    ctx = fld.context(source, index, kind if isinstance(kind, str) else "?")
    t = raw.get("t")
    try:
        if "t" not in raw:
            raise FieldError("missing (event time in s)", "t")
        t = fld.time(t, "t")
        return build_event(t, kind, {k: v for k, v in raw.items() if k not in ("t", "kind")})
    except FieldError as exc:
        raise SimulationError(str(exc), t if isinstance(t, float) else None, ctx) from None
