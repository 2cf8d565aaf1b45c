"""``synergrid demo``: the main job of ``make demo``.

Solves the power flow of every built-in case and prints one summary line per case.
"""

from __future__ import annotations

import argparse
import time


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run the demonstration (power flow of every built-in case)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from synergrid import cases
    from synergrid.network import powerflow

    header = (f"{'case':<12} {'buses':>5} {'machines':>8} {'iter':>4} {'mismatch':>9} "
              f"{'Vmin':>7} {'Vmax':>7} {'Pgen':>9} {'Pload':>9} {'losses':>8} {'ms':>6}")
    print("Power flow of every built-in case (system base, pu)\n")
    print(header)
    print("-" * len(header))
    for name in cases.names():
        case = cases.load(name)
        t0 = time.perf_counter()
        op = powerflow(case)
        ms = 1e3 * (time.perf_counter() - t0)
        print(f"{name:<12} {len(case.bus):>5} {len(case.mac_con):>8} {op.iterations:>4} "
              f"{op.max_mismatch:>9.1e} {op.V.min():>7.4f} {op.V.max():>7.4f} "
              f"{op.Pg.sum():>9.4f} {op.Pl.sum():>9.4f} {op.losses.real:>8.4f} "
              f"{ms:>6.1f}")
    return 0
