"""The stiff-stable method ``radau`` against the explicit engine (issue 18), side by side.

Every row is measured in this run and printed beside its target:

1. **Accuracy.** J of the dissertation's studies with radau at its default tolerances
   against the converged reference, rk4 at 5e-5 s: the chapter-3 SMIB triple (exciter
   only, PSS, synergetic) with and without the SVC (J of eq 3.76), two-area case I (the
   demo's four configurations on kundur, eq 3.76) and OC1 (ITAE of eq 5.34, the Table 5.2
   synergetic controllers).  J is the trapezoid over the recorded rows, and for radau
   the rows are a recording grid, not its steps: radau is run with rows at the
   reference's 5e-5 s (the integration error alone) and at the tuning step 5e-4 s (what
   a cheaper grid adds; rk4 at 5e-4 s beside it has the same grid).
2. **Tuning.** One swarm of ``--particles`` random gain sets of the two kundur synergetic
   controllers (bench_tuning's objective, 10 s): evaluations per second of radau
   (rows every ``--rows`` s) against rk4 at 5e-4 s (target >= 10x), and both swarms' J
   against rk4 at 5e-5 s on the first ``--checked`` particles.
3. **Environments.** The chapter-5 OC1 vector env (``--num-envs`` sub-environments,
   ``--t-end`` s, random actions of one seed): env steps per second with radau against
   rk4 at the environments' 2e-4 s (target >= 10x at rewards within 0.1 %).

Work counts (steps, rejected steps, Jacobians, stage evaluations) are printed beside the
times.  Run ``python benchmarks/bench_stiff.py`` (or ``make bench``).
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import best_of, print_table, seconds, timed, verdict  # noqa: E402

#: Targets of issue 18.
TARGET_J = 1e-3
TARGET_TUNING = 10.0
TARGET_ENVS = 10.0
#: The converged reference and the explicit methods' steps it is compared with.
REFERENCE_DT, TUNING_DT, ENV_DT = 5e-5, 5e-4, 2e-4


def _work(results) -> str:
    tot = {k: int(sum(int(np.sum(r.stats[k])) for r in results)) for k in results[0].stats}
    return ", ".join(f"{v} {k}" for k, v in tot.items())


def accuracy_rows() -> list[tuple[str, str]]:
    """Section 1: J of each study's configurations, radau against rk4 at 5e-5 s."""
    from synergrid import cases
    from synergrid.studies import rl_supervisor
    from synergrid.studies.demo import (CHAPTER3_GAINS, DemoRun, compare,
                                        kundur_configurations, scenario_path, smib_case,
                                        smib_configurations)

    oc1 = [DemoRun("synergetic, Table 5.2 fixed", rl_supervisor.table52_controllers(), False)]
    studies = [("c3-smib with SVC", lambda: smib_case(svc=True), "smib",
                smib_configurations, None, "J"),
               ("c3-smib without SVC", lambda: smib_case(svc=False), "smib",
                smib_configurations, None, "J"),
               ("two-area case I", lambda: cases.load("kundur"), "kundur",
                kundur_configurations, tuple(CHAPTER3_GAINS), "J"),
               ("OC1 (ITAE)", lambda: cases.load("kundur"), rl_supervisor.SCENARIOS["oc1"][0],
                lambda: oc1, rl_supervisor.CONTROLLED, "itae")]
    rows = []
    worst = {"radau, rows 5e-5": 0.0, "radau, rows 5e-4": 0.0, "rk4 5e-4": 0.0}
    for name, case_of, scenario, configurations, controlled, index in studies:
        path = scenario_path(scenario)

        def score(method, dt):
            runs = compare(case_of(), path, configurations(), controlled=controlled, dt=dt,
                           method=method)
            return runs, np.array([getattr(r, index) for r in runs])

        coarse_runs, J_coarse = score("radau", TUNING_DT)     # first: they compile
        _, J_rk4 = score("rk4", TUNING_DT)
        ref_runs, J_ref = score("rk4", REFERENCE_DT)
        fine_runs, J_fine = score("radau", REFERENCE_DT)
        for label, J in (("radau, rows 5e-5", J_fine), ("radau, rows 5e-4", J_coarse),
                         ("rk4 5e-4", J_rk4)):
            rel = np.abs(J / J_ref - 1.0)
            worst[label] = max(worst[label], float(np.max(rel)))
        rows.append((f"{name}: J of rk4 at 5e-5 s", ", ".join(f"{v:.5g}" for v in J_ref)))
        for label, J in (("radau, rows 5e-5", J_fine), ("radau, rows 5e-4", J_coarse),
                         ("rk4 5e-4", J_rk4)):
            rel = J / J_ref - 1.0
            rows.append((f"  {label}: relative difference",
                         ", ".join(f"{v:+.1e}" for v in rel)
                         + f"  (target {TARGET_J:.0e}: "
                         f"{verdict(float(np.max(np.abs(rel))), TARGET_J, 'lower')})"))
        t_ref = sum(r.seconds for r in ref_runs)
        t_fine = sum(r.seconds for r in fine_runs)
        rows.append(("  time, rk4 at 5e-5 s / radau with rows at 5e-5 s",
                     f"{seconds(t_ref)} / {seconds(t_fine)} ({t_ref / t_fine:.1f}x)"))
        rows.append(("  radau work (rows 5e-5 s / 5e-4 s)",
                     f"{_work([r.result for r in fine_runs])} / "
                     f"{_work([r.result for r in coarse_runs])}"))
    for label, w in worst.items():
        rows.append((f"worst relative difference, {label}",
                     f"{w:.1e} (target {TARGET_J:.0e}: {verdict(w, TARGET_J, 'lower')})"))
    return rows


def tuning_rows(particles: int, checked: int, rows_dt: float) -> list[tuple[str, str]]:
    """Section 2: one swarm, radau against rk4 at the tuning step."""
    import bench_tuning as bt

    from synergrid.simulate import load_scenario

    scenario = load_scenario(bt.SCENARIO).until(10.0)
    controllers = list(bt.CONTROLLERS)
    machines = [int(re.sub(r"\D", "", d)) for d in controllers]
    rk4 = bt.problem(controllers, scenario, machines, method="rk4", dt=TUNING_DT)
    rad = bt.problem(controllers, scenario, machines, method="radau", dt=rows_dt)
    ref = bt.problem(controllers, scenario, machines, method="rk4", dt=REFERENCE_DT)
    b = rk4.space.bounds
    X = b[:, 0] + (b[:, 1] - b[:, 0]) * np.random.default_rng(0).random((particles, len(b)))
    rk4(X[:1])
    rad(X[:1])
    t_rk4, J_rk4 = best_of(lambda: rk4(X), 2)
    t_rad, J_rad = best_of(lambda: rad(X), 2)
    work = rad.simulate(X, voltages=False)
    J_ref = ref(X[:checked])
    speedup = t_rk4 / t_rad
    d_rad = np.abs(J_rad[:checked] / J_ref - 1.0)
    d_rk4 = np.abs(J_rk4[:checked] / J_ref - 1.0)
    return [("swarm", f"{particles} random gain sets of {', '.join(controllers)}, 10 s "
                      "of the 3-101 fault (bench_tuning's objective)"),
            ("rk4 at 5e-4 s", f"{seconds(t_rk4)} ({particles / t_rk4:.1f} evaluations/s)"),
            (f"radau (rows every {rows_dt:g} s)",
             f"{seconds(t_rad)} ({particles / t_rad:.1f} evaluations/s); {_work([work])}"),
            ("speed-up radau / rk4", f"{speedup:.2f}x (target >= {TARGET_TUNING:g}x: "
                                    f"{verdict(speedup, TARGET_TUNING, 'higher')})"),
            (f"largest |J / J(rk4 5e-5) - 1| of the first {checked}, radau / rk4 5e-4",
             f"{d_rad.max():.1e} / {d_rk4.max():.1e} (target {TARGET_J:.0e}: radau "
             f"{verdict(float(d_rad.max()), TARGET_J, 'lower')})")]


def env_rows(num_envs: int, t_end: float, rows_dt: float) -> list[tuple[str, str]]:
    """Section 3: the batched chapter-5 env, radau against rk4 at the envs' step."""
    from synergrid.envs import EnvConfig, SynergeticTuningVectorEnv
    from synergrid.studies import rl_supervisor

    steps = int(t_end / 0.5)
    actions = np.random.default_rng(0).integers(0, 6, size=(steps + 1, num_envs))

    def episode(method: str, dt: float):
        env = SynergeticTuningVectorEnv(num_envs, EnvConfig(
            distribution=rl_supervisor.distribution("oc1", t_end=t_end, dt=dt), method=method))
        env.reset(seed=0)
        total = np.zeros(num_envs)
        for a in actions[:steps]:
            _, reward, term, trunc, _ = env.step(a)
            total += reward
            if np.all(term | trunc):
                break
        return total

    episode("rk4", ENV_DT)
    episode("radau", rows_dt)
    t_rk4, R_rk4 = timed(lambda: episode("rk4", ENV_DT))
    t_rad, R_rad = timed(lambda: episode("radau", rows_dt))
    ratio = t_rk4 / t_rad
    rel = float(np.max(np.abs(R_rad / R_rk4 - 1.0)))
    return [("episode", f"{num_envs} sub-environments, {t_end:g} s of OC1, {steps} steps"),
            (f"rk4 at {ENV_DT:g} s", f"{seconds(t_rk4)} ({num_envs * steps / t_rk4:.1f} "
                                     "env steps/s)"),
            (f"radau (rows every {rows_dt:g} s)",
             f"{seconds(t_rad)} ({num_envs * steps / t_rad:.1f} env steps/s)"),
            ("speed-up", f"{ratio:.2f}x (target >= {TARGET_ENVS:g}x: "
                         f"{verdict(ratio, TARGET_ENVS, 'higher')})"),
            ("largest relative difference of the episode rewards",
             f"{rel:.1e} (target {TARGET_J:.0e}: {verdict(rel, TARGET_J, 'lower')})")]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=30)
    parser.add_argument("--checked", type=int, default=4,
                        help="particles also scored with rk4 at 5e-5 s")
    parser.add_argument("--rows", type=float, default=0.01,
                        help="radau's row spacing in the tuning and env parts (s)")
    parser.add_argument("--num-envs", type=int, default=8)
    parser.add_argument("--t-end", type=float, default=3.0)
    parser.add_argument("--skip", default="", help="comma list of accuracy,tuning,envs")
    args = parser.parse_args(argv)
    skip = set(filter(None, args.skip.split(",")))
    if "accuracy" not in skip:
        print_table("radau at its default tolerances: J against rk4 at 5e-5 s",
                    accuracy_rows())
    if "tuning" not in skip:
        print_table("PSO objective, kundur with two synergetic controllers: radau vs rk4 "
                    "at 5e-4 s", tuning_rows(args.particles, args.checked, args.rows))
    if "envs" not in skip:
        print_table("chapter-5 environments: radau vs rk4 at 2e-4 s",
                    env_rows(args.num_envs, args.t_end, args.rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
