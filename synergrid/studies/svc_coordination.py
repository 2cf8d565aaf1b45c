"""Chapter 4: coordinating the synergetic excitation controller with an SVC damping
controller (dissertation Table 4.2, Figs 4.4-4.8 and 4.10-4.14).

- **c4-smib-fault** (Table 4.2, Figs 4.4-4.5): the ``smib_svc`` case (Table 4.1 machine,
  appendix A's SVC at bus 2) with four configurations of Table 4.2: the SVC damping
  controller alone, the synergetic controller alone (the chapter-3 SMIB law and gains),
  the PSS alone, and the coordinated pair (the SMIB+SVC synergetic law of docs/theory.md
  §3.2 with Table 4.2's adaptive gains, and the SVC damping controller of §3.4).  Fault on
  line 2-3 at 0.5 s, removed after 40 ms, reconnected after 60 ms (§9.1).  J is eq 4.26
  (eq 3.70 plus the SVC-bus voltage term).  Claim: the coordinated design has the
  smallest J.
- **c4-smib-pgen** (Figs 4.6-4.8): the coordinated pair from low to high generation, the
  load flow re-solved for each level.  The seed gives no levels; we take P_gen = 0.5,
  0.7, 0.9 (the case) and 1.1 pu.  Claim: every level stays stable and its swing decays.
- **c4-tas-svc** (Figs 4.10-4.14): two-area system; the synergetic controllers without
  the SVC (chapter-4 gains without SVC, ``kundur``), coordinated with the SVC damping
  controller at bus 101 (chapter-4 gains with SVC, ``kundur_svc``), and the GA-tuned PSS.
  Fault on 3-101 at 0.1 s, removed 0.19 s, reconnected 0.24 s.  J is eq 3.76 over every
  machine (the same J for the three, with or without an SVC).  Claim: the coordinated
  design has the smallest J.

The SVC damping controller's input is not stated for the SMIB: we take the active power
of the unfaulted 2-3 circuit (docs/theory.md §3.4 [A], M10).  On the two-area system it is
"the tie line power in one of the lines connecting the two areas": the unfaulted 3-101
circuit.  Both plants (one-axis, two-axis) are reported.

Every claim is also judged with the synergetic controllers under the other controller
readings (its ``under``; :data:`synergrid.studies.readings.VARIANTS`: σ = -1, M3; mode B's
output limits, M12), the other configurations' runs shared.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from synergrid.studies import comparison as C
from synergrid.studies import readings as RD
from synergrid.studies.reproduce.result import under
from synergrid.studies.reproduce.retune import Retuning, Target, with_gains

STUDIES = ("c4-smib-fault", "c4-smib-pgen", "c4-tas-svc")
#: Table 4.2 (docs/theory.md §9.2).
SVC_ALONE = {"KS": 80.1749, "Tws": 6.4087, "T1": 0.1687, "T2": 0.4753}
SVC_COORDINATED = {"KS": 3.3564, "Tws": 9.9978, "T1": 0.7009, "T2": 7.009}
SYNERGETIC_COORDINATED = {"alpha": 13.5, "K": 0.75, "kc": 3.5, "gamma1": 7.9677,
                          "gamma2": 8.4808}
#: The two-area gains with the SVC (docs/theory.md §9.2).
TAS_SVC_GAINS = {2: {"alpha": 30.2376, "gamma1": 14.309, "gamma2": 4.8233, "K": 1.5801,
                     "kc": 3.5628},
                 3: {"alpha": 29.2058, "gamma1": 35.4854, "gamma2": 8.1182, "K": 1.2720,
                     "kc": 5.7237}}
TAS_SVC_DAMPING = {"KS": 3.5949, "Tws": 10.0, "T1": 0.7655, "T2": 7.655}
#: The SMIB reactances of Table 4.1: X1 = x'_d + x_T, X2 = x_L1 || x_L2 (§3.1).
X1, X2 = 0.5, 0.93 * 0.5 / 1.43
#: Generation levels of c4-smib-pgen (pu on 100 MVA; the seed gives none).
LEVELS = (0.5, 0.7, 0.9, 1.1)
#: A level's swing "decays" when its largest speed deviation over the last DECAY_WINDOW
#: seconds is below DECAY_RATIO of its largest over the whole run.
DECAY_WINDOW, DECAY_RATIO = 2.0, 0.1
READINGS_SMIB = ["M1", "M3", "M6", "M8", "M9", "M10"]
READINGS_TAS = ["M1", "M3", "M5", "M6", "M9", "M10"]


def run(study: str, *, out_dir: Path, quick: bool = False, progress: bool = True,
        gains: dict | None = None) -> C.ComparisonResult:
    """Run ``study`` (one of :data:`STUDIES`); figures and tables in ``out_dir``.

    ``quick`` changes nothing here (every run is one short simulation); it is accepted so
    that every study has the same signature.  ``progress`` shows a bar over the runs.
    ``gains``: tuned gains by configuration key (``reproduce --retune``, :func:`retuning`)
    replacing the seed's."""
    if study not in STUDIES:
        from synergrid.errors import SynergridError
        raise SynergridError(f"unknown study {study!r}; one of {', '.join(STUDIES)}")
    started = time.perf_counter()
    res = {"c4-smib-fault": _smib_fault, "c4-smib-pgen": _smib_pgen,
           "c4-tas-svc": _tas_svc}[study](Path(out_dir), quick, progress, gains)
    res.system, res.scenario, res.controllers = describe(study, gains)
    res.seconds = time.perf_counter() - started
    return res


def describe(study: str, gains: dict | None = None):
    """What ``study`` runs (:func:`synergrid.studies.comparison.describe`): the SMIB+SVC
    case (at every generation level for c4-smib-pgen) or the two-area case with the SVC,
    the scenario and the configurations compared."""
    from synergrid import cases

    if study == "c4-tas-svc":
        case = cases.load("kundur_svc")
        configs = with_gains(tas_configurations(), gains)
        used = [case] + [c.case for c in configs.values() if c.case is not None]
        return C.describe(used, [_scenario("kundur_svc")], configs, case)
    configs = with_gains(smib_configurations(), gains)
    if study == "c4-smib-pgen":
        configs = {"coordinated": configs["coordinated"]}
    case = cases.load("smib_svc")
    text = C.describe([case], [_scenario("smib_svc")], configs, case)
    if study == "c4-smib-pgen":
        levels = ", ".join(f"{p:g}" for p in LEVELS)
        text = text._replace(system=f"{text.system}; generation at bus 1: {levels} pu, the "
                                    "load flow solved again at each")
    return text


def smib_configurations() -> dict[str, C.Configuration]:
    """The four columns of Table 4.2, by key."""
    from synergrid.control import (SMIBSVC, SVCDampingController, SynergeticExciterController,
                                   TieLinePower)
    from synergrid.studies.demo import SMIB_GAINS

    signal = TieLinePower(2, 3, 2)
    syn = SynergeticExciterController(machine=1, variant="B", output="B", **SMIB_GAINS)
    coordinated = (SynergeticExciterController(machine=1, variant="B", output="B",
                                               svc=SMIBSVC(X1=X1, X2=X2, bus=2),
                                               **SYNERGETIC_COORDINATED),
                   SVCDampingController(svc_bus=2, signal=signal, **SVC_COORDINATED))
    return {"svc": C.Configuration("SVC damping only", (SVCDampingController(
                svc_bus=2, signal=signal, **SVC_ALONE),)),
            "syn": C.Configuration("synergetic only", (syn,)),
            "pss": C.Configuration("PSS only", pss=True),
            "coordinated": C.Configuration("coordinated synergetic + SVC", coordinated)}


def tas_configurations() -> dict[str, C.Configuration]:
    """Synergetic without the SVC, coordinated with the SVC at bus 101, and the PSS."""
    from synergrid import cases
    from synergrid.control import SVCDampingController, SynergeticExciterController, TieLinePower
    from synergrid.studies.demo import CHAPTER4_GAINS

    def synergetic(gains):
        return tuple(SynergeticExciterController(machine=m, variant="A", output="B", **g)
                     for m, g in gains.items())

    kundur = cases.load("kundur")
    damping = SVCDampingController(svc_bus=101, signal=TieLinePower(3, 101, 2),
                                   **TAS_SVC_DAMPING)
    return {"syn": C.Configuration("synergetic without SVC", synergetic(CHAPTER4_GAINS),
                                   case=kundur),
            "coordinated": C.Configuration("coordinated synergetic + SVC (bus 101)",
                                           synergetic(TAS_SVC_GAINS) + (damping,)),
            "pss": C.Configuration("PSS (GA-tuned)", pss=True, case=kundur)}


def retuning(study: str) -> Retuning:
    """What ``reproduce STUDY --retune`` tunes (docs/theory.md §6 ranges): on the SMIB the
    SVC damping controller alone, the synergetic controller alone (α, K, k_c: the
    chapter-3 law has no adaptation) and the coordinated pair, each on the study's fault
    and J (eq 4.26); c4-smib-pgen the coordinated pair at the case's generation; on the
    two-area system the synergetic controllers without the SVC and the coordinated set
    with the SVC damping controller at bus 101.  The PSSs are the case's, not tuned."""
    from synergrid import cases

    if study == "c4-tas-svc":
        return Retuning((Target("syn", ("syn2", "syn3")),
                         Target("coordinated", ("syn2", "syn3", "svcd101"))),
                        tas_configurations, lambda: cases.load("kundur_svc"),
                        lambda quick: _scenario("kundur_svc"),
                        note="The GA-tuned PSS is the case's, not retuned.")
    smib = (Target("svc", ("svcd2",)), Target("syn", ("syn1",),
                                              params={"syn": ("alpha", "K", "kc")}))
    return Retuning(((smib if study == "c4-smib-fault" else ())
                     + (Target("coordinated", ("syn1", "svcd2")),)),
                    smib_configurations, lambda: cases.load("smib_svc"),
                    lambda quick: _scenario("smib_svc"), options={"svc_bus": 2},
                    note="The PSS (eq 3.72) is the case's, not retuned.")


def generation_case(level: float):
    """``smib_svc`` with the generator at bus 1 producing ``level`` pu (the load flow is
    solved again when the case is built)."""
    from synergrid import cases

    case = cases.load("smib_svc")
    bus = case.bus.array.copy()
    row = int(np.flatnonzero(np.rint(case.bus.number) == 1)[0])
    bus[row, 3] = level
    return case.with_table("bus", bus)


def _scenario(name: str):
    from synergrid.studies.two_area import scenario

    return scenario(name)


def _synergetic(config: C.Configuration) -> bool:
    from synergrid.control import SynergeticExciterController

    return any(isinstance(c, SynergeticExciterController) for c in config.controllers)


def _compare(case, sc, configs, plants, options, progress, desc) -> dict:
    """Every configuration on every plant, keyed (plant, key); the synergetic ones also
    under every other controller reading, keyed (plant, key, variant tag)."""
    from tqdm.auto import tqdm

    jobs = [(plant, key, v) for plant in plants for key, config in configs.items()
            for v in (RD.VARIANTS if _synergetic(config) else RD.VARIANTS[:1])]
    runs = {}
    with tqdm(total=len(jobs), desc=desc, disable=not progress, leave=False) as bar:
        for plant, key, v in jobs:
            config = configs[key] if v == RD.VARIANTS[0] else v.apply(configs[key])
            base = config.case if config.case is not None else case
            runs[(plant, key) if v == RD.VARIANTS[0] else (plant, key, v.tag)] = \
                C.run_configuration(case, sc, config, models=C.one_axis(base, C.PLANTS[plant]),
                                    options=options if base.has("shc_con") else None)
            bar.update()
    return runs


def _under_variant(runs: dict, plant: str, configs, v) -> dict:
    """The runs of ``plant`` by key with the synergetic configurations under reading
    ``v``."""
    return {k: runs.get((plant, k, v.tag), runs[(plant, k)]) if v != RD.VARIANTS[0]
            else runs[(plant, k)] for k in configs}


def _wins(runs: dict, best: str) -> tuple[bool, dict]:
    values = {r.label: float(r.J[0]) for r in runs.values()}
    label = runs[best].label
    return all(values[label] < v for k, v in values.items() if k != label), values


def _best_claim(res, plant, runs, best, text, dissertation, readings,
                multimachine=False) -> None:
    """Claim "``best`` has the smallest J of ``runs``" (a lost run scores the penalty),
    judged under every controller reading too (``res.runs`` holds their runs)."""
    wins, values = _wins(runs, best)
    ranked = " < ".join(sorted(values, key=values.get))
    label = runs[best].label
    matrix = []
    for v in RD.VARIANTS:
        other = _under_variant(res.runs, plant, runs, v)
        matrix.append(under(v.text, "reproduced" if _wins(other, best)[0] else "differs",
                            ", ".join(f"{r.label} {r.describe()}" for r in other.values())))
    reason = f"our order is {ranked}"
    if not wins:
        reason += (f"; {label} is {100 * (values[label] / min(values.values()) - 1):.1f} % "
                   "above the smallest")
        one = next((c for c in res.claims if c["id"] == f"{res.study}.one-axis"), None)
        if plant == "two-axis" and one is not None and one["verdict"] == "reproduced":
            reason += (f"; it holds on the one-axis plant, the controller's design model "
                       f"(E'_d = 0: {one['ours'].split(': ', 1)[-1]}), so the q-axis "
                       "transient the design leaves out is what moves the order (c3-smib's "
                       "two-axis claim measures it on the SMIB)")
    if multimachine:
        reason += C.angle_readings(list(runs.values()))
    res.claims.append(C.claim(
        f"{res.study}.{plant}", text, dissertation,
        f"{plant}: " + ", ".join(f"{r.label} {r.describe()}" for r in runs.values()),
        "reproduced" if wins else "differs", reason + C.rest_note(runs.values()), readings,
        under=matrix))


def _smib_fault(out: Path, quick: bool, progress: bool, gains) -> C.ComparisonResult:
    from synergrid import cases

    case, sc = cases.load("smib_svc"), _scenario("smib_svc")
    configs = with_gains(smib_configurations(), gains)
    res = C.ComparisonResult("c4-smib-fault")
    res.runs = _compare(case, sc, configs, list(C.PLANTS), {"svc_bus": 2}, progress,
                        res.study)
    for plant in C.PLANTS:
        _best_claim(res, plant, {k: res.runs[(plant, k)] for k in configs}, "coordinated",
                    "The coordinated synergetic + SVC damping design performs best of the "
                    "four of Table 4.2 (Figs 4.4-4.5)", "coordinated best (figures; no J "
                    "reported)", READINGS_SMIB)
    traces = C.Traces()
    for plant in C.PLANTS:
        runs = [res.runs[(plant, k)] for k in configs]
        tag = plant.replace("-", "_")
        res.figures += C.figure(out, f"fig4_4_{tag}", f"Fig 4.4: power angle of the "
                                f"generator ({plant})",
                                [("δ (deg)", [(r.label, r.result.t,
                                               C.relative_angle(r.result, 1, 2))
                                              for r in runs])], traces)
        res.figures += C.figure(out, f"fig4_5_{tag}", f"Fig 4.5: speed of the generator "
                                f"({plant})",
                                [("ω (pu)", [(r.label, r.result.t, r.result.omega[:, 0, 0])
                                             for r in runs])], traces)
    res.tables += _tables(out, res.runs, traces)
    return res


def _smib_pgen(out: Path, quick: bool, progress: bool, gains) -> C.ComparisonResult:
    from tqdm.auto import tqdm

    sc = _scenario("smib_svc")
    config = with_gains(smib_configurations(), gains)["coordinated"]
    plants = list(C.PLANTS)
    res = C.ComparisonResult("c4-smib-pgen")
    with tqdm(total=len(plants) * len(LEVELS) * len(RD.VARIANTS), desc=res.study,
              disable=not progress, leave=False) as bar:
        for plant in plants:
            for level in LEVELS:
                case = generation_case(level)
                for v in RD.VARIANTS:
                    key = (plant, f"P = {level:g}") + (() if v == RD.VARIANTS[0] else (v.tag,))
                    res.runs[key] = C.run_configuration(
                        case, sc, v.apply(config), models=C.one_axis(case, C.PLANTS[plant]),
                        options={"svc_bus": 2})
                    bar.update()
    for plant in plants:
        runs = {k[1]: r for k, r in res.runs.items() if k[0] == plant and len(k) == 2}
        decay = {k: _decay_ratio(r.result) for k, r in runs.items()}
        failed = [k for k, r in runs.items() if not r.ok or not decay[k] < DECAY_RATIO]
        matrix = []
        for v in RD.VARIANTS:
            other = {k: res.runs.get((plant, k, v.tag), runs[k]) if v != RD.VARIANTS[0]
                     else runs[k] for k in runs}
            bad = [k for k, r in other.items()
                   if not r.ok or not _decay_ratio(r.result) < DECAY_RATIO]
            matrix.append(under(v.text, "differs" if bad else "reproduced",
                                ", ".join(f"{k}: {r.describe()}" for k, r in other.items())))
        res.claims.append(C.claim(
            f"c4-smib-pgen.{plant}", "The coordinated controller keeps the SMIB stable and "
            "damped from low to high generation (Figs 4.6-4.8)",
            "stable and damped at every level (figures; levels not given)",
            f"{plant}: " + ", ".join(
                f"{k}: {r.describe()}, late/peak |Δω| {decay[k]:.2g}" for k, r in runs.items()),
            "differs" if failed else "reproduced",
            (f"not damped or not stable at {', '.join(failed)}" if failed else
             f"every level completes and its swing decays (late/peak |Δω| < {DECAY_RATIO})")
            + C.rest_note(runs.values()),
            READINGS_SMIB, under=matrix))
    traces = C.Traces()
    for plant in plants:
        runs = [(k[1], r) for k, r in res.runs.items() if k[0] == plant and len(k) == 2]
        tag = plant.replace("-", "_")
        for number, what, signal in (
                ("4.6", "electrical power (pu)", lambda r: r.Pe[:, 0, 0]),
                ("4.7", "speed (pu)", lambda r: r.omega[:, 0, 0]),
                ("4.8", "terminal voltage (pu)", lambda r: r.Vt[:, 0, 0])):
            res.figures += C.figure(
                out, f"fig{number.replace('.', '_')}_{tag}",
                f"Fig {number}: effect of low to high generation on the {what.split(' (')[0]} "
                f"({plant}, coordinated)",
                [(what, [(key, r.result.t, signal(r.result)) for key, r in runs])],
                traces)
    res.tables += _tables(out, res.runs, traces)
    return res


def _decay_ratio(result) -> float:
    """Largest |ω - 1| over the last :data:`DECAY_WINDOW` s over the largest of the run."""
    if not result.status[0].ok:
        return float("inf")
    dw = np.abs(result.omega[:, 0, 0] - 1.0)
    late = result.t >= result.t[-1] - DECAY_WINDOW
    return float(dw[late].max() / dw.max())


def _tas_svc(out: Path, quick: bool, progress: bool, gains) -> C.ComparisonResult:
    from synergrid import cases
    from synergrid.analysis.objectives import tie_line_power

    case, sc = cases.load("kundur_svc"), _scenario("kundur_svc")
    configs = with_gains(tas_configurations(), gains)
    res = C.ComparisonResult("c4-tas-svc")
    res.runs = _compare(case, sc, configs, list(C.PLANTS), None, progress, res.study)
    for plant in C.PLANTS:
        _best_claim(res, plant, {k: res.runs[(plant, k)] for k in configs}, "coordinated",
                    "The coordinated synergetic + SVC damping design is best of the three "
                    "(Figs 4.10-4.14)", "coordinated best (figures; no J reported)",
                    READINGS_TAS, multimachine=True)
    traces = C.Traces()

    def tie(r):
        p = tie_line_power(r, case, [(3, 101, 2)], sc)[:, 0] * case.basmva
        return p - p[0]

    for plant in C.PLANTS:
        runs = [res.runs[(plant, k)] for k in configs]
        tag = plant.replace("-", "_")
        for number, ylabel, signal, title in (
                ("4.10", "δ31 (deg)", lambda r: C.relative_angle(r, 3, 1),
                 "relative power angle 3 - 1"),
                ("4.11", "δ41 (deg)", lambda r: C.relative_angle(r, 4, 1),
                 "relative power angle 4 - 1"),
                ("4.12", "ΔP (MW)", tie, "tie-line power deviation on line 3-101 (circuit 2)"),
                ("4.13", "ω3 (pu)", lambda r: r.omega[:, 0, r.machine_index(3)],
                 "speed of generator 3"),
                ("4.14", "ω4 (pu)", lambda r: r.omega[:, 0, r.machine_index(4)],
                 "speed of generator 4")):
            res.figures += C.figure(out, f"fig{number.replace('.', '_')}_{tag}",
                                    f"Fig {number}: {title} ({plant})",
                                    [(ylabel, [(r.label, r.result.t, signal(r.result))
                                               for r in runs])], traces)
    res.tables += _tables(out, res.runs, traces)
    return res


def _tables(out: Path, runs: dict, traces: C.Traces) -> list[Path]:
    return [traces.write(out / "traces.csv"),
            C.write_csv(out / "J.csv", [{"plant": k[0], **row} for k, r in runs.items()
                                          for row in C.j_table({" ".join(k[1:]): r})])]


__all__ = ["run", "describe", "retuning", "STUDIES", "smib_configurations", "tas_configurations",
           "generation_case",
           "LEVELS"]
