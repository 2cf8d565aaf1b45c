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
from synergrid.case.psse.raw import RawFile, Record, Transformer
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
    ``generators`` lists the in-service generators by ``(bus, ID)``.  ``dyr`` is filled by
    the DYR reader (:mod:`synergrid.case.psse.dyr`).
    """

    raw_file: str
    version: int
    generators: dict[tuple[int, str], Generator] = field(default_factory=dict)
    circuits: dict[tuple, tuple[int, ...]] = field(default_factory=dict)
    star_buses: dict[tuple[int, int, int, str], int] = field(default_factory=dict)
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
    bus = np.array(conv.bus_rows, dtype=float)
    case.tables["bus"] = pad_table("bus", bus.reshape(-1, 15))
    case.origin["bus"] = conv.bus_lines
    line = np.array(conv.line_rows, dtype=float).reshape(-1, 10)
    case.tables["line"] = pad_table("line", line)
    case.origin["line"] = conv.line_lines
    load_con, load_lines = conv.load_con()
    if load_con.size:
        case.tables["load_con"] = pad_table("load_con", load_con)
        case.origin["load_con"] = load_lines
    case.psse = conv.info  # type: ignore[attr-defined]
    return case


class _Converter:
    """Accumulates the PST rows while walking the RAW sections."""

    def __init__(self, raw: RawFile):
        self.raw = raw
        self.file = raw.file
        self.sbase = raw.sbase
        self.info = PsseNetwork(raw.file, raw.version)
        self.bus_rows: list[list[float]] = []
        self.bus_lines: list[int] = []
        self.pos: dict[int, int] = {}
        self.isolated: set[int] = set()
        self.kv: dict[int, float] = {}
        self.vm: dict[int, float] = {}
        self.line_rows: list[list[float]] = []
        self.line_lines: list[int] = []
        self.load_parts: dict[int, np.ndarray] = {}
        self.load_line: dict[int, int] = {}

    # -------------------------------------------------------------- lookups
    def _bus(self, rec: Record, name: str = "I") -> int | None:
        """Row of the bus named by field ``name`` (None if isolated); unknown is an error."""
        number = abs(rec.int(name))
        if number in self.isolated:
            warnings.warn(f"{self.file}:{rec.line}: {rec.kind} at isolated bus {number} "
                          "(IDE 4) left out", stacklevel=4)
            return None
        if number not in self.pos:
            raise CaseDataError(f"{rec.kind} record refers to bus {number}, which is not in the "
                                "bus data", table=rec.kind, file=self.file,
                                line=rec.line_of(name))
        return self.pos[number]

    # -------------------------------------------------------------- sections
    def buses(self) -> None:
        records = self.raw.sections["bus"]
        if not records:
            raise CaseFormatError("the file has no bus data", self.file)
        for rec in records:
            number, ide = rec.int("I"), rec.int("IDE", 1)
            if number <= 0:
                raise CaseDataError(f"bus number {number} must be positive", table="bus",
                                    file=self.file, line=rec.line)
            if number in self.pos or number in self.isolated:
                raise CaseDataError(f"bus {number} appears twice", table="bus", file=self.file,
                                    line=rec.line)
            if ide == 4:
                self.isolated.add(number)
                warnings.warn(f"{self.file}:{rec.line}: bus {number} is isolated (IDE 4) and "
                              "left out", stacklevel=3)
                continue
            if ide not in _BUS_TYPE:
                raise CaseDataError(f"bus {number} has type IDE = {ide} (1 load, 2 generator, "
                                    "3 swing, 4 isolated)", table="bus", file=self.file,
                                    line=rec.line_of("IDE"))
            vm, va, kv = rec.get("VM", 1.0), rec.get("VA", 0.0), rec.get("BASKV", 0.0)
            if not vm > 0:
                raise CaseDataError(f"bus {number}: VM = {vm:g} must be > 0", table="bus",
                                    file=self.file, line=rec.line_of("VM"))
            self.pos[number] = len(self.bus_rows)
            self.kv[number], self.vm[number] = kv, vm
            row = [0.0] * 15
            row[0], row[1], row[2], row[9], row[12] = number, vm, va, _BUS_TYPE[ide], kv
            row[10], row[11], row[13], row[14] = 0.0, 0.0, 1.5, 0.5
            self.bus_rows.append(row)
            self.bus_lines.append(rec.line)

    def loads(self) -> None:
        for rec in self.raw.sections["load"]:
            if rec.int("STATUS", 1) == 0:
                continue
            k = self._bus(rec)
            if k is None:
                continue
            number = int(self.bus_rows[k][0])
            v = self.vm[number]
            parts = np.array([rec.get("PL", 0.0), rec.get("IP", 0.0) * v,
                              rec.get("YP", 0.0) * v * v, rec.get("QL", 0.0),
                              rec.get("IQ", 0.0) * v, -rec.get("YQ", 0.0) * v * v])
            self.load_parts[number] = self.load_parts.get(number, 0.0) + parts
            self.load_line.setdefault(number, rec.line)
            self.bus_rows[k][5] += parts[:3].sum() / self.sbase
            self.bus_rows[k][6] += parts[3:].sum() / self.sbase

    def shunts(self) -> None:
        for rec in self.raw.sections["fixed_shunt"]:
            if rec.int("STATUS", 1) == 0:
                continue
            k = self._bus(rec)
            if k is not None:
                self.bus_rows[k][7] += rec.get("GL", 0.0) / self.sbase
                self.bus_rows[k][8] += rec.get("BL", 0.0) / self.sbase
        for rec in self.raw.sections.get("switched_shunt", []):
            if rec.int("STAT", 1) == 0:
                continue
            k = self._bus(rec)
            if k is not None:
                self.bus_rows[k][8] += rec.get("BINIT", 0.0) / self.sbase

    def generators(self) -> None:
        has_gen = set()
        for rec in self.raw.sections["generator"]:
            if rec.int("STAT", 1) == 0:
                continue
            k = self._bus(rec)
            if k is None:
                continue
            number, gid = int(self.bus_rows[k][0]), rec.text("ID", "1")
            if (number, gid) in self.info.generators:
                raise CaseDataError(f"generator {gid!r} at bus {number} appears twice",
                                    table="generator", file=self.file, line=rec.line)
            mbase = rec.get("MBASE", self.sbase)
            if not mbase > 0:
                raise CaseDataError(f"generator {gid!r} at bus {number}: MBASE = {mbase:g} "
                                    "must be > 0", table="generator", file=self.file,
                                    line=rec.line_of("MBASE"))
            pg, qg = rec.get("PG", 0.0), rec.get("QG", 0.0)
            self.info.generators[(number, gid)] = Generator(
                number, gid, rec.line, mbase, rec.get("ZR", 0.0), rec.get("ZX", 1.0), pg, qg)
            row = self.bus_rows[k]
            row[3] += pg / self.sbase
            row[4] += qg / self.sbase
            row[10] += rec.get("QT", 9999.0) / self.sbase
            row[11] += rec.get("QB", -9999.0) / self.sbase
            if number not in has_gen and row[9] in (1.0, 2.0):
                row[1] = rec.get("VS", 1.0)
            has_gen.add(number)
            ireg = rec.int("IREG", 0)
            if ireg not in (0, number):
                warnings.warn(f"{self.file}:{rec.line}: generator {gid!r} at bus {number} "
                              f"regulates bus {ireg}; remote regulation is not modelled, its "
                              "set point is held at its own bus", stacklevel=3)
        for k, row in enumerate(self.bus_rows):
            if row[9] == 2.0 and int(row[0]) not in has_gen:
                row[9] = 3.0           # PSS/E: a generator bus without a generator is PQ

    def _add_line(self, f: int, t: int, r: float, x: float, b: float, tap: float,
                  phase: float, line: int) -> int:
        self.line_rows.append([self.bus_rows[f][0], self.bus_rows[t][0], r, x, b, tap, phase,
                               0.0, 0.0, 0.0])
        self.line_lines.append(line)
        return len(self.line_rows) - 1

    def _impedance(self, rec: Record, r: float, x: float) -> tuple[float, float]:
        if abs(complex(r, x)) < ZERO_IMPEDANCE_X:
            warnings.warn(f"{self.file}:{rec.line}: {rec.kind} of impedance below PSS/E's "
                          f"zero-impedance threshold given "
                          f"X = {ZERO_IMPEDANCE_X:g} pu",
                          stacklevel=4)
            return 0.0, ZERO_IMPEDANCE_X
        return r, x

    def branches(self) -> None:
        for rec in self.raw.sections["branch"]:
            if rec.int("ST", 1) == 0:
                continue
            f, t = self._bus(rec, "I"), self._bus(rec, "J")
            if f is None or t is None:
                continue
            r, x = self._impedance(rec, rec.get("R", 0.0), rec.get("X"))
            row = self._add_line(f, t, r, x, rec.get("B", 0.0), 1.0, 0.0, rec.line)
            for k, g, b in ((f, "GI", "BI"), (t, "GJ", "BJ")):
                self.bus_rows[k][7] += rec.get(g, 0.0)
                self.bus_rows[k][8] += rec.get(b, 0.0)
            self._circuit((abs(rec.int("I")), abs(rec.int("J")), rec.text("CKT", "1")), (row,),
                          rec)
        for rec in self.raw.sections.get("switching_device", []):
            if rec.int("STAT", 1) == 0:
                continue
            f, t = self._bus(rec, "I"), self._bus(rec, "J")
            if f is None or t is None:
                continue
            r, x = self._impedance(rec, 0.0, rec.get("X", ZERO_IMPEDANCE_X))
            row = self._add_line(f, t, r, x, 0.0, 1.0, 0.0, rec.line)
            self._circuit((abs(rec.int("I")), abs(rec.int("J")), rec.text("CKT", "1")), (row,),
                          rec)

    def _circuit(self, key: tuple, rows: tuple[int, ...], rec: Record) -> None:
        if key in self.info.circuits:
            raise CaseDataError(f"branch {'-'.join(map(str, key[:-1]))} circuit '{key[-1]}' "
                                "appears twice", table=rec.kind, file=self.file, line=rec.line)
        self.info.circuits[key] = rows

    # -------------------------------------------------------------- transformers
    def _ratio(self, xf: Transformer, w: Record, number: int) -> float:
        """Winding ratio in pu of the bus base voltage (code CW), which must be > 0."""
        t = self._ratio_value(xf, w, number)
        if not t > 0:
            raise CaseDataError(f"transformer winding at bus {number}: ratio {t:g} must be > 0 "
                                "(WINDV, NOMV)", table="transformer", file=self.file,
                                line=w.line)
        return t

    def _ratio_value(self, xf: Transformer, w: Record, number: int) -> float:
        cw = xf.head.int("CW", 1)
        kv = self.kv[number]
        if cw == 2:
            if not kv > 0:
                raise CaseDataError(f"transformer winding at bus {number}: CW = 2 (ratio in kV) "
                                    "needs the bus base voltage BASKV", table="transformer",
                                    file=self.file, line=w.line)
            return w.get("WINDV", kv) / kv
        windv = w.get("WINDV", 1.0)
        if cw == 3:
            nomv = w.get("NOMV", 0.0)
            if nomv and not kv > 0:
                raise CaseDataError(f"transformer winding at bus {number}: CW = 3 needs BASKV",
                                    table="transformer", file=self.file, line=w.line)
            return windv * (nomv / kv if nomv else 1.0)
        if cw != 1:
            raise CaseDataError(f"transformer CW = {cw} (1, 2 or 3)", table="transformer",
                                file=self.file, line=xf.head.line_of("CW"))
        return windv

    def _z(self, xf: Transformer, r_name: str, x_name: str, s_name: str) -> complex:
        """One winding-pair impedance on the system base (code CZ)."""
        cz = xf.head.int("CZ", 1)
        imp = xf.impedance
        r, x = imp.get(r_name, 0.0), imp.get(x_name)
        if cz == 1:
            return complex(r, x)
        sbase = imp.get(s_name, self.sbase)
        if not sbase > 0:
            raise CaseDataError(f"transformer {s_name} = {sbase:g} MVA must be > 0",
                                table="transformer", file=self.file, line=imp.line)
        if cz == 3:
            loss_pu = r / 1e6 / sbase                 # load loss W -> pu on SBASE1-2
            if abs(x) < loss_pu:
                raise CaseDataError(f"transformer with CZ = 3: |Z| = {x:g} pu is below the "
                                    f"resistance {loss_pu:g} pu its load loss implies",
                                    table="transformer", file=self.file, line=imp.line)
            r, x = loss_pu, np.sqrt(x * x - loss_pu * loss_pu)
        elif cz != 2:
            raise CaseDataError(f"transformer CZ = {cz} (1, 2 or 3)", table="transformer",
                                file=self.file, line=xf.head.line_of("CZ"))
        return complex(r, x) * self.sbase / sbase

    def _magnetising(self, xf: Transformer, k: int) -> None:
        cm = xf.head.int("CM", 1)
        g, b = xf.head.get("MAG1", 0.0), xf.head.get("MAG2", 0.0)
        if cm == 2:
            sbase = xf.impedance.get("SBASE1-2", self.sbase)
            g_pu = g / 1e6 / self.sbase
            y = b * sbase / self.sbase
            g, b = g_pu, -np.sqrt(max(y * y - g_pu * g_pu, 0.0))
        elif cm != 1:
            raise CaseDataError(f"transformer CM = {cm} (1 or 2)", table="transformer",
                                file=self.file, line=xf.head.line_of("CM"))
        self.bus_rows[k][7] += g
        self.bus_rows[k][8] += b

    def transformers(self) -> None:
        star_number = max([*self.pos, *self.isolated]) if self.pos else 0
        for xf in self.raw.sections["transformer"]:
            head = xf.head
            status = head.int("STAT", 1)
            if status == 0:
                continue
            names = ("I", "J") if len(xf.windings) == 2 else ("I", "J", "K")
            rows = [self._bus(head, n) for n in names]
            if any(r is None for r in rows):
                continue
            numbers = [abs(head.int(n)) for n in names]
            ratios = [self._ratio(xf, w, n) for w, n in zip(xf.windings, numbers)]
            angles = [w.get("ANG", 0.0) for w in xf.windings]
            ckt = head.text("CKT", "1")
            self._magnetising(xf, rows[0])
            if len(xf.windings) == 2:
                z = self._z(xf, "R1-2", "X1-2", "SBASE1-2") * ratios[1] ** 2
                r, x = self._impedance(head, z.real, z.imag)
                row = self._add_line(rows[0], rows[1], r, x, 0.0, ratios[0] / ratios[1],
                                     -(angles[0] - angles[1]), head.line)
                self._circuit((numbers[0], numbers[1], ckt), (row,), head)
                continue
            star_number += 1
            star = len(self.bus_rows)
            imp = xf.impedance
            self.bus_rows.append([star_number, imp.get("VMSTAR", 1.0), imp.get("ANSTAR", 0.0),
                                  0, 0, 0, 0, 0, 0, 3.0, 0, 0, 0, 1.5, 0.5])
            self.bus_lines.append(head.line)
            self.pos[star_number] = star
            self.kv[star_number], self.vm[star_number] = 0.0, 1.0
            self.info.star_buses[(numbers[0], numbers[1], numbers[2], ckt)] = star_number
            z12 = self._z(xf, "R1-2", "X1-2", "SBASE1-2")
            z23 = self._z(xf, "R2-3", "X2-3", "SBASE2-3")
            z31 = self._z(xf, "R3-1", "X3-1", "SBASE3-1")
            star_z = ((z12 + z31 - z23) / 2, (z12 + z23 - z31) / 2, (z23 + z31 - z12) / 2)
            out_winding = {2: 1, 3: 2, 4: 0}.get(status)
            made = []
            for w in range(3):
                if w == out_winding:
                    continue
                r, x = self._impedance(head, star_z[w].real, star_z[w].imag)
                made.append(self._add_line(rows[w], star, r, x, 0.0, ratios[w], -angles[w],
                                           xf.windings[w].line))
            self._circuit((numbers[0], numbers[1], numbers[2], ckt), tuple(made), head)

    # -------------------------------------------------------------- load model
    def load_con(self) -> tuple[np.ndarray, list[int]]:
        """Rows ``[bus, fpP, fqP, fpI, fqI]``: each bus load's constant-P and -I shares."""
        rows, lines = [], []
        for number, parts in self.load_parts.items():
            frac = []
            for total, const_p, const_i in ((parts[:3].sum(), parts[0], parts[1]),
                                            (parts[3:].sum(), parts[3], parts[4])):
                if abs(total) < 1e-12:
                    frac.append((1.0, 0.0))
                    continue
                fp, fi = const_p / total, const_i / total
                if min(fp, fi) < -1e-12 or fp + fi > 1 + 1e-12:
                    warnings.warn(f"{self.file}:{self.load_line[number]}: the load parts at bus "
                                  f"{number} have mixed signs; the load is held as constant "
                                  "power in the time domain", stacklevel=3)
                    fp, fi = 1.0, 0.0
                frac.append((min(max(fp, 0.0), 1.0), min(max(fi, 0.0), 1.0 - max(fp, 0.0))))
            (fpP, fpI), (fqP, fqI) = frac
            rows.append([number, fpP, fqP, fpI, fqI])
            lines.append(self.load_line[number])
        return np.array(rows, dtype=float).reshape(-1, 5), lines
