"""Chapter 5: Q-learning re-tuning of the synergetic controllers on the two-area system.

Three cases of docs/theory.md §9.1 on the built-in ``kundur`` case:

- ``"oc1"``: operating condition 1 (both 13-101 circuits); fault on 3-101 at bus 3 at
  0.1 s, line removed 0.19 s, reclosed 0.24 s (Figs 5.2-5.6);
- ``"oc2-I"``: operating condition 2 (one 13-101 circuit out before the fault, power flow
  solved on that network); cleared 0.23 s, reclosed 0.26 s (Figs 5.7-5.9);
- ``"oc2-II"``: the same, cleared 0.26 s and not reclosed (Figs 5.10-5.13).

Each runs four configurations on two plants, the one-axis model with x_q (docs/control.md
M6, the default of the demo) and the case file's two-axis model: exciter only, the
GA-tuned PSS (the case's ``pss_con``), the synergetic controllers of Table 5.2 with fixed
gains, and the same with one literal supervisor agent per controller
(:func:`synergrid.learning.run_supervised` with its defaults, online from a zero table).
The controllers are the demo's (variant A, output mode B, sigma = +1 with the literal
adaptation law).  Every run is integrated by :data:`METHOD`, radau at its default
tolerances, with rows every :data:`~.demo.DT` (the plotted traces; ITAE and J are the
method's own integrals, docs/theory.md eq (13.11)): on OC1 its ITAE is within 1.1e-4 of
the converged value, where RK4 at the former step of the synergetic runs
(:data:`~.demo.SYNERGETIC_DT`) is 2.9e-3 from it (docs/theory.md §13.6).  :func:`run`
returns the claims with verdicts, the figures (titled with the dissertation's figure
numbers) and the tables.

Every claim is also judged under the other readings (its ``under``, the report's readings
matrix): each clearing reading of the scenario
(:data:`synergrid.studies.readings.CHAPTER5`: on OC2 the near end opened at 0.15 s, PST's,
or 0.12, 0.17 s), each with the synergetic controllers under every controller reading
(:data:`synergrid.studies.readings.VARIANTS`: σ = -1, M3; mode B's output limits, M12),
and R4 + R7, the R4 supervisor's Q-tables carried over :data:`R7_EPISODES` episodes (the
run scored is the last episode), on the default clearing.  Where the fixed Table 5.2 gains
lose synchronism (default readings), the same controllers run once more with Γ = 0, and
the claims' reasons say whether the adaptive estimates are what loses it.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synergrid._io import write_csv
from synergrid.errors import SynergridError
from synergrid.learning.plant import PLANTS, table52_controllers
from synergrid.studies import describe as D
from synergrid.studies import readings as RD
from synergrid.studies.demo import DT, PLOT_POINTS, SYNERGETIC_DT
from synergrid.studies.reproduce.result import StudyResult, claim, under

#: scenario -> (scenario file of examples/scenarios, operating condition 2?): the default
#: clearing reading of each (:data:`synergrid.studies.readings.CHAPTER5`, which lists the
#: others: the near end opened at 0.12, 0.15 or 0.17 s on OC2).
SCENARIOS = {name: (clearings[0].file, name != "oc1")
             for name, clearings in RD.CHAPTER5.items()}
#: The dissertation's figure numbers of each scenario's plots (None: it has no such figure).
FIGURE_NUMBERS = {
    "oc1": {"delta31": "5.2", "delta41": "5.3", "tie": "5.4", "lam": "5.5", "K": "5.6"},
    "oc2-I": {"K": "5.7", "delta31": "5.8", "delta41": "5.9", "tie": None, "lam": None},
    "oc2-II": {"delta31": "5.10", "delta41": "5.11", "lam": "5.12", "K": "5.13", "tie": None},
}
#: Configurations, in table order.
CONFIGURATIONS = ("exciter only", "PSS (GA-tuned)", "synergetic, Table 5.2 fixed",
                  "synergetic + RL (literal)", "synergetic + RL (z on system base, R4)")
#: The supervisor of each RL configuration: the literal one, and the R4 alternative (the
#: action step z = |dP_e| on the system base, 9 times the machine-base value here) as a
#: diagnostic of why the literal gains hardly move.
SUPERVISORS = {CONFIGURATIONS[3]: {}, CONFIGURATIONS[4]: {"z_base": "system"}}
#: The plotted tie line: circuit 1 of 101-13, measured at bus 101.
TIE_LINE = (101, 13, 1)
#: Controlled generators (the agents' machines).
CONTROLLED = (2, 3)
#: Open points the RL results depend on (docs/learning.md, docs/control.md).
RL_READINGS = ["R1", "R2", "R3", "R4", "R6", "R7", "R8", "R9", "M3", "M5", "M6"]
#: The integrator of every run of the chapter-5 studies (rows every :data:`~.demo.DT`).
METHOD = "radau"
#: The requested step of every run (s): radau's row spacing (it takes steps of its own).
STEP = DT
# ``quick`` changes nothing in these studies (measured against the full run of all three,
# with RK4): a 4 s horizon hid the PSS losses at 3.9-8.6 s under the OC2 near-end readings,
# synergetic losses at 6.2-9.8 s and Fig 5.13's K range over 20 s (52 verdicts under other
# readings changed); over 20 s at 2e-4 s, four times RK4's former step of the synergetic
# runs, the R4 supervisor's runs still moved two (R4 + R7 on OC1: RL ITAE 48.08 against
# fixed 49.08 at 2e-4 s, 50.14 against 49.91 at 5e-5 s; OC2-II one-axis, near end 0.15 s,
# the PSS limits: RL 1.1 % below the fixed gains against 0.9 %, across the 1 % of
# NEGLIGIBLE).
#: R7: the episodes the Q-tables are carried over in that reading (the last one is scored).
R7_EPISODES = 12
#: The box of the supervisor's gains (R3's clamp, the rl1a bounds): [0.7, 1.3] x nominal.
BOX = (0.7, 1.3)
#: The PSO of the ceiling: (particles, iterations), its seed, and the integrator and step
#: it searches with, RK4 at 2e-4 s (the best gains are then scored by :data:`METHOD`):
#: radau is slower there, since particles that lose synchronism make it take thousands
#: of rejected and forced steps before the loss (docs/theory.md §13.3; OC2-II with a
#: radau search, load 8: the study took 864 s, of which its runs 368 s).
CEILING_BUDGET, CEILING_SEED, CEILING_METHOD, CEILING_DT = (6, 5), 1, "rk4", 2e-4
#: The range of K2, K3 read from the dissertation's Fig 5.13 data (docs/theory.md §9.3).
FIG513_K_RANGE = (0.4, 1.0)


def _integrator(step: float = STEP):
    """The integrator of the study's runs: :data:`METHOD` with rows ``step`` apart, or the
    one ``reproduce --method`` imposes (:func:`synergrid.tuning.objective.chosen`; an
    explicit one at :data:`~synergrid.studies.demo.SYNERGETIC_DT`, the step at which rk4
    follows the synergetic loop)."""
    from synergrid.tuning.objective import chosen

    return chosen(METHOD, step, explicit_dt=SYNERGETIC_DT)


@dataclass
class Chapter5Run:
    """One configuration on one plant: status, indices and the plotted traces."""

    plant: str
    label: str
    status: str
    t_lost: float
    itae: float
    J_376: float
    seconds: float
    traces: dict[str, np.ndarray] = field(default_factory=dict)
    supervised: object = None

    @property
    def ok(self) -> bool:
        return self.status == "completed"


@dataclass
class Chapter5Study(StudyResult):
    """What :func:`run` produced: the studies' result (``study`` is the scenario key;
    claims, figures and tables as Paths, the description) with every run (``runs``)."""

    runs: list[Chapter5Run] = field(default_factory=list)

    def table(self) -> list[dict]:
        """One row per plant and configuration."""
        return _index_rows(self.runs)

    def text(self) -> str:
        lines = [f"chapter 5, {self.study}"]
        for row in self.table():
            lines.append(f"  {row['plant']:<9} {row['configuration']:<28} "
                         f"ITAE {row['ITAE_5.34']:>11.5g}  J {row['J_3.76']:>10.4g}  "
                         f"{row['status']}" + (f" at {row['t_lost_s']:.3g} s"
                                               if row['status'] != 'completed' else ""))
        for c in self.claims:
            lines.append(f"  [{c['verdict']}] {c['claim']}: {c['ours']}")
        return "\n".join(lines)


def _index_rows(runs: list[Chapter5Run]) -> list[dict]:
    return [{"plant": r.plant, "configuration": r.label, "status": r.status,
             "t_lost_s": r.t_lost, "ITAE_5.34": r.itae, "J_3.76": r.J_376,
             "seconds": r.seconds} for r in runs]


def describe(scenario: str, quick: bool = False) -> D.Description:
    """What :func:`run` runs for ``scenario``: the operating condition's case on both
    plants, the scenario and its steps, and the configurations."""
    from synergrid.learning.plant import operating_condition

    oc, sc = _scenario(scenario)
    case = operating_condition(oc, with_pss=True)
    run = _integrator()
    return D.Description(
        D.system([case], PLANTS),
        f"{D.scenario(sc.with_dt(run.dt), run.method, run.rtol)}, every configuration",
        D.configurations((label, *_setup(case, label)) for label in CONFIGURATIONS)
        + "; one Q-learning supervisor agent per controller (SupervisorConfig) in " + ", ".join(
            f"{label} ({', '.join(f'{k} = {v}' for k, v in options.items()) or 'defaults'})"
            for label, options in SUPERVISORS.items()))


def _setup(case, label: str) -> tuple:
    """(case run, controllers) of configuration ``label``: the PSS configuration keeps
    the case's ``pss_con``, the synergetic ones attach the Table 5.2 controllers."""
    bare = case.copy()
    bare.tables.pop("pss_con", None)
    synergetic = label.startswith("synergetic")
    return (case if label.startswith("PSS") else bare,
            table52_controllers() if synergetic else ())


def distribution(name: str, *, t_end: float = 20.0, dt: float = SYNERGETIC_DT):
    """The environments' :class:`~synergrid.envs.ScenarioDistribution` that gives this
    study's scenario ``name`` in every episode (cut at ``t_end``; step ``dt``)."""
    from synergrid.envs.core import ScenarioDistribution

    oc, scenario = _scenario(name)
    scenario = scenario.until(t_end) if t_end < scenario.t_end else scenario
    return ScenarioDistribution(scenarios=((oc, scenario.with_dt(dt)),), t_end=t_end, dt=dt)


def _scenario(name: str, clearing: int = 0):
    """(operating condition, Scenario) of study ``name`` under its clearing reading
    number ``clearing`` (0: the default), from examples/scenarios/ (20 s, with or without
    ``quick``)."""
    from synergrid.simulate import load_scenario
    from synergrid.studies.demo import scenario_path

    if name not in SCENARIOS:
        raise SynergridError(f"unknown chapter-5 scenario {name!r}; one of "
                             f"{', '.join(SCENARIOS)}")
    oc2 = SCENARIOS[name][1]
    sc = load_scenario(scenario_path(RD.CHAPTER5[name][clearing].file))
    return ("oc2" if oc2 else "oc1"), sc


def run(scenario: str, *, out_dir: Path, quick: bool = False,
        progress: bool = True) -> Chapter5Study:
    """Run chapter 5's ``scenario`` ("oc1", "oc2-I", "oc2-II"); write figures and tables
    to ``out_dir``.  ``quick`` changes nothing (the module's note above
    :data:`R7_EPISODES` says why): verdicts depend on the 20 s horizon and on the
    accuracy of the supervised runs."""
    from synergrid.learning.plant import operating_condition

    oc = _scenario(scenario)[0]
    case = operating_condition(oc, with_pss=True)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    step = STEP
    jobs = _reading_jobs(scenario)
    bar = _bar(progress, len({k for _, job, _ in jobs for k in job}), scenario)
    done: dict[tuple, Chapter5Run] = {}
    sets = []
    for text, job, part in jobs:
        runs = []
        for key in job:
            if key not in done:
                clearing, plant, label, variant, episodes = key
                done[key] = _run_one(case, _scenario(scenario, clearing)[1], plant,
                                     label, step, variant=variant, episodes=episodes)
                if bar is not None:
                    bar.update(1)
            runs.append(done[key])
        sets.append((text, runs, part))
    runs = sets[0][1]
    gamma0 = {plant: _run_one(case, _scenario(scenario)[1], plant, CONFIGURATIONS[2], step,
                              adaptive=False)
              for plant in PLANTS if not _find(runs, plant, CONFIGURATIONS[2]).ok}
    ceilings = {plant: ceiling(case, _scenario(scenario)[1], plant, step,
                               _find(runs, plant, CONFIGURATIONS[2]))
                for plant in PLANTS}
    if bar is not None:
        bar.close()
        bar = None
    claims = _claims(scenario, runs, gamma0)
    for text, other, part in sets:
        by_id = {c["id"]: c for c in _claims(scenario, other)}
        for c in claims:
            if part in c["id"]:
                c.setdefault("under", []).append(under(text, by_id[c["id"]]["verdict"],
                                                       by_id[c["id"]]["ours"]))
    claims = _with_ceiling(claims, ceilings, runs)
    claims += [_ceiling_claim(scenario, plant, c, runs) for plant, c in ceilings.items()]
    return Chapter5Study(scenario, claims=claims, figures=_figures(scenario, runs, out),
                         tables=_tables(scenario, runs, claims, out)
                         + [_readings_table(scenario, done, out),
                            write_csv(out / f"{scenario}_ceiling.csv",
                                      [{"plant": p, **c.row()} for p, c in ceilings.items()])],
                         runs=runs,
                         **describe(scenario, quick)._asdict())


@dataclass
class Ceiling:
    """The most any supervisor of (λ, K) can gain on a scenario: the best fixed gains in
    :data:`BOX` (the PSO's), their ITAE at the study's step against the Table 5.2 gains'."""

    gains: dict[str, float]
    itae_best: float
    itae_fixed: float
    best_ok: bool
    fixed_ok: bool
    evaluations: int

    @property
    def ok(self) -> bool:
        """Whether both the Table 5.2 gains and the best gains keep synchronism."""
        return self.best_ok and self.fixed_ok

    @property
    def gain(self) -> float:
        """1 - ITAE(best) / ITAE(Table 5.2): the ceiling of a supervisor's relative gain."""
        return 1.0 - self.itae_best / self.itae_fixed

    def fraction(self, itae_rl: float) -> float:
        """A supervisor's relative gain as a fraction of the ceiling."""
        return (1.0 - itae_rl / self.itae_fixed) / self.gain if self.gain > 0 else float("nan")

    def row(self) -> dict:
        return {**self.gains, "ITAE_best": self.itae_best, "ITAE_table52": self.itae_fixed,
                "ceiling_gain": self.gain, "best_completed": self.best_ok,
                "table52_completed": self.fixed_ok,
                "evaluations": self.evaluations}


def ceiling(case, scenario, plant: str, step: float, fixed: Chapter5Run) -> Ceiling:
    """The best fixed (λ, K) of both controllers inside :data:`BOX` x the Table 5.2
    gains, found by the appendix-E PSO (:data:`CEILING_BUDGET`) on the ITAE (5.34) the
    study scores (machines 2 and 3, dP_e on the machine base, the scenario's horizon),
    searched by :data:`CEILING_METHOD` at :data:`CEILING_DT` and scored, with the Table 5.2
    gains as the swarm's first particle's competitor, by :data:`METHOD` at ``step``: the
    most any supervisor that
    moves λ and K within the box can gain, since a fixed point of the box is one policy
    it can follow."""
    from synergrid.analysis.objectives import itae
    from synergrid.learning.plant import machine_models
    from synergrid.tuning import pso
    from synergrid.tuning.objective import ParameterSpace, SimulationObjective, chosen

    bare, controllers = _setup(case, CONFIGURATIONS[2])
    space = ParameterSpace({f"{c.key}.{g}": (BOX[0] * getattr(c, g), BOX[1] * getattr(c, g))
                            for c in controllers for g in ("alpha", "K")})

    def objective(run):
        return SimulationObjective(bare, scenario, space, "itae",
                                   {"machines": list(CONTROLLED), "case": case},
                                   controllers=controllers, models=machine_models(case, plant),
                                   dt=run.dt, method=run.method, rtol=run.rtol)

    particles, iterations = CEILING_BUDGET
    res = pso(objective(chosen(CEILING_METHOD, CEILING_DT, own=True)), space.bounds,
              particles=particles, tmax=iterations, seed=CEILING_SEED, progress=False,
              names=space.names)
    best = objective(_integrator(step)).simulate(np.asarray(res.x, dtype=float)[None])
    J = float(itae(best, t_final=None, machines=list(CONTROLLED), case=case)[0])
    ok = bool(best.status[0].ok)
    if fixed.ok and not (ok and J < fixed.itae):    # the Table 5.2 gains are in the box too
        J, ok = fixed.itae, True
    return Ceiling(space.as_dict(res.x), J, fixed.itae, ok, fixed.ok, int(res.nfev))


def _ceiling_claim(scenario: str, plant: str, c: Ceiling, runs: list[Chapter5Run]) -> dict:
    """The ceiling of the supervisor's gain and the literal and R4 supervisors' gains as
    fractions of it."""
    rl = {label: _find(runs, plant, label) for label in SUPERVISORS}
    if not c.fixed_ok:
        found = (f"the best gains the PSO found in the box keep it (ITAE {c.itae_best:.4g})"
                 if c.best_ok else "the best gains the PSO found in the box lose it too")
        return claim(f"{scenario}.ceiling.{plant}", f"the most a supervisor of (λ, K) in "
                     f"{BOX[0]:g}-{BOX[1]:g} x nominal can gain ({plant})", None,
                     f"the Table 5.2 gains lose synchronism; {found}", "new result",
                     "fixed gains in the box keep synchronism, so a supervisor could"
                     if c.best_ok else "the PSO found no fixed gains in the box that keep "
                     "synchronism, so a supervisor of (λ, K) alone is unlikely to",
                     ["R3", "M3", "M6"])
    parts = [f"best fixed gains in the box ITAE {c.itae_best:.5g} against Table 5.2's "
             f"{c.itae_fixed:.5g}: a ceiling of {100 * c.gain:.3g} %"]
    for label, r in rl.items():
        if r.ok:
            parts.append(f"{label}: {100 * (1 - r.itae / c.itae_fixed):+.3g} %, "
                         f"{c.fraction(r.itae):.2g} of the ceiling")
        else:
            parts.append(f"{label}: {_describe(r)}")
    gains = ", ".join(f"{k} {v:.4g}" for k, v in c.gains.items())
    return claim(f"{scenario}.ceiling.{plant}", f"the most a supervisor of (λ, K) in "
                 f"{BOX[0]:g}-{BOX[1]:g} x nominal can gain, and the supervisors' share of "
                 f"it ({plant})", None, "; ".join(parts), "new result",
                 f"the PSO ({CEILING_BUDGET[0]} particles x {CEILING_BUDGET[1]} iterations, "
                 f"{c.evaluations} runs, {CEILING_METHOD} at {CEILING_DT:g} s) on the study's "
                 "ITAE (5.34); "
                 f"the best point scored at the study's step; its gains {gains}",
                 ["R3", "M3", "M6"])


def _with_ceiling(claims: list[dict], ceilings: dict[str, Ceiling],
                  runs: list[Chapter5Run]) -> list[dict]:
    """The RL-beats-fixed claims with the ceiling in their reason: how much of the most
    any supervisor could gain this one gains."""
    for c in claims:
        if ".rl_vs_fixed." not in c["id"] or c["verdict"] == "reproduced":
            continue
        plant = next(p for p in PLANTS if f".{p}" in c["id"])
        label = CONFIGURATIONS[4] if c["id"].endswith("z_system") else CONFIGURATIONS[3]
        r, top = _find(runs, plant, label), ceilings[plant]
        if r.ok and top.ok:
            c["reason"] += (f"; the best fixed gains in the {BOX[0]:g}-{BOX[1]:g} box gain "
                            f"{100 * top.gain:.3g} % (the ceiling of any supervisor of λ, K), "
                            f"this one {top.fraction(r.itae):.2g} of it")
    return claims


def _reading_jobs(scenario: str) -> list[tuple[str, list[tuple], str]]:
    """(combination text, run keys, claim-id part) of every combination of readings the
    claims are judged under, the default first; a combination judges the claims whose id
    contains the id part.  A run key is (clearing index, plant, configuration, controller
    reading, episodes); runs shared by several combinations (the PSS under every
    controller reading) are keys they share."""
    clearings = RD.CHAPTER5[scenario]
    jobs = []
    for i, clearing in enumerate(clearings):
        for v in RD.VARIANTS:
            keys = [(i, plant, label, v if label.startswith("synergetic") else RD.VARIANTS[0], 1)
                    for plant in PLANTS for label in CONFIGURATIONS]
            jobs.append((f"{RD.combination(clearing=clearing.text)}; {v.text}; "
                         f"{RD.combination(R7='from zero (default)')}", keys, ""))
    trained = [(0, plant, label, RD.VARIANTS[0], R7_EPISODES if label == CONFIGURATIONS[4] else 1)
               for plant in PLANTS for label in CONFIGURATIONS]
    jobs.append((f"{RD.combination(clearing=clearings[0].text)}; {RD.VARIANTS[0].text}; "
                 f"{RD.combination(R7=f'Q-tables carried over {R7_EPISODES} episodes')}",
                 trained, "z_system"))
    return jobs


def _run_one(case, scenario, plant: str, label: str, synergetic_dt: float = STEP, *,
             variant: RD.Variant = RD.VARIANTS[0], episodes: int = 1,
             adaptive: bool = True) -> Chapter5Run:
    """Configuration ``label`` on ``plant``; its synergetic controllers under the
    controller reading ``variant`` (σ, M3; the output limit, M12, the case's PSS limits
    taken from ``case``'s ``pss_con``), with their adaptation off (Γ = 0) unless
    ``adaptive``; an RL configuration's Q-tables carried over ``episodes`` runs (R7; the
    last is the one scored)."""
    from synergrid.analysis.objectives import ise, itae
    from synergrid.control import with_case_limits
    from synergrid.dynamics import build
    from synergrid.learning import SupervisorConfig, run_supervised
    from synergrid.learning.plant import machine_models
    from synergrid.learning.training import train
    from synergrid.simulate import simulate

    started = time.perf_counter()
    case_run, controllers = _setup(case, label)
    off = {} if adaptive else {"gamma1": 0.0, "gamma2": 0.0}
    controllers = with_case_limits(tuple(
        dataclasses.replace(c, sigma=variant.sigma, output_limit=variant.output_limit, **off)
        for c in controllers), case)
    system = build(case_run, models=machine_models(case, plant), controllers=controllers)
    run = _integrator(synergetic_dt if controllers else STEP)
    sc = scenario.with_dt(run.dt)
    supervised = None
    if label in SUPERVISORS:
        config = SupervisorConfig(**SUPERVISORS[label])
        supervised = run_supervised(system, sc, method=run.method, rtol=run.rtol,
                                    progress=False, config=config) if episodes == 1 else \
            train(system, sc, episodes=episodes, config=config, method=run.method,
                  rtol=run.rtol).last
        result = supervised.result
    else:
        result = simulate(system, sc, method=run.method, rtol=run.rtol, progress=False)
    status = result.status[0]
    traces = _traces(result, case, scenario, supervised)
    return Chapter5Run(plant=plant, label=label, status=status.kind,
                       t_lost=float("nan") if status.ok else float(status.t),
                       itae=float(itae(result, t_final=None, machines=list(CONTROLLED),
                                       case=case)[0]),
                       J_376=float(ise(result, t_final=None, reference=None)[0]),
                       seconds=time.perf_counter() - started, traces=traces,
                       supervised=None if supervised is None else _summary(supervised))


def _traces(result, case, scenario, supervised) -> dict[str, np.ndarray]:
    """The plotted signals, thinned to about PLOT_POINTS points."""
    from synergrid.analysis.objectives import tie_line_power

    k = slice(None, None, max(1, result.t.size // PLOT_POINTS))
    d = result.delta[k, 0]
    i1, i3, i4 = (result.machine_index(n) for n in (1, 3, 4))
    tie = tie_line_power(result, case, (TIE_LINE,), scenario)[k, 0] * case.basmva
    traces = {"t": result.t[k], "delta31": np.degrees(d[:, i3] - d[:, i1]),
              "delta41": np.degrees(d[:, i4] - d[:, i1]), "tie": tie - tie[0]}
    if supervised is not None:
        for gain in ("lam", "K"):
            t, v = supervised.gain_trace(gain)
            traces[f"{gain}_t"] = t
            for a, key in enumerate(supervised.agents):
                traces[f"{gain}_{key}"] = v[:, a]
    return traces


@dataclass
class _SupervisedSummary:
    """What the study keeps of a supervised run (its Result is dropped: 400 000 rows)."""

    agents: tuple
    t: np.ndarray
    J: np.ndarray
    action: np.ndarray
    lam: np.ndarray
    K: np.ndarray
    lam0: np.ndarray
    K0: np.ndarray
    final_q: np.ndarray
    excursions: list
    z: np.ndarray


def _summary(s) -> _SupervisedSummary:
    return _SupervisedSummary(agents=s.agents, t=s.t, J=s.J[:, 0], action=s.action[:, 0],
                              lam=s.lam[:, 0], K=s.K[:, 0], lam0=s.lam0[0], K0=s.K0[0],
                              final_q=s.final_q[0], excursions=s.excursions(),
                              z=_steps(s))


def _steps(s) -> np.ndarray:
    """(n, agents) |dP_e| at the samples where an agent moved a gain (NaN elsewhere)."""
    lam = np.concatenate([s.lam0[None, 0], s.lam[:, 0]])
    K = np.concatenate([s.K0[None, 0], s.K[:, 0]])
    step = np.maximum(np.abs(np.diff(lam, axis=0)), np.abs(np.diff(K, axis=0)))
    return np.where(step > 0, step, np.nan)


def _find(runs, plant: str, label: str) -> Chapter5Run:
    return next(r for r in runs if r.plant == plant and r.label == label)


def _describe(r: Chapter5Run) -> str:
    return f"ITAE {r.itae:.4g}" if r.ok else f"loses synchronism at {r.t_lost:.3g} s"


def _better(a: Chapter5Run, b: Chapter5Run) -> bool | None:
    """Whether a beats b on ITAE (5.34); None when neither completes."""
    if a.ok and b.ok:
        return a.itae < b.itae
    if a.ok != b.ok:
        return a.ok
    return None


def _claims(scenario: str, runs: list[Chapter5Run],
            gamma0: dict[str, Chapter5Run] | None = None) -> list[dict]:
    """The claims of ``scenario`` from its runs; ``gamma0`` (plant -> run): the Table 5.2
    controllers with Γ = 0 where their adaptive run is lost, for the reasons."""
    claims = []
    fixed, pss = CONFIGURATIONS[2], CONFIGURATIONS[1]
    for plant in PLANTS:
        r_fix, r_pss = _find(runs, plant, fixed), _find(runs, plant, pss)
        if scenario == "oc2-II":
            claims.append({"id": f"{scenario}.pss_unstable.{plant}",
                           "claim": f"the GA-tuned PSS loses synchronism ({plant})",
                           "dissertation": "the fixed PSS could not stabilize the system",
                           "ours": f"PSS {_describe(r_pss)}",
                           "verdict": "reproduced" if not r_pss.ok else "differs",
                           "reason": "" if not r_pss.ok else
                           "the PSS keeps synchronism on this plant", "readings": ["M6", "M8"]})
        for label, options in SUPERVISORS.items():
            r_rl = _find(runs, plant, label)
            tag = "" if not options else ".z_system"
            readings = RL_READINGS + ([] if not options else ["R4 (system base)"])
            for other, what, text in ((r_fix, "rl_vs_fixed", "fixed Table 5.2 gains"),
                                      (r_pss, "rl_vs_pss", "the GA-tuned PSS")):
                verdict, reason = _compare(r_rl, other, r_fix, text,
                                           (gamma0 or {}).get(plant))
                claims.append({"id": f"{scenario}.{what}.{plant}{tag}",
                               "claim": f"RL-tuned synergetic control beats {text} ({plant}, "
                                        f"{label})",
                               "dissertation": "better in every scenario (Figs 5.2-5.13, text)",
                               "ours": f"RL {_describe(r_rl)}; {text} {_describe(other)}",
                               "verdict": verdict, "reason": reason,
                               "readings": readings + (["PSS"] if what == "rl_vs_pss" else [])})
            if scenario == "oc2-II":
                claims.append(_k_range_claim(scenario, plant, label, tag, r_rl, readings))
    return claims


def _moved(r: Chapter5Run) -> float:
    """The largest relative move of K of any agent of an RL run."""
    s = r.supervised
    return float(np.nanmax(np.abs(s.K / s.K0 - 1.0))) if s.K.size else 0.0


#: A relative ITAE difference below which RL and the fixed gains count as equal.
NEGLIGIBLE = 0.01


def _compare(r_rl: Chapter5Run, other: Chapter5Run, r_fix: Chapter5Run,
             text: str, g0: Chapter5Run | None = None) -> tuple[str, str]:
    """Verdict and reason of "RL beats ``other``" on ITAE (5.34); ``g0``: the fixed gains
    with Γ = 0, run where ``r_fix`` is lost, which says whether the estimates lose it."""
    won = _better(r_rl, other)
    rel = 100 * _moved(r_rl)
    if won is None:
        reason = (f"both lose synchronism on this plant (RL at {r_rl.t_lost:.3g} s, {text} "
                  f"at {other.t_lost:.3g} s)")
        if not r_fix.ok:
            reason += ("; the fixed-gain synergetic run loses it too, so the supervisor is not "
                       "the cause" + _adaptation_note(g0))
        return "differs", reason
    if other is r_fix and r_rl.ok and r_fix.ok and \
            abs(1.0 - r_rl.itae / r_fix.itae) < NEGLIGIBLE:
        # a change this small flips sign with the step and horizon (quick vs full runs):
        # it neither confirms nor refutes "RL is better", so it does not reproduce the claim
        change = 100 * (r_rl.itae / r_fix.itae - 1.0)
        return ("differs",
                f"RL and the fixed gains are within {100 * NEGLIGIBLE:g} % (ITAE {change:+.2g} "
                f"%): the agents move K by at most {rel:.2g} % of nominal, because each step "
                "is |dP_e| at the sample instant")
    if won:
        return "reproduced", ""
    if r_rl.ok:
        return "differs", (f"RL does not improve on {text} here; the agents move K by at most "
                           f"{rel:.2g} % of nominal")
    reason = f"the RL run loses synchronism at {r_rl.t_lost:.3g} s"
    if not r_fix.ok:
        reason += (f", as the fixed gains do at {r_fix.t_lost:.3g} s (the Table 5.2 "
                   "synergetic controllers lose this case on this plant" +
                   _adaptation_note(g0) + ")")
    return "differs", reason


def _adaptation_note(g0: Chapter5Run | None) -> str:
    """What the run with Γ = 0 measured: whether the adaptive estimates lose the case."""
    if g0 is None:
        return ""
    if g0.ok:
        return (f"; with Γ = 0 the same controllers complete (ITAE {g0.itae:.4g}), so the "
                "adaptive estimates, wound up during the fault, are what loses it")
    return (f"; with Γ = 0 they lose it too, at {g0.t_lost:.3g} s, so the estimates are not "
            "the cause")


def _k_range_claim(scenario, plant, label, tag, r_rl, readings) -> dict:
    s = r_rl.supervised
    lo, hi = (float(np.nanmin(s.K)), float(np.nanmax(s.K))) if s.K.size else (np.nan,) * 2
    inside = FIG513_K_RANGE[0] - 0.02 <= lo and hi <= FIG513_K_RANGE[1] + 0.02
    wide = hi - lo > 0.5 * (FIG513_K_RANGE[1] - FIG513_K_RANGE[0])
    verdict = "reproduced" if inside and wide and r_rl.ok else \
        "reproduced in order only" if inside and r_rl.ok else "differs"
    if verdict == "reproduced":
        reason = ""
    elif not r_rl.ok:
        reason = f"the run loses synchronism at {r_rl.t_lost:.3g} s"
    else:
        reason = (f"K moves by at most {100 * _moved(r_rl):.2g} % of nominal: each action "
                  "steps a gain by |dP_e| at the sample instant, which is small once the "
                  "first swing has passed")
    return {"id": f"{scenario}.k_range.{plant}{tag}",
            "claim": f"K2, K3 stay between about 0.4 and 1 over 20 s ({plant}, {label})",
            "dissertation": "0.4 <= K <= 1 (Fig 5.13 data; bounds 0.405, 0.918)",
            "ours": f"K in [{lo:.3g}, {hi:.3g}]", "verdict": verdict, "reason": reason,
            "readings": readings}


def _figures(scenario: str, runs: list[Chapter5Run], out: Path) -> list[Path]:
    from synergrid.studies.figures import new_figure, save_figure

    numbers = FIGURE_NUMBERS[scenario]
    files = []
    for plant in PLANTS:
        mine = [r for r in runs if r.plant == plant]
        for sig, unit in (("delta31", "deg"), ("delta41", "deg"), ("tie", "MW")):
            fig = new_figure(1, _title(numbers.get(sig), _NAMES[sig], scenario, plant))
            ax = fig.axes[0]
            for r in mine:
                ax.plot(r.traces["t"], r.traces[sig], linewidth=1.0, label=r.label)
            ax.set_ylabel(f"{_NAMES[sig]} ({unit})")
            files += _save(fig, out / f"{scenario}_{plant}_{sig}", save_figure)
        for gain, label in (("lam", "lambda"), ("K", "K")):
            fig = new_figure(1, _title(numbers.get(gain), f"{label}2, {label}3 of the RL agents",
                                       scenario, plant))
            ax = fig.axes[0]
            for config, style in zip(SUPERVISORS, ("-", "--")):
                rl = _find(runs, plant, config)
                for key in rl.supervised.agents:
                    ax.step(rl.traces[f"{gain}_t"], rl.traces[f"{gain}_{key}"], where="post",
                            linestyle=style, linewidth=1.0, label=f"{label} ({key}), {config}")
            ax.set_ylabel(label)
            files += _save(fig, out / f"{scenario}_{plant}_{gain}", save_figure)
    return files


_NAMES = {"delta31": "relative angle delta31", "delta41": "relative angle delta41",
          "tie": "tie-line power deviation, 101-13 circuit 1"}


def _title(number: str | None, what: str, scenario: str, plant: str) -> str:
    head = f"Fig {number}: " if number else "(no dissertation figure) "
    return f"{head}{what}, {scenario}, {plant.replace('_', '-')} plant"


def _save(fig, stem: Path, save) -> list[Path]:
    for ax in fig.axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.axes[-1].set_xlabel("time (s)")
    return [save(fig, stem.with_suffix(".png")), save(fig, stem.with_suffix(".svg"))]


def _tables(scenario: str, runs: list[Chapter5Run], claims: list[dict], out: Path) -> list[Path]:
    files = [write_csv(out / f"{scenario}_indices.csv", _index_rows(runs)),
             write_csv(out / f"{scenario}_claims.csv",
                        [{**c, "readings": " ".join(c["readings"])} for c in claims])]
    rows = []
    for r in runs:
        tr = r.traces
        for j, t in enumerate(tr["t"]):
            rows.append({"plant": r.plant, "configuration": r.label, "t": t,
                         "delta31_deg": tr["delta31"][j], "delta41_deg": tr["delta41"][j],
                         "tie_MW": tr["tie"][j]})
    files.append(write_csv(out / f"{scenario}_traces.csv", rows))
    learned = [(r, r.supervised) for r in runs if r.supervised is not None]
    rows = [{"plant": r.plant, "configuration": r.label, "t": t, "agent": key, "J": s.J[k, a],
             "action": int(s.action[k, a]), "lam": s.lam[k, a], "K": s.K[k, a],
             "lam_rel": s.lam[k, a] / s.lam0[a], "K_rel": s.K[k, a] / s.K0[a]}
            for r, s in learned for k, t in enumerate(s.t) for a, key in enumerate(s.agents)]
    files.append(write_csv(out / f"{scenario}_rl_samples.csv", rows))
    rows = [{"plant": r.plant, "configuration": r.label, "agent": key, "state": i + 1,
             **{f"a{j + 1}": s.final_q[a, i, j] for j in range(6)}}
            for r, s in learned for a, key in enumerate(s.agents)
            for i in range(s.final_q.shape[1])]
    files.append(write_csv(out / f"{scenario}_q_tables.csv", rows))
    return files


def _readings_table(scenario: str, done: dict, out: Path) -> Path:
    """Every run of every combination of readings: its clearing file, plant,
    configuration, σ, episodes, status and indices."""
    return write_csv(out / f"{scenario}_readings.csv", [
        {"clearing": RD.CHAPTER5[scenario][i].file, "sigma": v.sigma,
         "output_limit": v.output_limit, "episodes": episodes, **row}
        for (i, _, _, v, episodes), r in done.items() for row in _index_rows([r])])


def _bar(progress: bool, total: int, scenario: str):
    if not progress:
        return None
    import sys

    from tqdm import tqdm
    return tqdm(total=total, unit="run", file=sys.stderr, leave=False, desc=f"chapter 5 {scenario}")


__all__ = ["run", "describe", "distribution", "Chapter5Study", "Chapter5Run", "SCENARIOS",
           "FIGURE_NUMBERS", "CONFIGURATIONS"]
