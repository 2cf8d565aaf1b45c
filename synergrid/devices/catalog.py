"""Every model declaration (:class:`~synergrid.devices.spec.ModelSpec`) the package knows,
and the user model library: :func:`register` adds a model declared outside the package.

The case layer reads the catalogue (never a model module by name): the table layouts
(``synergrid.case.tables.EXCITER_TYPES``), the DYR records the reader accepts and their
conversion to table rows (``synergrid.case.psse``), and docs/models.md's parameter tables
(:func:`synergrid.devices.spec.markdown_table`) come from :func:`specs`.
"""

from __future__ import annotations

from synergrid.devices import exciters, governors, induction, machines, pss, statcom, svc
from synergrid.devices.exciters.base import EXC_COMMON, own_params
from synergrid.devices.governors.columns import TG_CON
from synergrid.devices.machine_columns import MAC_CON
from synergrid.devices.pss.columns import PSS_CON
from synergrid.devices.spec import (ModelSpec, Param, TableSpec, markdown_models,
                                    markdown_table)

#: The device tables whose rows a model's parameters fill, by name.
TABLES: dict[str, TableSpec] = {t.name: t for t in (
    MAC_CON, exciters.EXC_CON, PSS_CON, TG_CON, *svc.TABLES.values(), induction.IND_CON,
    induction.MLD_CON, statcom.TABLE_SPEC)}
#: The tables of the model kinds a user may register (machines are built in only).
KINDS = {"exciter": "exc_con", "pss": "pss_con", "governor": "tg_con"}

_BUILT_IN: tuple[ModelSpec, ...] = (*machines.SPECS, *exciters.SPECS.values(), *pss.SPECS,
                                    *governors.SPECS, *svc.SPECS, induction.SPEC,
                                    statcom.SPEC)
_USER: list[ModelSpec] = []
#: Bumped by every :func:`register` and :func:`unregister` (:func:`generation`).
_GENERATION = 0


def specs(kind: str | None = None) -> tuple[ModelSpec, ...]:
    """The declarations, built-in then registered (of one ``kind`` if given)."""
    return tuple(s for s in (*_BUILT_IN, *_USER) if kind is None or s.kind == kind)


def generation() -> int:
    """How many times the catalogue has changed (:func:`register`, :func:`unregister`):
    what a table derived from :func:`specs` is cached by (``case.psse.models.MODELS``)."""
    return _GENERATION


def by_dyr(name: str) -> ModelSpec | None:
    """The declaration a DYR record of model ``name`` is read with, or None."""
    for spec in specs():
        if spec.dyr == name:
            return spec
    return None


def by_code(table: str, code: int) -> ModelSpec | None:
    """The declaration of type ``code`` of ``table``, or None."""
    for spec in specs():
        if spec.table == table and spec.code == code:
            return spec
    return None


def register(spec: ModelSpec) -> ModelSpec:
    """Add a model declared outside the package to the catalogue (and so to the DYR
    reader, the table layouts, the build and the stage: see
    :mod:`synergrid.devices.exciters`, "user exciters", :mod:`synergrid.devices.pss`,
    "user stabilisers", and :mod:`synergrid.devices.governors`, "user governors").  Its
    table type code must be free and its DYR name new; registering the same declaration
    again is a no-op."""
    if spec in _USER:
        return spec
    if spec.kind not in KINDS or spec.table != KINDS[spec.kind]:
        raise ValueError(f"{spec.name}: a model of kind {spec.kind!r} in table {spec.table!r} "
                         f"cannot be registered (kinds: {', '.join(KINDS)}, tables: "
                         f"{', '.join(KINDS.values())})")
    taken = by_code(spec.table, spec.code)
    if taken is not None:
        raise ValueError(f"{spec.name}: {spec.table} type {spec.code} is {taken.name}'s")
    if spec.dyr is not None and by_dyr(spec.dyr) is not None:
        raise ValueError(f"{spec.name}: the DYR model {spec.dyr} is declared already")
    global _GENERATION
    if spec.kind == "exciter":
        exciters.register(spec)
    elif spec.kind == "pss":
        pss.register(spec)
    elif spec.kind == "governor":
        governors.register(spec)
    _USER.append(spec)
    _GENERATION += 1
    return spec


def unregister(spec: ModelSpec) -> None:
    """Take a registered declaration out again (tests, notebooks)."""
    global _GENERATION
    _USER.remove(spec)
    _GENERATION += 1
    if spec.kind == "exciter":
        exciters.unregister(spec)
    elif spec.kind == "pss":
        pss.unregister(spec)
    elif spec.kind == "governor":
        governors.unregister(spec)


def column_index(spec: ModelSpec, name: str) -> int:
    """The 0-based column that stores ``spec``'s parameter column ``name``, in ``spec``'s
    table or the one its parameter names (``Param.table``; an exciter's own columns sit
    from column 10 on, in its parameters' order)."""
    if spec.table == "exc_con":
        own = [p.stored for p in own_params(spec)]
        if name in own:
            return EXC_COMMON + own.index(name)
    table = next((p.table for p in spec.params if p.stored == name and p.table), spec.table)
    return TABLES[table].names[name]


def table_row(spec: ModelSpec, columns: dict[str, float], number: int) -> list[float]:
    """A full row of ``spec``'s table: its type code, machine ``number`` and the named
    ``columns``, every other column at the table's default."""
    table = TABLES[spec.table]
    row = [c.default for c in table.columns]
    row[table.names["type"]] = float(spec.code)
    row[table.names["machine"]] = float(number)
    for name, value in columns.items():
        row[column_index(spec, name)] = float(value)
    return row


def device_row(spec: ModelSpec, columns: dict[str, float], number: int,
               bus: int) -> list[float]:
    """A full row of a bus device's table (``statcom_con``: number, bus, then its
    parameters): device ``number`` at ``bus`` with the named ``columns``, every other
    column at the table's default."""
    table = TABLES[spec.table]
    row = [c.default for c in table.columns]
    row[table.names["number"]], row[table.names["bus"]] = float(number), float(bus)
    for name, value in columns.items():
        row[table.names[name]] = float(value)
    return row


def _column_cell(spec: ModelSpec, p: Param) -> str:
    if p.stored is None:
        return "-"
    table = f"{p.table} " if p.table else ""
    return f"{table}{p.stored} ({column_index(spec, p.stored) + 1})"


#: The headings of docs/models.md's generated parameter tables, by kind.
DOC_KINDS = {"machine": "Machines (`mac_con`)",
             "exciter": "Exciters (`exc_con`)", "pss": "Stabilisers (`pss_con`)",
             "governor": "Turbine-governors (`tg_con`)",
             "svc": "SVCs (`svc_con`; `shc_con` with `svcm_ctrl`)",
             "induction": "Induction machines (`ind_con` with `mld_con`)"}


def markdown(kind: str) -> str:
    """docs/models.md's tables of the built-in models of ``kind``: one row per model (code,
    PST function, DYR name, states, equations), then one per parameter (its unit, range,
    default, 1-based table column and DYR name), generated
    from the declarations (``tests/test_model_specs.py`` checks the file holds it)."""
    specs = [s for s in _BUILT_IN if s.kind == kind]
    return markdown_models(specs) + "\n" + markdown_table(specs, _column_cell)
