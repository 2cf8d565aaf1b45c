"""The robust adaptive synergetic controller against the exciter alone, the PSS and the
faithful synergetic controller, on every system of the dissertation (issue 17, Targets).

The robust variant (:class:`~synergrid.control.RobustSynergeticExciterController`,
docs/theory.md §2.7) takes the faithful controllers' gains of each study unchanged (k_c
has no effect in it: in output mode B it asks the exciter for its field through K_A, R.12);
only its own seven constants (:data:`ROBUST_RANGES`: ``bound``, ``out_low``, ``out_high``,
``track``, ``v_fault``, ``q_damp``, ``q_time``) are new, and their defaults were tuned once
by the PSO on the comparisons' objective (eq 3.76) over :data:`TUNING` at once
(:func:`tune`), never per study.  Every run uses the objectives'
integrator and step (:data:`synergrid.tuning.objective.METHOD` at
:data:`~synergrid.tuning.objective.DT`, or the one ``reproduce --method`` imposes), the CCT
searches too (:func:`cct_integrator`).

Three kinds of row go into ``summary.csv`` (:data:`COLUMNS`), one per (study, plant,
scenario, controller):

- J (eq 3.76, own pre-fault angles, t_f = 10 s) and the outcome (completed or lost) on
  the scenarios of :data:`ENTRIES`: SMIB, SMIB+SVC, WSCC 9-bus, two-area cases I and II
  (every candidate definition), chapter 5's OC1, OC2-I, OC2-II, and the 50-machine fault;
- the critical clearing time of the main fault of smib, wscc9 and kundur
  (:data:`synergrid.studies.smallsignal.MAIN_FAULT`, line tripped), searched at the same
  step, and the damping ratio of the least-damped electromechanical mode (the inter-area
  mode on kundur) of the linearised closed loop.

:func:`targets` turns the rows into the issue's targets with verdicts.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from synergrid._io import write_csv
from synergrid.studies import comparison as C
from synergrid.studies.reproduce.result import StudyResult, shown_table
from synergrid.tuning.objective import DT, METHOD, chosen

#: summary.csv's columns.
COLUMNS = ("study", "plant", "scenario", "controller", "outcome", "J", "cct_ms", "damping")
#: The controllers of every row, in table order.
CONTROLLERS = ("exciter", "pss", "synergetic", "robust")
#: The robust variant's own constants, tuned once (:func:`tune`), with their PSO ranges.
ROBUST_RANGES = {"bound": (0.0, 20.0), "out_low": (0.02, 1.0), "out_high": (0.1, 1.0),
                 "track": (0.0, 1.0), "v_fault": (0.3, 0.95), "q_damp": (0.0, 20.0),
                 "q_time": (0.02, 1.0)}


@dataclass(frozen=True)
class Entry:
    """One scenario of the J comparison: its study, scenario label, case and scenario
    (``quick`` selects the study's quick horizon), the configurations by controller
    (``configs()``) and the objective's options."""

    study: str
    scenario: str
    case: Callable
    scenario_fn: Callable
    configs: Callable
    options: dict | None = None


def _smib():
    from synergrid.control import SynergeticExciterController
    from synergrid.studies.demo import SMIB_GAINS

    syn = SynergeticExciterController(machine=1, variant="B", output="B", **SMIB_GAINS)
    return {"exciter": C.Configuration("exciter only"), "pss": C.Configuration("PSS", pss=True),
            "synergetic": C.Configuration("synergetic", (syn,))}


def _wscc9():
    from synergrid.studies.smib_wscc9 import wscc9_configurations

    return {"exciter": C.Configuration("exciter only"), "pss": C.Configuration("PSS", pss=True),
            "synergetic": wscc9_configurations()["syn"]}


def _kundur(gains: str):
    from synergrid.control import SynergeticExciterController
    from synergrid.studies.demo import CHAPTER3_GAINS, CHAPTER5_GAINS

    table = CHAPTER3_GAINS if gains == "chapter 3" else CHAPTER5_GAINS
    syn = tuple(SynergeticExciterController(machine=m, variant="A", output="B", **g)
                for m, g in table.items())
    return {"exciter": C.Configuration("exciter only"),
            "pss": C.Configuration("PSS (GA-tuned)", pss=True),
            "synergetic": C.Configuration(f"synergetic ({gains})", syn)}


def _ieee50():
    from synergrid.studies.fifty_machine import configurations

    c = configurations()
    return {"exciter": c["exciter"], "pss": c["pss"], "synergetic": c["syn"]}


def _case(name: str):
    def load():
        from synergrid import cases
        from synergrid.learning.plant import oc2_case
        from synergrid.studies.demo import smib_case

        if name == "smib":
            return smib_case(svc=True)
        if name == "oc2":
            return oc2_case()
        return cases.load(name)
    return load


def _file(name: str, fault=None):
    def scenario(quick: bool):
        from synergrid.studies.smib_wscc9 import SMIB_FAULTS, WSCC9_FAULTS, _scenario
        from synergrid.studies.two_area import scenario as named

        if name in ("smib", "wscc9"):
            return _scenario(name, (SMIB_FAULTS if name == "smib" else WSCC9_FAULTS)[0])
        return named(name)
    return scenario


def _ieee50_scenario(quick: bool):
    from synergrid.studies.fifty_machine import scenario

    return scenario(quick)


def _entries() -> tuple[Entry, ...]:
    """Every scenario the targets name: the two-area case II and chapter 5's OC2 under
    every clearing reading of :mod:`synergrid.studies.readings`."""
    from synergrid.studies import readings

    def kundur(study, clearing, case, gains):
        return Entry(study, clearing.file + (" (ours)" if clearing.ours else ""),
                     _case(case), _file(clearing.file), lambda: _kundur(gains))

    return (
        Entry("c3-smib", "smib.toml (bus-2 end of circuit 1)", _case("smib"), _file("smib"),
              _smib),
        Entry("c4-smib-fault", "smib_svc.toml", _case("smib_svc"), _file("smib_svc"), _smib,
              {"svc_bus": 2}),
        Entry("c3-9bus", "wscc9.toml (bus-6 end)", _case("wscc9"), _file("wscc9"), _wscc9),
        kundur("c3-tas-I", readings.CHAPTER5["oc1"][0], "kundur", "chapter 3"),
        *(kundur("c3-tas-II", c, "oc2", "chapter 3") for c in readings.CASE_II),
        *(kundur(f"c5-{oc}", c, "kundur" if oc == "oc1" else "oc2", "Table 5.2")
          for oc, clearings in readings.CHAPTER5.items() for c in clearings),
        Entry("c3-50m", "ieee50.toml", _case("ieee50"), _ieee50_scenario, _ieee50),
    )


#: The J comparison: every scenario the targets name.
ENTRIES = _entries()


def robust_configuration(synergetic: C.Configuration, **constants) -> C.Configuration:
    """The robust variant of a synergetic configuration: each synergetic controller
    replaced by :meth:`~synergrid.control.RobustSynergeticExciterController.like` it
    (same gains), with ``constants`` overriding the variant's defaults."""
    from synergrid.control import (
        RobustSynergeticExciterController,
        SynergeticExciterController,
    )

    ctl = tuple(RobustSynergeticExciterController.like(c, **constants)
                if type(c) is SynergeticExciterController else c
                for c in synergetic.controllers)
    return C.Configuration("robust synergetic", ctl, synergetic.pss, synergetic.case)


def configurations(entry: Entry, **constants) -> dict[str, C.Configuration]:
    """The four configurations of ``entry`` by controller (:data:`CONTROLLERS`)."""
    configs = entry.configs()
    configs["robust"] = robust_configuration(configs["synergetic"], **constants)
    return configs


def j_runs(entry: Entry, plant: str, quick: bool, controllers=CONTROLLERS,
           constants: dict | None = None) -> dict:
    """The scored runs of ``entry`` on ``plant`` by controller."""
    case = entry.case()
    sc = entry.scenario_fn(quick)
    configs = configurations(entry, **(constants or {}))
    out = {}
    for key in controllers:
        cfg = configs[key]
        base = cfg.case if cfg.case is not None else case
        out[key] = C.run_configuration(case, sc, cfg, models=C.one_axis(base, C.PLANTS[plant]),
                                       options=entry.options)
    return out


def j_rows(entry: Entry, plant: str, runs: dict) -> list[dict]:
    return [{"study": entry.study, "plant": plant, "scenario": entry.scenario,
             "controller": key, "outcome": "completed" if run.ok else "lost",
             "J": float(run.J[0]) if run.ok else math.nan, "cct_ms": math.nan,
             "damping": math.nan, "lost_at_s": math.nan if run.ok else
             float(run.result.status[0].t)} for key, run in runs.items()]


#: The CCT and modal cases: smallsignal's main faults (line tripped).
CCT_CASES = ("smib", "wscc9", "kundur")


def stability_configurations(name: str, **constants) -> dict[str, C.Configuration]:
    """Exciter only, PSS, synergetic (smallsignal's, at the seed's gains) and robust for
    the CCT case ``name``, by controller."""
    from synergrid.studies import smallsignal

    cfgs = smallsignal.configurations(name)
    out = {key: C.Configuration(c.label, c.controllers, c.with_pss)
           for key, c in zip(("exciter", "pss", "synergetic"), cfgs)}
    out["robust"] = robust_configuration(out["synergetic"], **constants)
    return out


def stability_rows(name: str, plant: str, quick: bool, controllers=CONTROLLERS,
                   constants: dict | None = None) -> tuple[list[dict], dict]:
    """CCT (ms) and least-damped electromechanical mode of ``name`` on ``plant`` per
    controller: the rows, and the CCT results by controller (for the figures)."""
    from synergrid.analysis.cct import critical_clearing_time
    from synergrid.analysis.modal import modes
    from synergrid.dynamics import build
    from synergrid.studies import smallsignal

    case = smallsignal.load(name)
    settings = smallsignal.QUICK if quick else smallsignal.FULL
    rows, found = [], {}
    configs = stability_configurations(name, **(constants or {}))
    for key in controllers:
        cfg = configs[key]
        base = C.configuration_case(case, cfg)
        system = build(base, models=C.one_axis(base, C.PLANTS[plant]),
                       controllers=cfg.controllers)
        em = smallsignal._least_damped(modes(system))
        run = cct_integrator()
        cct = critical_clearing_time(system, [smallsignal.MAIN_FAULT[name]], dt=run.dt,
                                     method=run.method, rtol=run.rtol, progress=False,
                                     **settings)
        f = cct.faults[0]
        found[key] = cct
        rows.append({"study": f"smallsignal-{name}", "plant": plant,
                     "scenario": f"fault {smallsignal.MAIN_FAULT[name]}, line tripped",
                     "controller": key, "outcome": "completed", "J": math.nan,
                     "cct_ms": 1e3 * f.t_stable, "damping": float(em.damping[0]),
                     "lost_at_s": math.nan, "mode_Hz": float(em.frequency[0]),
                     "mode_kind": em.kind[0]})
    return rows, found


def cct_integrator():
    """The integrator of the CCT searches: the comparisons' (:func:`chosen`), with rows
    :data:`synergrid.analysis.cct.MAX_DT` apart under radau (its steps are its own, and a
    search records only whether each clearing time keeps synchronism)."""
    from synergrid.analysis.cct import MAX_DT

    return chosen(METHOD, MAX_DT if METHOD == "radau" else DT, explicit_dt=DT, rows=MAX_DT)


#: The scenarios the defaults are tuned on (study, scenario, plant): one of each system,
#: both plants where the targets name them, and three faults held close to the critical
#: clearing time of the exciter alone or the PSS (:func:`cct_probe`).  The full PSO budget
#: and the quick one (particles, iterations).
TUNING = (("c3-smib", None, "two-axis"), ("c4-smib-fault", None, "two-axis"),
          ("c3-9bus", None, "one-axis"), ("c3-tas-I", None, "one-axis"),
          ("c3-tas-I", None, "two-axis"),
          ("c3-tas-II", "kundur-ch5-oc2-scenario2-near017 (ours)", "one-axis"),
          ("c3-tas-II", "kundur-ch5-oc2-scenario1", "two-axis"),
          ("c3-50m", None, "one-axis"),
          ("probe", "kundur", "one-axis"), ("probe", "wscc9", "one-axis"),
          *(("probe", f"wscc9-{t}", "two-axis") for t in ("0.70", "0.85", "1.00")))
PSO_FULL, PSO_QUICK = (10, 8), (4, 2)
#: The probe faults: name -> (CCT case, clearing time in s).  kundur: the exciter alone's
#: CCT on the one-axis plant less 5 ms, so that a controller that shortens the CCT is
#: penalised in J; wscc9: 0.3 s; wscc9-<t>: three long clearing times up to the longest
#: the CCT search tries (1 s), all of which the exciter alone and the PSS survive on the
#: two-axis plant.
PROBES = {"kundur": ("kundur", 0.210), "wscc9": ("wscc9", 0.300),
          **{f"wscc9-{t:.2f}": ("wscc9", t) for t in (0.70, 0.85, 1.00)}}
SEED = 17
#: The cost of a tuning scenario the robust controller loses (a completed one costs its
#: J / J_ref, about 1 where it matches the reference).
LOST_COST = 100.0


def cct_probe(probe: str) -> Entry:
    """The CCT fault of :data:`PROBES` ``probe`` (smallsignal's main fault of its case,
    line tripped) cleared at its time, scored with J like every comparison."""
    from synergrid.analysis.cct import parse_fault
    from synergrid.analysis.objectives import T_FINAL
    from synergrid.simulate.scenario import Scenario
    from synergrid.studies import smallsignal

    name, t_clear = PROBES[probe]

    def scenario(quick: bool):
        fault = parse_fault(smallsignal.MAIN_FAULT[name])
        return Scenario(t_end=T_FINAL, dt=DT, events=fault.events(t_clear),
                        name=f"{fault.describe()} cleared at {t_clear} s")

    def configs():
        c = stability_configurations(name)
        del c["robust"]
        return c

    return Entry("probe", probe, lambda: smallsignal.load(name), scenario, configs)


def _tuning_entry(study: str, scenario: str | None) -> Entry:
    if study == "probe":
        return cct_probe(scenario)
    return next(e for e in ENTRIES if e.study == study and (scenario is None
                                                          or e.scenario == scenario))


class TuningObjective:
    """sum over :data:`TUNING` of J_robust / J_ref (eq 3.76, :func:`~synergrid.analysis.
    objectives.ise`, lost runs at the objectives' penalty), J_ref the PSS's J on that
    scenario, else the faithful controller's, else the exciter alone's: one batched
    simulation of the swarm per scenario.  The columns of a row are :data:`ROBUST_RANGES`'
    names, shared by every robust controller of a scenario.  Every scenario runs at the
    comparison's horizon (``quick``: the studies' quick horizons)."""

    def __init__(self, quick: bool = False, progress: bool = False):
        from synergrid.tuning.objective import ParameterSpace

        self.scenarios = []
        for study, scenario, plant in TUNING:
            entry = _tuning_entry(study, scenario)
            short = quick
            runs = j_runs(entry, plant, short, controllers=("pss", "synergetic", "exciter"))
            ref = next(float(runs[k].J[0]) for k in ("pss", "synergetic", "exciter")
                       if runs[k].ok)
            robust = configurations(entry)["robust"]
            keys = [c.key for c in robust.controllers if c.prefix == "rsyn"]
            first = keys[0]
            space = ParameterSpace({f"{first}.{n}": r for n, r in ROBUST_RANGES.items()},
                                   ties={f"{k}.{n}": f"{first}.{n}" for k in keys[1:]
                                         for n in ROBUST_RANGES})
            case = entry.case()
            base = robust.case if robust.case is not None else case
            objective = C.objective_for(case, entry.scenario_fn(short), robust,
                                        models=C.one_axis(base, C.PLANTS[plant]), space=space,
                                        options=entry.options)
            self.scenarios.append((f"{study} {scenario or entry.scenario} ({plant})", ref,
                               objective))

    def __call__(self, X: np.ndarray) -> np.ndarray:
        return self.costs(X).sum(axis=0)

    def costs(self, X: np.ndarray) -> np.ndarray:
        """(scenarios, n) costs: J / J_ref where the run completes, else LOST_COST times
        1 + the share of the horizon left when synchronism was lost (an earlier loss
        costs more, so the swarm sees which way survival lies)."""
        from synergrid.analysis.objectives import ise, reads_bus_voltages

        out = []
        for _, ref, obj in self.scenarios:
            result = obj.simulate(X, voltages=reads_bus_voltages(ise, obj.options))
            J = np.asarray(ise(result, **obj.options), dtype=float)
            t_end = obj.scenario.t_end
            left = np.array([0.0 if s.ok else (t_end - s.t) / t_end for s in result.status])
            ok = np.array([s.ok for s in result.status])
            out.append(np.where(ok, J / ref, LOST_COST * (1.0 + left)))
        return np.array(out)


def tune(out_dir: Path, quick: bool = False, progress: bool = True):
    """The one tuning of the robust variant's constants: the appendix-E PSO (docs/theory.md
    §6) on :class:`TuningObjective`, checkpointed into ``out_dir/checkpoints``."""
    from synergrid.tuning import pso, resume
    from synergrid.tuning.checkpoint import state_path

    particles, iters = PSO_QUICK if quick else PSO_FULL
    objective = TuningObjective(quick, progress)
    bounds = np.array(list(ROBUST_RANGES.values()))
    ckpt = Path(out_dir) / "checkpoints" / f"robust-n{particles}-t{iters}"
    if state_path(ckpt).is_file():
        return resume(str(ckpt), objective, progress=progress), objective
    return pso(objective, bounds, particles=particles, tmax=iters, seed=SEED,
               names=list(ROBUST_RANGES), checkpoint=str(ckpt), progress=progress), objective


# ---------------------------------------------------------------------- the study
#: Studies whose J targets apply on both plants (two-area, 50-machine), and the SMIB
#: studies where they apply on the two-axis plant.
J_BOTH = ("c3-tas-I", "c3-tas-II", "c5-oc1", "c5-oc2-I", "c5-oc2-II", "c3-50m")
J_TWO_AXIS = ("c3-smib", "c4-smib-fault")
READINGS = ["M1", "M3", "M5", "M6", "M9", "M12", "N2"]
#: Figures of target failures drawn per target, at most.
FAILURE_FIGURES = 3


def describe(quick: bool = False):
    """What the study runs (:func:`synergrid.studies.comparison.describe`)."""
    from synergrid.studies import describe as D
    from synergrid.studies import smallsignal

    cases, scenarios, configs = [], [], {}
    for e in ENTRIES:
        cases.append(e.case())
        scenarios.append(e.scenario_fn(quick))
        for key, c in configurations(e).items():
            configs.setdefault(f"{e.study} {key}", c)
    text = C.describe(cases[:1], scenarios, configs, cases[0])
    settings = smallsignal.QUICK if quick else smallsignal.FULL
    cct = "; ".join(f"{n}: CCT of {smallsignal.MAIN_FAULT[n]} (line tripped) to "
                    f"{1e3 * settings['tol']:g} ms up to {settings['t_max']:g} s"
                    for n in CCT_CASES)
    return D.Description(
        D.system(cases, tuple(C.PLANTS.values())),
        f"{text.scenario}; {cct}, by {cct_integrator().describe()}",
        f"exciter only, PSS, the faithful synergetic controllers and the robust variant "
        f"with the same gains (defaults {_defaults()}); {text.controllers}")


def _defaults() -> str:
    from synergrid.control import RobustSynergeticExciterController as R

    return ", ".join(f"{n} = {getattr(R, n):g}" for n in ROBUST_RANGES)


def run(*, out_dir: Path, quick: bool = False, progress: bool = True) -> StudyResult:
    """Every entry x plant x controller (J) and every CCT case x plant x controller (CCT,
    damping); ``summary.csv``, the target claims and the figures into ``out_dir``.
    ``quick`` searches the CCTs to 10 ms up to 0.6 s (smallsignal's quick settings)
    instead of 1 ms up to 1 s; everything else is the same run."""
    from tqdm.auto import tqdm

    started = time.perf_counter()
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    res = C.ComparisonResult("robust")
    rows, kept, ccts = [], {}, {}
    total = len(ENTRIES) * len(C.PLANTS) + len(CCT_CASES) * len(C.PLANTS)
    with tqdm(total=total, desc="robust", disable=not progress, leave=False) as bar:
        for plant in C.PLANTS:
            for e in ENTRIES:
                runs = j_runs(e, plant, quick=False)
                rows += j_rows(e, plant, runs)
                kept[(e.study, e.scenario, plant)] = runs
                bar.update()
            for name in CCT_CASES:
                got, found = stability_rows(name, plant, quick)
                rows += got
                ccts[(name, plant)] = found
                bar.update()
    table = [{k: r[k] for k in COLUMNS} for r in rows]
    res.tables.append(write_csv(out / "summary.csv", [[r[k] for k in COLUMNS] for r in table],
                                list(COLUMNS)))
    res.shown.append(shown_table("Robust controller summary (summary.csv): outcome, J, "
                                 "CCT (ms) and damping ratio per study, plant, scenario and "
                                 "controller", COLUMNS, [[r[k] for k in COLUMNS] for r in table]))
    res.tables.append(write_csv(out / "details.csv", [[r.get(k, "") for k in DETAIL]
                                                      for r in rows], list(DETAIL)))
    checks = targets(table)
    for c in checks:
        for r in c.failures:
            runs = kept.get((r["study"], r["scenario"], r["plant"]))
            if c.id.startswith("J") and runs is not None:
                r["split"] = ", ".join(f"{k} {common_part(runs[k].result):.4g}"
                                       for k in ("pss", "robust"))
                entry = _entry(r["study"], r["scenario"])
                r["braking"] = braking_note(runs, max(ev.t for ev in
                                                      entry.scenario_fn(False).events),
                                            entry.case())
    res.claims += [_claim(c) for c in checks]
    res.figures += _ratio_figure(out, table)
    traces = C.Traces()
    res.figures += _failure_figures(out, checks, kept, ccts, quick, traces)
    res.tables.append(traces.write(out / "traces.csv"))
    res.system, res.scenario, res.controllers = describe(quick)
    res.seconds = time.perf_counter() - started
    return res


DETAIL = (*COLUMNS, "lost_at_s", "mode_Hz", "mode_kind")


@dataclass
class Check:
    """One target on one plant: its id, text, whether it is met, and the rows that fail
    it (each a dict of summary.csv with the reference value)."""

    id: str
    text: str
    plant: str
    met: bool
    checked: int
    failures: list


def _pick(table, **match):
    return [r for r in table if all(r[k] == v for k, v in match.items())]


def _groups(table, studies):
    keys = []
    for r in table:
        k = (r["study"], r["plant"], r["scenario"])
        if r["study"] in studies and k not in keys:
            keys.append(k)
    return keys


def targets(table: list[dict]) -> list[Check]:
    """The issue's targets per plant from summary.csv's rows."""
    by = {(r["study"], r["plant"], r["scenario"], r["controller"]): r for r in table}
    checks = []
    for plant in C.PLANTS:
        survive, jbad, jn = [], [], 0
        for study, pl, sc in _groups(table, {e.study for e in ENTRIES}):
            if pl != plant:
                continue
            row = {k: by[(study, pl, sc, k)] for k in CONTROLLERS}
            rob = row["robust"]
            others = [k for k in ("pss", "synergetic") if row[k]["outcome"] == "completed"]
            if others and rob["outcome"] == "lost":
                survive.append({**rob, "ref": ", ".join(others) + " completed"})
            if study in J_BOTH or (study in J_TWO_AXIS and plant == "two-axis"):
                jn += 1
                pss = row["pss"]
                if pss["outcome"] == "completed" and not (
                        rob["outcome"] == "completed" and rob["J"] <= pss["J"]):
                    jbad.append({**rob, "ref": f"PSS J = {pss['J']:.4g}"})
        checks.append(Check(f"survive.{plant}", "never loses synchronism where the PSS or "
                            "the faithful synergetic controller survives", plant,
                            not survive, len(_groups(table, {e.study for e in ENTRIES})) // 2,
                            survive))
        checks.append(Check(f"J.{plant}", "J (eq 3.76) at most the PSS's on every two-area and "
                            "50-machine scenario" + (" and the SMIB plants" if plant == "two-axis"
                                                     else ""), plant, not jbad, jn, jbad))
        cbad, dbad = [], []
        for name in CCT_CASES:
            g = {k: by[(f"smallsignal-{name}", plant, _cct_scenario(name), k)]
                 for k in CONTROLLERS}
            best = max(g["exciter"]["cct_ms"], g["pss"]["cct_ms"])
            if g["robust"]["cct_ms"] < best:
                cbad.append({**g["robust"], "ref": f"max(exciter, PSS) = {best:.1f} ms"})
            if name == "kundur" and g["robust"]["damping"] < g["pss"]["damping"]:
                dbad.append({**g["robust"], "ref": f"PSS damping {g['pss']['damping']:.4f}"})
        checks.append(Check(f"cct.{plant}", "critical clearing time at least max(exciter "
                            "only, PSS) on smib, wscc9 and kundur", plant, not cbad,
                            len(CCT_CASES), cbad))
        checks.append(Check(f"damping.{plant}", "damping ratio of the inter-area mode "
                            "(kundur) at least the PSS's", plant, not dbad, 1, dbad))
    return checks


def _cct_scenario(name: str) -> str:
    from synergrid.studies import smallsignal

    return f"fault {smallsignal.MAIN_FAULT[name]}, line tripped"


def _describe_row(r: dict) -> str:
    if not math.isnan(r["cct_ms"]) and r["study"].startswith("smallsignal"):
        what = (f"CCT {r['cct_ms']:.1f} ms, damping {r['damping']:.4f}")
    elif r["outcome"] == "lost":
        what = "lost"
    else:
        what = f"J = {r['J']:.4g}"
    split = (f"; of J, the common swing of all machines (k1 N ∫ mean(δ − δ0)²) is "
             f"{r['split']}" if "split" in r else "")
    if "braking" in r:
        split += f"; {r['braking']}"
    return f"{r['study']} {r['scenario']}: robust {what} ({r['ref']}{split})"


def _claim(c: Check) -> dict:
    ours = (f"target met ({c.checked} checked)" if c.met else
            f"target NOT met in {len(c.failures)} of {c.checked}")
    reason = ("; ".join(_describe_row(r) for r in c.failures) if c.failures else
              "every row of summary.csv meets it")
    if c.id.startswith("damping") and c.failures:
        reason += ("; at the operating point the robust law linearises to the faithful law "
                   "plus its reactive-power term (R.9), so only q_damp and q_time of its "
                   "constants move the modes (figure robust_damping_*)")
    return C.claim(f"robust.{c.id}", f"Target ({c.plant}): the robust synergetic controller "
                   f"{c.text}", None, ours, "new result", reason, READINGS)


def _ratio_figure(out: Path, table) -> list[Path]:
    """J of the robust, the faithful and the PSS relative to the PSS per scenario."""
    from synergrid.studies.figures import new_figure

    fig = new_figure(len(C.PLANTS), "J relative to the PSS's (eq 3.76; lost runs at the top)",
                     height=3.2)
    for ax, plant in zip(fig.axes, C.PLANTS):
        groups = [g for g in _groups(table, {e.study for e in ENTRIES}) if g[1] == plant]
        labels = [f"{s} {sc[:24]}" for s, _, sc in groups]
        for k, key in enumerate(("synergetic", "robust", "exciter")):
            vals = []
            for s, pl, sc in groups:
                r = _pick(table, study=s, plant=pl, scenario=sc)
                row = {x["controller"]: x for x in r}
                ref = row["pss"]["J"] if row["pss"]["outcome"] == "completed" else math.nan
                v = row[key]["J"] / ref if row[key]["outcome"] == "completed" else 1e3
                vals.append(v if math.isfinite(v) else 1e3)
            ax.bar(np.arange(len(groups)) + 0.27 * (k - 1), vals, width=0.27, label=key)
        ax.axhline(1.0, color="k", linewidth=0.8)
        ax.set_yscale("log")
        ax.set_ylabel(f"{plant}: J / J_PSS")
        ax.set_xticks(np.arange(len(groups)), labels, rotation=70, fontsize=6)
        ax.legend(fontsize=7)
    from synergrid.studies.figures import save_both
    return save_both(fig, out / "robust_J_ratio")


def _failure_figures(out: Path, checks, kept, ccts, quick, traces) -> list[Path]:
    """The trajectory that shows why, for the first failures of each target."""
    files = []
    for c in checks:
        for k, r in enumerate(c.failures[:FAILURE_FIGURES]):
            stem = f"robust_{c.id.replace('.', '_')}_{k}"
            if c.id.startswith(("survive", "J")):
                runs = kept[(r["study"], r["scenario"], r["plant"])]
                files += _run_figure(out, stem, f"{c.plant}, {r['study']} {r['scenario']}",
                                     [runs["pss"], runs["synergetic"], runs["robust"]],
                                     _entry(r["study"], r["scenario"]).case(), traces)
            elif c.id.startswith("cct"):
                name = r["study"].removeprefix("smallsignal-")
                files += _cct_figure(out, stem, name, c.plant, ccts[(name, c.plant)], traces)
            else:
                files += _damping_figure(out, stem, c.plant)
    return files


def spread(result) -> np.ndarray:
    """max_i delta_i - min_i delta_i (deg) of batch element 0, infinite buses included: the
    swing that loses synchronism, without the common drift of the synchronous frame."""
    d = np.degrees(result.delta[:, 0])
    with np.errstate(invalid="ignore"):
        return np.max(d, axis=1) - np.min(d, axis=1)


def common_swing(result) -> np.ndarray:
    """The mean over the machines (infinite buses left out) of delta_i - delta_i0 (deg) of
    batch element 0: the common swing of the whole system against the synchronous frame,
    which J (each machine's angle against its own pre-fault angle) weighs once per
    machine."""
    from synergrid.analysis.objectives import ANGLE_REFERENCE, angle_deviation, infinite_buses

    moving = ~infinite_buses(result)
    return np.degrees(angle_deviation(result, ANGLE_REFERENCE)[:, 0][:, moving].mean(axis=1))


def common_part(result) -> float:
    """The part of J (eq 3.76) that the common swing of all machines makes,
    k1 N ∫ m² dt, m = :func:`common_swing` in rad: the angle term splits exactly into it and
    k1 Σ_i ∫ (δ_i − δ_i0 − m)² dt, since the deviations from their mean sum to zero."""
    from synergrid.analysis.objectives import ISE_WEIGHTS, T_FINAL, infinite_buses, integrate

    m = np.radians(common_swing(result))
    n = int((~infinite_buses(result)).sum())
    return float(ISE_WEIGHTS[0] * n * integrate(result.t, m ** 2, 0.0, T_FINAL))


def braking(result, case) -> np.ndarray:
    """∫_0^t Σ_i (ΔP_e,i − ΔP_m,i) dt (pu·s on the system base of ``case``, the case the
    run simulated; Δ from t = 0, the pre-disturbance equilibrium) of batch element 0,
    infinite buses left out: the electrical power drawn beyond the mechanical since
    t = 0, which decelerates the whole system (Σ_i 2 H_i (S_i/S_b) Δω_i = −braking −
    ∫ Σ_i D_i (S_i/S_b) Δω_i dt, docs/models.md's swing equation summed, up to the change
    of the armature losses, which the terminal power P_e leaves out; docs/theory.md §2.7,
    "What the design does not reach").  Negative while a fault accelerates the machines;
    with no governor only the loads' voltage dependence, the network's losses and D
    bring it back, and until it has climbed back the whole system stays ahead of its
    pre-fault angles, which J weighs once per machine (:func:`common_part`)."""
    from scipy.integrate import cumulative_trapezoid

    from synergrid.analysis.objectives import _machine_bases, infinite_buses

    moving = ~infinite_buses(result)
    pm = result.extra["Pm"][:, 0] * _machine_bases(result, case) / case.basmva
    net = ((result.Pe[:, 0] - result.Pe[0, 0]) - (pm - pm[0]))[:, moving].sum(axis=1)
    return cumulative_trapezoid(net, result.t, initial=0.0)


#: Seconds after the last event at which :func:`braking_note` reads the braking.
BRAKING_AFTER = (2.0, 4.0)


def braking_note(runs: dict, t_event: float, case) -> str:
    """The braking (:func:`braking`) of the PSS and the robust runs of ``runs`` (on
    ``case``) at the scenario's last event ``t_event`` (the momentum the disturbance
    left, negative) and :data:`BRAKING_AFTER` seconds later, as text for a failed J row."""
    parts = []
    at = [t_event, *(t_event + d for d in BRAKING_AFTER)]
    for key in ("pss", "robust"):
        r = runs[key].result
        vals = np.interp(at, r.t, braking(r, case))
        parts.append(f"{key} " + ", ".join(f"{v:+.3g}" for v in vals))
    times = ", ".join(["the last event", *(f"+{d:g} s" for d in BRAKING_AFTER)])
    return f"net braking ∫Σ(P_e − P_m) dt (pu·s) at {times}: " + "; ".join(parts)


def _entry(study: str, scenario: str) -> Entry:
    return next(e for e in ENTRIES if (e.study, e.scenario) == (study, scenario))


def _run_figure(out, stem, title, runs, case, traces) -> list[Path]:
    """Angle spread, common swing, the net braking of the whole system (on ``case``) and
    the fields of the first two machines the robust controller (the last of ``runs``)
    controls, in every run of ``runs``."""
    def lines(signal):
        return [(r.label + ("" if r.ok else f" (lost {r.result.status[0].t:.2f} s)"),
                 r.result.t, signal(r)) for r in runs]

    spread_, common, brake, field = WHY_LABELS
    panels = [(spread_, lines(lambda r: spread(r.result))),
              (common, lines(lambda r: common_swing(r.result))),
              (brake, lines(lambda r: braking(r.result, case))),
              (field, [(f"{r.label} gen {m}", r.result.t,
                        r.result.Efd[:, 0, r.result.machine_index(m)])
                       for r in runs for m in _controlled(runs[-1])[:2]])]
    return C.figure(out, stem, f"Why: {title}", panels, traces)


#: The y labels of the panels of :func:`_run_figure`.
WHY_LABELS = ("rotor-angle spread (deg)", "mean of δ − δ0 over machines (deg; J's common part)",
              "net braking ∫Σ(ΔP_e − ΔP_m) dt (pu·s)", "E_fd, controlled gens (pu)")


def _controlled(run) -> list[int]:
    return [c.site for c in run.configuration.controllers if c.prefix in ("syn", "rsyn")]


def _cct_figure(out, stem, name, plant, found, traces) -> list[Path]:
    """The robust controller at its first unstable clearing time, beside the exciter alone
    and the PSS at the same clearing time."""
    from synergrid.analysis.cct import parse_fault
    from synergrid.dynamics import build
    from synergrid.simulate import simulate
    from synergrid.simulate.scenario import Scenario
    from synergrid.studies import smallsignal

    f = found["robust"].faults[0]
    t_clear = f.t_unstable if math.isfinite(f.t_unstable) else f.t_stable
    run = chosen()
    sc = Scenario(t_end=3.0, dt=run.dt, events=parse_fault(smallsignal.MAIN_FAULT[name])
                  .events(t_clear))
    case = smallsignal.load(name)
    lines_a, lines_e = [], []
    for key, cfg in stability_configurations(name).items():
        base = C.configuration_case(case, cfg)
        r = simulate(build(base, models=C.one_axis(base, C.PLANTS[plant]),
                           controllers=cfg.controllers), sc, method=run.method,
                     rtol=run.rtol, progress=False)
        d = np.degrees(r.delta[:, 0] - r.delta[0, 0])
        lines_a.append((key, r.t, spread(r)))
        worst = int(np.argmax(np.nan_to_num(np.abs(d)).max(axis=0)))
        lines_e.append((key, r.t, r.Efd[:, 0, worst]))
    panels = [("rotor-angle spread (deg)", lines_a),
              ("E_fd of the machine swinging most (pu)", lines_e)]
    return C.figure(out, stem, f"Why: {name} ({plant}) cleared at {1e3 * t_clear:.1f} ms, "
                    "the robust controller's first unstable clearing time", panels, traces)


def _damping_figure(out, stem, plant) -> list[Path]:
    """The electromechanical eigenvalues of kundur per controller: the robust and the
    faithful coincide."""
    from synergrid.analysis.modal import modes
    from synergrid.dynamics import build
    from synergrid.studies import smallsignal
    from synergrid.studies.figures import new_figure, save_both

    case = smallsignal.load("kundur")
    fig = new_figure(1, f"Why: kundur ({plant}) electromechanical modes of the four "
                     "controllers", height=4.0)
    ax = fig.axes[0]
    for (key, cfg), marker in zip(stability_configurations("kundur").items(), "o^sx"):
        base = C.configuration_case(case, cfg)
        em = modes(build(base, models=C.one_axis(base, C.PLANTS[plant]),
                         controllers=cfg.controllers)).electromechanical()
        ax.scatter(em.eigenvalues.real, em.eigenvalues.imag, marker=marker, label=key,
                   facecolors="none" if marker != "x" else None)
    ax.set_xlabel("real (1/s)")
    ax.set_ylabel("imag (rad/s)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7)
    return save_both(fig, out / stem)


__all__ = [
    "COLUMNS",
    "CONTROLLERS",
    "ENTRIES",
    "TUNING",
    "Entry",
    "TuningObjective",
    "common_part",
    "common_swing",
    "configurations",
    "describe",
    "j_rows",
    "j_runs",
    "robust_configuration",
    "run",
    "stability_rows",
    "targets",
    "tune",
]


def main(argv=None) -> int:
    """``python -m synergrid.studies.robust tune [--quick] [--out DIR]``: the one tuning of
    the robust constants (:func:`tune`); writes ``tuning.csv`` (the best constants and the
    J / J_ref of each tuning scenario at them) into DIR."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m synergrid.studies.robust")
    parser.add_argument("command", choices=["tune"])
    parser.add_argument("--quick", action="store_true", help="a 4 x 2 PSO (a smoke run)")
    parser.add_argument("--out", default="out/reproduce/robust")
    args = parser.parse_args(argv)
    result, objective = tune(Path(args.out), quick=args.quick)
    x = np.atleast_2d(result.x)
    rows = [["constant", n, float(v)] for n, v in zip(ROBUST_RANGES, x[0])]
    rows += [["cost", name, float(c)] for (name, _, _), c in
             zip(objective.scenarios, objective.costs(x)[:, 0])]
    rows += [["total", "cost", float(result.fun)], ["pso", "evaluations", int(result.nfev)]]
    path = write_csv(Path(args.out) / "tuning.csv", rows, ["kind", "name", "value"])
    print("\n".join(f"{k:8s} {n:64s} {v:.6g}" for k, n, v in rows))
    print(f"written {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
