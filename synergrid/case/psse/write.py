"""A Case written as a PSS/E RAW file (version 33): the power-flow data only.

:func:`dumps_raw` gives the text and :func:`write_raw` writes it atomically; reading it
back with :func:`synergrid.case.psse.read_raw` gives the same power flow (the round trip is
tested).  What each PST table becomes:

- ``bus``: one bus record each (PST type 1 swing -> IDE 3, 2 -> IDE 2, 3 -> IDE 1; V, the
  angle in degrees and the rated kV; names from a MATPOWER file's ``bus_name`` where it
  has them), one load record where Pl or Ql is nonzero, one fixed shunt where G or B is
  nonzero, and one generator (ID ``'1'``) at every swing and generator bus and wherever
  Pg or Qg is nonzero, with PG, QG, QT, QB from the bus's sums, VS = V, on the system base
  (``MBASE`` = SBASE, ZSORCE = j1: the RAW data carry no machine model);
- ``load_con``: a load's constant-current and constant-admittance parts are written as
  IP, IQ, YP, YQ at the bus voltage V (the reader evaluates them there, so the sums and the
  fractions come back);
- ``line``: a row with tap 1 (or 0) and no phase shift is a branch record; any other is a
  two-winding transformer (CW = CZ = CM = 1, WINDV1 = tap, ANG1 = -phase, the PST sign
  convention, :mod:`synergrid.case.psse.network`), whose charging susceptance, which a
  PSS/E transformer does not have, is written as the equivalent fixed shunts at its two
  buses (b/2 / tap^2 at the tap side, b/2 at the other; exact for the intact network,
  a warning says how many).  Parallel rows get circuit IDs ``'1'``, ``'2'``, ... in order.

Tap ranges (``tapmax``/``tapmin``/``tapstep``) and every dynamic table are not written (a
warning names them); the DYR side of a case is :func:`synergrid.case.typical.typical_dyr`
for a MATPOWER case.
"""

from __future__ import annotations

import os
import warnings

import numpy as np

from synergrid._io import write_atomic
from synergrid.case.model import Case

#: PST bus type -> PSS/E IDE.
_IDE = {1: 3, 2: 2, 3: 1}


def write_raw(case: Case, path: str | os.PathLike) -> None:
    """Write ``case`` as a PSS/E RAW version 33 file (module docstring), atomically."""
    write_atomic(path, dumps_raw(case))


def _num(values) -> list[str]:
    """Shortest exact text of each number (Python's repr), whole numbers without '.0'."""
    return [str(int(v)) if v.is_integer() else repr(v)
            for v in np.asarray(values, dtype=float).tolist()]


def _circuits(f: np.ndarray, t: np.ndarray) -> list[str]:
    seen: dict[tuple[int, int], int] = {}
    out = []
    for a, b in zip(f.tolist(), t.tolist()):
        key = (min(a, b), max(a, b))
        seen[key] = seen.get(key, 0) + 1
        out.append(str(seen[key]))
    return out


def dumps_raw(case: Case) -> str:
    """The RAW version 33 text of ``case`` (module docstring)."""
    base = float(case.basmva)
    bus = case.tables["bus"]
    n = bus.shape[0]
    number = bus[:, 0].astype(int)
    V, angle = bus[:, 1], bus[:, 2]
    kinds = bus[:, 9].astype(int)
    left = sorted(k for k in case.tables if k not in ("bus", "line", "load_con"))
    if left:
        warnings.warn(f"{case.name}: the RAW file holds the power flow only; not written: "
                      f"{', '.join(left)}", stacklevel=2)
    out = [f"0, {base!r}, 33, 0, 1, {float(case.sys_freq)!r}     / written by synergrid",
           f"{case.name}", "PSS/E RAW version 33"]
    names = (case.matpower.names.get("bus_name") if getattr(case, "matpower", None) else None)
    kept = len(names) == n if names else False
    label = [(names[k] if kept else f"BUS{number[k]}")[:12].replace("'", " ") for k in range(n)]
    cols = [_num(c) for c in (V, angle, bus[:, 12])]
    for k in range(n):
        out.append(f"{number[k]},'{label[k]:<12}',{cols[2][k]},{_IDE.get(int(kinds[k]), 1)},"
                   f"1,1,1,{cols[0][k]},{cols[1][k]},1.1,0.9,1.1,0.9")
    out.append("0 / END OF BUS DATA, BEGIN LOAD DATA")
    _loads(case, out, number, V, base)
    out.append("0 / END OF LOAD DATA, BEGIN FIXED SHUNT DATA")
    line = case.tables["line"]
    G, B = bus[:, 7].copy(), bus[:, 8].copy()
    xf = _transformer_rows(line)
    charged = np.flatnonzero(xf & (line[:, 4] != 0))
    if charged.size:
        pos = {b: k for k, b in enumerate(number.tolist())}
        tap = np.where(line[:, 5] == 0, 1.0, line[:, 5])
        for r in charged.tolist():
            B[pos[int(line[r, 0])]] += line[r, 4] / 2 / tap[r] ** 2
            B[pos[int(line[r, 1])]] += line[r, 4] / 2
        warnings.warn(f"{case.name}: the charging of {charged.size} transformer(s) written as "
                      "fixed shunts at their buses (a PSS/E transformer has none)", stacklevel=2)
    sh = np.flatnonzero((G != 0) | (B != 0))
    for k, g, b in zip(number[sh].tolist(), _num(G[sh] * base), _num(B[sh] * base)):
        out.append(f"{k},'1',1,{g},{b}")
    out.append("0 / END OF FIXED SHUNT DATA, BEGIN GENERATOR DATA")
    on = np.flatnonzero(np.isin(kinds, (1, 2)) | (bus[:, 3] != 0) | (bus[:, 4] != 0))
    pg, qg, qt, qb = (_num(bus[on, c] * base) for c in (3, 4, 10, 11))
    vs = _num(V[on])
    for k, b in enumerate(number[on].tolist()):
        out.append(f"{b},'1',{pg[k]},{qg[k]},{qt[k]},{qb[k]},{vs[k]},0,{base!r},0,1,0,0,1,1,"
                   "100,9999,-9999")
    out.append("0 / END OF GENERATOR DATA, BEGIN BRANCH DATA")
    if line.shape[1] > 7 and np.any(line[:, 7:10] != 0):
        warnings.warn(f"{case.name}: tap ranges (line columns tapmax, tapmin, tapstep) not "
                      "written: PSS/E adjusts taps by control modes the reader does not apply",
                      stacklevel=2)
    f, t = line[:, 0].astype(int), line[:, 1].astype(int)
    ckt = _circuits(f, t)
    r, x, b = (_num(line[:, c]) for c in (2, 3, 4))
    for k in np.flatnonzero(~xf).tolist():
        out.append(f"{f[k]},{t[k]},'{ckt[k]}',{r[k]},{x[k]},{b[k]},0,0,0,0,0,0,0,1,1,0")
    out.append("0 / END OF BRANCH DATA, BEGIN TRANSFORMER DATA")
    tap = _num(np.where(line[:, 5] == 0, 1.0, line[:, 5]))
    ang = _num(-line[:, 6])
    for k in np.flatnonzero(xf).tolist():
        out += [f"{f[k]},{t[k]},0,'{ckt[k]}',1,1,1,0,0,2,'            ',1,1,1",
                f"{r[k]},{x[k]},{base!r}",
                f"{tap[k]},0,{ang[k]},0,0,0,0,0,1.1,0.9,1.1,0.9,33,0,0,0,0",
                "1,0"]
    out.append("0 / END OF TRANSFORMER DATA, BEGIN AREA DATA")
    for what in ("AREA", "TWO-TERMINAL DC", "VSC DC LINE", "IMPEDANCE CORRECTION",
                 "MULTI-TERMINAL DC", "MULTI-SECTION LINE", "ZONE", "INTER-AREA TRANSFER",
                 "OWNER", "FACTS DEVICE", "SWITCHED SHUNT", "GNE DEVICE",
                 "INDUCTION MACHINE"):
        out.append(f"0 / END OF {what} DATA")
    out.append("Q")
    return "\n".join(out) + "\n"


def _transformer_rows(line: np.ndarray) -> np.ndarray:
    """Rows that need a transformer record: an off-nominal tap or a phase shift."""
    tap = line[:, 5] if line.shape[1] > 5 else np.zeros(line.shape[0])
    phase = line[:, 6] if line.shape[1] > 6 else np.zeros(line.shape[0])
    return ((tap != 0) & (tap != 1)) | (phase != 0)


def _loads(case: Case, out: list[str], number: np.ndarray, V: np.ndarray, base: float) -> None:
    bus = case.tables["bus"]
    P, Q = bus[:, 5] * base, bus[:, 6] * base
    fp, fq = np.ones(bus.shape[0]), np.ones(bus.shape[0])
    fpi, fqi = np.zeros(bus.shape[0]), np.zeros(bus.shape[0])
    if "load_con" in case.tables and case.tables["load_con"].size:
        pos = {b: k for k, b in enumerate(number.tolist())}
        for row in case.tables["load_con"].tolist():
            k = pos.get(int(row[0]))
            if k is not None:
                fp[k], fq[k], fpi[k], fqi[k] = row[1], row[2], row[3], row[4]
    pl, ql = P * fp, Q * fq
    ip, iq = P * fpi / V, Q * fqi / V
    yp, yq = P * (1 - fp - fpi) / V ** 2, -Q * (1 - fq - fqi) / V ** 2
    on = np.flatnonzero((P != 0) | (Q != 0))
    text = [_num(a[on]) for a in (pl, ql, ip, iq, yp, yq)]
    for k, b in enumerate(number[on].tolist()):
        out.append(f"{b},'1',1,1,1,{text[0][k]},{text[1][k]},{text[2][k]},{text[3][k]},"
                   f"{text[4][k]},{text[5][k]},1,1")
