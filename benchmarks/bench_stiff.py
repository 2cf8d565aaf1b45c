"""The stiff-stable method ``radau`` against the explicit engine (issue 18), side by side.

Every row is measured in this run and printed beside its target:

1. **Accuracy.** J of the dissertation's studies with radau at its default tolerances
   against the converged reference, rk4 at 5e-5 s: the chapter-3 SMIB triple (exciter
   only, PSS, synergetic) with and without the SVC (J of eq 3.76), two-area case I (the
   demo's four configurations on kundur, eq 3.76) and OC1 (ITAE of eq 5.34, the Table 5.2
   synergetic controllers; also against rk4 at 1.25e-5 s, where rk4 has converged).
   radau's J is its own integral (docs/theory.md eq (13.11)), on rows every 5e-4 s and
   every 10 ms; rk4 at 5e-4 s beside them.
2. **Tuning.** One swarm of ``--particles`` random gain sets of the two kundur synergetic
   controllers (bench_tuning's objective, 10 s): evaluations per second of radau
   (rows every ``--rows`` s) against rk4 at 5e-4 s (target >= 10x), and both swarms' J
   against rk4 at 5e-5 s on the first ``--checked`` particles.
3. **Environments.** The chapter-5 OC1 vector env (``--num-envs`` sub-environments,
   ``--t-end`` s and ``--env-long`` s, random actions of one seed): env steps per second
   at the environments' default integrator (radau) against rk4 at 2e-4 s, today's
   (target >= 10x at rewards within 0.1 % of rk4 at 1.25e-5 s, shown converged by its
   step halving).
4. **ANDES.** kundur GENROU + TGOV1 against ANDES's variable-step TDS at its defaults, at
   the same angle accuracy (each against its own converged run): the ratio.
5. **Explicit paths.** The classical and PST-parity runs of this tree against the tree at
   ``--baseline`` (target: within 5 %).

Work counts (steps, rejected steps, Jacobians, stage evaluations) are printed beside the
times.  ``reproduce`` itself is timed study by study against the baseline tree by
``benchmarks/bench_reproduce.py``.  Run ``python benchmarks/bench_stiff.py`` (or ``make
bench``); ``--skip`` leaves sections out.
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
#: radau's coarse rows (its J is its own integral, docs/theory.md eq (13.11)), and a step at
#: which rk4 has converged on OC1's ITAE (it has not at 5e-5 s: docs/theory.md §13.6).
ROWS_DT, CONVERGED_DT = 0.01, 1.25e-5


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
    labels = ("radau, rows 5e-4", "radau, rows 1e-2", "rk4 5e-4")
    worst = dict.fromkeys(labels, 0.0)
    for name, case_of, scenario, configurations, controlled, index in studies:
        path = scenario_path(scenario)

        def score(method, dt):
            runs = compare(case_of(), path, configurations(), controlled=controlled, dt=dt,
                           method=method)
            return runs, np.array([getattr(r, index) for r in runs])

        coarse_runs, J_coarse = score("radau", ROWS_DT)      # first: they compile
        rad_runs, J_rad = score("radau", TUNING_DT)
        rk4_runs, J_rk4 = score("rk4", TUNING_DT)
        ref_runs, J_ref = score("rk4", REFERENCE_DT)
        rows.append((f"{name}: J of rk4 at 5e-5 s", ", ".join(f"{v:.5g}" for v in J_ref)))
        for label, J in zip(labels, (J_rad, J_coarse, J_rk4)):
            rel = J / J_ref - 1.0
            worst[label] = max(worst[label], float(np.max(np.abs(rel))))
            rows.append((f"  {label}: relative difference",
                         ", ".join(f"{v:+.1e}" for v in rel)
                         + f"  (target {TARGET_J:.0e}: "
                         f"{verdict(float(np.max(np.abs(rel))), TARGET_J, 'lower')})"))
        if index == "itae":
            _, J_conv = score("rk4", CONVERGED_DT)
            rows.append((f"  rk4 at {CONVERGED_DT:g} s (the reference converged): J",
                         ", ".join(f"{v:.5g}" for v in J_conv)
                         + "; radau's relative difference "
                         + ", ".join(f"{v:+.1e}" for v in J_rad / J_conv - 1.0)
                         + f", rk4 at 5e-5 s's {float(np.max(J_ref / J_conv - 1.0)):+.1e}"))
        t = [sum(r.seconds for r in runs) for runs in (ref_runs, rk4_runs, rad_runs,
                                                      coarse_runs)]
        rows.append(("  time, rk4 5e-5 / rk4 5e-4 / radau rows 5e-4 / radau rows 1e-2",
                     " / ".join(seconds(v) for v in t)))
        rows.append(("  radau work", _work([r.result for r in rad_runs])))
    for label, w in worst.items():
        rows.append((f"worst relative difference, {label}",
                     f"{w:.1e} (target {TARGET_J:.0e}: {verdict(w, TARGET_J, 'lower')})"))
    return rows


def tuning_rows(particles: int, checked: int, rows_dt: float,
                per_set: bool = False) -> list[tuple[str, str]]:
    """Section 2: one swarm, radau against rk4 at the tuning step (``per_set``: radau's
    work counts of every gain set, with its J)."""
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
    work = rad.simulate(X, voltages=False, signals=False)     # what rad(X) runs
    J_ref = ref(X[:checked])
    speedup = t_rk4 / t_rad
    d_rad = np.abs(J_rad[:checked] / J_ref - 1.0)
    d_rk4 = np.abs(J_rk4[:checked] / J_ref - 1.0)
    sets = [(f"  gain set {k}", f"J {J_rad[k]:.5g}; " + ", ".join(
        f"{int(v[k])} {name}" for name, v in work.stats.items())) for k in range(particles)]
    return [("swarm", f"{particles} random gain sets of {', '.join(controllers)}, 10 s "
                      "of the 3-101 fault (bench_tuning's objective)"),
            ("rk4 at 5e-4 s", f"{seconds(t_rk4)} ({particles / t_rk4:.1f} evaluations/s)"),
            (f"radau (rows every {rows_dt:g} s)",
             f"{seconds(t_rad)} ({particles / t_rad:.1f} evaluations/s); {_work([work])}"),
            ("speed-up radau / rk4", f"{speedup:.2f}x (target >= {TARGET_TUNING:g}x: "
                                    f"{verdict(speedup, TARGET_TUNING, 'higher')})"),
            (f"largest |J / J(rk4 5e-5) - 1| of the first {checked}, radau / rk4 5e-4",
             f"{d_rad.max():.1e} / {d_rk4.max():.1e} (target {TARGET_J:.0e}: radau "
             f"{verdict(float(d_rad.max()), TARGET_J, 'lower')})")] + (sets if per_set else [])


def env_rows(num_envs: int, t_end: float, long_t_end: float) -> list[tuple[str, str]]:
    """Section 3: the batched chapter-5 env at its default integrator (radau, rows at the
    decision instants only) against today's, rk4 at the envs' 2e-4 s.  The rewards are
    compared with a converged reference: rk4 at 1.25e-5 s, whose step halving from 2.5e-5 s
    is printed beside it (rk4 converges towards radau's value: docs/learning.md,
    "Integrator").  The speed is also timed over the seed's 10-s horizon
    (``long_t_end``), where the first interval (the fault) weighs less."""
    from synergrid.envs import EnvConfig, SynergeticTuningVectorEnv
    from synergrid.studies import rl_supervisor

    def episode(method: str | None, dt: float, horizon: float):
        steps = int(horizon / 0.5)
        actions = np.random.default_rng(0).integers(0, 6, size=(steps, num_envs))
        changes = {} if method is None else {"method": method}
        env = SynergeticTuningVectorEnv(num_envs, EnvConfig.preset(
            "chapter5", distribution=rl_supervisor.distribution("oc1", t_end=horizon, dt=dt),
            **changes))
        env.reset(seed=0)
        total = np.zeros(num_envs)
        for k, a in enumerate(actions):
            _, reward, term, trunc, _ = env.step(a)
            total += reward
            if np.all(term | trunc):
                return total, k + 1
        return total, steps

    default = EnvConfig.preset("chapter5").method
    rows = [("episode", f"{num_envs} sub-environments of the OC1 scenario, random discrete "
                        "actions of one seed; the default integrator: " + default)]
    for horizon in (t_end, long_t_end):
        episode("rk4", ENV_DT, horizon)                 # compile, caches
        episode(None, ENV_DT, horizon)
        t_rk4, (R_rk4, steps) = best_of(lambda: episode("rk4", ENV_DT, horizon), 2)
        t_new, (R_new, _) = best_of(lambda: episode(None, ENV_DT, horizon), 2)
        ratio = t_rk4 / t_new
        rows += [(f"{horizon:g} s ({steps} steps): rk4 at {ENV_DT:g} s (today)",
                  f"{seconds(t_rk4)} ({num_envs * steps / t_rk4:.1f} env steps/s)"),
                 (f"  {default} (the default)",
                  f"{seconds(t_new)} ({num_envs * steps / t_new:.1f} env steps/s)"),
                 ("  speed-up", f"{ratio:.2f}x (target >= {TARGET_ENVS:g}x: "
                                f"{verdict(ratio, TARGET_ENVS, 'higher')})")]
        if horizon != t_end:
            continue
        R_half, _ = episode("rk4", 2 * CONVERGED_DT, horizon)
        R_ref, _ = episode("rk4", CONVERGED_DT, horizon)
        rel = float(np.max(np.abs(R_new / R_ref - 1.0)))
        rows += [(f"  reference: rk4 at {CONVERGED_DT:g} s", "step halving from "
                  f"{2 * CONVERGED_DT:g} s changes the rewards by up to "
                  f"{float(np.max(np.abs(R_half / R_ref - 1.0))):.1e}"),
                 (f"  largest |reward / reference - 1|, {default}",
                  f"{rel:.1e} (target {TARGET_J:.0e}: {verdict(rel, TARGET_J, 'lower')})"),
                 ("  the same, rk4 at 2e-4 s (today)",
                  f"{float(np.max(np.abs(R_rk4 / R_ref - 1.0))):.1e}")]
    return rows


def _andes_angles(ss, t: np.ndarray, buses) -> np.ndarray:
    """ANDES's rotor angles (rad) of the machines at ``buses`` on the times ``t``."""
    from andes_reference import machine_columns

    ts = np.asarray(ss.dae.ts.t)
    keep = np.r_[np.diff(ts) > 0, True]          # ANDES stores event times twice
    x = np.asarray(ss.dae.ts.x)[keep]
    cols = {name: a for name, a, _ in machine_columns((ss.GENROU,))}
    return np.column_stack([np.interp(t, ts[keep], x[:, cols[str(b)]]) for b in buses])


def andes_rows(t_end: float) -> list[tuple[str, str]]:
    """Section 4: kundur GENROU + TGOV1 (tests/data/psse, the ANDES references' fault at
    bus 8, cleared at 1.1 s by tripping 8-9), ANDES's variable-step TDS at its defaults
    (fixt = 0) against radau at the loosest rtol of 1e-3 ... 1e-7 whose angle error is at
    most ANDES's.  Each program's angle error is against its own converged run (ANDES at
    a fixed 1 ms step, trapezoidal: second order; synergrid rk4 at 1e-4 s), on relative
    angles over a 10 ms grid, so the model differences of the two (0.007 deg) do not
    enter."""
    import warnings

    from andes_reference import PSSE, fault_system
    from common import require

    from synergrid.case import load_case
    from synergrid.dynamics import build
    from synergrid.network.powerflow import powerflow
    from synergrid.simulate import simulate
    from synergrid.simulate.scenario import Event, Scenario

    andes = require("andes")
    andes.config_logger(40)
    raw, dyr, bus, line = PSSE / "kundur.raw", PSSE / "kundur_genrou_tgov1.dyr", 8, (8, 9)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        case = load_case(raw, dyr=dyr)
    case.tables["line"][:, 2:4] += 1e-8              # ANDES's branch regularisation
    op = powerflow(case, enforce_q_limits=False, tol=1e-10)
    system = build(case, op, ignore=("load_con",), torque="power")
    grid = np.round(np.arange(0.0, t_end + 1e-9, 0.01), 9)
    scenario = Scenario(t_end=t_end, dt=0.01, events=(
        Event(t=1.0, kind="fault", bus=bus, impedance=1e-4j),
        Event(t=1.1, kind="clear_fault", bus=bus), Event(t=1.1, kind="trip_line",
                                                          line=(*line, 1))))
    buses = case.mac_con.bus.astype(int)

    def rel(delta):
        return delta - delta[:, :1]

    ours_ref = rel(simulate(system, scenario.with_dt(1e-4), method="rk4", progress=False)
                   .delta[:, 0])[::100]

    def andes_run(fixed: bool):
        ss = fault_system(andes, raw, dyr, bus, line)
        ss.TDS.config.tf = t_end
        if fixed:
            ss.TDS.config.tstep = 1e-3
        else:                                    # its defaults, variable step
            ss.TDS.config.fixt, ss.TDS.config.tstep, ss.TDS.config.shrinkt = 0, 1 / 30, 1
        t_run, _ = timed(ss.TDS.run)
        return t_run, rel(_andes_angles(ss, grid, buses))

    _, andes_ref = andes_run(True)
    t_andes, andes_var = andes_run(False)
    err_andes = float(np.degrees(np.abs(andes_var - andes_ref)).max())
    chosen = None
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
        simulate(system, scenario, method="radau", rtol=rtol, progress=False)   # compile
        t_ours, r = best_of(lambda: simulate(system, scenario, method="radau", rtol=rtol,
                                             progress=False, voltages=False), 3)
        err = float(np.degrees(np.abs(rel(r.delta[:, 0]) - ours_ref)).max())
        chosen = (rtol, t_ours, err, r)
        if err <= err_andes:
            break
    rtol, t_ours, err, r = chosen
    ratio = t_andes / t_ours
    model = float(np.degrees(np.abs(ours_ref - andes_ref)).max())
    return [("case", f"kundur GENROU + TGOV1, fault at bus {bus} 1.0-1.1 s, line 8-9 tripped, "
                     f"{t_end:g} s"),
            (f"ANDES {andes.__version__} variable step (fixt = 0, its defaults)",
             f"{seconds(t_andes)}, angle error {err_andes:.2e} deg against its 1 ms run"),
            (f"synergrid radau, rtol {rtol:g} (the loosest at that accuracy)",
             f"{seconds(t_ours)}, angle error {err:.2e} deg against rk4 at 1e-4 s; "
             f"{_work([r])}"),
            ("ratio ANDES / synergrid (same angle accuracy)",
             f"{ratio:.0f}x" + ("" if err <= err_andes else " (radau did not reach ANDES's "
                                                           "accuracy at rtol 1e-7)")),
            ("the two programs' converged runs differ by (models)", f"{model:.3f} deg")]


def _tree(ref: str, into: Path) -> Path | None:
    """The repository at git ``ref`` unpacked into ``into`` (None: no git or no such ref)."""
    import subprocess
    import tarfile

    root = Path(__file__).resolve().parents[1]
    archive = into / "tree.tar"
    done = subprocess.run(["git", "-C", str(root), "archive", "-o", str(archive), ref],
                          capture_output=True)
    if done.returncode != 0:
        return None
    with tarfile.open(archive) as tar:
        tar.extractall(into / "tree", filter="data")
    return into / "tree"


#: The explicit paths timed against a baseline tree: kundur classical (20 s, pst at 10 ms,
#: bench_engine's benchmark 1), kundur as built under pst_compat (PST's formulation, 10 s,
#: pst at 10 ms: the PST-parity runs), kundur as built (10 s, rk4 at 5 ms).
_EXPLICIT = """
import sys, time, json
sys.path.insert(0, "benchmarks")
import bench_engine as be
from synergrid import cases
from synergrid.dynamics import build
from synergrid.simulate import simulate
k = cases.load("kundur")
sc = be.two_area_scenario
runs = {"classical kundur, 20 s pst": (build(be.classical(k)), sc(20.0, 0.01), "pst"),
        "kundur pst_compat, 10 s pst": (build(k, pst_compat=True), sc(10.0, 0.01), "pst"),
        "kundur as built, 10 s rk4 5 ms": (build(k), sc(10.0, 0.005), "rk4")}
out = {}
for name, (system, sc, method) in runs.items():
    simulate(system, sc, method=method, progress=False)
    best = 1e9
    for _ in range(7):
        t0 = time.perf_counter(); simulate(system, sc, method=method, progress=False)
        best = min(best, time.perf_counter() - t0)
    out[name] = best
print(json.dumps(out))
"""


def explicit_rows(baseline: str) -> list[tuple[str, str]]:
    """Section 5: the explicit paths (classical, PST parity) of this tree against the tree
    at git ``baseline``, each timed (best of 7, warm) in its own interpreter, the two
    interpreters alternated twice and the better of each kept (target: within 5 %)."""
    import json
    import os
    import subprocess
    import tempfile

    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        base = _tree(baseline, Path(tmp))
        if base is None:
            return [("explicit paths", f"not measured: no git ref {baseline!r} here")]
        best: dict[str, dict[str, float]] = {"this tree": {}, baseline: {}}
        for _ in range(2):
            for label, tree in (("this tree", root), (baseline, base)):
                env = {**os.environ, "PYTHONPATH": str(tree)}
                done = subprocess.run([sys.executable, "-c", _EXPLICIT], cwd=tree, env=env,
                                      capture_output=True, text=True, check=True)
                for name, t in json.loads(done.stdout.strip().splitlines()[-1]).items():
                    best[label][name] = min(best[label].get(name, np.inf), t)
    rows = []
    for name, t_new in best["this tree"].items():
        t_old = best[baseline][name]
        change = t_new / t_old - 1.0
        rows.append((name, f"{seconds(t_new)} here, {seconds(t_old)} at {baseline}: "
                           f"{change:+.1%} (target within +5 %: "
                           f"{verdict(change, 0.05, 'lower')})"))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--particles", type=int, default=30)
    parser.add_argument("--checked", type=int, default=4,
                        help="particles also scored with rk4 at 5e-5 s")
    parser.add_argument("--rows", type=float, default=0.01,
                        help="radau's row spacing in the tuning part (s)")
    parser.add_argument("--per-set", action="store_true",
                        help="print radau's work counts of every gain set of the swarm")
    parser.add_argument("--num-envs", type=int, default=8)
    parser.add_argument("--t-end", type=float, default=3.0,
                        help="the env episodes' horizon (s)")
    parser.add_argument("--env-long", type=float, default=10.0,
                        help="a second env horizon, timed only (s; the seed's 10 s)")
    parser.add_argument("--andes-t-end", type=float, default=20.0)
    parser.add_argument("--baseline", default="69f8d19",
                        help="git ref of the explicit paths' baseline (before issue 18's "
                             "third round)")
    parser.add_argument("--skip", default="",
                        help="comma list of accuracy,tuning,envs,andes,explicit")
    args = parser.parse_args(argv)
    skip = set(filter(None, args.skip.split(",")))
    if "accuracy" not in skip:
        print_table("radau at its default tolerances: J against rk4 at 5e-5 s",
                    accuracy_rows())
    if "tuning" not in skip:
        print_table("PSO objective, kundur with two synergetic controllers: radau vs rk4 "
                    "at 5e-4 s", tuning_rows(args.particles, args.checked, args.rows,
                                          args.per_set))
    if "envs" not in skip:
        print_table("chapter-5 environments: the default integrator vs rk4 at 2e-4 s",
                    env_rows(args.num_envs, args.t_end, args.env_long))
    if "andes" not in skip:
        print_table("radau against ANDES's variable-step TDS at the same angle accuracy",
                    andes_rows(args.andes_t_end))
    if "explicit" not in skip:
        print_table(f"explicit paths against {args.baseline} (classical, PST parity)",
                    explicit_rows(args.baseline))
    return 0


if __name__ == "__main__":
    sys.exit(main())
