"""Chapter 3's case studies for ``synergrid reproduce``: the toy examples, the SMIB and the
WSCC 9-bus system with its induction machine (docs/theory.md §4, §7, §9).

- ``toy``: examples 2 and 3 (Figs 3.1-3.7) from :mod:`synergrid.studies.toy`.
- ``c3-smib``: exciter only, the PSS of eq. (3.72) and the synergetic controller (variant
  B, mode B, α = 10.3131, K = 0.228, k_c = 1) through the fault of
  ``examples/scenarios/smib.toml`` (Figs 3.9-3.11; J of eq. 3.70: 2.276, 0.1865, 0.116).
- ``c3-9bus``: the case's PSO-tuned PSSs against the adaptive synergetic controllers of
  §9.2 on generators 1-3 (variant A, mode B) through the line 6-9 fault of
  ``examples/scenarios/wscc9.toml`` (Figs 3.13-3.17; Table 3.2).

The seed leaves open which plant (appendix A's SVC at bus 2 or not; one-axis or two-axis
machines), which circuit and which end of the SMIB's faulted line, and the weights
k1, k2, k3 of J.  Every plant is reported (none is chosen).  J is linear in the weights, so
each run keeps the three unweighted integrals
(:func:`~synergrid.analysis.objectives.ise_terms`), and the weights are one decision for all
studies, :data:`~synergrid.analysis.objectives.ISE_WEIGHTS`, taken on the evidence of the
sensitivity table c3-smib writes (``weights.csv``, over the runs of both systems): the
root-mean-square log10 ratio of our J to every reported number, per candidate weighting.
All runs use the objectives' integrator and step (:data:`synergrid.tuning.objective.METHOD`
at :data:`~synergrid.tuning.objective.DT`), or the one ``reproduce --method`` imposes
(:func:`~synergrid.tuning.objective.chosen`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from synergrid.analysis import objectives
from synergrid.devices.machines import uniform_models
from synergrid._io import write_csv
from synergrid.studies import describe as D
from synergrid.studies import readings as RD
from synergrid.studies.figures import save_both
from synergrid.studies.reproduce.result import (StudyResult, claim, under, value_verdict,
                                                write_traces)
from synergrid.studies.reproduce.retune import Retuning, Target, with_gains
from synergrid.tuning.objective import chosen

#: The dissertation's J (3.70) of the SMIB (§9.3), in :data:`SMIB_CONTROLLERS` order.
SMIB_REPORTED = (2.276, 0.1865, 0.116)
SMIB_CONTROLLERS = ("exciter only", "PSS (3.72)", "synergetic")
#: Table 3.2: J_i (3.76) of generators 1-3.
TABLE_3_2 = {"synergetic": (0.009253, 0.004278, 0.01111), "PSS": (0.3238, 0.3231, 0.3269)}
#: The 9-bus synergetic gains (§9.2).
WSCC9_GAINS = {1: {"alpha": 9.0, "gamma1": 1.0, "gamma2": 15.0, "K": 0.15, "kc": 1.5},
               2: {"alpha": 9.0, "gamma1": 4.0, "gamma2": 18.0, "K": 0.015, "kc": 1.5},
               3: {"alpha": 7.0, "gamma1": 3.0, "gamma2": 21.0, "K": 0.015, "kc": 1.5}}
#: Candidate weightings (k1, k2, k3) of the sensitivity table.
WEIGHT_CANDIDATES = tuple((1.0, k2, k3) for k2 in (1.0, 10.0, 100.0)
                          for k3 in (0.0, 0.3, 1.0, 3.0, 10.0))
#: The horizon t_f of J (s).
T_FINAL = objectives.T_FINAL


@dataclass(frozen=True)
class Plant:
    """A reading of the plant: a label, appendix A's SVC at bus 2 (SMIB only) and the
    machine model (None: the case file's two-axis model)."""

    label: str
    svc: bool
    model: str | None


@dataclass(frozen=True)
class Fault:
    """A reading of the fault: the faulted bus (the line end) and the circuit."""

    label: str
    at: int
    circuit: int


SMIB_PLANTS = (Plant("with SVC, one-axis", True, "one_axis"),
               Plant("with SVC, two-axis", True, None),
               Plant("without SVC, one-axis", False, "one_axis"),
               Plant("without SVC, two-axis", False, None))
SMIB_FAULTS = (Fault("bus-2 end of circuit 1 (x = 0.93)", 2, 1),
               Fault("bus-3 end of circuit 1 (x = 0.93)", 3, 1),
               Fault("bus-2 end of circuit 2 (x = 0.5)", 2, 2),
               Fault("bus-3 end of circuit 2 (x = 0.5)", 3, 2))
WSCC9_PLANTS = (Plant("one-axis", False, "one_axis"), Plant("two-axis", False, None))
WSCC9_FAULTS = (Fault("bus-6 end", 6, 1), Fault("bus-9 end", 9, 1))


@dataclass
class Run:
    """One simulation: its readings, controller, status and the (n, 3) unweighted J terms."""

    plant: Plant
    fault: Fault
    controller: str
    status: str
    ok: bool
    terms: np.ndarray
    result: object = None
    terms_rel1: np.ndarray | None = None

    def J(self, weights: Sequence[float] = objectives.ISE_WEIGHTS) -> np.ndarray:
        """J_i per machine (NaN where the run lost synchronism)."""
        return self.terms @ np.asarray(weights, dtype=float) if self.ok else \
            np.full(self.terms.shape[0], np.nan)


# ---------------------------------------------------------------------- simulation
def _scenario(name: str, fault: Fault):
    """The study's scenario file with the fault moved to ``fault``'s end and circuit."""
    from synergrid.simulate import load_scenario
    from synergrid.simulate.scenario.events import Fault as FaultEvent
    from synergrid.studies.demo import scenario_path

    sc = load_scenario(scenario_path(name))
    events = []
    for ev in sc.events:
        moved = {"line": (ev.line[0], ev.line[1], fault.circuit)}
        if isinstance(ev, FaultEvent):
            moved["at"] = fault.at
        events.append(dataclasses.replace(ev, **moved))
    return dataclasses.replace(sc, events=tuple(events),
                               source=f"{name}.toml ({fault.label})").with_dt(chosen().dt)


def _simulate(case, controllers, plant: Plant, scenario, label: str, fault: Fault,
              keep: bool) -> Run:
    from synergrid.dynamics import build
    from synergrid.simulate import simulate

    models = None if plant.model is None else uniform_models(case, plant.model)
    run = chosen()
    r = simulate(build(case, controllers=controllers, models=models), scenario,
                 method=run.method, rtol=run.rtol, progress=False)
    status = r.status[0]
    ok = bool(status.ok)
    terms = objectives.ise_terms(r, t_final=T_FINAL)[0] if ok else \
        np.full((int((~objectives.infinite_buses(r)).sum()), 3), np.nan)
    text = "completed" if ok else f"lost synchronism at {status.t:.2f} s"
    rel1 = objectives.ise_terms(r, t_final=T_FINAL, reference=int(r.machine_numbers[0])) \
        if ok and not objectives.infinite_buses(r).any() else None
    return Run(plant, fault, label, text, ok, terms, r if keep else None, rel1)


def smib_configurations() -> dict:
    """The SMIB's tuned configuration (the synergetic controller, §9.2 gains) on the
    plant the gains are tuned on (appendix A's SVC at bus 2), by key."""
    from synergrid.control import SynergeticExciterController
    from synergrid.studies.comparison import Configuration
    from synergrid.studies.demo import SMIB_GAINS, smib_case

    syn = SynergeticExciterController(machine=1, variant="B", output="B", **SMIB_GAINS)
    return {"syn": Configuration("synergetic", (syn,), case=smib_case(svc=True))}


def wscc9_configurations() -> dict:
    """The 9-bus tuned configurations by key: the adaptive synergetic controllers (§9.2)
    and the case's PSO-tuned PSSs as controllers (the same devices as its ``pss_con``)."""
    from synergrid import cases
    from synergrid.control import LeadLagPSS, SynergeticExciterController
    from synergrid.studies.comparison import Configuration

    case = cases.load("wscc9")
    syn = tuple(SynergeticExciterController(machine=m, variant="A", output="B", **g)
                for m, g in WSCC9_GAINS.items())
    pss = tuple(LeadLagPSS.from_case(case, int(m)) for m in case.pss_con.machine)
    return {"syn": Configuration("synergetic", syn), "pss": Configuration("PSS", pss)}


def retuning_smib() -> Retuning:
    """``reproduce c3-smib --retune``: α, K, k_c of the synergetic controller (variant B
    has no adaptation) on the reported plant and fault reading, J of eq 3.70."""
    from synergrid.studies.demo import smib_case

    return Retuning((Target("syn", ("syn1",), params={"syn": ("alpha", "K", "kc")}),),
                    smib_configurations, lambda: smib_case(svc=True),
                    lambda quick: _scenario("smib", SMIB_FAULTS[0]),
                    options={"t_final": T_FINAL},
                    note="Tuned on the first plant and fault reading; the runs of the "
                         "9-bus system in the weights table keep the seed's gains.")


def retuning_wscc9() -> Retuning:
    """``reproduce c3-9bus --retune``: the three synergetic controllers and the three PSSs
    (K, Tw, T1-T4: the case's T3, T4 differ from T1, T2, so nothing is tied), J of eq 3.76
    summed over the generators, on the bus-6 end fault."""
    from synergrid import cases

    return Retuning((Target("syn", ("syn1", "syn2", "syn3")),
                     Target("pss", ("pss1", "pss2", "pss3"))),
                    wscc9_configurations, lambda: cases.load("wscc9"),
                    lambda quick: _scenario("wscc9", WSCC9_FAULTS[0]),
                    options={"t_final": T_FINAL})


def smib_runs(faults: Sequence[Fault] = SMIB_FAULTS, plants: Sequence[Plant] = SMIB_PLANTS,
              progress=None, gains=None) -> list[Run]:
    """Every SMIB plant x fault reading x controller (:func:`_runs`).  ``gains``: tuned
    gains by configuration key (:func:`retuning_smib`) instead of the seed's."""
    from synergrid.studies.demo import smib_case

    (syn,) = with_gains(smib_configurations(), gains)["syn"].controllers
    return _runs("smib", plants, lambda plant: _smib_setups(smib_case(svc=plant.svc), syn),
                 faults, progress)


def _runs(system: str, plants: Sequence[Plant], setups, faults: Sequence[Fault],
          progress) -> list[Run]:
    """Every plant x fault reading x configuration of ``system`` ("smib" or "wscc9");
    ``setups(plant)``: the (label, case run, controllers) on that plant.  The results of
    the first fault reading (the plotted ones) are kept."""
    runs = []
    for plant in plants:
        configurations = setups(plant)
        for f, fault in enumerate(faults):
            sc = _scenario(system, fault)
            for label, c, ctl in configurations:
                runs.append(_simulate(c, ctl, plant, sc, label, fault, f == 0))
                _tick(progress)
    return runs


def _smib_setups(case, syn) -> list[tuple]:
    """(label, case run, controllers) of :data:`SMIB_CONTROLLERS` on ``case``: the
    exciter alone, the case's PSS (3.72), the synergetic controller ``syn``."""
    bare = case.copy()
    bare.tables.pop("pss_con")
    return list(zip(SMIB_CONTROLLERS, (bare, case, bare), ((), (), (syn,))))


def _wscc9_setups(gains=None) -> list[tuple]:
    """(label, case run, controllers) of the 9-bus PSS and synergetic configurations;
    tuned PSSs (``gains``) run as controllers on the case without its ``pss_con``, the
    seed's as the case's table."""
    from synergrid import cases

    case = cases.load("wscc9")
    bare = case.copy()
    bare.tables.pop("pss_con")
    configs = with_gains(wscc9_configurations(), gains)
    pss = (bare, configs["pss"].controllers) if "pss" in (gains or {}) else (case, ())
    return [("PSS",) + pss, ("synergetic", bare, configs["syn"].controllers)]


def wscc9_runs(faults: Sequence[Fault] = WSCC9_FAULTS, plants: Sequence[Plant] = WSCC9_PLANTS,
               progress=None, gains=None) -> list[Run]:
    """Every 9-bus plant x fault end x controller (PSS, synergetic).  ``gains``: tuned gains
    by configuration key (:func:`retuning_wscc9`, :func:`_wscc9_setups`)."""
    setups = _wscc9_setups(gains)
    return _runs("wscc9", plants, lambda plant: setups, faults, progress)


def _tick(progress) -> None:
    if progress is not None:
        progress.update(1)


def _bar(total: int, name: str, progress: bool):
    from tqdm import tqdm

    return tqdm(total=total, desc=name, unit="run", disable=not progress, leave=False)


# ---------------------------------------------------------------------- evidence
def _pick(runs: Sequence[Run], plant: Plant, fault: Fault) -> list[Run]:
    return [r for r in runs if r.plant == plant and r.fault == fault]


def _smib_values(runs: Sequence[Run], weights) -> np.ndarray:
    return np.array([r.J(weights)[0] for r in runs])


def _wscc9_values(runs: Sequence[Run], weights) -> np.ndarray:
    """(PSS J_1..3, synergetic J_1..3)."""
    by = {r.controller: r.J(weights) for r in runs}
    return np.concatenate([by["PSS"], by["synergetic"]])


def weight_table(smib: Sequence[Run], wscc9: Sequence[Run]) -> list[dict]:
    """Per candidate weighting and reading of each system: the RMS log10 ratio of our J to
    the SMIB triple and Table 3.2's six values (NaN where a run lost synchronism)."""
    rows = []
    reported = np.log10(np.concatenate([SMIB_REPORTED, TABLE_3_2["PSS"],
                                        TABLE_3_2["synergetic"]]))
    for plant_s in SMIB_PLANTS:
        for fault_s in SMIB_FAULTS:
            a = _pick(smib, plant_s, fault_s)
            for plant_w in WSCC9_PLANTS:
                for fault_w in WSCC9_FAULTS:
                    b = _pick(wscc9, plant_w, fault_w)
                    if not a or not b:
                        continue
                    for w in WEIGHT_CANDIDATES:
                        ours = np.concatenate([_smib_values(a, w), _wscc9_values(b, w)])
                        err = np.log10(ours) - reported
                        rows.append({"k1": w[0], "k2": w[1], "k3": w[2],
                                     "smib_plant": plant_s.label, "smib_fault": fault_s.label,
                                     "wscc9_plant": plant_w.label, "wscc9_fault": fault_w.label,
                                     "rms_log10_all": float(np.sqrt(np.mean(err ** 2))),
                                     "rms_log10_smib": float(np.sqrt(np.mean(err[:3] ** 2))),
                                     "rms_log10_wscc9": float(np.sqrt(np.mean(err[3:] ** 2)))})
    return rows


def _weights_claim(table: Sequence[dict]) -> dict:
    """The evidence for the weights: the mean RMS log10 error of each candidate over every
    reading, against that of the decided weights."""
    score: dict[tuple, list[float]] = {}
    for row in table:
        score.setdefault((row["k1"], row["k2"], row["k3"]), []).append(row["rms_log10_all"])
    mean = {k: float(np.nanmean(v)) if np.isfinite(v).any() else float("nan")
            for k, v in score.items()}
    best = min((k for k in mean if np.isfinite(mean[k])), key=mean.get)
    chosen = tuple(float(x) for x in objectives.ISE_WEIGHTS)
    ours = {f"k = ({k[0]:g}, {k[1]:g}, {k[2]:g})": v for k, v in mean.items()}
    return claim(
        "weights", "the weights k1, k2, k3 of J (3.70, 3.76) are not given", None, ours,
        "new result",
        f"mean over every plant and fault reading of the RMS log10 ratio of our J to the "
        f"nine reported values (SMIB triple, Table 3.2); lowest for k = "
        f"({best[0]:g}, {best[1]:g}, {best[2]:g}) at {mean[best]:.3f}; the decided weights "
        f"(objectives.ISE_WEIGHTS) k = ({chosen[0]:g}, {chosen[1]:g}, {chosen[2]:g}) score "
        f"{mean.get(chosen, float('nan')):.3f}; weights.csv has every reading",
        ["M9: weights and t_f = 10 s assumed", "one weighting for every study, not fitted "
         "per study"])


# ---------------------------------------------------------------------- descriptions
def _readings(system: str, plants: Sequence[Plant], faults: Sequence[Fault]) -> D.Description:
    """System and scenario of a study on ``system`` ("smib" or "wscc9"): its cases, plants
    and the scenario of the first fault reading (the plotted one), the others named."""
    from synergrid import cases
    from synergrid.studies.demo import smib_case

    used = [smib_case(svc=p.svc) for p in plants] if system == "smib" else [cases.load(system)]
    models = dict.fromkeys(p.model for p in plants)
    return D.Description(
        D.system(used, models),
        D.scenario(_scenario(system, faults[0]), chosen().method, chosen().rtol)
        + f"; fault readings: {', '.join(f.label for f in faults)}", "")


def describe_smib(gains=None) -> D.Description:
    """What c3-smib runs: the SMIB plants and fault readings, the three configurations
    (and, for the weights table, the 9-bus runs of :func:`describe_wscc9`)."""
    from synergrid.studies.demo import smib_case

    (syn,) = with_gains(smib_configurations(), gains)["syn"].controllers
    smib, wscc9 = _readings("smib", SMIB_PLANTS, SMIB_FAULTS), describe_wscc9()
    return D.Description(f"{smib.system}; for the weights table {wscc9.system}",
                         smib.scenario, D.configurations(_smib_setups(smib_case(), syn)))


def describe_wscc9(gains=None) -> D.Description:
    """What c3-9bus runs: both plants and fault ends, PSS and synergetic."""
    return _readings("wscc9", WSCC9_PLANTS, WSCC9_FAULTS)._replace(
        controllers=D.configurations(_wscc9_setups(gains)))


def describe_toy(runs=None) -> D.Description:
    """What the toy study runs (:func:`toy_runs` unless ``runs`` are given): each
    example's plant, initial state, horizon and step, and its control laws."""
    runs = [r for group in (runs or toy_runs()) for r in
            (group.values() if isinstance(group, dict) else group)]
    by_plant: dict[str, list] = {}
    for r in runs:
        by_plant.setdefault(r.plant, []).append(r)
    return D.Description(
        "; ".join(by_plant),
        "; ".join(dict.fromkeys(
            f"{p.split(':')[0]}: x(0) = ({', '.join(f'{v:g}' for v in r.x[0])}), 0 to "
            f"{r.t[-1]:g} s, RK4 at {r.t[1] - r.t[0]:g} s with the control held over each "
            "step" for p, rs in by_plant.items() for r in rs)),
        "; ".join(f"{p.split(':')[0]}: {' / '.join(dict.fromkeys(r.label for r in rs))}"
                  for p, rs in by_plant.items()))


# ---------------------------------------------------------------------- studies
def run_smib(*, out_dir, quick: bool = False, progress: bool = True,
             gains=None) -> StudyResult:
    """c3-smib: every plant and fault reading; claims at the decided weights.  ``quick``
    changes nothing: the 56 runs (the 9-bus ones for the weights table) take seconds.
    ``gains``: tuned gains (:func:`retuning_smib`) instead of the seed's."""
    out_dir = Path(out_dir)
    total = len(SMIB_PLANTS) * len(SMIB_FAULTS) * 3 + len(WSCC9_PLANTS) * len(WSCC9_FAULTS) * 2
    with _bar(total, "c3-smib", progress) as bar:
        smib = smib_runs(progress=bar, gains=gains)
        wscc9 = wscc9_runs(progress=bar)
        sweep = tqo_sweep(gains)
    w = objectives.ISE_WEIGHTS
    weights_txt = f"k = ({w[0]:g}, {w[1]:g}, {w[2]:g}), t_f = {T_FINAL:g} s"
    claims = []
    main_fault = SMIB_FAULTS[0]
    two_axis = _tqo_note(sweep, w)
    for k, plant in enumerate(SMIB_PLANTS):
        runs = _pick(smib, plant, main_fault)
        ours = _smib_values(runs, w)
        verdict = value_verdict(SMIB_REPORTED, ours)
        claims.append(claim(
            "J" if k == 0 else f"J, {plant.label}",
            "J (3.70): exciter only 2.276 > PSS 0.1865 > synergetic 0.116",
            dict(zip(SMIB_CONTROLLERS, SMIB_REPORTED)),
            dict(zip(SMIB_CONTROLLERS, ours)), verdict,
            _smib_reason(runs, w, plant) + ("" if plant.model else f"; {two_axis}"),
            [f"plant: {plant.label}" + (" (M6, M8: the demo's reading)" if k == 0 else ""),
             f"fault: {main_fault.label} (docs/theory.md §9.1 [A])", f"M9: {weights_txt}",
             "M1: variant B", "M5: output mode B"]))
    plant = SMIB_PLANTS[0]
    per_fault = {f.label: _smib_values(_pick(smib, plant, f), w) for f in SMIB_FAULTS}
    verdicts = [value_verdict(SMIB_REPORTED, v) for v in per_fault.values()]
    fit = [float(np.sqrt(np.mean(np.log10(v / np.array(SMIB_REPORTED)) ** 2)))
           for v in per_fault.values()]
    lost = [k for k, v in per_fault.items() if not np.isfinite(v[0])]
    best = min((k for k, e in zip(per_fault, fit) if np.isfinite(e)),
               key=lambda k: fit[list(per_fault).index(k)], default="none")
    claims.append(claim(
        "fault readings", "the fault is on 'the first transmission line' (circuit and end "
        "not stated): which reading the reported J support",
        dict(zip(SMIB_CONTROLLERS, SMIB_REPORTED)),
        {k: dict(zip(SMIB_CONTROLLERS, v)) for k, v in per_fault.items()}, "new result",
        "per reading, verdict and RMS log10 ratio to the reported triple: " + "; ".join(
            f"{k}: {v}, {e:.3f}" for k, v, e in zip(per_fault, verdicts, fit))
        + f". The exciter-only run loses synchronism on {', '.join(lost) or 'none'} "
          f"(the dissertation reports a finite J); the reading that fits best is {best}",
        [f"plant: {plant.label}", f"M9: {weights_txt}"]))
    claims.append(claim(
        "two-axis", "the design model assumes E'_d = 0 (one-axis machine); the seed does not "
        "say what the controller does on a two-axis one", None,
        {f"T'qo = {k}": {c: r.J(w)[0] for c, r in v.items()} for k, v in sweep.items()},
        "new result", f"{two_axis}. This is a property of the controller (its design model "
        "leaves out the q-axis transient), not of the simulation",
        [f"plant: {TQO_PLANT.label}", f"fault: {main_fault.label}", f"M9: {weights_txt}",
         "M6"]))
    table = weight_table(smib, wscc9)
    claims.append(_weights_claim(table))
    files = _smib_figures([r for r in smib if r.fault == main_fault], out_dir)
    tables = [write_csv(out_dir / "J.csv", _run_rows(smib, "smib")),
              write_csv(out_dir / "weights.csv", table)]
    return StudyResult("c3-smib", claims=claims, figures=files[:-1],
                       tables=tables + files[-1:], **describe_smib(gains)._asdict())


#: The plant and the q-axis transient time constants (s) of the two-axis finding: the
#: one-axis design model (None), short and long T'qo, and the case's own (1 s).
TQO_PLANT = SMIB_PLANTS[1]
TQO_VALUES = (None, 0.05, 0.2, "data")


def tqo_sweep(gains=None) -> dict:
    """PSS and synergetic on the SMIB with the SVC under the first fault reading, with the
    generator one-axis and two-axis at each q-axis transient time constant of
    :data:`TQO_VALUES`: {T'qo text: {controller: Run}}."""
    from synergrid.studies.demo import smib_case

    (syn,) = with_gains(smib_configurations(), gains)["syn"].controllers
    base, fault = smib_case(svc=True), SMIB_FAULTS[0]
    sc = _scenario("smib", fault)
    out = {}
    for tqo in TQO_VALUES:
        case, plant = base, TQO_PLANT
        if tqo is None:
            plant = SMIB_PLANTS[0]
        elif tqo != "data":
            arr = base.mac_con.array.copy()
            col = base.mac_con.spec.names["Tqop"]
            arr[arr[:, col] > 0, col] = tqo
            case = base.with_table("mac_con", arr)
        key = ("one-axis (x_q, no E'_d)" if tqo is None else
               f"{float(base.mac_con.Tqop.max()):g} s (the case's)" if tqo == "data"
               else f"{tqo:g} s")
        out[key] = {label: _simulate(c, ctl, plant, sc, label, fault, False)
                    for label, c, ctl in _smib_setups(case, syn)[1:]}
    return out


def _tqo_note(sweep: dict, w) -> str:
    """The two-axis finding in words: synergetic and PSS J against T'qo."""
    J = {k: {c: r.J(w)[0] for c, r in v.items()} for k, v in sweep.items()}
    one, *two = J.values()
    syn = [v["synergetic"] for v in two]
    pss = [v["PSS (3.72)"] for v in [one, *two]]
    return (f"the synergetic J is {one['synergetic']:.3g} on the one-axis machine and "
            f"{np.nanmin(syn):.3g}-{np.nanmax(syn):.3g} on the two-axis one at every T'qo "
            f"tried ({', '.join(list(J)[1:])}), while the PSS's stays within "
            f"{np.nanmin(pss):.3g}-{np.nanmax(pss):.3g}: the design model assumes E'_d = 0")


def exciter_only_mode(plant: Plant) -> complex:
    """The least-damped oscillatory mode (1/s) of the exciter-only SMIB on ``plant``,
    linearised at its operating point (:func:`synergrid.analysis.modal.modes`): a positive
    real part is why the exciter-only run loses synchronism whatever the fault."""
    from synergrid.analysis.modal import modes
    from synergrid.dynamics import build
    from synergrid.studies.demo import smib_case

    bare = smib_case(svc=plant.svc).copy()
    bare.tables.pop("pss_con")
    models = None if plant.model is None else uniform_models(bare, plant.model)
    ev = modes(build(bare, models=models)).eigenvalues
    ev = ev[ev.imag > 0]
    return complex(ev[np.argmax(ev.real)])


def _smib_reason(runs: Sequence[Run], w, plant: Plant) -> str:
    J = _smib_values(runs, w)
    lost = [r.controller for r in runs if not r.ok]
    if lost:
        pair = "holds" if J[2] < J[1] else "does not hold"
        text = f"{', '.join(lost)} lost synchronism on this plant; synergetic < PSS {pair}"
        if SMIB_CONTROLLERS[0] in lost:
            mode = exciter_only_mode(plant)
            text += (f"; the exciter-only SMIB {'with' if plant.svc else 'without'} the SVC "
                     f"has the electromechanical mode {mode.real:+.3g} ± {mode.imag:.2f}j "
                     "1/s (linearised at the operating point): "
                     + ("small-signal unstable, so its swing grows after any fault and its J "
                        "is not finite" if mode.real > 0 else "small-signal stable, so the "
                        "fault itself takes it out of synchronism"))
        return text
    volt = np.array([r.terms[0, 2] * w[2] for r in runs]) / J
    ratio = J[2] / J[1]
    swing = [_peak_to_peak(runs[0].result, a, a + 2.0) for a in (2.0, T_FINAL - 2.0)]
    return (f"the exciter-only swing is not damped (peak to peak {swing[0]:.3g} rad over "
            f"2-4 s, {swing[1]:.3g} rad over the last 2 s of t_f), so its J grows with "
            f"t_f; synergetic/PSS ratio {ratio:.3g} (dissertation 0.622); the terminal-voltage "
            f"term is {', '.join(f'{v:.0%}' for v in volt)} of the three J, most of it the "
            "dip while the fault is on, which no excitation controller removes, so the "
            "values follow k3 (decided once on all nine reported numbers: the claim "
            "'weights')")


def run_wscc9(*, out_dir, quick: bool = False, progress: bool = True,
               gains=None) -> StudyResult:
    """c3-9bus: PSS against synergetic, both plants and fault ends; Table 3.2.  ``quick``
    changes nothing (8 runs).  ``gains``: tuned gains (:func:`retuning_wscc9`)."""
    out_dir = Path(out_dir)
    n = len(WSCC9_PLANTS) * len(WSCC9_FAULTS)
    with _bar(n * (1 + len(RD.VARIANTS)), "c3-9bus", progress) as bar:
        runs = wscc9_runs(progress=bar, gains=gains)
        variants = _wscc9_variants(gains, bar)
    w = objectives.ISE_WEIGHTS
    weights_txt = f"k = ({w[0]:g}, {w[1]:g}, {w[2]:g}), t_f = {T_FINAL:g} s"
    reported = {"PSS": list(TABLE_3_2["PSS"]), "synergetic": list(TABLE_3_2["synergetic"])}
    claims = []
    for plant in WSCC9_PLANTS:
        for fault in WSCC9_FAULTS:
            sel = _pick(runs, plant, fault)
            v = _wscc9_values(sel, w)
            ours = {"PSS": v[:3], "synergetic": v[3:]}
            pairs = [value_verdict([TABLE_3_2["PSS"][i], TABLE_3_2["synergetic"][i]],
                                   [v[i], v[3 + i]]) for i in range(3)]
            main = plant == WSCC9_PLANTS[0] and fault == WSCC9_FAULTS[0]
            pss = next(r for r in sel if r.controller == "PSS")
            matrix = [under(RD.VARIANTS[0].text, _worst(pairs),
                            f"synergetic {', '.join(f'{x:.4g}' for x in v[3:])}")]
            for variant in RD.VARIANTS[1:]:
                syn = variants[(plant, fault, variant)]
                J = syn.J(w)
                matrix.append(under(variant.text, _worst([value_verdict(
                    [TABLE_3_2["PSS"][i], TABLE_3_2["synergetic"][i]], [v[i], J[i]])
                    for i in range(3)]) if syn.ok else "differs",
                    f"synergetic {', '.join(f'{x:.4g}' for x in J)}" if syn.ok
                    else f"synergetic {syn.status}"))
            claims.append(claim(
                "Table 3.2" if main else f"Table 3.2, {plant.label}, {fault.label}",
                "J_i (3.76): synergetic far below the PSS on every generator", reported, ours,
                _worst(pairs),
                f"per generator: {', '.join(pairs)}; the PSS's J_i are "
                f"{_spread(v[:3]):.1%} apart (dissertation 1.2 %): its angle term "
                f"{pss.terms[:, 0].mean():.3g} is the common drift of the absolute angles, "
                "which the synergetic controllers pull back",
                [f"plant: {plant.label}" + (" (M6)" if main else ""),
                 f"fault: line 6-9, {fault.label} (docs/theory.md §9.1 [A])",
                 f"M9: {weights_txt}, own-angle deviations", "M1: variant A",
                 "M5: output mode B", "M3: sigma = +1, literal adaptation"], under=matrix))
    main = _pick(runs, WSCC9_PLANTS[0], WSCC9_FAULTS[0])
    claims.append(_reference_claim(next(r for r in main if r.controller == "PSS"), w))
    files = _wscc9_figures([r for r in runs if r.fault == WSCC9_FAULTS[0]], out_dir)
    tables = [write_csv(out_dir / "J.csv", _run_rows(runs, "wscc9"))]
    return StudyResult("c3-9bus", claims=claims, figures=files[:-1],
                       tables=tables + files[-1:], **describe_wscc9(gains)._asdict())


def _wscc9_variants(gains, progress) -> dict:
    """The synergetic controllers of the 9-bus study under every other controller reading
    (:data:`synergrid.studies.readings.VARIANTS`: σ = -1, the output limits, the case's
    PSS limits taken from its ``pss_con``), on every plant and fault end, keyed (plant,
    fault, reading)."""
    from synergrid import cases
    from synergrid.control import with_case_limits

    case = cases.load("wscc9")
    label, bare, syn = _wscc9_setups(gains)[1]
    out = {}
    for plant in WSCC9_PLANTS:
        for fault in WSCC9_FAULTS:
            sc = _scenario("wscc9", fault)
            for v in RD.VARIANTS[1:]:
                ctl = with_case_limits(tuple(dataclasses.replace(
                    c, sigma=v.sigma, output_limit=v.output_limit) for c in syn), case)
                out[(plant, fault, v)] = _simulate(bare, ctl, plant, sc, label, fault, False)
                _tick(progress)
    return out


def _reference_claim(pss: Run, w) -> dict:
    """Own angles or angles relative to machine 1 in J: which fits Table 3.2's PSS row."""
    reported = np.array(TABLE_3_2["PSS"])
    own, rel1 = pss.terms @ np.asarray(w), pss.terms_rel1[0] @ np.asarray(w)
    fit = {k: float(np.sqrt(np.mean(np.log10(v / reported) ** 2)))
           for k, v in (("own", own), ("rel1", rel1))}
    return claim(
        "angle reference", "Table 3.2: the PSS's J_i are nearly equal on all three generators "
        "(generator 1 included)", {"PSS": list(reported)},
        {"PSS, own angles": own, "PSS, relative to machine 1": rel1}, "new result",
        f"spread of the three J_i {_spread(own):.1%} with own angles, {_spread(rel1):.0%} "
        f"relative to machine 1 (dissertation {_spread(reported):.1%}); RMS log10 ratio to "
        f"the row {fit['own']:.3f} against {fit['rel1']:.3f}.  Relative to itself generator 1 "
        "has no angle term, so only own angles can give it a J_1 like the others: the "
        "default of every J (objectives.ANGLE_REFERENCE)",
        [f"plant: {pss.plant.label}", f"fault: {pss.fault.label}", "M9"])


def toy_runs() -> tuple:
    """The toy study's runs: example 2 over lambda (K = 0.1) and over K (lambda = 5),
    example 3 under sliding mode by eta and under the synergetic law by K."""
    from synergrid.studies import toy

    return ([toy.example2(lam, 0.1) for lam in (2.0, 5.0, 10.0)],
            [toy.example2(5.0, K) for K in (0.05, 0.1, 0.5, 1.0)],
            {eta: toy.example3(eta=eta) for eta in (0.0, 2.0, 5.0)},
            {K: toy.example3(K=K) for K in (1.0, 0.1)})


def run_toy(*, out_dir, quick: bool = False, progress: bool = True) -> StudyResult:
    """toy: examples 2 and 3 (Figs 3.1-3.7) and the chattering table (docs/theory.md §4).
    ``quick`` changes nothing."""
    from synergrid.studies import toy

    out_dir = Path(out_dir)
    with _bar(3, "toy", progress) as bar:
        by_lam, by_K, smc, syn = toy_runs()
        bar.update(2)
        x = [(f"x{i + 1}", i) for i in range(3)]
        specs = [
            ("fig3_1", "Fig 3.1: example 2, x2 for several lambda (K = 0.1)",
             [("x2", by_lam, lambda r: r.x[:, 1])]),
            ("fig3_2", "Fig 3.2: example 2, x2 for several K (lambda = 5)",
             [("x2", by_K, lambda r: r.x[:, 1])]),
            ("fig3_3", "Fig 3.3: example 2, the states for lambda = 5, K = 1",
             [(n, [by_K[-1]], lambda r, i=i: r.x[:, i]) for n, i in x]),
            ("fig3_4", "Fig 3.4: example 3, sliding mode with eta = 0",
             _example3_panels([smc[0.0]])),
            ("fig3_5", "Fig 3.5: example 3, sliding mode with eta = 2 and 5",
             _example3_panels([smc[2.0], smc[5.0]])),
            ("fig3_6", "Fig 3.6: example 3, synergetic control with K = 1",
             _example3_panels([syn[1.0]])),
            ("fig3_7", "Fig 3.7: example 3, synergetic control with K = 0.1",
             _example3_panels([syn[0.1]]))]
        figs, figures = [], []
        for stem, title, panels in specs:
            figs.append(toy.figure(panels, title))
            figures += save_both(figs[-1], out_dir / stem)
        traces = _figure_traces(figs, out_dir)
        bar.update(1)
    settle_K = [toy.settling(r)[0] for r in (by_K[0], by_K[-1])]
    settle_lam = [toy.settling(r)[0] for r in (by_lam[0], by_lam[-1])]
    stats_smc = [toy.chattering(smc[e]) for e in (2.0, 5.0)]
    stats_syn = [toy.chattering(syn[K]) for K in (1.0, 0.1)]
    claims = [
        claim("K", "example 2: a smaller K settles faster (lambda = 5)", None,
              {"settling K = 0.05 (s)": settle_K[0], "settling K = 1 (s)": settle_K[1]},
              "reproduced" if settle_K[0] < settle_K[1] else "differs",
              "2 % settling time of x2 (the dissertation shows the curves, no number)",
              ["M7: initial condition {-5, 3, -2}"]),
        claim("lambda", "example 2: a larger lambda settles faster (K = 0.1)", None,
              {"settling lambda = 2 (s)": settle_lam[0],
               "settling lambda = 10 (s)": settle_lam[1]},
              "reproduced" if settle_lam[1] < settle_lam[0] else "differs",
              "2 % settling time of x2 (the dissertation shows the curves, no number)",
              ["M7: initial condition {-5, 3, -2}"]),
        claim("chattering", "example 3: sliding mode chatters, the synergetic law does not",
              None,
              {"sign changes of phi in [5, 6] s, eta = 2, 5": [s.sign_changes for s in stats_smc],
               "same, synergetic K = 1, 0.1": [s.sign_changes for s in stats_syn],
               "TV(u), eta = 2, 5": [s.total_variation for s in stats_smc],
               "TV(u), K = 1, 0.1": [s.total_variation for s in stats_syn]},
              "reproduced" if min(s.sign_changes for s in stats_smc) > 100 and
              max(s.sign_changes for s in stats_syn) == 0 else "differs",
              "RK4 at 1 ms with the control held over each step (a sampled controller)",
              ["docs/theory.md §4.3: example 3 as decoded"]),
    ]
    return StudyResult("toy", claims=claims, figures=figures, tables=[traces],
                       **describe_toy((by_lam, by_K, smc, syn))._asdict())


def _example3_panels(runs) -> list:
    """x1, x2, phi (the distance from the hyperplane phi = 0) and u of example-3 runs."""
    return [("x1", runs, lambda r: r.x[:, 0]), ("x2", runs, lambda r: r.x[:, 1]),
            ("phi", runs, lambda r: r.phi), ("u", runs, lambda r: r.u)]


def _figure_traces(figures: Sequence, out_dir: Path) -> Path:
    """Every line drawn in ``figures`` (sharing one time grid) as one CSV, read back from
    the figures themselves, so the file holds exactly what was plotted."""
    series, t = {}, None
    for fig in figures:
        for ax in fig.axes:
            for line in ax.get_lines():
                t = line.get_xdata() if t is None else t
                series[f"{ax.get_ylabel()} [{line.get_label()}]"] = line.get_ydata()
    return write_traces(out_dir / "traces.csv", t, series)


# ---------------------------------------------------------------------- figures and tables
def _run_rows(runs: Sequence[Run], system: str) -> list[dict]:
    rows = []
    for r in runs:
        for i, terms in enumerate(r.terms):
            rows.append({"system": system, "plant": r.plant.label, "fault": r.fault.label,
                         "controller": r.controller, "status": r.status, "machine": i + 1,
                         "int_ddelta2": terms[0], "int_domega2": terms[1], "int_dvt2": terms[2],
                         "J": r.J()[i]})
    return rows


def _plot(panels, out_dir: Path, stem: str, title: str, traces: dict) -> list[Path]:
    """One figure of ``panels`` (ylabel, runs, pick(result) -> (nt,) array), every run a
    line; every line is added to ``traces``."""
    from synergrid.studies.figures import new_figure

    fig = new_figure(len(panels), title, height=2.2 if len(panels) > 1 else 2.6)
    for ax, (ylabel, runs, pick) in zip(fig.axes, panels):
        for r in runs:
            t, y = _every(r.result.t), _every(pick(r.result))
            ax.plot(t, y, linewidth=1.0, label=r.controller)
            traces[f"{ylabel} [{r.controller}]".replace("\n", ", ")] = y
        ax.set_ylabel(ylabel, fontsize=8)
        ax.grid(True, alpha=0.3)
    fig.axes[0].legend(fontsize=8)
    fig.axes[-1].set_xlabel("time (s)")
    return save_both(fig, out_dir / stem)


def _every(y: np.ndarray) -> np.ndarray:
    """Every 10th point (5 ms at the default step): what the figures and traces hold."""
    return y[::10]


def _figures(runs: Sequence[Run], plants: Sequence[Plant], specs, out_dir: Path,
             system: str) -> list[Path]:
    """One figure per spec (stem, title, ylabel, pick), a panel per plant, and the CSV of
    every trace drawn."""
    traces: dict = {}
    files = []
    by_plant = [(p, [r for r in runs if r.plant == p]) for p in plants]
    for stem, title, ylabel, pick in specs:
        panels = [(f"{ylabel}\n{p.label}", sel, pick) for p, sel in by_plant]
        files += _plot(panels, out_dir, stem, f"{title} ({system})", traces)
    t = _every(by_plant[0][1][0].result.t)
    return files + [write_traces(out_dir / "traces.csv", t, traces)]


def _smib_figures(runs: Sequence[Run], out_dir: Path) -> list[Path]:
    """Figs 3.9-3.11, one panel per plant (the scenario file's fault reading)."""
    return _figures(runs, SMIB_PLANTS, (
        ("fig3_9_angle", "Fig 3.9: power angle of the generator", "delta (deg)",
         lambda r: np.degrees(r.delta[:, 0, 0])),
        ("fig3_10_speed", "Fig 3.10: angular speed of the generator", "omega (pu)",
         lambda r: r.omega[:, 0, 0]),
        ("fig3_11_voltage", "Fig 3.11: terminal voltage of the generator", "V_T (pu)",
         lambda r: r.Vt[:, 0, 0])), out_dir, "SMIB")


def _wscc9_figures(runs: Sequence[Run], out_dir: Path) -> list[Path]:
    """Figs 3.13-3.17, one panel per plant (the bus-6 end fault)."""
    def rel(i):
        return lambda r: np.degrees(r.delta[:, 0, r.machine_index(i)]
                                    - r.delta[:, 0, r.machine_index(1)])

    def speed(i):
        return lambda r: r.omega[:, 0, r.machine_index(i)]

    return _figures(runs, WSCC9_PLANTS, (
        ("fig3_13_delta21", "Fig 3.13: relative rotor angle 2-1", "delta21 (deg)", rel(2)),
        ("fig3_14_delta31", "Fig 3.14: relative rotor angle 3-1", "delta31 (deg)", rel(3)),
        ("fig3_15_speed1", "Fig 3.15: speed of generator 1", "omega1 (pu)", speed(1)),
        ("fig3_16_speed2", "Fig 3.16: speed of generator 2", "omega2 (pu)", speed(2)),
        ("fig3_17_speed3", "Fig 3.17: speed of generator 3", "omega3 (pu)", speed(3))),
        out_dir, "WSCC 9-bus")


def _peak_to_peak(result, t0: float, t1: float) -> float:
    """Peak-to-peak rotor angle (rad) of machine 1 over [t0, t1]."""
    sel = (result.t >= t0) & (result.t <= t1)
    d = result.delta[sel, 0, 0]
    return float(d.max() - d.min())


def _spread(v: np.ndarray) -> float:
    return float((np.max(v) - np.min(v)) / np.mean(v))


def _worst(verdicts: Sequence[str]) -> str:
    order = ("differs", "reproduced in order only", "reproduced")
    return next(v for v in order if v in verdicts)


__all__ = ["run_toy", "run_smib", "run_wscc9", "describe_toy", "describe_smib",
           "describe_wscc9", "toy_runs", "smib_runs", "wscc9_runs", "weight_table",
           "smib_configurations", "wscc9_configurations", "retuning_smib", "retuning_wscc9",
           "Plant", "Fault", "Run", "SMIB_PLANTS", "SMIB_FAULTS", "WSCC9_PLANTS",
           "WSCC9_FAULTS", "WEIGHT_CANDIDATES", "SMIB_REPORTED", "TABLE_3_2", "WSCC9_GAINS"]
