"""Case-file readers at scale: MATPOWER, PSS/E RAW and DYR, in MB/s beside the 20 MB/s
target and ACTIVSg70k's read beside 2 s (issue 21, item 2).

- MATPOWER: ``read_matpower`` on the largest cases of the ``matpower`` package.
- PSS/E RAW: ACTIVSg10k and ACTIVSg70k written as RAW version 33 by
  :func:`synergrid.case.psse.write.write_raw` (no large public RAW file is at hand; the
  written file has every record kind a converted MATPOWER case needs: buses, loads, fixed
  shunts, generators, branches, two-winding transformers), read by ``read_raw``.
- PSS/E DYR: for every in-service generator of ACTIVSg70k, the GENROU, ST2CUT, ESST3A and
  TGOV1 records of ieee14_all.dyr's unit 1 with the bus and ID replaced (a realistic mix of
  multi-line records); and the typical-data rule's one-line GENCLS records of ACTIVSg2000,
  ACTIVSg10k and ACTIVSg70k (0.01, 0.04 and 0.2 MB: the DYR text every simulation or
  screening of those cases reads, :func:`synergrid.case.typical.with_typical_dynamics`),
  read by ``parse_dyr``.

Each is the smallest of ``--repeat`` reads (more for a read under a second: as many as
fit in about one, at most 50), wall and CPU time (``time.process_time``:
what the reader itself costs, which the load of other processes does not inflate as it
does wall time); MB/s is file size over wall time and over CPU time, each beside the
target with its verdict (the wall figure needs a quiet machine).  Memory:
the peak of Python allocations during one read (``tracemalloc``) over the file size.  The
same files are read by ANDES's parsers (``andes.io.matpower.m2mpc``; ``andes.io.psse.read``
into a bare System), on the 10k case, in the same run, and the ratio printed.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import tracemalloc
import warnings
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import best_of, print_table, require, seconds, verdict  # noqa: E402

from synergrid.case import read_matpower, validate  # noqa: E402
from synergrid.case.psse import read_raw  # noqa: E402
from synergrid.case.psse.dyr import parse_dyr  # noqa: E402
from synergrid.case.psse.write import write_raw  # noqa: E402
from synergrid.case.typical import typical_dyr  # noqa: E402

TARGET_MB_S = 20.0
TARGET_70K_S = 2.0
MATPOWER_CASES = ("case_ACTIVSg2000", "case9241pegase", "case_ACTIVSg10k", "case_ACTIVSg70k")
RAW_CASES = ("case_ACTIVSg10k", "case_ACTIVSg70k")
#: The typical-data rule's GENCLS file (what every run of a MATPOWER case reads) of each;
#: ACTIVSg70k's also with four models per unit.
DYR_CASES = ("case_ACTIVSg2000", "case_ACTIVSg10k", "case_ACTIVSg70k")
TEMPLATE = Path(__file__).resolve().parents[1] / "tests" / "data" / "psse" / "ieee14_all.dyr"


def _quiet(fn):
    def call():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return fn()
    return call


def measure(label: str, path: Path, read, repeat: int, big: bool = False) -> tuple[str, str]:
    mb = path.stat().st_size / 1e6
    read = _quiet(read)
    once, _ = best_of(read, 1)
    repeat = max(repeat, min(50, int(1.0 / max(once, 1e-3))))   # short reads: more tries
    wall, _ = best_of(read, repeat)
    cpu, _ = best_of(read, repeat, clock=time.process_time)
    tracemalloc.start()
    read()
    peak = tracemalloc.get_traced_memory()[1] / 1e6
    tracemalloc.stop()
    rate, cpu_rate = mb / wall, mb / cpu
    text = (f"{seconds(wall):>9s} wall, {seconds(cpu):>9s} CPU; MB/s vs target >= {TARGET_MB_S:g}: "
            f"wall {rate:6.1f} {verdict(rate, TARGET_MB_S, 'higher'):6s}, "
            f"CPU {cpu_rate:6.1f} {verdict(cpu_rate, TARGET_MB_S, 'higher'):6s}")
    if big:
        text += f"; <= {TARGET_70K_S:g} s: {verdict(wall, TARGET_70K_S, 'lower')}"
    text += f"; peak {peak:.0f} MB = {peak / mb:.1f}x the file"
    return f"{label} ({mb:.{1 if mb >= 1 else 3}f} MB)", text


def realistic_dyr(case) -> str:
    """ieee14_all.dyr's records of unit 1 repeated for every in-service unit of ``case``."""
    text = TEMPLATE.read_text()
    unit = [r.strip() for r in text.split("/") if r.strip().split()[:1] == ["1"]]
    _, units = typical_dyr(case)
    out = []
    for bus, gid in units:
        for rec in unit:
            words = rec.split()
            out.append(f"{bus} {words[1]} '{gid}' " + rec.split(None, 3)[3] + " /")
    return "\n".join(out) + "\n"


def rows(folder: Path, work: Path, repeat: int, peers: bool) -> list[tuple[str, str]]:
    out = []
    cases = {}
    for name in MATPOWER_CASES:
        path = folder / f"{name}.m"
        out.append(measure(f"MATPOWER {name}", path, lambda: read_matpower(path), repeat,
                           big=name == "case_ACTIVSg70k"))
        if name in RAW_CASES:
            cases[name] = validate(read_matpower(path))
    for name, case in cases.items():
        raw = work / f"{name}.raw"
        _quiet(lambda: write_raw(case, raw))()
        out.append(measure(f"PSS/E RAW {name}", raw, lambda: read_raw(raw), repeat,
                           big=name == "case_ACTIVSg70k"))
    for name in DYR_CASES:
        case = cases.get(name) or _quiet(lambda: validate(read_matpower(folder / f"{name}.m")))()
        files = [("gencls-fuel, one-line GENCLS", typical_dyr(case)[0])]
        if name == "case_ACTIVSg70k":
            files.append(("GENROU+ST2CUT+ESST3A+TGOV1", realistic_dyr(case)))
        for label, text in files:
            dyr = work / f"{name}_{label.split()[0].replace('+', '_')}.dyr"
            dyr.write_text(text)
            out.append(measure(f"DYR {name.replace('case_', '')} {label}", dyr,
                               lambda: parse_dyr(dyr.read_text(), str(dyr)), repeat))
    if peers:
        out += peer_rows(folder, work, repeat)
    return out


def peer_rows(folder: Path, work: Path, repeat: int) -> list[tuple[str, str]]:
    """ANDES's MATPOWER and RAW parsers on ACTIVSg10k, against synergrid's, in this run."""
    andes = require("andes")
    andes.config_logger(40)
    from andes.io import matpower as andes_matpower
    from andes.io import psse as andes_psse

    mfile, rfile = folder / "case_ACTIVSg10k.m", work / "case_ACTIVSg10k.raw"
    ours_m, _ = best_of(_quiet(lambda: read_matpower(mfile)), repeat)
    theirs_m, _ = best_of(_quiet(lambda: andes_matpower.m2mpc(str(mfile))), repeat)
    ours_r, _ = best_of(_quiet(lambda: read_raw(rfile)), repeat)

    def andes_raw():
        system = andes.System(no_output=True, default_config=True)
        return andes_psse.read(system, str(rfile))
    theirs_r, _ = best_of(_quiet(andes_raw), 1)
    return [
        ("ANDES m2mpc, ACTIVSg10k .m", f"{theirs_m:6.3f} s: ANDES / synergrid "
                                       f"{theirs_m / ours_m:5.1f}x"),
        ("ANDES psse.read, ACTIVSg10k .raw", f"{theirs_r:6.3f} s (one call, into a bare "
                                             f"System): ANDES / synergrid "
                                             f"{theirs_r / ours_r:5.1f}x"),
    ]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="reads of each (the fastest)")
    parser.add_argument("--no-peers", action="store_true", help="leave out the ANDES runs")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    matpower = require("matpower")
    folder = Path(os.path.dirname(matpower.__file__)) / "data"
    print(f"load: {os.getloadavg()[0]:.1f} (1-min average) on {os.cpu_count()} cores")
    with tempfile.TemporaryDirectory(prefix="synergrid-readers-") as tmp:
        table = rows(folder, Path(tmp), args.repeat, not args.no_peers)
    print_table("Case-file readers (issue 21 item 2)", table)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
