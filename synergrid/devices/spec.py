"""The one declaration of a device model (:class:`ModelSpec`, its :class:`Param`), and
the column declarations of the PST matrices (:class:`Column`, :class:`TableSpec`).

A model module declares its model once, as a :class:`ModelSpec`: its parameters, each
with its unit, meaning, valid range, default, the table column that stores it (PST's
layout) and its PSS/E DYR name; its named states; the equations it cites; its backward
initialisation and its kernel; the signals it records.  Everything else is derived from
that declaration (docs/architecture.md, "How to add a device model"):

- the case layer's table layouts (``synergrid.case.tables``: ``EXCITER_TYPES``, the
  padding of short rows, the validator's range checks, the PST writer's headers);
- the DYR record declarations and their conversion to table rows
  (``synergrid.case.psse``, which keeps the records themselves generic);
- the build's range messages (``Param.check``);
- the model and parameter tables of docs/models.md (:func:`markdown_models`,
  :func:`markdown_table`, checked by ``tests/test_model_specs.py``).

This module is plain data: it imports nothing of the package, so that every layer may
read a declaration.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, NamedTuple


@dataclass(frozen=True)
class Column:
    """One column of a PST matrix."""

    name: str
    unit: str
    meaning: str
    default: float = 0.0
    positive: bool = False      #: must be > 0
    nonnegative: bool = False   #: must be >= 0
    integer: bool = False       #: must be a whole number (bus/device numbers, types)
    #: The names PSS/E's DYR records give this parameter where they differ from ``name``
    #: (the DYR conversion reads the first the record has).
    dyr: tuple[str, ...] = ()


@dataclass(frozen=True)
class TableSpec:
    """Declaration of one PST matrix: its columns and how many a row must give."""

    name: str
    meaning: str
    columns: tuple[Column, ...]
    min_columns: int
    vector: bool = False  #: a flag vector (``ibus_con``), not a table of rows
    names: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", {c.name: i for i, c in enumerate(self.columns)})

    @property
    def width(self) -> int:
        return len(self.columns)


#: ``Param.column`` of a parameter the table does not store (a DYR record's switch, a
#: ratio the conversion turns into a time constant).
NOT_STORED = None


@dataclass(frozen=True)
class Param:
    """One parameter of a model, declared once.

    - ``name``: the model's name for it (PSS/E's, for a PSS/E model).
    - ``unit``, ``meaning``: as docs/models.md prints them.
    - ``default``: its value where a row or record leaves it out.
    - ``positive``, ``nonnegative``, ``integer``: its valid range (:attr:`range`).
    - ``column``: the column of the model's table that stores it ("" : the column called
      ``name``; :data:`NOT_STORED`: none, the model's ``dyr_row`` reads it).
    - ``dyr``: its name in a DYR record ("" : ``name``; None: not in the record, the
      column then takes ``default``).
    - ``dyr_check``: the DYR reader's check where it is looser than the range (the build
      then refuses the value, naming the device; "text": a quoted text the reader keeps
      out of the values, such as an ID); None: :attr:`check`.
    - ``table``: the table whose column stores it where that is not the model's own
      ("" : the model's ``ModelSpec.table``; an SVC's regulator gains in ``svcm_ctrl``,
      an induction machine's load torque in ``mld_con``).
    """

    name: str
    unit: str
    meaning: str
    default: float = 0.0
    positive: bool = False
    nonnegative: bool = False
    integer: bool = False
    column: str | None = ""
    dyr: str | None = ""
    dyr_check: str | None = None
    table: str = ""

    @property
    def stored(self) -> str | None:
        """The table column that holds it, or None."""
        return self.name if self.column == "" else self.column

    @property
    def dyr_name(self) -> str | None:
        """Its DYR name, or None."""
        return self.name if self.dyr == "" else self.dyr

    @property
    def check(self) -> str:
        """The DYR reader's check: "positive", "nonnegative", "integer" or ""."""
        if self.dyr_check is not None:
            return self.dyr_check
        if self.integer:
            return "integer"
        return "positive" if self.positive else "nonnegative" if self.nonnegative else ""

    @property
    def range(self) -> str:
        """Its valid range in words ("> 0", ">= 0", "integer", "any")."""
        text = "> 0" if self.positive else ">= 0" if self.nonnegative else ""
        if self.integer:
            return f"integer {text}".strip()
        return text or "any"

    def as_column(self, name: str | None = None) -> Column:
        """The table column it is stored in (named ``name``, default :attr:`stored`)."""
        dyr = self.dyr_name
        column = name or self.stored
        return Column(column, self.unit, self.meaning, self.default, self.positive,
                      self.nonnegative, self.integer,
                      dyr=(dyr,) if dyr is not None and dyr != column else ())


class DeviceOutput(NamedTuple):
    """One signal the step loop records for every device of a type (``integrator._record``
    writes it, compiled and explicit), as the Result names it; a model declares its own
    (``ModelSpec.outputs``), and its registry line records them.

    - ``name``: its key in ``Result.extra``, ``units`` and ``extra_numbers``.
    - ``field``: the ``Outputs`` field it is recorded in.
    - ``column``: its column of that field's last axis (None: the field has one value
      per device); for the field ``states``, the state slot recorded (every device's).
    - ``unit``: its unit, for ``Result.units``.
    """

    name: str
    field: str
    column: int | None
    unit: str


@dataclass(frozen=True, eq=False)
class ModelSpec:
    """The one declaration of a device model.

    - ``name``: the industry's name (``IEEEX1``, PST's ``smpexc``).
    - ``kind``: "exciter", "pss" or "governor" (the device type that runs it).
    - ``table``, ``code``: its table and its type code there (column ``type``).
    - ``meaning``: one line, for tables and messages.
    - ``params``: its :class:`Param` s, in the order docs/models.md lists them; those
      stored past a type's common columns take the table's columns in this order.
    - ``states``: the names of its state slots.
    - ``equations``: what its docstrings cite (``docs/models.md E-10``).
    - ``pst``: PST's function of the same formulation ("" : not one of PST's types).
    - ``dyr``: its PSS/E model name (None: not read from DYR files); ``dyr_record``: the
      record's parameters by DYR name in record order; ``dyr_ordered``: DYR names whose
      values must not increase (maximum before minimum); ``dyr_row``: the columns a
      record gives other than one-to-one (``(record) -> {column: value}``: a ratio times a
      time constant, a refused option), applied after the one-to-one ones;
      ``dyr_facts``: the record names a FACTS device of the RAW file
      (``'NAME' 'MODEL' ICONs CONs /``, a STATCOM's), not a generator (``IBUS 'MODEL' ID``).
    - ``parameters``, ``initialise``, ``kernel``: the module's builder, backward
      initialisation and compiled kernel (None: declared, so that files holding it read,
      but not run by the engine); ``limits``: the fixed bounds of its non-windup states
      (``limits(p, lo, hi)``; None: all free); for the signatures a registered model's
      functions have, see :func:`synergrid.devices.register`.
    - ``outputs``: the signals recorded for each of its devices besides its states and
      the machine signals that are ``Result`` fields (:class:`DeviceOutput`).
    """

    name: str
    kind: str
    table: str
    code: int
    meaning: str
    params: tuple[Param, ...]
    states: tuple[str, ...] = ()
    equations: str = ""
    pst: str = ""
    dyr: str | None = None
    dyr_record: tuple[str, ...] = ()
    dyr_ordered: tuple[tuple[str, ...], ...] = ()
    dyr_row: Callable | None = None
    dyr_facts: bool = False
    parameters: Callable | None = None
    initialise: Callable | None = None
    kernel: Callable | None = None
    limits: Callable | None = None
    outputs: tuple[DeviceOutput, ...] = ()

    def __post_init__(self) -> None:
        names = [p.name for p in self.params]
        if len(set(names)) != len(names):
            raise ValueError(f"{self.name}: a parameter is declared twice")
        by_dyr = {p.dyr_name: p for p in self.params if p.dyr_name is not None}
        missing = [n for n in self.dyr_record if n not in by_dyr]
        if missing:
            raise ValueError(f"{self.name}: DYR parameters {missing} are not declared")

    def param(self, name: str) -> Param:
        """The parameter called ``name``."""
        for p in self.params:
            if p.name == name:
                return p
        raise KeyError(f"{self.name} has no parameter {name!r}")

    def dyr_param(self, dyr_name: str) -> Param:
        """The parameter a DYR record calls ``dyr_name``."""
        for p in self.params:
            if p.dyr_name == dyr_name:
                return p
        raise KeyError(f"{self.name} has no DYR parameter {dyr_name!r}")

    def stored_in(self, table: str) -> tuple[Param, ...]:
        """Its parameters stored in columns of ``table``, in declaration order."""
        own = table == self.table
        return tuple(p for p in self.params if p.stored is not None
                     and (p.table == table or (own and p.table == "")))

    def table_of(self, p: Param) -> str:
        """The table whose column stores parameter ``p``."""
        return p.table or self.table

    def dyr_columns(self, values: dict[str, float]) -> dict[str, float]:
        """{column: value} of a DYR record's ``values`` (by DYR name): each stored
        parameter from the record (its default where the record lacks it), then
        ``dyr_row``'s columns."""
        out = {}
        for p in self.params:
            if p.stored is None:
                continue
            name = p.dyr_name
            out[p.stored] = float(values[name]) if name in values else p.default
        if self.dyr_row is not None:
            out.update(self.dyr_row(values))
        return out


def derived_table(name: str, meaning: str, leading: tuple[Column, ...], specs,
                  min_columns: int) -> TableSpec:
    """The layout of table ``name``: its ``leading`` columns (device number, bus, a
    switch: what no model parameter is), then the columns of the parameters ``specs``
    store in it, in declaration order (a column two specs share, once)."""
    columns, seen = list(leading), {c.name for c in leading}
    for spec in specs:
        for p in spec.stored_in(name):
            if p.stored not in seen:
                columns.append(p.as_column())
                seen.add(p.stored)
    return TableSpec(name, meaning, tuple(columns), min_columns)


def slot_map(params, read: tuple[str, ...], derived: tuple[str, ...] = ()) -> dict[str, int]:
    """The parameter-array slot of each name, decided by name: first the declared
    parameters a kernel reads (``read``: names of ``params``, a ModelSpec's parameters
    or a TableSpec's columns, in slot order), then the ``derived`` slots its builder
    computes.  A ``read`` name that is not declared, or a name given twice, is refused
    at import.  The slots are plain ints at module level (constants to numba)."""
    declared = {p.name for p in params}
    missing = [n for n in read if n not in declared]
    if missing:
        raise ValueError(f"slots {missing} name no declared parameter")
    names = (*read, *derived)
    if len(set(names)) != len(names):
        raise ValueError("a slot is named twice")
    return {n: k for k, n in enumerate(names)}


def markdown_models(specs) -> str:
    """One row per model of ``specs``: its table type code, name, PST function, DYR name,
    named states, the equations it cites and its meaning."""
    lines = ["| code | model | PST | DYR | states | equations | meaning |",
             "|---|---|---|---|---|---|---|"]
    for spec in specs:
        run = "" if spec.kernel is not None else " (not run)"
        lines.append(f"| {spec.code} | {spec.name} | {spec.pst or '-'} | {spec.dyr or '-'} | "
                     f"{', '.join(spec.states) or '-'} | {spec.equations or '-'} | "
                     f"{spec.meaning}{run} |")
    return "\n".join(lines) + "\n"


def _cell(text: str) -> str:
    """``text`` as a Markdown table cell (its bars escaped)."""
    return text.replace("|", "\\|")


def markdown_table(specs, columns: Callable[[ModelSpec, Param], str]) -> str:
    """The parameter table of ``specs`` as docs/models.md prints it: one row per
    parameter, with its model, name, unit, range, default, column and DYR name, and its
    meaning; ``columns(spec, param)`` writes the column cell."""
    lines = ["| model | parameter | unit | range | default | column | DYR | meaning |",
             "|---|---|---|---|---|---|---|---|"]
    for spec in specs:
        for p in spec.params:
            dyr = p.dyr_name if spec.dyr is not None and p.dyr_name is not None else "-"
            lines.append(f"| {spec.name} | {p.name} | {p.unit} | {p.range} | {p.default:g} | "
                         f"{columns(spec, p)} | {dyr} | {_cell(p.meaning)} |")
    return "\n".join(lines) + "\n"
