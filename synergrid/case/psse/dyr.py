"""PSS/E DYR dynamic-data files: records, checks, and conversion to the engine's tables.

A DYR record is ``IBUS 'MODEL' ID p1 p2 ... /``: it may run over several lines and ends
at a slash (the rest of that line is a comment).  Each record is checked against its
declaration in :mod:`synergrid.case.psse.models` (parameter count, integer ICONs, signs,
ordered limits) and must name an in-service RAW generator ``(IBUS, ID)``.

What the engine runs (docs/models.md, "PSS/E models"):

- GENCLS becomes a classical machine (``mac_con``: H, D, X'd = ZX and r_a = ZR of the
  generator's ZSORCE, on MBASE);
- GENROU and GENSAL become the engine's ``genrou`` and ``gensal`` machines with their own
  reactances, time constants, H, D, S(1.0) and S(1.2) (r_a = ZR of ZSORCE; X''q = X''d;
  :data:`DyrData.machine_models` names the model of each ``mac_con`` row);
- SEXS, STAB1, TGOV1, the stabilisers IEEEST and ST2CUT and the governors IEEEG1 and
  HYGOV on a GENROU or GENSAL machine become ``exc_con``, ``pss_con`` and ``tg_con`` rows
  (:mod:`synergrid.case.psse.controls`: the same equations; an option the engine lacks,
  such as a remote input bus, is a CaseDataError naming the line);
- the exciters IEEEX1, EXDC2, ESDC2A, EXST1 and ESST3A become ``exc_con`` rows of their
  own types (5-9: :mod:`synergrid.case.psse.controls`, :mod:`synergrid.devices.exciters`);
- the STATCOM SVSMO3T2, whose record ``'NAME' 'SVSMO3T2' ICONs CONs /`` names a shunt
  FACTS device of the RAW file, becomes a ``statcom_con`` row at the device's bus
  (:func:`_device_tables`; docs/models.md "STATCOMs" gives the record order's sources);
- a declared model without an engine model (none at present) would be kept on
  ``case.psse.dyr.pending`` and :func:`synergrid.case.validate.check_runnable` (called by ``build``)
  refuses the case, naming each record.

A record without a bus number (``Line 'Toggle' Line_1 1.0 /``) belongs to ANDES's extension
of the format (its events and devices), not to PSS/E's: it is always left out, with a
warning naming its line (a scenario file gives events).

``unsupported`` chooses what happens otherwise: ``"error"`` (default: a model the reader
does not know is a CaseFormatError listing every such record with its line; pending
records make ``build`` refuse), ``"drop"`` (unknown and pending records are left out,
a warning names each), ``"classical"`` (as ``"drop"``, but a GENROU or GENSAL machine
becomes GENCLS with its own H, D and X'd, with a warning).  Controllers attached to a
classical machine are left out with a warning (a classical machine has no field winding
or governor input in the engine).
"""

from __future__ import annotations

import os
import re
import sys
import warnings
from collections.abc import Mapping, Sequence
from typing import NamedTuple
from dataclasses import dataclass, field

import numpy as np

from synergrid.case.model import Case, pad_table
from synergrid.case.tables import MAC_CON
from synergrid.case.psse.controls import TABLE as CONTROL_TABLE
from synergrid.case.psse.controls import controller_tables
from synergrid.case.psse.models import MODELS, DyrModel
from synergrid.case.psse.network import PsseNetwork
from synergrid.case.psse.tokens import Field, integer, number, split_fields
from synergrid.devices import catalog
from synergrid.devices.machine_columns import MODEL_NAMES
from synergrid.errors import CaseDataError, CaseFormatError

UNSUPPORTED = ("error", "drop", "classical")


class DyrRecord(NamedTuple):
    """One DYR record: the model, the generator it belongs to, its named parameters
    (``record["H"]``).  Immutable; a named tuple, so that the many records of a large file
    are made at C speed."""

    model: str
    bus: int
    id: str
    values: Mapping[str, float]
    line: int
    file: str
    #: the FACTS device a FACTS model's record names (its RAW name; "" for a generator's)
    device: str = ""

    def where(self) -> str:
        return f"{self.model} at line {self.line} of {os.path.basename(self.file)}"

    def __getitem__(self, name):
        """The parameter ``name`` (a position reads the tuple's field)."""
        return self.values[name] if isinstance(name, str) else tuple.__getitem__(self, name)


@dataclass
class DyrData:
    """The records of a DYR file: all of them, and those the engine cannot run yet."""

    file: str
    #: every record, in file order: a list (the record reader's), or the fast path's
    #: :class:`DyrRecords` (stored by model, :class:`DyrColumns`; a record is made when it
    #: is read)
    records: Sequence[DyrRecord] = field(default_factory=list)
    pending: list[DyrRecord] = field(default_factory=list)
    dropped: list[DyrRecord] = field(default_factory=list)
    unknown: list[tuple[str, int]] = field(default_factory=list)
    #: ANDES's own records (``Line 'Toggle' Line_1 1.0 /``: no bus number; events and
    #: devices of ANDES's extended DYR format), as (text, line): always left out, noted.
    andes: list[tuple[str, int]] = field(default_factory=list)
    #: the engine model of each ``mac_con`` row ("classical", "genrou" or "gensal").
    machine_models: list[str] = field(default_factory=list)
    #: the PSS/E generator (bus, ID) of each ``mac_con`` row.
    machine_keys: list[tuple[int, str]] = field(default_factory=list)

    def counts(self) -> dict[str, int]:
        """How many records of each model the file has (known models only)."""
        if isinstance(self.records, DyrRecords):
            return {c.model.name: len(c) for c in self.records.columns}
        out: dict[str, int] = {}
        for r in self.records:
            out[r.model] = out.get(r.model, 0) + 1
        return out


#: The start of a DYR record, ``IBUS 'MODEL'`` (text after a '/' that reads so is refused).
_RECORD_START = re.compile(r"""^\s*\d+\s*,?\s*['"][A-Za-z][A-Za-z0-9_]*['"]""")


def _records(text: str, file: str) -> list[tuple[list[Field], int]]:
    """The raw records: their fields and the line of the first one."""
    out, current = [], []
    for k, line in enumerate(text.splitlines(), start=1):
        fields, ended = split_fields(line, k, file)
        if ended and _RECORD_START.match(line.split("/", 1)[-1]):
            raise CaseFormatError("the text after '/' looks like another record "
                                  f"({line.split('/', 1)[-1].strip()[:40]!r}); a DYR file "
                                  "reads the rest of a line after '/' as a comment: put "
                                  "each record on its own line", file, k)
        current.extend(fields)
        if ended:
            if current:
                out.append((current, current[0].line))
            current = []
    if current:
        raise CaseFormatError("the last record is not ended by '/'", file, current[0].line)
    return out


def parse_dyr(text: str, file: str, unsupported: str = "error") -> DyrData:
    """The checked records of DYR text (see the module docstring for ``unsupported``)."""
    if unsupported not in UNSUPPORTED:
        raise CaseFormatError(f"unsupported={unsupported!r}: choose one of "
                              f"{', '.join(UNSUPPORTED)}", file)
    data = DyrData(file)
    fast = _fast_records(text, file)
    if fast is not None:
        data.records = fast
        return data
    known: dict[str, DyrModel | None] = {}     # one catalogue lookup per model name
    for fields, line in _records(text, file):
        if len(fields) < 3:
            raise CaseFormatError("a DYR record needs at least IBUS 'MODEL' ID", file, line)
        name = (fields[1].text or "").strip().upper()
        if name not in known:
            known[name] = MODELS.get(name)
        model = known[name]
        if model is not None and model.facts:
            data.records.append(_record(model, 0, fields, line, file))
            continue
        try:
            bus = integer(fields[0], file, "IBUS")
        except CaseFormatError:
            if not fields[1].quoted:
                raise
            data.andes.append((" ".join(f"'{f.text}'" if f.quoted else f.text or ""
                                        for f in fields[:4]), line))
            continue
        if model is None:
            data.unknown.append((name, line))
            continue
        data.records.append(_record(model, bus, fields, line, file))
    if data.unknown and unsupported == "error":
        listed = ", ".join(f"{n} (line {ln})" for n, ln in data.unknown)
        raise CaseFormatError(f"models the reader does not know: {listed}; pass "
                              "unsupported='drop' (CLI: --unsupported drop) to leave them out",
                              file, data.unknown[0][1])
    for name, line in data.unknown:
        warnings.warn(f"{file}:{line}: {name} is not a model synergrid reads; left out",
                      stacklevel=3)
    for record, line in data.andes:
        warnings.warn(f"{file}:{line}: {record} is a record of ANDES's extended DYR format "
                      "(no bus number), not PSS/E dynamic data; left out (events go in a "
                      "scenario file)", stacklevel=3)
    return data


#: An empty field (two commas with nothing between).
_EMPTY_FIELD = re.compile(r",[ \t]*,")
#: A record start after a '/' (the record reader refuses it).
_HIDDEN_RECORD = re.compile(r"""/[ \t]*\d+[ \t]*,?[ \t]*['"][A-Za-z]""")
_COMMENT = re.compile(r"/[^\n]*")
#: A comment that holds something (a slash followed on its line by a non-blank).
_COMMENT_TEXT = re.compile(r"/[ \t\r]*[^ \t\r\n]")
_FORTRAN_EXPONENT = re.compile(r"([0-9.])[dD](?=[+-]?[0-9])")
#: Field separators (blanks and commas), by byte.
_SEPARATOR = np.zeros(256, dtype=bool)
_SEPARATOR[[ord(c) for c in " \t\n\r\f\v,"]] = True
#: The bytes a record's numbers (bus and parameters) may hold, separators included.
_NUMERIC = _SEPARATOR.copy()
_NUMERIC[[ord(c) for c in "0123456789.+-eE"]] = True
_DIGIT = np.zeros(256, dtype=bool)
_DIGIT[[ord(c) for c in "0123456789"]] = True
_MARK, _SLASH, _BLANK = 1, ord("/"), ord(" ")      # a quoted text once marked; '/'; ' '


class _Values(tuple, Mapping):
    """A fast-path record's parameters by name: ``(index, rows, k)``, row ``k`` of its
    model's value array (the records of one model share one array), read as floats.  A
    tuple, so that it is made at C speed (``tuple.__new__``)."""

    __slots__ = ()

    def __getitem__(self, name: str) -> float:
        index, rows, k = tuple.__iter__(self)
        return float(rows[k, index[name]])

    def __contains__(self, name) -> bool:
        return name in tuple.__getitem__(self, 0)

    def __iter__(self):
        return iter(tuple.__getitem__(self, 0))

    def __len__(self) -> int:
        return len(tuple.__getitem__(self, 0))

    __eq__ = Mapping.__eq__
    __hash__ = None      # type: ignore[assignment]

    def __ne__(self, other) -> bool:
        return not self == other

    def __repr__(self) -> str:
        return repr(dict(self))


@dataclass(frozen=True, eq=False)
class DyrColumns:
    """The records of one model, stored by column: their buses, IDs, lines, and one
    ``(n, model.count)`` array of their parameters in DYR record order (the fast path's
    storage: no object per record).  :meth:`record` is record ``k`` as the record reader
    makes it (its values a view of row ``k``)."""

    model: DyrModel
    bus: np.ndarray          #: int64, one per record
    id: list[str]
    values: np.ndarray       #: float64, (records, model.count)
    line: np.ndarray         #: int64, the line each record starts on
    file: str

    def __len__(self) -> int:
        return len(self.id)

    def record(self, k: int) -> DyrRecord:
        return tuple.__new__(DyrRecord, (
            self.model.name, int(self.bus[k]), self.id[k],
            tuple.__new__(_Values, (self.model.index, self.values, k)), int(self.line[k]),
            self.file, ""))


class DyrRecords(Sequence):
    """The records of a DYR file in file order, stored by model (:class:`DyrColumns`,
    :attr:`columns`): record ``j`` is row ``row[j]`` of ``columns[which[j]]``, made (a
    :class:`DyrRecord`) each time it is read.  Equal to any sequence of the same
    records."""

    __slots__ = ("columns", "_which", "_row")

    def __init__(self, columns: list[DyrColumns], which: np.ndarray, row: np.ndarray):
        self.columns = columns
        self._which, self._row = which, row

    def __len__(self) -> int:
        return int(self._row.size)

    def __getitem__(self, j):
        if isinstance(j, slice):
            return [self[i] for i in range(*j.indices(len(self)))]
        j = range(len(self))[j]                      # negative positions; IndexError
        return self.columns[int(self._which[j])].record(int(self._row[j]))

    def __iter__(self):
        if len(self.columns) == 1:
            return map(self.columns[0].record, range(len(self)))
        made = [c.record for c in self.columns]
        return map(lambda b, k: made[b](k), self._which.tolist(), self._row.tolist())

    def __eq__(self, other) -> bool:
        if not isinstance(other, Sequence) or isinstance(other, (str, bytes)):
            return NotImplemented
        return len(self) == len(other) and all(a == b for a, b in zip(self, other))

    __hash__ = None      # type: ignore[assignment]

    def __repr__(self) -> str:
        models = ", ".join(f"{len(c)} {c.model.name}" for c in self.columns)
        return f"DyrRecords({models})"


def _spans(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """The positions of every character of the tokens [starts, ends)."""
    lengths = ends - starts
    offsets = np.cumsum(lengths) - lengths
    return np.repeat(starts - offsets, lengths) + np.arange(int(lengths.sum()))


def _fast_records(text: str, file: str) -> DyrRecords | None:
    """Every record of ``text``, read without the field-by-field tokenizer, or None when
    the text needs it (double quotes, a quoted text with a blank, comma or slash, an empty
    field, a record after a '/', a quote in a comment, ANDES's records, an unquoted model
    name, a model the reader does not know ...) or when any record fails a check: the
    record reader then reads the file and reports the first problem with its own message
    and line.

    Each quoted text becomes one marker byte, so that the file is a byte array of
    numbers, markers, separators and slashes: tokens and records (the pieces between
    slashes, each slash's comment dropped) are found by numpy at C speed, a record's
    first token is its bus, the second (a marker) its model, the third its ID (quoted or
    not); the bus numbers and parameters are parsed in one pass (``numpy.fromstring``,
    correctly rounded as ``float`` is) and each model's parameters checked for all its
    records at once (count, sign, whole numbers, order).  A record's values are a row of
    its model's array (:class:`_Values`), not a dict of its own."""
    if '"' in text or "\x01" in text or ("," in text and _EMPTY_FIELD.search(text)) or \
            _HIDDEN_RECORD.search(text):
        return None
    parts = text.split("'")                    # text, quoted, text, quoted, ..., text
    if len(parts) % 2 == 0:
        return None                            # an unpaired quote
    quoted = parts[1::2]
    inside = "".join(quoted)
    if any(c in inside for c in " \t\r,/\n"):
        return None                            # a quoted blank, comma, slash ...
    rest = "\x01".join(parts[0::2])            # each quoted text one marker byte
    del parts, inside
    if _COMMENT_TEXT.search(rest):
        if "\x01" in "".join(_COMMENT.findall(rest)):
            return None                        # a quote in a comment
        rest = _COMMENT.sub("/", rest)
    given = rest                               # the IDs' own text (before 1.0D-3 -> 1.0E-3)
    if "d" in rest or "D" in rest:
        rest = _FORTRAN_EXPONENT.sub(r"\1E", rest)
    if rest[rest.rfind("/") + 1:].strip():
        return None                            # the last record is not ended by '/'
    try:
        raw = rest.encode("ascii")
    except UnicodeEncodeError:
        return None
    chars = np.frombuffer(raw, dtype=np.uint8)
    solid = ~_SEPARATOR[chars]
    slashes = np.flatnonzero(chars == _SLASH)
    solid[slashes] = False
    edges = np.diff(solid.view(np.int8), prepend=np.int8(0), append=np.int8(0))
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    del solid, edges
    record = slashes.searchsorted(starts)      # the record of each token
    counts = np.bincount(record, minlength=slashes.size)
    held = np.flatnonzero(counts)              # "/ /": no record between
    if not held.size:
        return []
    first = record.searchsorted(held)          # each record's first token (its bus)
    tokens = counts[held]
    if (tokens < 3).any():
        return None
    model, ident = first + 1, first + 2
    if not ((chars[starts[model]] == _MARK) & (ends[model] - starts[model] == 1)).all():
        return None                            # an unquoted model name
    if not _DIGIT[chars[_spans(starts[first], ends[first])]].all():
        return None                            # ANDES's records (no bus number) ...
    marks = np.flatnonzero(chars == _MARK)     # the k-th marker stands for quoted[k]
    is_quoted = (chars[starts[ident]] == _MARK) & (ends[ident] - starts[ident] == 1)
    numbers = np.frombuffer(bytearray(raw), dtype=np.uint8)
    numbers[_spans(starts[model], ends[model])] = _BLANK
    numbers[_spans(starts[ident], ends[ident])] = _BLANK
    numbers[slashes] = _BLANK
    if not _NUMERIC[numbers].all():
        return None                            # a text, nan or inf among the parameters
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            flat = np.fromstring(numbers.tobytes().replace(b",", b" "), sep=" ")
        except (ValueError, DeprecationWarning):
            return None
    del numbers
    width = tokens - 2                         # bus and parameters
    if flat.size != int(width.sum()):
        return None
    at = np.cumsum(width) - width              # each record's bus in ``flat``
    pieces = np.array(quoted, dtype=object)    # the quoted texts, by marker
    del quoted
    given_names = pieces[marks.searchsorted(starts[model])]
    q = marks.searchsorted(starts[ident])
    if is_quoted.all():
        ids = pieces[q]
    else:
        ids = np.array([pieces[j] if isq else given[s:e] for j, isq, s, e in
                        zip(q.tolist(), is_quoted.tolist(), starts[ident].tolist(),
                            ends[ident].tolist())], dtype=object)
    del pieces
    ids[ids == ""] = "1"                       # '' reads as '1'
    lines = np.flatnonzero(chars == 10).searchsorted(starts[first]) + 1
    variants: dict[str, list[str]] = {}        # each model's spellings ('GENCLS', 'gencls')
    for given_name in set(given_names.tolist()):
        variants.setdefault(given_name.upper(), []).append(given_name)
    groups = []
    for name, spellings in variants.items():
        model_ = MODELS.get(name)
        if model_ is None or model_.facts:
            return None                        # a FACTS record: no generator ID
        if len(variants) == 1 and len(spellings) == 1:
            rows = np.arange(held.size)
        else:
            rows = np.flatnonzero(np.logical_or.reduce([given_names == g for g in spellings]))
        if (width[rows] != model_.count + 1).any():
            return None                        # another parameter count: its own message
        values = flat[at[rows][:, None] + 1 + np.arange(model_.count)]
        if not _plausible(model_, values):
            return None
        groups.append((int(rows[0]), model_, rows, values))
    groups.sort(key=lambda g: g[0])            # the models in the order they first appear
    which = np.empty(held.size, dtype=np.intp)
    row = np.empty(held.size, dtype=np.intp)
    columns = []
    for b, (_, model_, rows, values) in enumerate(groups):
        which[rows], row[rows] = b, np.arange(rows.size)
        bus, at_line = flat[at[rows]].astype(np.int64), lines[rows]
        for array in (bus, values, at_line):
            array.flags.writeable = False      # the records are views: immutable
        columns.append(DyrColumns(model_, bus, list(map(sys.intern, ids[rows].tolist())),
                                  values, at_line, file))
    return DyrRecords(columns, which, row)


def _plausible(model: DyrModel, values: np.ndarray) -> bool:
    """Whether every record of ``model`` passes the checks :func:`_record` makes."""
    if not np.isfinite(values).all():
        return False
    for k, p in enumerate(model.params):
        v = values[:, k]
        if p.check == "positive" and not (v > 0).all() or \
                p.check == "nonnegative" and not (v >= 0).all() or \
                p.check == "integer" and not (v == np.floor(v)).all():
            return False
    for names in model.ordered:
        cols = values[:, [model.index[n] for n in names]]
        if (np.diff(cols, axis=1) > 0).any():
            return False
    return True


def _record(model: DyrModel, bus: int, fields: list[Field], line: int, file: str) -> DyrRecord:
    """The checked record of ``fields``: ``IBUS 'MODEL' ID values``, or for a FACTS model
    ``'NAME' 'MODEL' values`` (bus 0 until :func:`attach_dyr` finds the device)."""
    device = (fields[0].text or "").strip() if model.facts else ""
    gid = "" if model.facts else (fields[2].text or "1").strip()
    values = fields[2:] if model.facts else fields[3:]
    what = f"{model.name} of FACTS device {device!r}" if model.facts else \
        f"{model.name} at bus {bus}"
    if len(values) != model.count:
        raise CaseFormatError(f"{what} has {len(values)} parameters; {model.name} has "
                              f"{model.count} ({', '.join(p.name for p in model.params)})",
                              file, line)
    named: dict[str, float] = {}
    for p, f in zip(model.params, values):
        if p.check == "text":
            continue
        v = number(f, file, f"{what}: {p.name}")
        bad = {"positive": not v > 0, "nonnegative": not v >= 0,
               "integer": v != int(v)}.get(p.check, False)
        if bad or not np.isfinite(v):
            need = {"positive": "> 0", "nonnegative": ">= 0", "integer": "a whole number"}
            raise CaseDataError(f"{what}: {p.name} = {f.text} must be "
                                f"{need.get(p.check, 'finite')} ({p.meaning})",
                                table=model.name, file=file, line=f.line)
        named[p.name] = v
    for names in model.ordered:
        vals = [named[n] for n in names]
        for a, b, va, vb in zip(names, names[1:], vals, vals[1:]):
            if va < vb:
                raise CaseDataError(f"{what}: {a} = {va:g} is below {b} = {vb:g}",
                                    table=model.name, file=file, line=line)
    return DyrRecord(model.name, bus, gid, named, line, file, device)


def attach_dyr(case: Case, text: str, file: str, unsupported: str = "error") -> Case:
    """``case`` (read from RAW) with the machines and controllers of DYR text added."""
    info = case.psse
    if not isinstance(info, PsseNetwork):
        raise CaseFormatError("a DYR file needs the case read from its RAW file", file)
    data = parse_dyr(text, file, unsupported)
    info.dyr = data
    machines: dict[tuple[int, str], DyrRecord] = {}
    seen: dict[tuple[int, str], int] = {}
    controllers: list[DyrRecord] = []
    devices: list[DyrRecord] = []
    kind: dict[str, str] = {}
    for rec in data.records:
        if rec.device:
            devices.append(rec)            # a FACTS device's: _device_tables
            continue
        if rec.model not in kind:
            kind[rec.model] = MODELS[rec.model].kind
        if (rec.bus, rec.id) not in info.generators:
            raise CaseDataError(f"{rec.model} names generator {rec.id!r} at bus {rec.bus}, "
                                f"which is not an in-service generator of {info.raw_file}",
                                table=rec.model, file=file, line=rec.line)
        if kind[rec.model] == "machine":
            if (rec.bus, rec.id) in seen:
                raise CaseDataError(f"generator {rec.id!r} at bus {rec.bus} has two machine "
                                    f"models (lines {seen[(rec.bus, rec.id)]} and "
                                    f"{rec.line})", table=rec.model, file=file, line=rec.line)
            seen[(rec.bus, rec.id)] = rec.line
            choice = _machine_choice(rec, unsupported, data)
            if choice is not None:
                machines[(rec.bus, rec.id)] = choice
        else:
            controllers.append(rec)
    rows, lines = _mac_con(info, machines)
    data.machine_models = [ENGINE_MODELS[rec.model] for rec in machines.values()
                           if rec.model in ENGINE_MODELS]
    data.machine_keys = [key for key, rec in machines.items() if rec.model in ENGINE_MODELS]
    if rows.size:
        case.tables["mac_con"], case.origin["mac_con"] = pad_table("mac_con", rows), lines
        case.sources["mac_con"] = file
    numbers = {key: k + 1 for k, key in enumerate(
        key for key, rec in machines.items() if rec.model in ENGINE_MODELS)}
    converted = []
    for rec in controllers:
        machine = machines.get((rec.bus, rec.id))
        if (rec.bus, rec.id) not in seen:
            raise CaseDataError(f"{rec.model} names generator {rec.id!r} at bus {rec.bus}, "
                                "which has no machine model (GENCLS, GENROU, GENSAL record) "
                                f"in {os.path.basename(file)}", table=rec.model, file=file,
                                line=rec.line)
        if machine is not None and machine.model == "GENCLS":
            warnings.warn(f"{file}:{rec.line}: {rec.model} on the classical machine at bus "
                          f"{rec.bus} left out", stacklevel=2)
            data.dropped.append(rec)
        elif machine is not None and rec.model in CONTROL_TABLE:
            converted.append(rec)
        else:
            _pending(rec, unsupported, data)
    for table, (rows, lines) in controller_tables(converted, numbers).items():
        case.tables[table], case.origin[table] = rows, lines
        case.sources[table] = file
    _device_tables(case, info, devices, data)
    missing = sorted(set(info.generators) - set(machines))
    if missing:
        warnings.warn(f"{file}: no machine model for generator(s) "
                      f"{', '.join(f'{b} {i!r}' for b, i in missing)}; their output enters the "
                      "simulation as a negative load", stacklevel=2)
    named = {rec.device for rec in devices}
    bare = [name for name, (_, j, mode, _) in info.facts.items()
            if j == 0 and mode != 0 and name not in named]
    if bare:
        warnings.warn(f"{file}: no dynamic model for FACTS device(s) "
                      f"{', '.join(repr(n) for n in bare)}; their load-flow reactive power "
                      "enters the simulation as a negative load", stacklevel=2)
    return case


def _device_tables(case: Case, info: PsseNetwork, records: list[DyrRecord],
                   data: DyrData) -> None:
    """The device tables (``statcom_con``) of the FACTS models' ``records``: each names a
    shunt FACTS device of the RAW file (J = 0), whose bus I holds it; a device out of
    service (MODE 0) is left out with a warning.  The record's values, with ``IBUS`` its
    bus, become the row (``ModelSpec.dyr_columns``); the model's ``dyr_row`` refuses what
    the engine lacks (CaseDataError naming the line) and may warn (the warning names it)."""
    rows: dict[str, tuple[list, list[int]]] = {}
    for rec in records:
        where = dict(table=rec.model, file=rec.file, line=rec.line)
        device = info.facts.get(rec.device)
        if device is None:
            known = ", ".join(repr(n) for n in info.facts) or "none"
            raise CaseDataError(f"{rec.model} names FACTS device {rec.device!r}, which is not "
                                f"in {os.path.basename(info.raw_file)} (FACTS devices: "
                                f"{known})", **where)
        bus, j, mode, _ = device
        if j != 0:
            raise CaseDataError(f"{rec.model} names FACTS device {rec.device!r}, a series "
                                f"device (buses {bus}-{j}); {rec.model} is a shunt device "
                                "(J = 0)", **where)
        if mode == 0:
            warnings.warn(f"{rec.file}:{rec.line}: {rec.model} of FACTS device "
                          f"{rec.device!r} (out of service, MODE 0) left out", stacklevel=3)
            data.dropped.append(rec)
            continue
        spec = catalog.by_dyr(rec.model)
        with warnings.catch_warnings(record=True) as said:
            warnings.simplefilter("always")
            try:
                columns = spec.dyr_columns({**rec.values, "IBUS": float(bus)})
            except ValueError as err:
                raise CaseDataError(f"{rec.model} of FACTS device {rec.device!r}: {err}",
                                    **where) from None
        for w in said:
            warnings.warn(f"{rec.file}:{rec.line}: {rec.model} of FACTS device "
                          f"{rec.device!r}: {w.message}", stacklevel=3)
        got = rows.setdefault(spec.table, ([], []))
        got[0].append(catalog.device_row(spec, columns, len(got[0]) + 1, bus))
        got[1].append(rec.line)
    for table, (values, lines) in rows.items():
        case.tables[table] = pad_table(table, np.array(values, dtype=float))
        case.origin[table], case.sources[table] = lines, data.file


def _machine_choice(rec: DyrRecord, unsupported: str, data: DyrData) -> DyrRecord | None:
    """The machine record the engine will run (GENCLS, GENROU, GENSAL, or GENCLS in place
    of a detailed machine under ``"classical"``), the pending
    record itself (``"error"``), or None when it is dropped."""
    if rec.model == "GENCLS":
        return rec
    if unsupported == "classical":
        warnings.warn(f"{rec.file}:{rec.line}: {rec.model} at bus {rec.bus} replaced by a "
                      "classical machine (GENCLS with its H, D and X'd)", stacklevel=4)
        data.dropped.append(rec)
        return DyrRecord("GENCLS", rec.bus, rec.id, {"H": rec["H"], "D": rec["D"],
                                                     "X'd": rec["X'd"]}, rec.line, rec.file)
    if rec.model in ENGINE_MODELS:
        return rec
    _pending(rec, unsupported, data)
    return rec if unsupported == "error" else None


def _pending(rec: DyrRecord, unsupported: str, data: DyrData) -> None:
    if unsupported == "error":
        data.pending.append(rec)                 # each record arrives here once
        return
    warnings.warn(f"{rec.file}:{rec.line}: {rec.model} at bus {rec.bus} is not supported by "
                  "the engine yet; left out", stacklevel=4)
    data.dropped.append(rec)


def _mac_con(info: PsseNetwork,
             machines: dict[tuple[int, str], DyrRecord]) -> tuple[np.ndarray, list[int]]:
    """mac_con rows of the machines the engine runs, in DYR order, numbered from 1."""
    rows, lines = [], []
    per_bus: dict[int, list[tuple[int, str]]] = {}
    for key in info.generators:
        per_bus.setdefault(key[0], []).append(key)
    for key, rec in machines.items():
        if rec.model not in ENGINE_MODELS:
            continue
        gen = info.generators[key]
        row = np.zeros(23)
        row[0], row[1], row[2] = len(rows) + 1, gen.bus, gen.mbase
        row[4], row[6] = gen.zr, rec.values.get("X'd", gen.zx)
        row[15], row[16], row[18] = rec["H"], rec["D"], gen.bus
        spec = catalog.by_dyr(rec.model)
        for name, value in spec.dyr_columns(rec.values).items():
            row[MAC_CON.names[name]] = value
        row[21:23] = _shares(info, per_bus[gen.bus], key)
        rows.append(row)
        lines.append(rec.line)
    return np.array(rows).reshape(-1, 23), lines


#: DYR machine models the engine runs, and its name for each (their declarations'; each
#: parameter's mac_con column is its declaration's, docs/models.md "Model parameters").
ENGINE_MODELS = {s.dyr: MODEL_NAMES[s.code] for s in catalog.specs("machine")
                 if s.dyr is not None}


def _shares(info: PsseNetwork, keys: list[tuple[int, str]], key: tuple[int, str]) -> tuple:
    """This generator's share of its bus's P and Q (1, 1 when it is alone)."""
    if len(keys) == 1:
        return 1.0, 1.0
    out = []
    for attr in ("pg", "qg"):
        total = sum(getattr(info.generators[k], attr) for k in keys)
        own = getattr(info.generators[key], attr)
        out.append(own / total if total else 1.0 / len(keys))
    return tuple(out)
