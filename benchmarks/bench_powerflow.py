"""Newton-Raphson power flow of the 145-bus network against PYPOWER on the same data.

The network is the built-in ``ieee50`` case, whose buses and lines are those of PST's
``data50m.m`` (145 buses, 453 branches, one swing bus).  The script converts it to a
PYPOWER ``ppc`` (MW/MVAr on the system base; generation at PQ buses folded into the
load; PST's phase-shift angle with its sign reversed, because PST's ``y_sparse`` uses
``exp(-j*phi)`` where PYPOWER's ``makeYbus`` uses ``exp(+j*shift)``), solves both from
the same initial guess to the same tolerance 1e-8 pu, and prints the median wall time of
``--repeat`` calls of each, their ratio and the largest |V| difference between the two
solutions.  synergrid's call includes the network checks and the OperatingPoint (branch
flows, machine outputs); PYPOWER's ``runpf`` includes its own conversions and output.
PYPOWER's Newton core (``newtonpf`` on a prepared Ybus and Sbus) is timed as well.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import print_table, require  # noqa: E402

from synergrid import cases  # noqa: E402
from synergrid.case import Case  # noqa: E402
from synergrid.network import powerflow  # noqa: E402

TOL = 1e-8


def median_time(fn: Callable[[], Any], repeat: int) -> tuple[float, Any]:
    """Median wall time (s) of ``repeat`` calls of ``fn`` after one warm-up call, and its value."""
    value = fn()
    times = []
    for _ in range(max(1, repeat)):
        t0 = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), value


def to_ppc(case: Case) -> dict[str, Any]:
    """The case's network as a PYPOWER case dict (version 2), same initial guess."""
    base = case.basmva
    bus = case.bus
    n = len(bus)
    pp_type = np.select([bus.type == 1, bus.type == 2], [3, 2], 1)
    pp_bus = np.zeros((n, 13))
    pp_bus[:, 0] = bus.number
    pp_bus[:, 1] = pp_type
    pq = pp_type == 1
    pp_bus[:, 2] = base * (bus.Pl - np.where(pq, bus.Pg, 0.0))
    pp_bus[:, 3] = base * (bus.Ql - np.where(pq, bus.Qg, 0.0))
    pp_bus[:, 4] = base * bus.G
    pp_bus[:, 5] = base * bus.B
    pp_bus[:, 6] = 1
    pp_bus[:, 7] = bus.V
    pp_bus[:, 8] = bus.angle
    pp_bus[:, 9] = np.where(bus.kV > 0, bus.kV, 1.0)
    pp_bus[:, 10] = 1
    pp_bus[:, 11] = 1.5
    pp_bus[:, 12] = 0.5
    gens = np.flatnonzero(~pq)
    gen = np.zeros((gens.size, 21))
    gen[:, 0] = bus.number[gens]
    gen[:, 1] = base * bus.Pg[gens]
    gen[:, 2] = base * bus.Qg[gens]
    gen[:, 3] = base * bus.Qmax[gens]
    gen[:, 4] = base * bus.Qmin[gens]
    gen[:, 5] = bus.V[gens]
    gen[:, 6] = base
    gen[:, 7] = 1
    gen[:, 8] = 1e6
    gen[:, 9] = -1e6
    line = case.line
    branch = np.zeros((len(line), 13))
    branch[:, 0] = line.from_bus
    branch[:, 1] = line.to_bus
    branch[:, 2] = line.r
    branch[:, 3] = line.x
    branch[:, 4] = line.b
    branch[:, 8] = line.tap
    branch[:, 9] = -line.phase
    branch[:, 10] = 1
    branch[:, 11] = -360
    branch[:, 12] = 360
    return {"version": "2", "baseMVA": base, "bus": pp_bus, "gen": gen, "branch": branch}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20, help="timed calls of each (median)")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    pypower = require("pypower.api")
    newtonpf = require("pypower.newtonpf").newtonpf
    makeYbus = require("pypower.makeYbus").makeYbus
    makeSbus = require("pypower.makeSbus").makeSbus
    bustypes = require("pypower.bustypes").bustypes

    case = cases.load("ieee50")
    t_ours, op = median_time(lambda: powerflow(case, tol=TOL), args.repeat)

    ppc = to_ppc(case)
    opt = pypower.ppoption(VERBOSE=0, OUT_ALL=0, PF_TOL=TOL, PF_ALG=1, PF_MAX_IT=30)
    t_pp, (result, ok) = median_time(lambda: pypower.runpf(ppc, opt), args.repeat)
    if not ok:
        raise RuntimeError("PYPOWER's power flow did not converge")
    Vm = result["bus"][:, 7]

    internal = pypower.ext2int(ppc)
    Ybus, _, _ = makeYbus(internal["baseMVA"], internal["bus"], internal["branch"])
    Sbus = makeSbus(internal["baseMVA"], internal["bus"], internal["gen"])
    ref, pv, pq = bustypes(internal["bus"], internal["gen"])
    V0 = internal["bus"][:, 7] * np.exp(1j * np.deg2rad(internal["bus"][:, 8]))
    t_core, (_, _, core_it) = median_time(lambda: newtonpf(Ybus, Sbus, V0, ref, pv, pq, opt),
                                          args.repeat)

    dV = np.abs(op.V - Vm).max()
    dA = np.abs(np.rad2deg(op.theta) - result["bus"][:, 8]).max()
    ms = lambda t: f"{1e3 * t:8.3f} ms"  # noqa: E731
    print_table(f"Power flow, ieee50 (PST data50m.m network: {len(case.bus)} buses, "
                f"{len(case.line)} branches), tol {TOL:g} pu, median of {args.repeat}", [
        ("synergrid powerflow", f"{ms(t_ours)}  ({op.iterations} iterations)"),
        ("PYPOWER runpf", ms(t_pp)),
        ("PYPOWER newtonpf (core only)", f"{ms(t_core)}  ({core_it} iterations)"),
        ("ratio runpf / synergrid", f"{t_pp / t_ours:8.2f}x"),
        ("ratio newtonpf / synergrid", f"{t_core / t_ours:8.2f}x"),
        ("max |V| difference", f"{dV:.2e} pu"),
        ("max angle difference", f"{dA:.2e} deg"),
    ])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
