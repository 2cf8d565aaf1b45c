"""Chapter 3, the 50-machine system: synergetic controllers against the PSO-tuned PSS and
the exciters alone (dissertation Figs 3.29-3.32).

The built-in ``ieee50`` case with controllers on generators 1, 2, 5 and 6 (buses 93, 104,
110, 111): the adaptive synergetic controllers with the gains of Table 3.3 (docs/theory.md
§9.2; variant A, output mode B, the literal adaptation law), the PSO-tuned PSS of
Table 3.4 (speed input; the table gives K_w, T_w, T1, T2 only, so T3 = T1, T4 = T2 and
the output within ±0.2, docs/theory.md §5.1, P2), and the simple exciters alone.  The
fault is three-phase on line 6-9 at bus 6 at 0.1 s, cleared with the line reclosed at
0.25 s (§9.1).  Claim: J (eq 3.76, every machine) is smallest with the synergetic
controllers, then the PSS, then the exciters alone.  Both plants are reported: one-axis
for the six detailed machines (M6) and the case's two-axis data.  A synergetic run with
Γ = 0 separates the adaptive estimate from the manifold.
"""

from __future__ import annotations

import time
from pathlib import Path

from synergrid.studies import comparison as C
from synergrid.studies import readings as RD
from synergrid.studies.reproduce.result import under
from synergrid.studies.reproduce.retune import Retuning, Target, with_gains, without_adaptation

#: Table 3.3: generator -> (alpha, Gamma1, Gamma2, K, k_c).
SYNERGETIC_GAINS = {1: (65.0, 23.25, 31.0, 0.895, 3.5), 2: (53.5, 61.3, 28.5, 0.705, 1.75),
                    5: (65.0, 23.25, 31.0, 0.895, 3.5), 6: (53.5, 61.3, 28.5, 0.705, 1.75)}
#: Table 3.4: generator -> (K_w, T_w, T1, T2).
PSS_GAINS = {1: (93.4223, 3.4140, 0.59, 0.39), 2: (28.3032, 1.6609, 1.01, 0.35),
             5: (81.3726, 8.5178, 0.38, 0.28), 6: (7.1390, 0.5353, 0.99, 0.40)}
#: P2: the PSS output limits (not given).
PSS_LIMIT = 0.2
READINGS = ["M1", "M3", "M5", "M6", "M9", "N1", "P2"]
#: M13: the MVA base of x3 in the Table 3.3 gains, by reading (None: the machine base of
#: the case, appendix D's 100 MVA, which is the system base too).  Appendix D's machines
#: 1 and 5 are twice data50m.m's 889 MVA unit (x'_d 0.024 on 100 MVA = 0.213 on 889 MVA,
#: half of data50m.m's 0.427), machines 2 and 6 its 2352 MVA unit (0.012 = 0.287 x 100 /
#: 2352).
BASES = {"machine base = system base, 100 MVA (default)": None,
         "own rating, 1778 / 2352 MVA": {1: 1778.0, 2: 2352.0, 5: 1778.0, 6: 2352.0},
         "data50m.m unit rating, 889 / 2352 MVA": {1: 889.0, 2: 2352.0, 5: 889.0, 6: 2352.0}}
#: Horizon (s) of the quick PSO runs (``reproduce c3-50m --retune --quick`` and the robust
#: controller's tuning); the comparison itself runs the objectives' t_f with or without
#: ``quick``: over 3 s the claim held under no reading on the two-axis plant, over t_f it
#: holds under the own ratings with the PSS limits, so the short horizon changed a verdict.
QUICK_HORIZON = 3.0


def configurations(gains: dict | None = None) -> dict[str, C.Configuration]:
    """Exciter only, PSS (Table 3.4), synergetic (Table 3.3) and synergetic with Γ = 0;
    ``gains`` (by key) replace the tables' values, the Γ = 0 run taking the tuned
    synergetic gains with the adaptation off."""
    from synergrid.control import LeadLagPSS, SynergeticExciterController

    def synergetic(adaptive: bool) -> tuple:
        return tuple(SynergeticExciterController(
            machine=m, alpha=a, K=K, kc=kc, gamma1=g1 if adaptive else 0.0,
            gamma2=g2 if adaptive else 0.0, variant="A", output="B")
            for m, (a, g1, g2, K, kc) in SYNERGETIC_GAINS.items())

    pss = tuple(LeadLagPSS(machine=m, K=K, Tw=Tw, T1=T1, T2=T2, T3=T1, T4=T2,
                           vmax=PSS_LIMIT, vmin=-PSS_LIMIT)
                for m, (K, Tw, T1, T2) in PSS_GAINS.items())
    configs = with_gains({"exciter": C.Configuration("exciter only"),
                          "pss": C.Configuration("PSS (PSO-tuned, Table 3.4)", pss),
                          "syn": C.Configuration("synergetic (Table 3.3)", synergetic(True)),
                          "syn_g0": C.Configuration("synergetic, Γ = 0", synergetic(False))},
                         gains)
    if "syn" in (gains or {}):
        configs["syn_g0"] = without_adaptation(configs["syn"], configs["syn_g0"].label)
    return configs


def retuning() -> Retuning:
    """What ``reproduce c3-50m --retune`` tunes (docs/theory.md §6 ranges): the synergetic
    controllers and the PSSs (K, Tw, T1, T2 with T3 = T1, T4 = T2, as Table 3.4) of
    generators 1, 2, 5, 6, on the one-axis plant, J of eq 3.76 over the study's horizon
    (:data:`QUICK_HORIZON` with ``--quick``, to keep the PSO affordable; the comparison
    then scores the tuned gains over t_f)."""
    from synergrid import cases

    pss = tuple(f"pss{m}" for m in PSS_GAINS)
    ties = {f"{d}.{a}": f"{d}.{b}" for d in pss for a, b in (("T3", "T1"), ("T4", "T2"))}
    return Retuning((Target("syn", tuple(f"syn{m}" for m in SYNERGETIC_GAINS)),
                     Target("pss", pss, params={"pss": ("K", "Tw", "T1", "T2")}, ties=ties)),
                    configurations, lambda: cases.load("ieee50"), scenario)


def scenario(quick: bool):
    """The line 6-9 fault of ``examples/scenarios/ieee50.toml`` up to the objectives' t_f,
    or :data:`QUICK_HORIZON` with ``quick``."""
    from synergrid.analysis.objectives import T_FINAL
    from synergrid.simulate import load_scenario
    from synergrid.studies.demo import scenario_path

    return load_scenario(scenario_path("ieee50")).until(QUICK_HORIZON if quick else T_FINAL)


def describe(quick: bool = False, gains: dict | None = None):
    """What the study runs (:func:`synergrid.studies.comparison.describe`)."""
    from synergrid import cases

    case = cases.load("ieee50")
    return C.describe([case], [scenario(False)], configurations(gains), case)


def run(*, out_dir: Path, quick: bool = False, progress: bool = True,
        gains: dict | None = None) -> C.ComparisonResult:
    """The comparison on both plants; figures and tables in ``out_dir``.

    ``quick`` changes nothing here: the comparison runs the objectives' t_f either way
    (:data:`QUICK_HORIZON`; the 26 runs take about 20 s).  ``gains``: tuned gains by
    configuration key (``reproduce --retune``, :func:`retuning`).
    """
    from tqdm.auto import tqdm

    from synergrid import cases

    started = time.perf_counter()
    out = Path(out_dir)
    case = cases.load("ieee50")
    sc = scenario(False)
    configs = configurations(gains)
    res = C.ComparisonResult("c3-50m", **describe(quick, gains)._asdict())
    variants = reading_configurations(configs["syn"], case)
    with tqdm(total=len(C.PLANTS) * (len(configs) + len(variants) - 1), desc="c3-50m",
              disable=not progress, leave=False) as bar:
        for plant, model in C.PLANTS.items():
            for key, config in {**configs, **variants}.items():
                if key == DEFAULT:
                    continue
                res.runs[(plant, key)] = C.run_configuration(case, sc, config,
                                                             models=C.one_axis(case, model))
                bar.update()
            res.runs[(plant, DEFAULT)] = res.runs[(plant, "syn")]
    for plant in C.PLANTS:
        runs = {k: res.runs[(plant, k)] for k in configs}
        verdict, reason = _verdict(runs, runs["syn"])
        matrix = [under(f"{v.text}; {RD.combination(M13=base)}", _verdict(runs, r)[0],
                        f"synergetic {r.describe()}, PSS {runs['pss'].describe()}, exciter "
                        f"only {runs['exciter'].describe()}")
                  for base in BASES for v in RD.VARIANTS
                  for r in (res.runs[(plant, ("syn", v.tag, base))],)]
        if not runs["syn"].ok and runs["syn_g0"].ok:
            reason += (f"; the synergetic run {runs['syn'].describe()}, with Γ = 0 it "
                       f"completes ({runs['syn_g0'].describe()}): the adaptive estimate "
                       "destabilises it")
        res.claims.append(C.claim(
            f"c3-50m.{plant}", "The synergetic controllers damp the rotor oscillations better "
            "than the PSO-tuned PSS and the exciters alone (Figs 3.29-3.30)",
            "synergetic < PSS < exciter only (figures; no J reported)",
            f"{plant}: " + ", ".join(f"{r.label} {r.describe()}" for r in runs.values()),
            verdict, reason + C.angle_readings(list(runs.values()))
            + C.rest_note(runs.values()), READINGS + ["M13"], under=matrix))
    traces = C.Traces()
    for plant in C.PLANTS:
        runs = [res.runs[(plant, k)] for k in configs]
        res.figures += _figures(out, plant, runs, traces)
    res.tables.append(traces.write(out / "traces.csv"))
    res.tables.append(C.write_csv(out / "J.csv", [
        {"plant": plant, **row} for (plant, key), r in res.runs.items()
        if key != DEFAULT for row in C.j_table({_key(key): r})]))
    res.seconds = time.perf_counter() - started
    return res


def reading_configurations(syn: C.Configuration, case) -> dict:
    """The synergetic configuration under every base reading (M13, :data:`BASES`) and
    every controller reading (:data:`synergrid.studies.readings.VARIANTS`: σ, M3; the
    output limit, M12, where "the case's PSS limits" are Table 3.4's PSS's ±0.2, P2, as
    the case has no ``pss_con``), keyed ("syn", variant tag, base label); the default
    (:data:`DEFAULT`, the study's "syn" run) included."""
    out = {}
    limited = RD.synergetic_with(syn, pss_limits=(-PSS_LIMIT, PSS_LIMIT))
    for base, ratings in BASES.items():
        on = limited if ratings is None else RD.on_base(limited, ratings, case)
        for v in RD.VARIANTS:
            out[("syn", v.tag, base)] = v.apply(on, f"{syn.label}, {v.text}, x3 on {base}")
    return out


#: The key of the default reading in :func:`reading_configurations` (the "syn" run).
DEFAULT = ("syn", RD.VARIANTS[0].tag, next(iter(BASES)))


def _verdict(runs: dict, syn: C.Run) -> tuple[str, str]:
    """Verdict of "synergetic < PSS < exciter only" with ``syn`` as the synergetic run."""
    return C.ordering_verdict({"synergetic": syn.J[0], "PSS": runs["pss"].J[0],
                               "exciter only": runs["exciter"].J[0]},
                              ["synergetic", "PSS", "exciter only"])


def _key(key) -> str:
    return key if isinstance(key, str) else f"syn {key[1]}, x3 on {key[2]}"


def _figures(out: Path, plant: str, runs: list, traces: C.Traces) -> list[Path]:
    def lines(signal, only=None):
        return [(r.label, r.result.t, signal(r.result)) for r in runs
                if only is None or only(r)]

    tag = plant.replace("-", "_")
    files = C.figure(out, f"fig3_29_{tag}", f"Fig 3.29: relative rotor angles 6 - 1 and "
                     f"2 - 6, 50-machine system ({plant})",
                     [("δ61 (deg)", lines(lambda r: C.relative_angle(r, 6, 1))),
                      ("δ26 (deg)", lines(lambda r: C.relative_angle(r, 2, 6)))], traces)
    files += C.figure(out, f"fig3_30_{tag}", f"Fig 3.30: relative rotor angle 2 - 1, "
                      f"50-machine system ({plant})",
                      [("δ21 (deg)", lines(lambda r: C.relative_angle(r, 2, 1)))], traces)
    controlled = lambda r: bool(r.configuration.controllers)  # noqa: E731
    files += C.figure(out, f"fig3_31_{tag}", f"Fig 3.31: excitation control signals of "
                      f"generators 2 and 6 ({plant})",
                      [(f"V_s gen {m} (pu)", lines(lambda r, m=m: C.control_signal(r, m),
                                                   controlled)) for m in (2, 6)], traces)
    files += C.figure(out, f"fig3_32_{tag}", f"Fig 3.32: terminal voltages of generators 2 "
                      f"and 6 ({plant})",
                      [(f"V_T gen {m} (pu)", lines(lambda r, m=m: r.Vt[:, 0, r.machine_index(m)]))
                       for m in (2, 6)], traces)
    return files


__all__ = ["run", "describe", "retuning", "scenario", "configurations", "SYNERGETIC_GAINS",
           "PSS_GAINS"]
