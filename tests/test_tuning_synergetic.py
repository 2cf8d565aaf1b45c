"""Tuning the SMIB synergetic controller (alpha, K, k_c) with PSO (issue 6).

Chapter 3 of the dissertation tunes the SMIB synergetic controller with PSO and reports
J (eq. 3.70) of 0.116 for it against 0.1865 for the PSS.  Here both are tuned with the
same swarm budget on the same scenario (docs/theory.md §9.1 fault, 5 s horizon), with the plant
on the one-axis flux-decay model (M6), the SMIB law in variant B (M1) and output mode B
(M5), and J weighted k = (1, 100, 3) (docs/theory.md §7, decided in issue 13).  Neither
tuning run is told anything of good gains: each starts from a random swarm over the whole
docs/theory.md §6 box.

The closed loop (output mode B into the K_A = 200, T_A = 0.015 s exciter) is stiff: at the
scenario's 10 ms step neither ``pst`` nor ``rk4`` integrates it stably (a flat run swings
the field voltage between its ±15 limits within 0.1 s; ``pst`` leaves rest within 1 s
even at 1 ms, ``rk4`` stays at rest from 2 ms down), so the
runs here use ``rk4`` at 2 ms, where a flat run stays at rest and J is within 0.4 % of
its value at a quarter of the objective's 0.5 ms step.  Measured at 2 ms (20 x 40): the
chapter-3 gains 0.159, tuned synergetic 0.1345; the case's PSS 0.258, tuned PSS 0.1342
(re-scored at 0.25 ms: 0.1340 and 0.1341; at 1 ms and 0.5 ms the order is the same).
So the dissertation's claim that the tuned synergetic controller beats the tuned PSS does
not hold here: the two tuned controllers end equal to within 0.3 %, because most of J is
the terminal-voltage dip while the fault is on (0.2-0.27 s), which no excitation
controller removes.  What holds, and is asserted: tuning improves both controllers, the
tuned synergetic controller beats the case's PSS, and the two tuned controllers are
within 1 % of each other.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from synergrid import cases
from synergrid.control import SynergeticExciterController
from synergrid.simulate import Scenario, load_scenario
from synergrid.tuning import pso
from synergrid.tuning.objective import DT, METHOD, ParameterSpace, SimulationObjective

SCENARIO = Path(__file__).resolve().parents[1] / "examples" / "scenarios" / "smib.toml"
MODELS = {1: "one_axis"}
#: rk4 at 2 ms: the coarsest of the steps tried (10, 5, 2, 1 ms) at which the closed loop
#: is integrated stably (checked below); 4 times cheaper than the objective's default.
STEP = dict(method="rk4", dt=2e-3)
BUDGET = dict(particles=20, tmax=40, seed=0)
CHAPTER3 = dict(alpha=10.3131, K=0.228, kc=1.0)


def _objectives(**step):
    case = cases.load("smib")
    bare = case.copy()
    del bare.tables["pss_con"]
    scenario = load_scenario(SCENARIO).until(5.0)
    chapter3 = SynergeticExciterController(machine=1, **CHAPTER3, variant="B", output="B")
    syn_space = ParameterSpace.for_controllers(
        ["syn1"], {"syn.alpha": (1.0, 70.0), "syn.K": (0.01, 2.0), "syn.kc": (0.5, 10.0)})
    syn = SimulationObjective(bare, scenario, syn_space, controllers=(chapter3,),
                              models=MODELS, **step)
    pss_space = ParameterSpace({"pss1.K": (0.1, 100.0), "pss1.Tw": (0.5, 20.0),
                                "pss1.T1": (0.01, 1.5), "pss1.T2": (0.01, 1.5)},
                               ties={"pss1.T3": "pss1.T1", "pss1.T4": "pss1.T2"})
    pss = SimulationObjective(case, scenario, pss_space, models=MODELS, **step)
    return syn, pss


def _max_speed_deviation_at_rest(objective, X) -> float:
    """max |omega - 1| (pu) of 1 s with no event, for the rows of ``X``, at the test's step."""
    flat = SimulationObjective(objective.case, Scenario(t_end=1.0, dt=STEP["dt"]),
                               objective.space, controllers=objective.controllers,
                               models=objective.models, method=STEP["method"], dt=None)
    r = flat.simulate(np.atleast_2d(X))
    assert all(s.ok for s in r.status)
    return float(np.max(np.abs(r.omega - 1)))


def test_tuned_synergetic_matches_tuned_pss_and_beats_untuned():
    syn, pss = _objectives(**STEP)
    untuned, case_pss = syn.score_case(), pss.score_case()
    tuned = pso(syn, syn.space.bounds, **BUDGET)
    tuned_pss = pso(pss, pss.space.bounds, **BUDGET)

    # The step integrates the loop stably at the gains that were scored (at 10 ms this
    # is ~7e-5 pu for the chapter-3 gains).
    assert _max_speed_deviation_at_rest(syn, [list(CHAPTER3.values()), tuned.x]) < 1e-10
    assert _max_speed_deviation_at_rest(pss, tuned_pss.x) < 1e-10
    # J has converged at this step: the optima re-scored at the objective's default step.
    fine_syn, fine_pss = _objectives(method=METHOD, dt=DT)
    assert abs(fine_syn(tuned.x[None])[0] - tuned.fun) < 0.01 * tuned.fun
    assert abs(fine_pss(tuned_pss.x[None])[0] - tuned_pss.fun) < 0.01 * tuned_pss.fun

    assert tuned.fun < untuned
    assert tuned_pss.fun < case_pss
    assert tuned.fun < case_pss
    assert abs(tuned.fun - tuned_pss.fun) < 0.01 * tuned_pss.fun
