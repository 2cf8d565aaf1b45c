"""Speed of the small-signal analysis and of the batched critical-clearing-time search.

Three measurements (issue 11, "Benchmarks"):

1. ``synergrid modes ieee50``: build, linearise every state and compute every mode, warm
   (best of N in this process), and the whole command in a fresh interpreter; target 2 s.
2. The classical two-area export of ``bench_engine.py``: synergrid's linearisation and
   eigen-analysis (its build excluded) beside ANDES's ``EIG`` on the same system (its
   power flow and initialisation excluded), the ratio printed.
3. The CCT of the kundur fault on 3-101 at bus 3 (line tripped) to 1 ms: batched
   bracketing (16 clearing times per run) warm, target 3 s, with the serial bisection
   (one clearing time per run) of the same search beside it.

Run ``python benchmarks/bench_analysis.py`` (or ``make bench``).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from common import Skip, best_of, print_table, require, seconds, timed, verdict  # noqa: E402

TARGET_MODES_S = 2.0
TARGET_CCT_S = 3.0


def bench_modes(repeat: int) -> None:
    from synergrid import cases
    from synergrid.analysis.modal import modes
    from synergrid.dynamics import build

    case = cases.load("ieee50")
    first, r = timed(lambda: modes(build(case)))
    warm, r = best_of(lambda: modes(build(case)), repeat)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "synergrid.cli", "modes", "ieee50"], check=True,
                   stdout=subprocess.DEVNULL)
    cli = time.perf_counter() - t0
    print_table("synergrid modes ieee50 (build + linearisation + eigen-analysis)", [
        ("states / modes", f"{r.model.A.shape[0]} / {len(r)} "
                           f"({len(r.electromechanical())} electromechanical)"),
        ("first call in this process", seconds(first)),
        ("warm, best of %d" % repeat, f"{seconds(warm)}   target {TARGET_MODES_S:g} s: "
                                      f"{verdict(warm, TARGET_MODES_S, 'lower')}"),
        ("whole command, fresh interpreter", f"{seconds(cli)}   target {TARGET_MODES_S:g} s: "
                                             f"{verdict(cli, TARGET_MODES_S, 'lower')}"),
    ])


def bench_vs_andes(repeat: int) -> None:
    import numpy as np

    from bench_engine import andes_power_flow, classical, to_andes
    from synergrid import cases
    from synergrid.analysis.modal import modes
    from synergrid.dynamics import build
    from synergrid.network import powerflow

    require("andes")
    case = classical(cases.load("kundur"))
    op = powerflow(case)
    system = build(case, op)
    ours, r = best_of(lambda: modes(system), repeat)

    def andes_eig():
        ss = to_andes(case, op, dt=0.01, t_end=1.0)
        andes_power_flow(ss, op)
        ss.TDS.init()
        t0 = time.perf_counter()
        ss.EIG.run()
        return time.perf_counter() - t0, np.asarray(ss.EIG.mu)

    runs = [andes_eig() for _ in range(max(1, repeat))]
    theirs = min(t for t, _ in runs)
    mu = runs[0][1]
    diff = max(np.min(np.abs(mu - lam)) for lam in r.eigenvalues)
    print_table("classical two-area: synergrid modes vs ANDES EIG", [
        ("synergrid linearise + eig (after build)", seconds(ours)),
        ("ANDES EIG.run (after its PF and TDS init)", seconds(theirs)),
        ("ratio ANDES / synergrid", f"{theirs / ours:.2f}"),
        ("largest eigenvalue difference", f"{diff:.1e} 1/s"),
    ])


def bench_cct(repeat: int) -> None:
    from synergrid import cases
    from synergrid.analysis.cct import critical_clearing_time
    from synergrid.dynamics import build

    system = build(cases.load("kundur"))
    first, _ = timed(lambda: critical_clearing_time(system, ["3-101@3"], progress=False))
    batched, rb = best_of(lambda: critical_clearing_time(system, ["3-101@3"],
                                                         progress=False), repeat)
    serial, rs = best_of(lambda: critical_clearing_time(system, ["3-101@3"], candidates=1,
                                                        progress=False), repeat)
    b, s = rb.faults[0], rs.faults[0]
    print_table("CCT of kundur 3-101@3 to 1 ms (rk4, dt 0.01 s, 5 s horizon)", [
        ("first call (JIT / cache load)", seconds(first)),
        ("batched bracketing, 16 per run", f"{seconds(batched)}  ({rb.runs} runs, "
                                           f"{b.simulations} simulations)   target "
                                           f"{TARGET_CCT_S:g} s: "
                                           f"{verdict(batched, TARGET_CCT_S, 'lower')}"),
        ("serial bisection", f"{seconds(serial)}  ({rs.runs} runs, {s.simulations} "
                             "simulations)"),
        ("ratio serial / batched", f"{serial / batched:.2f}"),
        ("CCT batched / serial", f"{1e3 * b.cct:.2f} ms / {1e3 * s.cct:.2f} ms"),
    ])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=3, help="timings: best of N")
    args = p.parse_args(argv)
    for name, part in (("modes ieee50", lambda: bench_modes(args.repeat)),
                       ("vs ANDES", lambda: bench_vs_andes(args.repeat)),
                       ("cct kundur", lambda: bench_cct(args.repeat))):
        try:
            part()
        except Skip as exc:
            print(f"skipped: {name}: {exc}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
