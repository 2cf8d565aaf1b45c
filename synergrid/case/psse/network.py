"""A PSS/E RAW file converted to PST form: the bus and line tables (and load_con).

Units: PSS/E gives powers in MW/Mvar and impedances per unit; everything here becomes per
unit on the system base SBASE, as in PST's ``bus`` and ``line`` matrices.  What the
conversion does, record by record (docs/file-formats.md has the full list of limits):

- **Buses**: IDE 3 -> swing (PST type 1), 2 -> generator (2), 1 -> load (3); IDE 4
  (isolated) buses are left out with the equipment on them (a warning names each).
  A generator bus without an in-service generator becomes a load bus, as in PSS/E.
- **Loads** (STATUS 1): the constant-power, -current and -admittance parts are evaluated
  at the bus voltage VM of the file, ``P = PL + IP V + YP V^2``, ``Q = QL + IQ V - YQ V^2``
  (YQ is negative for an inductive load), and summed per bus into Pl, Ql; the shares of
  the three parts go to ``load_con`` (constant power and constant current; the rest is
  constant impedance), so the time-domain load behaves as PSS/E's.  The power flow itself
  holds Pl, Ql constant, which is exact when the file holds a solved case.
- **Fixed shunts** and **switched shunts** (the latter fixed at BINIT) add to the bus
  G + jB; so do the line-end shunts GI, BI, GJ, BJ of branches and the magnetising
  admittance of transformers (at the winding-1 bus), which therefore stay when that
  branch is switched out in a scenario.
- **Generators** (STAT 1): PG, QG, QT, QB summed per bus; the voltage set point is the
  first in-service generator's VS, held at its own bus (remote regulation, IREG, is not
  modelled: a warning names it).  The step-up data RT, XT, GTAP are not used (as in PSS/E's
  power flow).  ZR, ZX and MBASE are kept for the dynamic models (GENCLS).
- **Branches** (ST 1): R, X, B on the system base; ratings ignored.
- **Transformers** (STAT 1): the winding ratios t_k from WINDV by the code CW (1: pu of the
  bus base voltage, 2: kV, 3: pu of NOMV), the impedance by CZ (1: pu system base, 2: pu on
  SBASE1-2, 3: load loss in W and |Z| in pu on SBASE1-2), the magnetising admittance by CM
  (1: pu system base, 2: no-load loss in W and exciting current in pu on SBASE1-2).  A
  two-winding transformer ``I -- t1:1 -- Z -- 1:t2 -- J`` becomes one PST line with tap
  t1/t2 at I and impedance Z t2^2; a three-winding one becomes three lines from each
  winding's bus to a new star bus (numbered after the largest bus number), with the star
  impedances Z1 = (Z12 + Z31 - Z23)/2, ... and each winding's ratio.  PSS/E's ANG is the
  angle by which the winding's bus leads the far side (MATPOWER's SHIFT); the PST line's
  phase column (docs/models.md, network) has the opposite sign, so phase = -ANG.  The
  automatic controls (COD, tap and phase-shift adjustment) are not applied: taps stay at
  their given values.
- **Switching devices** (v34, STAT 1): lines of reactance X.

Every row of the ``bus`` and ``line`` tables keeps the line of its RAW record in
``case.origin``; :class:`PsseNetwork` on ``case.psse`` maps PSS/E identifiers (bus
numbers, branch circuit IDs, generator IDs) to the Case's rows.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from synergrid.case.model import Case, pad_table
from synergrid.case.psse.raw import RawFile, Table, Transformers
from synergrid.errors import CaseDataError, CaseFormatError

#: PSS/E bus type (IDE) -> PST bus type.
_BUS_TYPE = {3: 1.0, 2: 2.0, 1: 3.0}
#: Reactance given to a branch or switch of zero impedance (PSS/E's default THRSHZ), pu.
ZERO_IMPEDANCE_X = 1e-4


@dataclass(frozen=True)
class Generator:
    """An in-service RAW generator record: where it is and what the dynamic models need."""

    bus: int
    id: str
    line: int
    mbase: float       #: MVA
    zr: float          #: pu on mbase (ZSORCE)
    zx: float          #: pu on mbase (ZSORCE)
    pg: float          #: MW
    qg: float          #: Mvar


@dataclass
class PsseNetwork:
    """What a Case read from PSS/E files knows about its source, beyond the PST tables.

    ``circuits`` maps a branch ``(I, J, CKT)`` (and for three-winding transformers
    ``(I, J, K, CKT)`` to their three rows) to the Case's ``line`` rows (0-based);
    ``star_buses`` maps three-winding transformers to the star bus added for them;
    ``generators`` lists the in-service generators by ``(bus, ID)``; ``facts`` the FACTS
    devices by name (v32: by number) as ``(I, J, MODE, line)``, which the DYR record of a
    FACTS model names (a shunt device in service holds its bus voltage in the load flow:
    ``_Converter.facts``).  ``dyr`` is filled by the DYR
    reader (:mod:`synergrid.case.psse.dyr`).
    """

    raw_file: str
    version: int
    generators: dict[tuple[int, str], Generator] = field(default_factory=dict)
    circuits: dict[tuple, tuple[int, ...]] = field(default_factory=dict)
    star_buses: dict[tuple[int, int, int, str], int] = field(default_factory=dict)
    facts: dict[str, tuple[int, int, int, int]] = field(default_factory=dict)
    dyr: object | None = None

    def circuit_number(self, case: Case, i: int, j: int, ckt: str) -> tuple[int, int, int]:
        """The scenario name ``(i, j, n)`` of PSS/E branch ``(i, j, ckt)``.

        A scenario names a line by its two buses and ``n``, the position (from 1) of its
        row among the rows joining those buses (docs/scenarios.md); this gives ``n`` for
        a PSS/E circuit ID, or raises CaseDataError listing the circuits that exist.
        """
        ckt = str(ckt).strip()
        rows = self.circuits.get((i, j, ckt)) or self.circuits.get((j, i, ckt))
        if rows is None or len(rows) != 1:
            known = sorted(f"{k[0]}-{k[1]} '{k[2]}'" for k in self.circuits
                           if len(k) == 3 and {k[0], k[1]} == {i, j})
            raise CaseDataError(f"no branch {i}-{j} with circuit ID '{ckt}'"
                                + (f"; circuits there: {', '.join(known)}" if known else
                                   "; no branch joins those buses"), table="line",
                                file=self.raw_file)
        row = rows[0]
        pair = {i, j}
        line = case.line                          # one Table view, not one per row
        ends = zip(line.from_bus.astype(int).tolist(), line.to_bus.astype(int).tolist())
        same = [k for k, (f, t) in enumerate(ends) if {f, t} == pair]
        return i, j, same.index(row) + 1


def case_from_raw(raw: RawFile, name: str) -> Case:
    """The PST-form Case of a parsed RAW file (see the module docstring)."""
    conv = _Converter(raw)
    case = Case(name=name, basmva=raw.sbase, sys_freq=raw.frequency, source=raw.file)
    conv.buses()
    conv.loads()
    conv.shunts()
    conv.generators()
    conv.branches()
    conv.transformers()
    conv.facts()
    bus = np.concatenate([conv.bus, np.array(conv.star_rows, dtype=float).reshape(-1, 15)])
    case.tables["bus"] = pad_table("bus", bus)
    case.origin["bus"] = conv.bus_lines.tolist() + conv.star_lines
    line = np.concatenate(conv.line_rows) if conv.line_rows else np.zeros((0, 10))
    case.tables["line"] = pad_table("line", line)
    case.origin["line"] = np.concatenate(conv.line_lines).tolist() if conv.line_lines else []
    load_con, load_lines = conv.load_con()
    if load_con.size:
        case.tables["load_con"] = pad_table("load_con", load_con)
        case.origin["load_con"] = load_lines
    case.psse = conv.info  # type: ignore[attr-defined]
    return case


def _first(mask: np.ndarray) -> int:
    return int(np.flatnonzero(mask)[0])


def _required(tab: Table, name: str, use: np.ndarray) -> np.ndarray:
    """Field ``name`` of the records ``use`` selects, which must give it."""
    v = tab.num(name, np.nan)[use]
    if np.isnan(v).any():
        j = int(np.flatnonzero(use)[_first(np.isnan(v))])
        raise CaseFormatError(f"{tab.kind} record: field {name} is missing", tab.file,
                              int(tab.lines[j]))
    return v


class _Converter:
    """Builds the PST tables from the RAW sections, a section at a time (numpy arrays, one
    pass per field; warnings and errors name the record's line)."""

    def __init__(self, raw: RawFile):
        self.raw = raw
        self.file = raw.file
        self.sbase = raw.sbase
        self.info = PsseNetwork(raw.file, raw.version)
        self.line_rows: list[np.ndarray] = []
        self.line_lines: list[np.ndarray] = []
        self.star_rows: list[list[float]] = []
        self.star_lines: list[int] = []
        self.load_parts = np.zeros((0, 6))

    # -------------------------------------------------------------- lookups
    def _rows(self, tab: Table, name: str = "I", on: np.ndarray | None = None) -> np.ndarray:
        """Bus-table row of the bus field ``name`` of every record ``on`` selects (-1: an
        isolated bus, warned about, or a record not selected); a bus not in the bus data is
        an error at the record's line."""
        number = np.abs(tab.int(name))
        if on is None:
            on = np.ones(number.size, dtype=bool)
        k = np.searchsorted(self.sorted_numbers, number)
        k = np.minimum(k, max(self.sorted_numbers.size - 1, 0))
        found = self.sorted_numbers[k] == number if self.sorted_numbers.size else \
            np.zeros(number.size, dtype=bool)
        rows = np.where(found & on, self.sorted_rows[k] if self.sorted_rows.size else -1, -1)
        isolated = on & ~found & np.isin(number, self.isolated)
        unknown = on & ~found & ~isolated
        if unknown.any():
            j = _first(unknown)
            raise CaseDataError(f"{tab.kind} record refers to bus {number[j]}, which is not in "
                                "the bus data", table=tab.kind, file=self.file,
                                line=int(tab.lines[j]))
        for j in np.flatnonzero(isolated).tolist():
            warnings.warn(f"{self.file}:{tab.lines[j]}: {tab.kind} at isolated bus {number[j]} "
                          "(IDE 4) left out", stacklevel=4)
        return rows

    # -------------------------------------------------------------- sections
    def buses(self) -> None:
        tab = self.raw.sections["bus"]
        if not len(tab):
            raise CaseFormatError("the file has no bus data", self.file)
        number, ide = tab.int("I"), tab.int("IDE", 1)
        bad = number <= 0
        if bad.any():
            j = _first(bad)
            raise CaseDataError(f"bus number {number[j]} must be positive", table="bus",
                                file=self.file, line=int(tab.lines[j]))
        order = np.argsort(number, kind="stable")
        twice = np.flatnonzero(np.diff(number[order]) == 0)
        if twice.size:
            j = int(order[twice + 1].min())
            raise CaseDataError(f"bus {number[j]} appears twice", table="bus", file=self.file,
                                line=int(tab.lines[j]))
        isolated = ide == 4
        for j in np.flatnonzero(isolated).tolist():
            warnings.warn(f"{self.file}:{tab.lines[j]}: bus {number[j]} is isolated (IDE 4) and "
                          "left out", stacklevel=3)
        wrong = ~isolated & ~np.isin(ide, list(_BUS_TYPE))
        if wrong.any():
            j = _first(wrong)
            raise CaseDataError(f"bus {number[j]} has type IDE = {ide[j]} (1 load, 2 generator, "
                                "3 swing, 4 isolated)", table="bus", file=self.file,
                                line=int(tab.lines[j]))
        vm, va, kv = tab.num("VM", 1.0), tab.num("VA", 0.0), tab.num("BASKV", 0.0)
        bad = ~isolated & ~(vm > 0)
        if bad.any():
            j = _first(bad)
            raise CaseDataError(f"bus {number[j]}: VM = {vm[j]:g} must be > 0", table="bus",
                                file=self.file, line=int(tab.lines[j]))
        keep = ~isolated
        self.isolated = number[isolated]
        self.numbers = number[keep]
        n = self.numbers.size
        bus = np.zeros((n, 15))
        bus[:, 0], bus[:, 1], bus[:, 2] = self.numbers, vm[keep], va[keep]
        bus[:, 9] = np.select([ide[keep] == 3, ide[keep] == 2], [1.0, 2.0], 3.0)
        bus[:, 12], bus[:, 13], bus[:, 14] = kv[keep], 1.5, 0.5
        self.bus, self.bus_lines = bus, tab.lines[keep]
        self.kv, self.vm = kv[keep], vm[keep]
        self._index()

    def _index(self) -> None:
        numbers = self.bus[:, 0].astype(np.int64) if not self.star_rows else np.concatenate(
            [self.bus[:, 0].astype(np.int64), [int(r[0]) for r in self.star_rows]])
        self.sorted_rows = np.argsort(numbers, kind="stable")
        self.sorted_numbers = numbers[self.sorted_rows]

    def loads(self) -> None:
        tab = self.raw.sections["load"]
        on = tab.int("STATUS", 1) != 0
        rows = self._rows(tab, on=on)
        use = rows >= 0
        v = self.vm[np.maximum(rows, 0)]
        parts = np.column_stack([tab.num("PL", 0.0), tab.num("IP", 0.0) * v,
                                 tab.num("YP", 0.0) * v * v, tab.num("QL", 0.0),
                                 tab.num("IQ", 0.0) * v, -tab.num("YQ", 0.0) * v * v])[use]
        rows_on, lines_on = rows[use], tab.lines[use]
        self.load_parts = np.zeros((self.bus.shape[0], 6))
        np.add.at(self.load_parts, rows_on, parts)
        self.has_load = np.zeros(self.bus.shape[0], dtype=bool)
        self.has_load[rows_on] = True
        self.load_line = np.zeros(self.bus.shape[0], dtype=np.int64)
        first = np.unique(rows_on, return_index=True)
        self.load_line[first[0]] = lines_on[first[1]]
        self.load_order = rows_on[np.sort(first[1])]   # buses in order of their first load
        np.add.at(self.bus[:, 5], rows_on, parts[:, :3].sum(axis=1) / self.sbase)
        np.add.at(self.bus[:, 6], rows_on, parts[:, 3:].sum(axis=1) / self.sbase)

    def shunts(self) -> None:
        tab = self.raw.sections["fixed_shunt"]
        on = tab.int("STATUS", 1) != 0
        rows = self._rows(tab, on=on)
        use = rows >= 0
        np.add.at(self.bus[:, 7], rows[use], tab.num("GL", 0.0)[use] / self.sbase)
        np.add.at(self.bus[:, 8], rows[use], tab.num("BL", 0.0)[use] / self.sbase)
        tab = self.raw.sections.get("switched_shunt")
        if tab is not None and len(tab):
            on = tab.int("STAT", 1) != 0
            rows = self._rows(tab, on=on)
            use = rows >= 0
            np.add.at(self.bus[:, 8], rows[use], tab.num("BINIT", 0.0)[use] / self.sbase)

    def facts(self) -> None:
        """The FACTS devices by name (v32: number), for the DYR records that name them.

        A shunt device in service (J = 0, MODE not 0) takes part in the load flow as PSS/E
        solves it: it holds its bus at VSET (the bus becomes a PV bus unless a generator
        there already regulates it) within +-SHMX (Mvar at unity voltage) of reactive
        power, added to the bus's limits, so the load flow's reactive generation at its
        bus is its own (a STATCOM's initial current, docs/models.md "STATCOMs").  A
        series device is left out with a warning (the engine has no series FACTS
        model); so is the remote regulation of a shunt one (REMOT), as a generator's."""
        tab = self.raw.sections.get("facts")
        if tab is None or not len(tab):
            return
        names = tab.text("NAME") if self.raw.version >= 33 else \
            [str(n) for n in tab.int("N").tolist()]
        i, j, mode = tab.int("I"), tab.int("J", 0), tab.int("MODE", 1)
        for k, name in enumerate(names):
            self.info.facts[name.strip()] = (int(i[k]), int(j[k]), int(mode[k]),
                                             int(tab.lines[k]))
        on = mode != 0
        for k in np.flatnonzero(on & (j != 0)).tolist():
            warnings.warn(f"{self.file}:{tab.lines[k]}: series FACTS device "
                          f"{names[k].strip()!r} (buses {i[k]}-{j[k]}) left out of the load "
                          "flow and the simulation (not modelled)", stacklevel=3)
        shunt = on & (j == 0)
        rows = self._rows(tab, on=shunt)
        use = np.flatnonzero(rows >= 0)
        remote = tab.int("REMOT", 0)
        for k in use[(remote[use] != 0) & (remote[use] != i[use])].tolist():
            warnings.warn(f"{self.file}:{tab.lines[k]}: FACTS device {names[k].strip()!r} at "
                          f"bus {i[k]} regulates bus {remote[k]}; remote regulation is not "
                          "modelled, its set point is held at its own bus", stacklevel=3)
        shmx = tab.num("SHMX", 9999.0) / self.sbase
        vset = tab.num("VSET", 1.0)
        for k in use.tolist():
            r = rows[k]
            if self.bus[r, 9] == 3.0:                     # a load bus: the device holds it
                self.bus[r, 9], self.bus[r, 1] = 2.0, vset[k]
            self.bus[r, 10] += shmx[k]
            self.bus[r, 11] -= shmx[k]

    def generators(self) -> None:
        tab = self.raw.sections["generator"]
        on = tab.int("STAT", 1) != 0
        rows = self._rows(tab, on=on)
        ids = tab.text("ID", "1")
        use = np.flatnonzero(rows >= 0)
        mbase = tab.num("MBASE", self.sbase)
        pg, qg = tab.num("PG", 0.0), tab.num("QG", 0.0)
        zr, zx = tab.num("ZR", 0.0), tab.num("ZX", 1.0)
        ireg = tab.int("IREG", 0)
        number = self.bus[:, 0].astype(np.int64)
        gens = self.info.generators
        for j in use.tolist():
            bus = int(number[rows[j]])
            key = (bus, ids[j])
            if key in gens:
                raise CaseDataError(f"generator {ids[j]!r} at bus {bus} appears twice",
                                    table="generator", file=self.file, line=int(tab.lines[j]))
            if not mbase[j] > 0:
                raise CaseDataError(f"generator {ids[j]!r} at bus {bus}: MBASE = {mbase[j]:g} "
                                    "must be > 0", table="generator", file=self.file,
                                    line=int(tab.lines[j]))
            gens[key] = Generator(bus, ids[j], int(tab.lines[j]), float(mbase[j]),
                                  float(zr[j]), float(zx[j]), float(pg[j]), float(qg[j]))
        r = rows[use]
        np.add.at(self.bus[:, 3], r, pg[use] / self.sbase)
        np.add.at(self.bus[:, 4], r, qg[use] / self.sbase)
        np.add.at(self.bus[:, 10], r, tab.num("QT", 9999.0)[use] / self.sbase)
        np.add.at(self.bus[:, 11], r, tab.num("QB", -9999.0)[use] / self.sbase)
        buses, first = np.unique(r, return_index=True)       # each bus's first generator
        regulated = np.isin(self.bus[buses, 9], (1.0, 2.0))
        self.bus[buses[regulated], 1] = tab.num("VS", 1.0)[use[first[regulated]]]
        remote = (ireg[use] != 0) & (ireg[use] != number[r])
        for j in use[remote].tolist():
            warnings.warn(f"{self.file}:{tab.lines[j]}: generator {ids[j]!r} at bus "
                          f"{number[rows[j]]} regulates bus {ireg[j]}; remote regulation is "
                          "not modelled, its set point is held at its own bus", stacklevel=3)
        has_gen = np.zeros(self.bus.shape[0], dtype=bool)
        has_gen[r] = True
        self.bus[(self.bus[:, 9] == 2.0) & ~has_gen, 9] = 3.0   # PSS/E: no generator -> PQ

    def _add_lines(self, f: np.ndarray, t: np.ndarray, r, x, b, tap, phase,
                   lines: np.ndarray) -> np.ndarray:
        """Append line rows (bus-table rows f, t); their 0-based rows in the line table."""
        n = f.size
        block = self._line_block(f, t, r, x, b, tap, phase)
        start = sum(len(rows) for rows in self.line_rows)
        self.line_rows.append(block)
        self.line_lines.append(np.asarray(lines, dtype=np.int64))
        return np.arange(start, start + n)

    def _line_block(self, f: np.ndarray, t: np.ndarray, r, x, b, tap, phase) -> np.ndarray:
        block = np.zeros((f.size, 10))
        number = self._bus_numbers()
        block[:, 0], block[:, 1] = number[f], number[t]
        block[:, 2], block[:, 3], block[:, 4], block[:, 5], block[:, 6] = r, x, b, tap, phase
        return block

    def _bus_numbers(self) -> np.ndarray:
        if not self.star_rows:
            return self.bus[:, 0]
        return np.concatenate([self.bus[:, 0], [r[0] for r in self.star_rows]])

    def _impedance(self, tab: Table, r: np.ndarray, x: np.ndarray, lines: np.ndarray):
        small = np.abs(r + 1j * x) < ZERO_IMPEDANCE_X
        for j in np.flatnonzero(small).tolist():
            warnings.warn(f"{self.file}:{lines[j]}: {tab.kind} of impedance below PSS/E's "
                          f"zero-impedance threshold given X = {ZERO_IMPEDANCE_X:g} pu",
                          stacklevel=4)
        return np.where(small, 0.0, r), np.where(small, ZERO_IMPEDANCE_X, x)

    def branches(self) -> None:
        tab = self.raw.sections["branch"]
        on = tab.int("ST", 1) != 0
        f, t = self._rows(tab, "I", on), self._rows(tab, "J", on)
        use = on & (f >= 0) & (t >= 0)
        x = _required(tab, "X", use)
        r, x = self._impedance(tab, tab.num("R", 0.0)[use], x, tab.lines[use])
        made = self._add_lines(f[use], t[use], r, x, tab.num("B", 0.0)[use], 1.0, 0.0,
                               tab.lines[use])
        for k, g, b in ((f, "GI", "BI"), (t, "GJ", "BJ")):
            np.add.at(self.bus[:, 7], k[use], tab.num(g, 0.0)[use])
            np.add.at(self.bus[:, 8], k[use], tab.num(b, 0.0)[use])
        self._circuits(tab, use, ("I", "J"), made)
        tab = self.raw.sections.get("switching_device")
        if tab is not None and len(tab):
            on = tab.int("STAT", 1) != 0
            f, t = self._rows(tab, "I", on), self._rows(tab, "J", on)
            use = on & (f >= 0) & (t >= 0)
            r, x = self._impedance(tab, np.zeros(int(use.sum())),
                                   tab.num("X", ZERO_IMPEDANCE_X)[use], tab.lines[use])
            made = self._add_lines(f[use], t[use], r, x, 0.0, 1.0, 0.0, tab.lines[use])
            self._circuits(tab, use, ("I", "J"), made)

    def _circuits(self, tab: Table, use: np.ndarray, ends: tuple[str, ...],
                  made: np.ndarray) -> None:
        """``info.circuits[(I, J, CKT)] = (row,)`` for the records ``use`` selects."""
        numbers = [np.abs(tab.int(e))[use].tolist() for e in ends]
        ckt = tab.text("CKT", "1")
        ckts = [ckt[j] for j in np.flatnonzero(use).tolist()]
        keys = list(zip(*numbers, ckts))
        new = dict(zip(keys, zip(made.tolist())))      # (I, J, CKT) -> (row,)
        circuits = self.info.circuits
        if len(new) == len(keys) and not (new.keys() & circuits.keys()):
            circuits.update(new)
            return
        lines = tab.lines[use].tolist()
        for k, key in enumerate(keys):             # name the first one met twice
            if key in circuits:
                raise CaseDataError(f"branch {'-'.join(map(str, key[:-1]))} circuit "
                                    f"'{key[-1]}' appears twice", table=tab.kind,
                                    file=self.file, line=lines[k])
            circuits[key] = (int(made[k]),)

    # -------------------------------------------------------------- transformers
    def _ratio(self, xf: Transformers, w: int, rows: np.ndarray, cw: np.ndarray) -> np.ndarray:
        """Winding ratios in pu of the bus base voltage (code CW), which must be > 0."""
        tab = xf.windings[w]
        lines = tab.lines
        kv = self.kv_all[rows]
        windv = tab.num("WINDV", np.nan)
        nomv = tab.num("NOMV", 0.0)
        bad = ~np.isin(cw, (1, 2, 3))
        if bad.any():
            j = _first(bad)
            raise CaseDataError(f"transformer CW = {cw[j]} (1, 2 or 3)", table="transformer",
                                file=self.file, line=int(xf.head.lines[j]))
        need = ((cw == 2) | ((cw == 3) & (nomv != 0))) & ~(kv > 0)
        if need.any():
            j = _first(need)
            number = int(self._bus_numbers()[rows[j]])
            msg = ("CW = 2 (ratio in kV) needs the bus base voltage BASKV" if cw[j] == 2 else
                   "CW = 3 needs BASKV")
            raise CaseDataError(f"transformer winding at bus {number}: {msg}",
                                table="transformer", file=self.file, line=int(lines[j]))
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.select([cw == 2, cw == 3],
                          [np.where(np.isnan(windv), kv, windv) / kv,
                           np.where(np.isnan(windv), 1.0, windv)
                           * np.where(nomv != 0, nomv / kv, 1.0)],
                          np.where(np.isnan(windv), 1.0, windv))
        bad = ~(t > 0)
        if bad.any():
            j = _first(bad)
            number = int(self._bus_numbers()[rows[j]])
            raise CaseDataError(f"transformer winding at bus {number}: ratio {t[j]:g} must be "
                                "> 0 (WINDV, NOMV)", table="transformer", file=self.file,
                                line=int(lines[j]))
        return t

    def _z(self, xf: Transformers, cz: np.ndarray, r_name: str, x_name: str,
           s_name: str) -> np.ndarray:
        """Winding-pair impedances on the system base (code CZ)."""
        imp = xf.impedance
        r, x = imp.num(r_name, 0.0), imp.num(x_name)
        bad = ~np.isin(cz, (1, 2, 3))
        if bad.any():
            j = _first(bad)
            raise CaseDataError(f"transformer CZ = {cz[j]} (1, 2 or 3)", table="transformer",
                                file=self.file, line=int(xf.head.lines[j]))
        sbase = imp.num(s_name, self.sbase)
        bad = (cz != 1) & ~(sbase > 0)
        if bad.any():
            j = _first(bad)
            raise CaseDataError(f"transformer {s_name} = {sbase[j]:g} MVA must be > 0",
                                table="transformer", file=self.file, line=int(imp.lines[j]))
        three = cz == 3
        loss_pu = np.where(three, r / 1e6 / np.where(sbase > 0, sbase, 1.0), 0.0)
        bad = three & (np.abs(x) < loss_pu)
        if bad.any():
            j = _first(bad)
            raise CaseDataError(f"transformer with CZ = 3: |Z| = {x[j]:g} pu is below the "
                                f"resistance {loss_pu[j]:g} pu its load loss implies",
                                table="transformer", file=self.file, line=int(imp.lines[j]))
        r = np.where(three, loss_pu, r)
        x = np.where(three, np.sqrt(np.maximum(x * x - loss_pu * loss_pu, 0.0)), x)
        scale = np.where(cz == 1, 1.0, self.sbase / np.where(sbase > 0, sbase, 1.0))
        return (r + 1j * x) * scale

    def _magnetising(self, xf: Transformers, rows: np.ndarray, use: np.ndarray) -> None:
        head = xf.head
        cm = head.int("CM", 1)
        bad = use & ~np.isin(cm, (1, 2))
        if bad.any():
            j = _first(bad)
            raise CaseDataError(f"transformer CM = {cm[j]} (1 or 2)", table="transformer",
                                file=self.file, line=int(head.lines[j]))
        g, b = head.num("MAG1", 0.0), head.num("MAG2", 0.0)
        sbase = xf.impedance.num("SBASE1-2", self.sbase)
        g_pu = g / 1e6 / self.sbase
        y = b * sbase / self.sbase
        two = cm == 2
        g = np.where(two, g_pu, g)
        b = np.where(two, -np.sqrt(np.maximum(y * y - g_pu * g_pu, 0.0)), b)
        np.add.at(self.bus[:, 7], rows[use], g[use])
        np.add.at(self.bus[:, 8], rows[use], b[use])

    def transformers(self) -> None:
        xf = self.raw.sections["transformer"]
        if not len(xf):
            return
        head = xf.head
        status = head.int("STAT", 1)
        three = xf.three
        on = status != 0
        i, j = self._rows(head, "I", on), self._rows(head, "J", on)
        k = self._rows_where(head, "K", on & three)
        use = on & (i >= 0) & (j >= 0) & (~three | (k >= 0))
        self.kv_all = self.kv
        numbers = [np.abs(head.int(n, 0)) for n in ("I", "J", "K")]
        cw, cz = head.int("CW", 1), head.int("CZ", 1)
        sel = np.flatnonzero(use)
        ratios = [self._sub_ratio(xf, w, rows, cw, sel if w < 2 else sel[three[sel]])
                  for w, rows in enumerate((i, j, k))]
        angles = [w.num("ANG", 0.0) for w in xf.windings]
        ckt = head.text("CKT", "1")
        self._magnetising(xf, i, use)
        start = sum(len(rows) for rows in self.line_rows)
        blocks, lines, order_q, order_w = [], [], [], []
        two = sel[~three[sel]]
        if two.size:
            z = self._z_rows(xf, cz, two, "R1-2", "X1-2", "SBASE1-2") * ratios[1][two] ** 2
            r, x = self._impedance(head, z.real, z.imag, head.lines[two])
            blocks.append(self._line_block(i[two], j[two], r, x, 0.0,
                                           ratios[0][two] / ratios[1][two],
                                           -(angles[0][two] - angles[1][two])))
            lines.append(head.lines[two])
            order_q.append(two)
            order_w.append(np.zeros(two.size, dtype=np.int64))
        star_number = int(max(self.sorted_numbers.max(initial=0),
                              self.isolated.max(initial=0)))
        made3 = []
        for q in sel[three[sel]].tolist():
            star_number += 1
            rows3, lines3, windings = self._three_winding(xf, q, (i, j, k), numbers, ratios,
                                                          angles, ckt[q], cz, star_number,
                                                          status[q])
            blocks.append(rows3)
            lines.append(lines3)
            order_q.append(np.full(len(windings), q))
            order_w.append(np.array(windings, dtype=np.int64))
            made3.append((q, len(windings)))
        if not blocks:
            return
        block, where = np.concatenate(blocks), np.concatenate(lines)
        order = np.lexsort((np.concatenate(order_w), np.concatenate(order_q)))
        position = np.empty(order.size, dtype=np.int64)
        position[order] = start + np.arange(order.size)   # file order, windings in order
        self.line_rows.append(block[order])
        self.line_lines.append(where[order])
        for m, q in enumerate(two.tolist()):
            key = (int(numbers[0][q]), int(numbers[1][q]), ckt[q])
            self._circuit(key, (int(position[m]),), head, q)
        at = two.size
        for q, count in made3:
            key = (int(numbers[0][q]), int(numbers[1][q]), int(numbers[2][q]), ckt[q])
            self._circuit(key, tuple(int(p) for p in position[at:at + count]), head, q)
            at += count

    def _rows_where(self, tab: Table, name: str, mask: np.ndarray) -> np.ndarray:
        """:meth:`_rows` of the records ``mask`` selects (0 elsewhere)."""
        out = np.zeros(len(tab), dtype=np.int64)
        if mask.any():
            sub = _Subset(tab, mask)
            out[mask] = self._rows(sub, name)
        return out

    def _sub_ratio(self, xf, w, rows, cw, sel) -> np.ndarray:
        out = np.ones(len(xf))
        if sel.size:
            sub = Transformers(_Subset(xf.head, sel), _Subset(xf.impedance, sel),
                               tuple(_Subset(t, sel) for t in xf.windings), xf.three[sel])
            out[sel] = self._ratio(sub, w, rows[sel], cw[sel])
        return out

    def _z_rows(self, xf, cz, sel, r_name, x_name, s_name) -> np.ndarray:
        sub = Transformers(_Subset(xf.head, sel), _Subset(xf.impedance, sel),
                           tuple(_Subset(t, sel) for t in xf.windings), xf.three[sel])
        return self._z(sub, cz[sel], r_name, x_name, s_name)

    def _circuit(self, key: tuple, rows: tuple[int, ...], head: Table, q: int) -> None:
        if key in self.info.circuits:
            raise CaseDataError(f"branch {'-'.join(map(str, key[:-1]))} circuit '{key[-1]}' "
                                "appears twice", table=head.kind, file=self.file,
                                line=int(head.lines[q]))
        self.info.circuits[key] = rows

    def _three_winding(self, xf, q, rows, numbers, ratios, angles, ckt, cz, star_number,
                       status):
        """A three-winding transformer: its star bus (added), and the line rows from each
        winding's bus to it, their lines and their windings (0-2)."""
        head, imp = xf.head, xf.impedance
        sel = np.array([q])
        star = self.bus.shape[0] + len(self.star_rows)
        self.star_rows.append([star_number, float(imp.num("VMSTAR", 1.0)[q]),
                               float(imp.num("ANSTAR", 0.0)[q]), 0, 0, 0, 0, 0, 0, 3.0, 0, 0,
                               0, 1.5, 0.5])
        self.star_lines.append(int(head.lines[q]))
        self.kv_all = np.concatenate([self.kv_all, [0.0]])
        self.info.star_buses[(int(numbers[0][q]), int(numbers[1][q]), int(numbers[2][q]),
                              ckt)] = star_number
        z12, z23, z31 = (self._z_rows(xf, cz, sel, *names)[0] for names in
                         (("R1-2", "X1-2", "SBASE1-2"), ("R2-3", "X2-3", "SBASE2-3"),
                          ("R3-1", "X3-1", "SBASE3-1")))
        star_z = ((z12 + z31 - z23) / 2, (z12 + z23 - z31) / 2, (z23 + z31 - z12) / 2)
        out_winding = {2: 1, 3: 2, 4: 0}.get(int(status))
        blocks, lines, windings = [], [], []
        for w in range(3):
            if w == out_winding:
                continue
            r, x = self._impedance(head, np.array([star_z[w].real]), np.array([star_z[w].imag]),
                                   head.lines[sel])
            blocks.append(self._line_block(np.array([rows[w][q]]), np.array([star]), r, x, 0.0,
                                           ratios[w][q], -angles[w][q]))
            lines.append(int(xf.windings[w].lines[q]))
            windings.append(w)
        return np.concatenate(blocks), np.array(lines, dtype=np.int64), windings

    # -------------------------------------------------------------- load model
    def load_con(self) -> tuple[np.ndarray, list[int]]:
        """Rows ``[bus, fpP, fqP, fpI, fqI]``: each bus load's constant-P and -I shares."""
        if not self.load_parts.size or not self.has_load.any():
            return np.zeros((0, 5)), []
        k = self.load_order
        parts = self.load_parts[k]
        number = self.bus[k, 0]
        frac = []
        mixed = np.zeros(k.size, dtype=bool)
        for total, const_p, const_i in ((parts[:, :3].sum(axis=1), parts[:, 0], parts[:, 1]),
                                        (parts[:, 3:].sum(axis=1), parts[:, 3], parts[:, 4])):
            zero = np.abs(total) < 1e-12
            with np.errstate(divide="ignore", invalid="ignore"):
                fp = np.where(zero, 1.0, const_p / np.where(zero, 1.0, total))
                fi = np.where(zero, 0.0, const_i / np.where(zero, 1.0, total))
            bad = ~zero & ((np.minimum(fp, fi) < -1e-12) | (fp + fi > 1 + 1e-12))
            mixed |= bad
            fp, fi = np.where(bad, 1.0, fp), np.where(bad, 0.0, fi)
            frac.append((np.clip(fp, 0.0, 1.0),
                         np.clip(fi, 0.0, None).clip(max=1.0 - np.maximum(fp, 0.0))))
        for m in np.flatnonzero(mixed).tolist():
            warnings.warn(f"{self.file}:{self.load_line[k[m]]}: the load parts at bus "
                          f"{int(number[m])} have mixed signs; the load is held as constant "
                          "power in the time domain", stacklevel=3)
        (fpP, fpI), (fqP, fqI) = frac
        rows = np.column_stack([number, fpP, fqP, fpI, fqI])
        return rows, self.load_line[k].tolist()


class _Subset(Table):
    """The records ``sel`` (a mask or positions) of a table."""

    def __init__(self, table: Table, sel: np.ndarray):
        self.table, self.sel = table, sel
        self.kind, self.file = table.kind, table.file
        self.lines = table.lines[sel]

    def _column(self, name: str) -> np.ndarray:
        return self.table._column(name)[self.sel]

    def int(self, name: str, default: int | None = None) -> np.ndarray:
        return self.table.int(name, default)[self.sel] if default is not None else \
            super().int(name, default)

    def text(self, name: str, default: str = "") -> list[str]:
        full = self.table.text(name, default)
        idx = np.flatnonzero(self.sel) if self.sel.dtype == bool else self.sel
        return [full[k] for k in idx.tolist()]
