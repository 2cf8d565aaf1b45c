"""Power flow of each PSS/E case ANDES ships: synergrid against ANDES, in one run.

For every RAW file in tests/data/psse/ that ANDES solves, both programs solve the power
flow from the file's initial guess (synergrid: ``powerflow(read_raw(...))`` without
reactive limits, tolerance 1e-8 pu, including its network checks and the OperatingPoint;
ANDES: ``PFlow.run()`` on a loaded system, which re-initialises from the file, with its
default tolerance).  The table gives the median wall time of ``--repeat`` calls of each
after a warm-up, their ratio, and the largest |V| and angle difference between the two
solutions (as read, and with ANDES's 1e-8 pu added to every branch r and x, which is the
only model difference: tests/test_psse_raw.py).  Reading the RAW file is timed apart.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_powerflow import median_time  # noqa: E402
from common import print_table, require  # noqa: E402

from synergrid.case.psse import read_raw  # noqa: E402
from synergrid.network import powerflow  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "psse"
CASES = ("kundur", "ieee14", "wscc9", "ieee39", "npcc", "wecc")


def _read(path: Path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_raw(path)


def _difference(op, ss) -> tuple[float, float]:
    pos = [op.bus_index(b) for b in ss.Bus.idx.v]
    dv = np.abs(op.V[pos] - ss.Bus.v.v).max()
    da = np.degrees(np.abs(op.theta[pos] - ss.Bus.a.v)).max()
    return float(dv), float(da)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20)
    args = parser.parse_args()
    andes = require("andes")
    andes.config_logger(40)
    rows = []
    for name in CASES:
        path = DATA / f"{name}.raw"
        t_read, case = median_time(lambda: _read(path), args.repeat)
        t_ours, op = median_time(lambda: powerflow(case, enforce_q_limits=False), args.repeat)
        ss = andes.load(str(path), default_config=True, no_output=True)
        t_andes, _ = median_time(ss.PFlow.run, args.repeat)
        dv, da = _difference(op, ss)
        same = case.copy()
        same.tables["line"][:, 2:4] += 1e-8
        dv8, da8 = _difference(powerflow(same, enforce_q_limits=False, tol=1e-10), ss)
        rows.append((f"{name} ({len(case.bus)} buses)",
                     f"synergrid {1e3 * t_ours:7.2f} ms (read {1e3 * t_read:6.2f} ms)  "
                     f"ANDES {1e3 * t_andes:7.2f} ms  ratio {t_andes / t_ours:5.1f}x  "
                     f"max |dV| {dv:.1e} pu, |d angle| {da:.1e} deg "
                     f"(same r, x: {dv8:.0e} pu, {da8:.0e} deg)"))
    print_table(f"PSS/E power flows, synergrid vs ANDES {andes.__version__} "
                f"(median of {args.repeat})", rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
