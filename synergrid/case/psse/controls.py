"""DYR exciter, stabiliser and governor records to engine table rows, derived from the
models' declarations.

A record of a model with a DYR name (``ModelSpec.dyr``, :mod:`synergrid.devices.catalog`,
registered models included) becomes one row of the model's table (``exc_con``,
``pss_con``, ``tg_con``) of its type code: each of its parameters stored in a column
(``Param.column``) is the record's value of its DYR name (``Param.dyr``; the parameter's
default where the record has none, such as T_B, T_C of an exciter without a lead-lag),
then the model's ``dyr_row`` gives the columns that are not one-to-one (a lead
(TA/TB) TB, 1/R, a symmetric limit, unused PST columns the table requires > 0) and
refuses what the engine lacks (a remote input bus, an input code other than speed or
electrical power, a second machine of an IEEEG1) with a CaseDataError naming the line.
Each conversion is exact: the PSS/E block diagram and the engine model have the same
equations (docs/models.md, "PSS/E models", whose tables give every column).

Base: every quantity is per unit on the generator's MBASE in PSS/E and in the engine.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from synergrid.case.model import pad_table
from synergrid.devices import catalog
from synergrid.errors import CaseDataError


class _Tables(Mapping):
    """DYR model -> the engine table its records become, for every declaration with a DYR
    name (read from the catalogue at each lookup, so registered models count)."""

    def _all(self) -> dict[str, str]:
        return {s.dyr: s.table for s in catalog.specs() if s.dyr is not None}

    def __getitem__(self, model: str) -> str:
        return self._all()[model]

    def __iter__(self):
        return iter(self._all())

    def __len__(self) -> int:
        return len(self._all())


#: DYR model -> the engine table it becomes.
TABLE: Mapping[str, str] = _Tables()


def _refuse(r, message: str) -> CaseDataError:
    return CaseDataError(f"{r.model} at bus {r.bus}: {message}", table=r.model, file=r.file,
                         line=r.line)


def record_row(r, number: int) -> tuple[str, list[float]]:
    """(table, row) of DYR record ``r`` of the generator with machine ``number``."""
    spec = catalog.by_dyr(r.model)
    try:
        columns = spec.dyr_columns(r.values)
    except ValueError as err:
        raise _refuse(r, str(err)) from None
    return spec.table, catalog.table_row(spec, columns, number)


def controller_tables(records, numbers: dict) -> dict[str, tuple[np.ndarray, list[int]]]:
    """``{table: (rows, DYR lines)}`` of the convertible ``records``; ``numbers`` maps a
    generator ``(bus, id)`` to its ``mac_con`` machine number."""
    rows: dict[str, tuple[list, list[int]]] = {}
    for r in records:
        table, row = record_row(r, numbers[(r.bus, r.id)])
        got = rows.setdefault(table, ([], []))
        got[0].append(pad_table(table, np.array([row], dtype=float))[0])
        got[1].append(r.line)
    return {t: (np.array(v), lines) for t, (v, lines) in rows.items()}
