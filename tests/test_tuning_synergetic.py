"""Tuning the SMIB synergetic controller (alpha, K, k_c) with PSO (issue 6).

Chapter 3 of the dissertation tunes the SMIB synergetic controller with PSO and reports
J (eq. 3.70) of 0.116 for it against 0.1865 for the PSS.  Here both are tuned with the
same swarm budget on the same scenario (docs/theory.md §9.1 fault, 5 s horizon), with the plant
on the one-axis flux-decay model (M6), the SMIB law in variant B (M1) and output mode B
(M5).  Neither tuning run is told anything of good gains: each starts from a random swarm
over the whole docs/theory.md §6 box.  (Measured: chapter-3 gains 0.414, tuned synergetic
0.337; the case's PSS 0.533, tuned PSS 0.342.  About 0.25 of every J is the
terminal-voltage dip while the fault is on (0.2-0.27 s), which no excitation controller
removes, so the two tuned controllers end close together.  Measured with k3 = 10, before
issue 13 decided k3 = 3.)
"""

from __future__ import annotations

from pathlib import Path

from synergrid import cases
from synergrid.control import SynergeticExciterController
from synergrid.simulate import load_scenario
from synergrid.tuning import pso
from synergrid.tuning.objective import ParameterSpace, SimulationObjective

SCENARIO = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "smib.toml"
MODELS = {1: "one_axis"}
#: PST's method at the scenario's 10 ms step, 20 times cheaper than the objective's
#: converged default (tests/test_tuning_objective.py checks that one); this test is about
#: what PSO finds, not about the value of J.
FAST = dict(method="pst", dt=None)
BUDGET = dict(particles=20, tmax=40, seed=0)


def test_tuned_synergetic_beats_untuned_and_tuned_pss():
    case = cases.load("smib")
    bare = case.copy()
    del bare.tables["pss_con"]
    scenario = load_scenario(SCENARIO).until(5.0)
    chapter3 = SynergeticExciterController(machine=1, alpha=10.3131, K=0.228, kc=1.0,
                                           variant="B", output="B")
    syn_space = ParameterSpace.for_controllers(
        ["syn1"], {"syn.alpha": (1.0, 70.0), "syn.K": (0.01, 2.0), "syn.kc": (0.5, 10.0)})
    syn = SimulationObjective(bare, scenario, syn_space, controllers=(chapter3,), models=MODELS,
                              **FAST)
    pss_space = ParameterSpace({"pss1.K": (0.1, 100.0), "pss1.Tw": (0.5, 20.0),
                                "pss1.T1": (0.01, 1.5), "pss1.T2": (0.01, 1.5)},
                               ties={"pss1.T3": "pss1.T1", "pss1.T4": "pss1.T2"})
    pss = SimulationObjective(case, scenario, pss_space, models=MODELS, **FAST)

    untuned = syn.score_case()
    tuned = pso(syn, syn_space.bounds, **BUDGET)
    tuned_pss = pso(pss, pss_space.bounds, **BUDGET)
    assert tuned.fun < untuned
    assert tuned_pss.fun < pss.score_case()
    assert tuned.fun < tuned_pss.fun
