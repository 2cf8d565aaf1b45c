"""Speed of PSO tuning with whole-swarm batched simulations (issue 6, "Benchmark").

Tunes the two synergetic controllers of ``kundur`` (generators 2 and 3; alpha, K, k_c,
Gamma1, Gamma2 each: 10 parameters, math.md section 6 ranges; variant A, output mode B,
the chapter-3 gains of math.md 9.2 as the untuned reference, one-axis machines as in the
demo) with the appendix-E PSO, 30 particles x 50 iterations (the stall limit is set to
the iteration limit, so every iteration runs), each particle a 10 s simulation of the
two-area fault (examples/scenarios/kundur.toml cut at 10 s), scored with eq. 3.76 on the
two controlled generators, integrated with PST's method at the scenario's 10 ms step
(``--dt``; the step at which the issue-6 and issue-9 targets were set; the tuning
default since issue 13, rk4 at 0.5 ms, is twenty times the work and is timed on one
swarm beside it).  Printed: the wall time of the whole run against the target
(< 60 s), evaluations per second (target >= 600, issue 9), and the same figure for a loop of
separate
single-particle simulations, ours and ANDES's (one 10 s run of the classical-machine
kundur export of bench_engine.py, which is less work than our detailed models), with the
ratios; J of the chapter-3 gains, of the case's PSS and of the tuned gains, and the tuned
gains re-scored with rk4 at a twentieth of the step; and the same swarm with radau
(rows every 10 ms, its J its own integral) against rk4 at 0.5 ms, the speed-up beside
issue 18's target (>= 10x).  ``--controllers pss2,pss3`` tunes
the PSSs instead (K, T1..T4 each).

Run ``python benchmarks/bench_tuning.py`` (or ``make bench`` for every benchmark).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import Skip, best_of, print_table, seconds, timed, verdict  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "examples" / "scenarios" / "kundur.toml"

#: Target of issue 6: the whole tuning run.
TARGET_S = 60.0
#: Target of issue 9: evaluations per second of the batched swarm.
TARGET_RATE = 600.0
#: The tuned parameters: five per controller, on generators 2 and 3.
PARAMETERS = {"syn": ("alpha", "K", "kc", "gamma1", "gamma2"),
              "pss": ("K", "T1", "T2", "T3", "T4")}
CONTROLLERS = ("syn2", "syn3")
#: The re-scoring of the tuned gains: rk4 at the tuning step divided by this.
REFINEMENT = 20
#: Target of issue 18: the swarm's evaluations per second with radau against rk4 at the
#: tuning default step, and radau's row spacing (its J is its own integral).
TARGET_RADAU = 10.0
RADAU_ROWS = 0.01


def space_for(controllers):
    """Five parameters per controller with math.md's ranges (10 for two controllers)."""
    from synergrid.tuning.objective import DEFAULT_RANGES, ParameterSpace

    ranges = {}
    for dev in controllers:
        kind = re.sub(r"\d", "", dev)
        for name in PARAMETERS[kind]:
            ranges[f"{dev}.{name}"] = DEFAULT_RANGES[kind][name]
    return ParameterSpace(ranges)


def problem(controllers, scenario, machines, method="pst", dt=None):
    """The objective: synergetic controllers on the case without its PSS, or its PSSs."""
    from synergrid import cases
    from synergrid.control import SynergeticExciterController
    from synergrid.studies.demo import CHAPTER3_GAINS
    from synergrid.tuning.objective import SimulationObjective

    case = cases.load("kundur")
    models = {int(n): "one_axis" for n in case.mac_con.number}
    space = space_for(controllers)
    attached = tuple(SynergeticExciterController(machine=m, variant="A", output="B",
                                                 **CHAPTER3_GAINS[m])
                     for m in machines if f"syn{m}" in controllers)
    if attached:
        del case.tables["pss_con"]
    return SimulationObjective(case, scenario, space, "ise", {"machines": machines},
                               method=method, controllers=attached, models=models, dt=dt)


def andes_per_run(t_end: float, dt: float) -> float:
    """Wall time (s) of one ANDES time-domain run of the classical kundur export."""
    import bench_engine
    from synergrid import cases
    from synergrid.network import powerflow

    case = bench_engine.classical(cases.load("kundur"))
    ss = bench_engine.to_andes(case, powerflow(case), dt=dt, t_end=t_end)
    bench_engine.andes_power_flow(ss, powerflow(case))
    ss.TDS.init()
    t_run, _ = timed(ss.TDS.run)
    return t_run


def fine(objective, scenario, machines, dt=None):
    """The same objective at rk4 and a finer step (``dt``, default the scenario's step
    divided by REFINEMENT): is the tuned optimum a property of the controllers rather than
    of the integration step?"""
    from synergrid.tuning.objective import SimulationObjective

    return SimulationObjective(objective.case, scenario, objective.space, "ise",
                               {"machines": machines}, method="rk4",
                               controllers=objective.controllers, models=objective.models,
                               dt=dt or scenario.dt / REFINEMENT)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=30)
    parser.add_argument("--iters", type=int, default=50)
    parser.add_argument("--t-end", type=float, default=10.0)
    parser.add_argument("--dt", type=float, default=None,
                        help="PSO step in s (default: the scenario's, 0.01)")
    parser.add_argument("--executor", default="serial",
                        help="serial, processes, dask or dask:ADDRESS")
    parser.add_argument("--singles", type=int, default=30,
                        help="separate single-particle runs timed for the loop figure")
    parser.add_argument("--controllers", default=",".join(CONTROLLERS))
    args = parser.parse_args(argv)

    from synergrid.simulate import load_scenario
    from synergrid.tuning import make_executor, pso

    from synergrid.tuning.objective import DT

    scenario = load_scenario(SCENARIO).until(args.t_end)
    if args.dt:
        scenario = scenario.with_dt(args.dt)
    controllers = args.controllers.split(",")
    machines = [int(re.sub(r"\D", "", d)) for d in controllers]
    objective = problem(controllers, scenario, machines)
    default = fine(objective, scenario, machines, dt=DT)
    stiff = problem(controllers, scenario, machines, method="radau", dt=RADAU_ROWS)
    space = objective.space
    pss_J = problem([f"pss{m}" for m in machines], scenario, machines).score_case()
    rng = np.random.default_rng(0)
    b = space.bounds
    X = b[:, 0] + (b[:, 1] - b[:, 0]) * rng.random((args.particles, len(space)))
    t_first, _ = timed(lambda: objective(X[:1]))

    executor = make_executor(args.executor)
    try:
        t_tune, result = timed(lambda: pso(objective, b, particles=args.particles,
                                           tmax=args.iters, stall=args.iters, seed=1,
                                           executor=executor, progress=False))
    finally:
        executor.close()
    t_batch, _ = best_of(lambda: objective(X), 3)
    t_default, _ = timed(lambda: default(X))
    stiff(X[:1])                                    # compile
    t_stiff, _ = timed(lambda: stiff(X))
    work = stiff.simulate(X, voltages=False, signals=False).stats     # what stiff(X) runs
    speedup = t_default / t_stiff
    singles = X[:max(1, args.singles)]
    t_loop, _ = timed(lambda: [objective(x[None]) for x in singles])
    per_single = t_loop / len(singles)
    rate_tune = result.nfev / t_tune
    rate_single = 1.0 / per_single

    rows = [
        ("tuned parameters", f"{len(space)}: {', '.join(space.names)}"),
        ("first simulate (JIT compile / cache load)", seconds(t_first)),
        (f"PSO {args.particles} particles x {result.nit} iterations ({executor.describe()})",
         f"{seconds(t_tune)} (target < {TARGET_S:g} s: {verdict(t_tune, TARGET_S, 'lower')})"),
        ("evaluations", f"{result.nfev}"),
        ("evaluations per second, batched swarm",
         f"{rate_tune:.0f} (target >= {TARGET_RATE:g}: "
         f"{verdict(rate_tune, TARGET_RATE, 'higher')})"),
        (f"one swarm of {args.particles} as one batch (best of 3)", seconds(t_batch)),
        (f"one swarm with rk4 at the tuning default step {DT:g} s",
         f"{seconds(t_default)} ({args.particles / t_default:.0f} evaluations/s)"),
        (f"one swarm with radau (rows every {RADAU_ROWS:g} s)",
         f"{seconds(t_stiff)} ({args.particles / t_stiff:.0f} evaluations/s); "
         + ", ".join(f"{int(v.sum())} {k}" for k, v in work.items())),
        (f"speed-up radau / rk4 at {DT:g} s",
         f"{speedup:.2f}x (target >= {TARGET_RADAU:g}x: "
         f"{verdict(speedup, TARGET_RADAU, 'higher')})"),
        (f"loop of {len(singles)} single simulations, per run", seconds(per_single)),
        ("evaluations per second, loop of single runs", f"{rate_single:.0f}"),
        ("speed-up of batched tuning over the loop", f"{rate_tune / rate_single:.1f}x"),
        (f"J (eq 3.76, gens {', '.join(map(str, machines))}) of the untuned "
         f"{'chapter-3 gains' if objective.controllers else 'case PSS'}",
         f"{objective.score_case():.5g}"),
        ("J of the case's (GA-tuned) PSS", f"{pss_J:.5g}"),
        ("best J of the initial swarm -> tuned", f"{result.history[0]:.5g} -> {result.fun:.5g}"),
        (f"tuned gains re-scored with rk4 at step {scenario.dt / REFINEMENT:g} s",
         f"{fine(objective, scenario, machines)(result.x[None])[0]:.5g}"),
    ]
    try:
        t_andes = andes_per_run(args.t_end, scenario.dt)
        rows += [("ANDES single run (classical kundur, bench_engine export)", seconds(t_andes)),
                 ("evaluations per second, ANDES loop", f"{1.0 / t_andes:.1f}"),
                 ("batched tuning / ANDES loop", f"{rate_tune * t_andes:.0f}x")]
    except Skip as exc:
        rows.append(("ANDES single run", f"skipped: {exc}"))
    print_table(f"kundur PSO tuning: {args.t_end:g} s simulations of the 3-101 fault, "
                f"pst at step {scenario.dt:g} s, {len(space)} parameters", rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
