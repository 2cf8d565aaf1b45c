"""Chapter 3, two-area system (TAS): the synergetic controllers against the GA-tuned PSS
(dissertation Figs 3.19-3.27).

Both studies run the built-in ``kundur`` case with the controllers on generators 2 and 3:
the GA-tuned PSS of the case's ``pss_con`` against the adaptive synergetic controllers
with the chapter-3 gains (docs/theory.md §9.2; variant A, output mode B, the literal
adaptation law, docs/control.md M1, M3, M5), on the one-axis plant the design assumes
(M6) and on the two-axis plant of the case file (the seed's "transient model").

- **c3-tas-I** (Figs 3.19-3.23): three-phase fault on line 3-101 near bus 3 at 0.1 s; the
  rest of the sequence is lost in the seed and taken from chapter 4 (line removed at
  0.19 s, reclosed at 0.24 s; docs/theory.md §9.1, N2).  Claim: both stabilise the
  fault, the synergetic controllers with the smaller J (eq 3.76).
- **c3-tas-II** (Figs 3.25-3.27): the seed lost the case definition; it says only that
  the PSS loses stability there.  We take it from chapter 5's operating condition 2 (one
  13-101 circuit out before the fault, power flow re-solved), as docs/theory.md §9.1
  proposes, and decide between its two scenarios on that one fact: case II is the first
  of scenario II (cleared at 0.26 s, not reclosed) and scenario I (cleared 0.23 s,
  reclosed 0.26 s) in which the PSS loses stability on the plant.  Claim: the synergetic
  controllers keep it stable.  A run with the adaptation off (Γ = 0) says whether a
  difference comes from the adaptive estimate.  Every other clearing reading of
  :data:`synergrid.studies.readings.CASE_II` (the near end opened at 0.12, 0.15 or 0.17 s,
  the case-I sequence on OC2) and the σ pairings of M3 are run too: the claim's ``under``
  says under which combination it holds (the report's readings matrix).

Fig 3.24 (the interconnection terms d̂ of generators 2 and 3) is not drawn: the engine
does not record the controllers' adaptive states.
"""

from __future__ import annotations

import time
from pathlib import Path

from synergrid.learning.plant import oc2_case
from synergrid.simulate.scenario.events import Fault
from synergrid.studies import comparison as C
from synergrid.studies import readings as RD
from synergrid.studies.reproduce.result import under
from synergrid.studies.reproduce.retune import Retuning, Target, with_gains, without_adaptation

STUDIES = ("c3-tas-I", "c3-tas-II")
#: The controlled generators and the tie line of Fig 3.23 (both 101-13 circuits at 101).
CONTROLLED = (2, 3)
#: Case-II candidates in the order they are tried: chapter 5, OC2 scenario II, then I;
#: then the other clearing readings (:data:`synergrid.studies.readings.CASE_II`).
CASE_II_CANDIDATES = tuple(c.file for c in RD.CASE_II)
#: The candidates today's choice of case II is made among (the first in which the PSS
#: loses stability): chapter 5's two OC2 scenarios as the seed states them.
CASE_II_DEFAULTS = CASE_II_CANDIDATES[:2]
READINGS = ["M1", "M3", "M5", "M6", "M9", "N2"]


def run(study: str, *, out_dir: Path, quick: bool = False, progress: bool = True,
        gains: dict | None = None) -> C.ComparisonResult:
    """Run ``study`` ("c3-tas-I" or "c3-tas-II"), write figures and tables to ``out_dir``.

    ``quick`` changes nothing here (every run is one short simulation); it is accepted so
    that every study has the same signature.  ``progress`` shows a bar over the runs.
    ``gains``: tuned synergetic gains (``reproduce --retune``, :func:`retuning`); the
    Γ = 0 run then takes them with the adaptation off.
    """
    if study not in STUDIES:
        from synergrid.errors import SynergridError
        raise SynergridError(f"unknown study {study!r}; one of {', '.join(STUDIES)}")
    started = time.perf_counter()
    out = Path(out_dir)
    res = (_case_one if study == "c3-tas-I" else _case_two)(out, progress,
                                                            configurations(gains))
    res.system, res.scenario, res.controllers = describe(study, gains)
    res.seconds = time.perf_counter() - started
    return res


def configurations(gains: dict | None = None) -> dict[str, C.Configuration]:
    """PSS, synergetic (chapter-3 gains, or the tuned ``gains`` by key), synergetic with
    Γ = 0, and the synergetic controllers under every other controller reading
    (:data:`synergrid.studies.readings.VARIANTS`: σ = -1, the output limits), keyed
    "syn <variant tag>", by key."""
    from synergrid.studies.demo import kundur_configurations

    demo = {run.label: run for run in kundur_configurations()}
    syn = demo["synergetic (chapter 3)"].controllers
    configs = with_gains({"pss": C.Configuration("PSS (GA-tuned)", pss=True),
                          "syn": C.Configuration("synergetic (chapter 3)", syn),
                          "syn_g0": C.Configuration("synergetic, Γ = 0",
                                                    demo["synergetic, no adaptation"]
                                                    .controllers)}, gains)
    if "syn" in (gains or {}):
        configs["syn_g0"] = without_adaptation(configs["syn"], configs["syn_g0"].label)
    for v in RD.VARIANTS[1:]:
        configs[f"syn {v.tag}"] = v.apply(configs["syn"], f"synergetic, {v.text}")
    return configs


def _variant_key(v) -> str:
    """The configuration key of the synergetic controllers under reading ``v``."""
    return "syn" if v == RD.VARIANTS[0] else f"syn {v.tag}"


def describe(study: str, gains: dict | None = None):
    """What ``study`` runs (:func:`synergrid.studies.comparison.describe`): case I the
    ``kundur`` case and its scenario, case II chapter 5's OC2 network and every candidate
    definition (the clearing readings)."""
    from synergrid import cases

    if study == "c3-tas-I":
        case, names = cases.load("kundur"), ("kundur",)
    else:
        case, names = oc2_case(), CASE_II_CANDIDATES
    configs = configurations(gains)
    if study == "c3-tas-I":
        del configs["syn_g0"]
    return C.describe([case], [scenario(n) for n in names], configs, case)


def retuning(study: str) -> Retuning:
    """What ``reproduce STUDY --retune`` tunes: the synergetic controllers of generators 2
    and 3 (docs/theory.md §6 ranges), on the one-axis plant, J of eq 3.76; case II on the
    first candidate definition (chapter 5's OC2 scenario II).  The PSS is GA-tuned in the
    dissertation and the case's; it is not retuned."""
    from synergrid import cases

    one = study == "c3-tas-I"
    return Retuning((Target("syn", tuple(f"syn{m}" for m in CONTROLLED)),), configurations,
                    (lambda: cases.load("kundur")) if one else oc2_case,
                    lambda quick: scenario("kundur" if one else CASE_II_CANDIDATES[0]),
                    note="The GA-tuned PSS is the case's, not retuned"
                         + ("" if one else "; tuned on case II's first candidate "
                            f"definition, {CASE_II_CANDIDATES[0]}") + ".")


def scenario(name: str):
    """examples/scenarios/<name>.toml, cut at the objectives' horizon t_f."""
    from synergrid.analysis.objectives import T_FINAL
    from synergrid.simulate import load_scenario
    from synergrid.studies.demo import scenario_path

    return load_scenario(scenario_path(name)).until(T_FINAL)


def _bar(total: int, progress: bool, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, desc=desc, disable=not progress, leave=False)


def _case_one(out: Path, progress: bool, configs: dict) -> C.ComparisonResult:
    from synergrid import cases

    case, sc = cases.load("kundur"), scenario("kundur")
    res = C.ComparisonResult("c3-tas-I")
    keys = ("pss", *(_variant_key(v) for v in RD.VARIANTS))
    with _bar(len(keys) * len(C.PLANTS), progress, "c3-tas-I") as bar:
        for plant, model in C.PLANTS.items():
            for key in keys:
                res.runs[(plant, key)] = C.run_configuration(
                    case, sc, configs[key], models=C.one_axis(case, model))
                bar.update()
    for plant in C.PLANTS:
        pss = res.runs[(plant, "pss")]
        syn = res.runs[(plant, "syn")]
        verdict, reason = _case_one_verdict(syn, pss)
        res.claims.append(C.claim(
            f"c3-tas-I.{plant}", "Case I: the synergetic controllers damp the fault better "
            "than the GA-tuned PSS (Figs 3.19-3.23), both stable",
            "synergetic better than PSS (figures; no J reported)",
            f"{plant}: synergetic {syn.describe()}, PSS {pss.describe()} (eq 3.76)",
            verdict, reason + C.angle_readings([syn, pss]) + C.rest_note([pss, syn]),
            READINGS, under=[under(v.text, _case_one_verdict(r, pss)[0],
                                   f"synergetic {r.describe()}, PSS {pss.describe()}")
                             for v in RD.VARIANTS
                             for r in (res.runs[(plant, _variant_key(v))],)]))
    traces = C.Traces()
    runs = {plant: [res.runs[(plant, k)] for k in ("pss", "syn")] for plant in C.PLANTS}
    res.figures += _angle_figures(out, runs, traces, ("3.19", "3.20"), "case I")
    res.figures += _speed_figures(out, runs, traces)
    res.figures += _tie_figure(out, runs, case, sc, traces)
    res.tables.append(traces.write(out / "traces.csv"))
    res.tables.append(C.write_csv(out / "J.csv", _rows(res.runs)))
    return res


def _case_one_verdict(syn: C.Run, pss: C.Run) -> tuple[str, str]:
    """Verdict and reason of case I's claim: both stable, the synergetic J the smaller."""
    verdict, reason = C.ordering_verdict({"synergetic": syn.J[0], "PSS": pss.J[0]},
                                         ["synergetic", "PSS"])
    if not (pss.ok and syn.ok):
        lost = [r.label for r in (syn, pss) if not r.ok]
        return "differs", f"{' and '.join(lost)} lost synchronism ({syn.describe()})"
    return verdict, reason


def _case_two(out: Path, progress: bool, configs: dict) -> C.ComparisonResult:
    case = oc2_case()
    res = C.ComparisonResult("c3-tas-II")
    chosen = {}
    keys = ("pss", "syn_g0", *(_variant_key(v) for v in RD.VARIANTS))
    with _bar(len(C.PLANTS) * len(CASE_II_CANDIDATES) * len(keys), progress,
              "c3-tas-II") as bar:
        for plant, model in C.PLANTS.items():
            models = C.one_axis(case, model)
            for name in CASE_II_CANDIDATES:
                sc = scenario(name)
                for key in keys:
                    res.runs[(plant, f"{key} {name}")] = C.run_configuration(
                        case, sc, configs[key], models=models)
                    bar.update()
            lost = [n for n in CASE_II_DEFAULTS if not res.runs[(plant, f"pss {n}")].ok]
            chosen[plant] = (lost or CASE_II_DEFAULTS)[0]
            for key in ("pss", "syn", "syn_g0"):
                res.runs[(plant, key)] = res.runs[(plant, f"{key} {chosen[plant]}")]
    for plant in C.PLANTS:
        pss, syn, g0 = (res.runs[(plant, k)] for k in ("pss", "syn", "syn_g0"))
        verdict, reason = _case_two_verdict(pss, syn, g0, bolted_ms(scenario(chosen[plant])))
        matrix = []
        for reading in RD.CASE_II:
            p = res.runs[(plant, f"pss {reading.file}")]
            for v in RD.VARIANTS:
                s = res.runs[(plant, f"{_variant_key(v)} {reading.file}")]
                matrix.append(under(f"{RD.combination(clearing=reading.text)}; {v.text}",
                                    _case_two_verdict(p, s, None)[0],
                                    f"PSS {p.describe()}, synergetic {s.describe()}"))
        res.claims.append(C.claim(
            f"c3-tas-II.{plant}", "Case II: the PSS loses stability, the synergetic "
            "controllers keep the system stable (Figs 3.25-3.27)",
            "PSS unstable, synergetic stable (figures)",
            f"{plant}, case II = {chosen[plant]}: PSS {pss.describe()}, synergetic "
            f"{syn.describe()}, synergetic with Γ = 0 {g0.describe()}",
            verdict, reason + C.rest_note([pss, syn, g0]), READINGS, under=matrix))
    traces = C.Traces()
    runs = {plant: [res.runs[(plant, k)] for k in ("pss", "syn", "syn_g0")]
            for plant in C.PLANTS}
    res.figures += _angle_figures(out, runs, traces, ("3.25", "3.26"), "case II")
    res.figures += _control_figure(out, runs, traces)
    res.tables.append(traces.write(out / "traces.csv"))
    res.tables.append(C.write_csv(out / "J.csv", _rows(
        {k: r for k, r in res.runs.items() if k[1] not in ("pss", "syn", "syn_g0")})))
    return res


def bolted_ms(sc) -> float:
    """How long (ms) the scenario's first fault is fed from both ends: from the fault to
    the first event after it (the near end opened, the line tripped or the fault cleared)."""
    events = list(sc.events)
    k = next(i for i, ev in enumerate(events) if isinstance(ev, Fault))
    return 1e3 * (events[k + 1].t - events[k].t)


def _case_two_verdict(pss: C.Run, syn: C.Run, g0: C.Run | None,
                      bolted: float | None = None) -> tuple[str, str]:
    """Verdict and reason of case II's claim: the PSS lost, the synergetic run not.
    ``bolted``: how long the fault is fed from both ends (ms), for the reason."""
    if not pss.ok and syn.ok:
        return "reproduced", "the PSS loses synchronism and the synergetic controllers do not"
    if pss.ok:
        return "differs", (f"the PSS is stable in this definition of case II "
                           f"({pss.describe()})")
    reason = f"the synergetic controllers lose synchronism too ({syn.describe()})"
    if g0 is not None and g0.ok:
        reason += (f"; with Γ = 0 they complete ({g0.describe()}), so the adaptive estimate "
                   "winds up while the bolted fault is on")
    elif g0 is not None:
        reason += (f"; with Γ = 0 too ({g0.describe()}), so the adaptive estimate is not "
                   "the cause: this plant does not survive the fault fed from both ends for "
                   f"{bolted:.0f} ms under any of the three controllers")
    return "differs", reason


def _rows(runs: dict) -> list[dict]:
    return [{"plant": plant, **row} for (plant, key), run in runs.items()
            for row in C.j_table({key: run})]


def _lines(runs, signal) -> list:
    return [(r.label, r.result.t, signal(r.result)) for r in runs]


def _angle_figures(out, runs, traces, numbers, which) -> list[Path]:
    files = []
    for number, machine in zip(numbers, (3, 4)):
        panels = [(f"{plant}: δ{machine}1 (deg)",
                   _lines(rs, lambda r, m=machine: C.relative_angle(r, m, 1)))
                  for plant, rs in runs.items()]
        files += C.figure(out, f"fig{number.replace('.', '_')}",
                          f"Fig {number}: relative rotor angle {machine} - 1, {which} (TAS)",
                          panels, traces)
    return files


def _speed_figures(out, runs, traces) -> list[Path]:
    files = []
    for number, machine in (("3.21", 2), ("3.22", 3)):
        panels = [(f"{plant}: ω{machine} (pu)",
                   _lines(rs, lambda r, m=machine: r.omega[:, 0, r.machine_index(m)]))
                  for plant, rs in runs.items()]
        files += C.figure(out, f"fig{number.replace('.', '_')}",
                          f"Fig {number}: speed of generator {machine}, case I", panels,
                          traces)
    return files


def _tie_figure(out, runs, case, sc, traces) -> list[Path]:
    from synergrid.analysis.objectives import tie_line_power
    from synergrid.studies.demo import TIE_LINE

    def deviation(r):
        p = tie_line_power(r, case, TIE_LINE, sc)[:, 0] * case.basmva
        return p - p[0]

    panels = [(f"{plant}: ΔP tie (MW)", _lines(rs, deviation)) for plant, rs in runs.items()]
    return C.figure(out, "fig3_23", "Fig 3.23: deviation of the tie-line power (both "
                    "101-13 circuits at bus 101), case I", panels, traces)


def _control_figure(out, runs, traces) -> list[Path]:
    panels = []
    for plant, rs in runs.items():
        syn = [r for r in rs if r.configuration.controllers]
        for machine in CONTROLLED:
            panels.append((f"{plant}: V_s gen {machine} (pu)",
                           _lines(syn, lambda r, m=machine: C.control_signal(r, m))))
    return C.figure(out, "fig3_27", "Fig 3.27: synergetic excitation control signals of "
                    "generators 2 and 3, case II", panels, traces)


__all__ = ["run", "describe", "retuning", "STUDIES", "configurations", "oc2_case", "scenario",
           "CASE_II_CANDIDATES"]
