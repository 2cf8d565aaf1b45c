"""PSS/E RAW power-flow files, versions 32, 33 and 34: records by section.

A RAW file is a header (three lines: ``IC, SBASE, REV, XFRRAT, NXFRAT, BASFRQ`` and two
heading lines), then data sections in a fixed order, each ended by a record ``0`` (with
an optional ``/`` comment) and the whole ended by ``Q``.  Version 34 adds a system-wide
data section before the buses and a switching-device section after the branches, and
inserts fields in the generator (``NREG``, ``BASLOD``), branch (``NAME``, twelve
ratings), transformer winding (``NODE``, twelve ratings) and switched-shunt (``NREG``)
records.  This module reads the sections synergrid uses into :class:`Record` objects
(named fields with defaults, each with its source line) and skips the others; the
conversion to a :class:`~synergrid.case.model.Case` is :mod:`synergrid.case.psse.network`.

Field layouts are those of the PSS/E Program Operation Manual (revisions 32-34) as
restated by public readers; only the fields synergrid uses are named, the rest of each
record is accepted and ignored.
"""

from __future__ import annotations

from dataclasses import dataclass

from synergrid.case.psse.tokens import Field, integer, number, split_fields
from synergrid.errors import CaseFormatError

VERSIONS = (32, 33, 34)

_COMMON_TAIL = ("two_terminal_dc", "vsc_dc", "impedance_correction", "multi_terminal_dc",
                "multi_section_line", "zone", "inter_area_transfer", "owner", "facts",
                "switched_shunt", "gne")

#: Section order by RAW version (sections after ``switched_shunt`` are not read).
SECTIONS: dict[int, tuple[str, ...]] = {
    32: ("bus", "load", "fixed_shunt", "generator", "branch", "transformer", "area")
        + _COMMON_TAIL,
    33: ("bus", "load", "fixed_shunt", "generator", "branch", "transformer", "area")
        + _COMMON_TAIL + ("induction_machine",),
    34: ("system_wide", "bus", "load", "fixed_shunt", "generator", "branch",
         "switching_device", "transformer", "area") + _COMMON_TAIL
        + ("induction_machine", "substation"),
}

#: The sections a file must reach (ended by ``0``) before a ``Q`` may end it.
REQUIRED = ("bus", "load", "fixed_shunt", "generator", "branch", "transformer")

_R12 = tuple(f"RATE{k}" for k in range(1, 13))

#: Field names by (section, version) in record order; ``None`` marks the versions alike.
LAYOUTS: dict[str, dict[int, tuple[str, ...]]] = {
    "bus": {32: ("I", "NAME", "BASKV", "IDE", "AREA", "ZONE", "OWNER", "VM", "VA"),
            33: ("I", "NAME", "BASKV", "IDE", "AREA", "ZONE", "OWNER", "VM", "VA", "NVHI",
                 "NVLO", "EVHI", "EVLO")},
    "load": {32: ("I", "ID", "STATUS", "AREA", "ZONE", "PL", "QL", "IP", "IQ", "YP", "YQ",
                  "OWNER", "SCALE")},
    "fixed_shunt": {32: ("I", "ID", "STATUS", "GL", "BL")},
    "generator": {32: ("I", "ID", "PG", "QG", "QT", "QB", "VS", "IREG", "MBASE", "ZR", "ZX",
                       "RT", "XT", "GTAP", "STAT", "RMPCT", "PT", "PB"),
                  34: ("I", "ID", "PG", "QG", "QT", "QB", "VS", "IREG", "NREG", "MBASE", "ZR",
                       "ZX", "RT", "XT", "GTAP", "STAT", "RMPCT", "PT", "PB", "BASLOD")},
    "branch": {32: ("I", "J", "CKT", "R", "X", "B", "RATEA", "RATEB", "RATEC", "GI", "BI",
                    "GJ", "BJ", "ST", "MET", "LEN"),
               34: ("I", "J", "CKT", "R", "X", "B", "NAME") + _R12
                   + ("GI", "BI", "GJ", "BJ", "ST", "MET", "LEN")},
    "switching_device": {34: ("I", "J", "CKT", "X") + _R12 + ("STAT", "NSTAT", "MET", "STYPE",
                                                              "NAME")},
    "transformer": {32: ("I", "J", "K", "CKT", "CW", "CZ", "CM", "MAG1", "MAG2", "NMETR", "NAME",
                         "STAT")},
    "impedance": {32: ("R1-2", "X1-2", "SBASE1-2", "R2-3", "X2-3", "SBASE2-3", "R3-1", "X3-1",
                       "SBASE3-1", "VMSTAR", "ANSTAR")},
    "winding": {32: ("WINDV", "NOMV", "ANG")},
    "switched_shunt": {32: ("I", "MODSW", "ADJM", "STAT", "VSWHI", "VSWLO", "SWREM", "RMPCT",
                            "RMIDNT", "BINIT"),
                       34: ("I", "MODSW", "ADJM", "STAT", "VSWHI", "VSWLO", "SWREG", "NREG",
                            "RMPCT", "RMIDNT", "BINIT")},
}

#: Text fields (everything else is numeric).
TEXT = frozenset({"NAME", "ID", "CKT", "RMIDNT"})


def layout(kind: str, version: int) -> tuple[str, ...]:
    """The field names of record ``kind`` in RAW ``version`` (the latest earlier layout)."""
    table = LAYOUTS[kind]
    return table[max(v for v in table if v <= version)]


@dataclass(frozen=True)
class Record:
    """One data record: named fields (text) with their lines, and where it starts.

    ``get(name, default)`` gives a number, ``text(name, default)`` a string;
    a field the record does not give (or leaves blank) takes the default.
    """

    kind: str
    fields: dict[str, Field]
    line: int
    file: str

    def _field(self, name: str) -> Field | None:
        f = self.fields.get(name)
        return None if f is None or f.text is None else f

    def get(self, name: str, default: float | None = None) -> float:
        f = self._field(name)
        if f is None:
            if default is None:
                raise CaseFormatError(f"{self.kind} record: field {name} is missing", self.file,
                                      self.line)
            return default
        return number(f, self.file, f"{self.kind} record field {name}")

    def int(self, name: str, default: int | None = None) -> int:
        f = self._field(name)
        if f is None:
            return int(self.get(name, default))  # the default, or the "missing" error
        return integer(f, self.file, f"{self.kind} record field {name}")

    def text(self, name: str, default: str = "") -> str:
        f = self._field(name)
        return default if f is None else f.text.strip()  # type: ignore[union-attr]

    def line_of(self, name: str) -> int:
        f = self.fields.get(name)
        return f.line if f is not None else self.line


@dataclass(frozen=True)
class Transformer:
    """A transformer record: its first line, impedance line and two or three windings."""

    head: Record
    impedance: Record
    windings: tuple[Record, ...]

    @property
    def line(self) -> int:
        return self.head.line


@dataclass
class RawFile:
    """The sections of one RAW file that synergrid uses."""

    file: str
    version: int
    sbase: float
    frequency: float
    sections: dict[str, list]


class _Lines:
    """The data lines of a file (blank lines and ``@!`` header comments skipped), in order."""

    def __init__(self, text: str, file: str, start: int):
        self.file = file
        self.items = [(k + 1, s) for k, s in enumerate(text.splitlines())
                      if k + 1 > start and s.strip() and not s.lstrip().startswith("@!")]
        self.pos = 0

    def next(self, what: str) -> tuple[int, list[Field]]:
        if self.pos >= len(self.items):
            last = self.items[-1][0] if self.items else None
            raise CaseFormatError(f"the file ends inside the {what} (no '0' or 'Q' "
                                  "record closes it)", self.file, last)
        line, text = self.items[self.pos]
        self.pos += 1
        return line, split_fields(text, line, self.file)[0]


def _ends_section(fields: list[Field]) -> bool:
    return bool(fields) and fields[0].text is not None and fields[0].text.strip() == "0" \
        and not fields[0].quoted


def _ends_file(fields: list[Field]) -> bool:
    return bool(fields) and fields[0].text is not None and fields[0].text.strip().upper() == "Q" \
        and not fields[0].quoted


def _named(kind: str, names: tuple[str, ...], fields: list[Field], line: int,
           file: str) -> Record:
    if len(fields) > 0 and fields[0].text is None and kind != "winding":
        raise CaseFormatError(f"{kind} record starts with an empty field", file, line)
    return Record(kind, dict(zip(names, fields)), line, file)


def parse_header(text: str, file: str) -> tuple[int, float, float]:
    """``(version, SBASE in MVA, BASFRQ in Hz)`` from the first line of a RAW file."""
    first = text.splitlines()[0] if text.strip() else ""
    fields, _ = split_fields(first, 1, file)
    if len(fields) < 3 or fields[1].text is None or fields[2].text is None:
        raise CaseFormatError("the first line must be 'IC, SBASE, REV, XFRRAT, NXFRAT, BASFRQ' "
                              "(a PSS/E RAW case identification record)", file, 1)
    sbase = number(fields[1], file, "SBASE")
    version = integer(fields[2], file, "REV (the RAW version)")
    freq = number(fields[5], file, "BASFRQ") if len(fields) > 5 and fields[5].text else 60.0
    if version not in VERSIONS:
        raise CaseFormatError(f"RAW version {version} is not supported (read: "
                              f"{', '.join(map(str, VERSIONS))})", file, 1)
    if not sbase > 0:
        raise CaseFormatError(f"SBASE = {sbase:g} MVA must be > 0", file, 1)
    if not freq > 0:
        raise CaseFormatError(f"BASFRQ = {freq:g} Hz must be > 0", file, 1)
    return version, sbase, freq


def parse_raw(text: str, file: str) -> RawFile:
    """The records of the sections synergrid uses, with file and line for every field."""
    version, sbase, freq = parse_header(text, file)
    lines = _Lines(text, file, start=3)
    sections: dict[str, list] = {}
    ended = False
    for section in SECTIONS[version]:
        records: list = []
        sections[section] = records
        if ended:
            continue
        while True:
            line, fields = lines.next(f"{section.replace('_', ' ')} data")
            if _ends_file(fields):
                ended = True
                break
            if _ends_section(fields):
                break
            if section == "transformer":
                records.append(_transformer(fields, line, lines, version, file))
            elif section in LAYOUTS:
                records.append(_named(section, layout(section, version), fields, line, file))
        if ended:
            order = SECTIONS[version]
            missing = [s for s in REQUIRED if order.index(s) >= order.index(section)]
            if missing:
                raise CaseFormatError(f"'Q' ends the file before the end of the "
                                      f"{', '.join(m.replace('_', ' ') for m in missing)} "
                                      "data", file, line)
        if section == "switched_shunt":
            break
    return RawFile(file, version, sbase, freq, sections)


def _transformer(fields: list[Field], line: int, lines: _Lines, version: int,
                 file: str) -> Transformer:
    head = _named("transformer", layout("transformer", version), fields, line, file)
    three = head.int("K", 0) != 0
    what = "transformer record (4 lines, 5 for three windings)"
    zl, zf = lines.next(what)
    impedance = _named("impedance", layout("impedance", version), zf, zl, file)
    windings = []
    for _ in range(3 if three else 2):
        wl, wf = lines.next(what)
        windings.append(_named("winding", layout("winding", version), wf, wl, file))
    for rec in (impedance, *windings):
        if not rec.fields or all(f.text is None for f in rec.fields.values()):
            raise CaseFormatError(f"transformer record of line {line}: line {rec.line} "
                                  "gives no data", file, rec.line)
    return Transformer(head, impedance, tuple(windings))
