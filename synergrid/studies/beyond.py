"""Beyond the dissertation: robust tuning over the chapter-5 scenarios, and the sensitivity
of J to the synergetic gains.

- **robust-tuning**: the two synergetic controllers of the two-area system (generators 2
  and 3; variant A, output mode B, the literal adaptation law) are tuned with the
  appendix-E PSO (docs/tuning.md) on the three chapter-5 scenarios at once — OC1 (fault
  on 3-101 at bus 3, 0.1 s, removed 0.19 s, reclosed 0.24 s), OC2-I and OC2-II (one
  13-101 circuit out; cleared 0.23 s and reclosed 0.26 s / cleared 0.26 s for good;
  docs/theory.md §9.1) — minimising the sum of their J (eq 3.76), each scenario one
  batched simulation of the whole swarm.  The same PSO budget tunes them on OC1 alone.
  Both gain sets, and the seed's Table 5.2 gains (tuned by the dissertation on OC1),
  are then compared in one batched run per scenario on the three scenarios and on two
  faults no tuning saw: a fault on 101-13 at bus 13 (removed 0.19 s, reclosed 0.24 s),
  and a bolted fault at load bus 14 cleared after 0.1 s without switching.
- **sensitivity**: J of the chapter-3 gains on OC1 over a grid of common scale factors
  of α (both generators) and of K (both generators), 0.5 to 1.5 times the tuned values:
  the whole grid is ONE batched simulation.  Drawn as a heat map of log10 J.

Both run on the one-axis plant (docs/control.md M6).  The PSO runs checkpoint into
``out_dir/checkpoints/`` and resume from there when the study is run again.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from synergrid.studies import comparison as C
from synergrid.studies.figures import save_both

STUDIES = ("robust-tuning", "sensitivity")
CONTROLLED = ("syn2", "syn3")
#: PSO budget (particles, iterations) of the full and the quick run.
PSO_FULL, PSO_QUICK = (20, 30), (3, 2)
#: Grid points per axis of the sensitivity map (full, quick) and the scale range.
GRID_FULL, GRID_QUICK = 9, 3
SCALE = (0.5, 1.5)
SEED = 1
READINGS = ["M1", "M3", "M5", "M6", "M9", "P1"]


def run(study: str, *, out_dir: Path, quick: bool = False,
        progress: bool = True) -> C.ComparisonResult:
    """Run ``study`` ("robust-tuning" or "sensitivity"); figures and tables in ``out_dir``.

    ``quick``: a PSO of 3 particles and 2 iterations instead of 20 and 30; a 3 x 3 grid
    instead of 9 x 9.
    """
    if study not in STUDIES:
        from synergrid.errors import SynergridError
        raise SynergridError(f"unknown study {study!r}; one of {', '.join(STUDIES)}")
    started = time.perf_counter()
    fn = _robust if study == "robust-tuning" else _sensitivity
    res = fn(Path(out_dir), quick, progress)
    res.system, res.scenario, res.controllers = describe(study, quick)
    res.seconds = time.perf_counter() - started
    return res


def scenarios() -> dict[str, tuple]:
    """The tuning scenarios and the unseen faults: name -> (case, scenario)."""
    from synergrid import cases
    from synergrid.analysis.objectives import T_FINAL
    from synergrid.simulate import Event, Scenario
    from synergrid.studies.two_area import oc2_case, scenario

    oc1, oc2 = cases.load("kundur"), oc2_case()
    unseen1 = Scenario(t_end=T_FINAL, name="fault on 101-13 at bus 13", events=(
        Event(0.1, "fault", line=(101, 13, 1), at=13), Event(0.19, "trip_line", line=(101, 13, 1)),
        Event(0.24, "reclose_line", line=(101, 13, 1))))
    unseen2 = Scenario(t_end=T_FINAL, name="fault at bus 14 cleared at 0.2 s", events=(
        Event(0.1, "fault", bus=14), Event(0.2, "clear_fault", bus=14)))
    return {"OC1": (oc1, scenario("kundur")),
            "OC2-I": (oc2, scenario("kundur-ch5-oc2-scenario1")),
            "OC2-II": (oc2, scenario("kundur-ch5-oc2-scenario2")),
            "unseen: 101-13 at 13": (oc1, unseen1.with_dt(scenario("kundur").dt)),
            "unseen: bus 14": (oc1, unseen2.with_dt(scenario("kundur").dt))}


TUNING_SCENARIOS = ("OC1", "OC2-I", "OC2-II")


def describe(study: str, quick: bool = False):
    """What ``study`` runs (:func:`synergrid.studies.comparison.describe`), on the
    one-axis plant: robust-tuning the five scenarios and the synergetic controllers at the
    seed's gains, which both PSO runs start from; sensitivity OC1 and the chapter-3 gains
    the grid scales."""
    if study == "robust-tuning":
        used = scenarios()
        case = used["OC1"][0]
        config = _space_and_config(seed_gains())[1]
        particles, iters = PSO_QUICK if quick else PSO_FULL
        text = C.describe([c for c, _ in used.values()], [sc for _, sc in used.values()],
                          {"syn": config}, case, models=("one_axis",))
        return text._replace(controllers=f"{text.controllers}; the same tuned by the PSO "
                             f"({particles} particles x {iters} iterations) on OC1 alone and "
                             f"on {', '.join(TUNING_SCENARIOS)} at once")
    from synergrid import cases
    from synergrid.studies.two_area import configurations, scenario

    case, n = cases.load("kundur"), GRID_QUICK if quick else GRID_FULL
    text = C.describe([case], [scenario("kundur")], {"syn": configurations()["syn"]}, case,
                      models=("one_axis",))
    names = ", ".join(sensitivity_grid(n)[0].names)
    return text._replace(controllers=f"{text.controllers}; {names} scaled by "
                         f"{SCALE[0]:g} to {SCALE[1]:g} on a {n} x {n} grid")


def _space_and_config(start: dict[str, float]):
    from synergrid.tuning.objective import ParameterSpace, generator_controllers

    space = ParameterSpace.for_controllers(list(CONTROLLED))
    controllers = generator_controllers(list(CONTROLLED), space, start)
    return space, C.Configuration("synergetic, gens 2 and 3", controllers)


def seed_gains() -> dict[str, float]:
    """Table 5.2 (the dissertation's OC1 gains) as ``syn<N>.<name>``."""
    from synergrid.studies.demo import CHAPTER5_GAINS

    return {f"syn{m}.{k}": v for m, g in CHAPTER5_GAINS.items() for k, v in g.items()}


def _robust(out: Path, quick: bool, progress: bool) -> C.ComparisonResult:
    from synergrid.tuning import pso, resume
    from synergrid.tuning.checkpoint import state_path
    from synergrid.tuning.objective import SumObjective

    particles, iters = PSO_QUICK if quick else PSO_FULL
    start = seed_gains()
    space, config = _space_and_config(start)
    cases_ = scenarios()
    models = C.one_axis(cases_["OC1"][0])
    parts = {name: C.objective_for(case, sc, config, models=models, space=space)
             for name, (case, sc) in cases_.items()}
    tuned = {}
    res = C.ComparisonResult("robust-tuning")
    for label, objective in (("tuned on OC1", parts["OC1"]),
                             ("robust (sum of OC1, OC2-I, OC2-II)",
                              SumObjective([(1.0, parts[n]) for n in TUNING_SCENARIOS]))):
        ckpt = out / "checkpoints" / f"{label.split(' ')[0]}-n{particles}-t{iters}"
        if state_path(ckpt).is_file():
            r = resume(str(ckpt), objective, progress=progress)
        else:
            r = pso(objective, space.bounds, particles=particles, tmax=iters, seed=SEED,
                    names=space.names, checkpoint=str(ckpt), progress=progress)
        tuned[label] = r
    sets = {"seed (Table 5.2)": np.array([start[n] for n in space.names])}
    sets.update({label: np.asarray(r.x) for label, r in tuned.items()})
    X = np.vstack(list(sets.values()))
    from synergrid.analysis import objectives

    J = {}
    for name, objective in parts.items():
        result = objective.simulate(X)
        J[name] = getattr(objectives, objective.cost)(result, **objective.options)
        res.runs[name] = C.Run(config, result, J[name])
    table = [{"gains": g, **{name: float(J[name][k]) for name in parts},
              "worst": float(max(J[name][k] for name in parts))}
             for k, g in enumerate(sets)]
    worst = {row["gains"]: row["worst"] for row in table}
    stable = {g: int(sum(J[n][k] < objectives.PENALTY for n in parts))
              for k, g in enumerate(sets)}
    labels = list(sets)
    robust, single = labels[2], labels[1]
    # First more scenarios kept stable, then the smaller worst J.
    better = (stable[robust], -worst[robust]) > (stable[single], -worst[single])
    lost_by_all = [n for n in parts if all(J[n] >= objectives.PENALTY)]
    both = [n for n in parts if max(J[n][1], J[n][2]) < objectives.PENALTY]
    common = (f"; over the {len(both)} scenarios both keep stable the worst J is "
              f"{max(J[n][2] for n in both):.4g} (robust) against "
              f"{max(J[n][1] for n in both):.4g} (OC1 only)") if both else ""
    res.claims.append(C.claim(
        "robust-tuning.worst-case", "Tuning on the three chapter-5 scenarios at once does "
        "better over the three and two unseen faults (first: more scenarios stable; then: "
        "a smaller worst-case J) than tuning on OC1 alone",
        "not studied (the dissertation tunes on one scenario)",
        "; ".join(f"{g}: stable in {stable[g]}/{len(parts)}, worst J {worst[g]:.4g}"
                  for g in labels),
        "new result",
        ("it does" if better else "it does not") + f" with a PSO of {particles} particles "
        f"and {iters} iterations per tuning" + common
        + (f"; lost by every gain set: {', '.join(lost_by_all)} (its penalty, which grows "
           "the earlier the loss, then dominates the sum)" if lost_by_all else ""),
        READINGS))
    traces = C.Traces()
    res.figures += C.figure(out, "robust_convergence", "Robust tuning: best J per PSO "
                            "iteration (two-area, gens 2 and 3)",
                            [("best J", [(label, np.arange(1, len(r.history) + 1),
                                          np.asarray(r.history)) for label, r in tuned.items()])],
                            traces, xlabel="iteration")
    res.figures += _bars(out, table, list(parts), traces)
    res.tables.append(traces.write(out / "traces.csv"))
    res.tables.append(C.write_csv(out / "J.csv", table))
    res.tables.append(C.write_csv(out / "gains.csv", [
        {"gains": g, **dict(zip(space.names, map(float, x)))} for g, x in sets.items()]))
    return res


def _bars(out: Path, table: list[dict], names: list[str], traces: C.Traces) -> list[Path]:
    """Grouped bars of J (log scale) per scenario and gain set."""
    from synergrid.studies.figures import new_figure

    fig = new_figure(1, "Robust tuning: J (eq 3.76) per scenario and gain set", width=10,
                     height=3.4)
    ax = fig.axes[0]
    x = np.arange(len(names))
    width = 0.8 / len(table)
    for k, row in enumerate(table):
        y = np.array([row[n] for n in names])
        ax.bar(x + (k - (len(table) - 1) / 2) * width, y, width, label=row["gains"])
        traces.add(fig.get_suptitle(), "J", row["gains"], x, y)
    ax.set_xticks(x, names, fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("J (penalty ≥ 1e6: lost)")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=7)
    return save_both(fig, out / "robust_J")


def sensitivity_grid(n: int):
    """The sensitivity grid: the ParameterSpace of the four gains (α and K of generators 2
    and 3), the scale factors (length n, the middle one 1) and the (n*n, 4) rows X, α
    scale major."""
    from synergrid.studies.demo import CHAPTER3_GAINS
    from synergrid.tuning.objective import ParameterSpace

    gains = [(m, p) for p in ("alpha", "K") for m in CHAPTER3_GAINS]
    names = [f"syn{m}.{p}" for m, p in gains]
    nominal = np.array([CHAPTER3_GAINS[m][p] for m, p in gains])
    space = ParameterSpace({nm: (SCALE[0] * v, SCALE[1] * v) for nm, v in zip(names, nominal)})
    scale = np.linspace(*SCALE, n)
    A, K = np.meshgrid(scale, scale, indexing="ij")
    X = np.column_stack([A.ravel(), A.ravel(), K.ravel(), K.ravel()]) * nominal
    return space, scale, X


def sensitivity_run(n: int):
    """J of the chapter-3 gains on OC1 over the n x n grid: ONE batched simulation."""
    from synergrid import cases
    from synergrid.studies.two_area import configurations, scenario

    space, scale, X = sensitivity_grid(n)
    case = cases.load("kundur")
    return C.run_configuration(case, scenario("kundur"), configurations()["syn"],
                               models=C.one_axis(case), space=space, X=X), scale


def _sensitivity(out: Path, quick: bool, progress: bool) -> C.ComparisonResult:
    from synergrid.analysis.objectives import PENALTY

    n = GRID_QUICK if quick else GRID_FULL
    res = C.ComparisonResult("sensitivity")
    run, scale = sensitivity_run(n)
    res.runs["grid"] = run
    J = run.J.reshape(n, n)
    centre = J[n // 2, n // 2]
    ok = J < PENALTY
    i, k = np.unravel_index(np.argmin(J), J.shape)
    res.claims.append(C.claim(
        "sensitivity.alpha-K", "J of the chapter-3 two-area gains over α and K scaled by "
        f"{SCALE[0]:g}-{SCALE[1]:g} (both generators; OC1)", "not studied",
        f"J at the tuned gains {centre:.4g}; grid minimum {J[i, k]:.4g} at α x{scale[i]:.2f}, "
        f"K x{scale[k]:.2f}; stable at {int(ok.sum())}/{J.size} points; J over the stable "
        f"points {J[ok].min():.4g}-{J[ok].max():.4g}", "new result",
        ("the tuned point is the grid's minimum" if (i, k) == (n // 2, n // 2) else
         f"the tuned point is {centre / J[i, k]:.2f} times the grid's minimum"), READINGS))
    res.figures += _heat_map(out, scale, scale, J)
    A, K = np.meshgrid(scale, scale, indexing="ij")
    res.tables.append(C.write_csv(out / "grid.csv", [
        {"alpha_scale": float(a), "K_scale": float(b), "J": float(j), "status": str(st)}
        for a, b, j, st in zip(A.ravel(), K.ravel(), run.J, run.result.status)]))
    return res


def _heat_map(out: Path, sa: np.ndarray, sk: np.ndarray, J: np.ndarray) -> list[Path]:
    from synergrid.analysis.objectives import PENALTY
    from synergrid.studies.figures import new_figure

    fig = new_figure(1, "Sensitivity of J (eq 3.76) to the synergetic gains, two-area OC1 "
                     "(white: lost synchronism)", width=7, height=5)
    ax = fig.axes[0]
    shown = np.where(J < PENALTY, np.log10(J), np.nan)
    mesh = ax.pcolormesh(sk, sa, shown, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="log10 J")
    ax.plot([1.0], [1.0], marker="x", color="red", markersize=10, label="tuned gains")
    ax.set_xlabel("K / K_tuned")
    ax.set_ylabel("α / α_tuned")
    ax.legend(fontsize=8)
    return save_both(fig, out / "sensitivity")


__all__ = ["run", "describe", "STUDIES", "scenarios", "seed_gains", "sensitivity_grid",
           "sensitivity_run",
           "TUNING_SCENARIOS"]
