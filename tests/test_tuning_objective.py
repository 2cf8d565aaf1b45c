"""Parameter mapping, batched swarm evaluation and the serial/process executors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from synergrid import cases
from synergrid.analysis import ise
from synergrid.simulate import load_scenario, simulate
from synergrid.tuning import ProcessExecutor, SerialExecutor, TuningError, make_executor, pso
from synergrid.tuning.objective import (DEFAULT_RANGES, DT, METHOD, ParameterSpace,
                                        SimulationObjective, SumObjective,
                                        generator_controllers, load_gains, save_gains)

SCENARIOS = Path(__file__).resolve().parents[1] / "examples" / "scenarios"


@pytest.fixture(scope="module")
def smib():
    case = cases.load("smib")
    return case, load_scenario(SCENARIOS / "smib.toml").until(2.0)


@pytest.fixture(scope="module")
def pss_objective(smib):
    case, scenario = smib
    space = ParameterSpace({"pss1.K": (1.0, 60.0), "pss1.Tw": (0.5, 20.0), "pss1.T1": (0.01, 1.5),
                            "pss1.T2": (0.01, 1.5)},
                           ties={"pss1.T3": "pss1.T1", "pss1.T4": "pss1.T2"})
    return SimulationObjective(case, scenario, space)


def swarm(space, n, seed):
    rng = np.random.default_rng(seed)
    b = space.bounds
    return b[:, 0] + (b[:, 1] - b[:, 0]) * rng.random((n, len(space)))


def test_row_names_ties_and_fixed_values_map_onto_engine_params():
    case = cases.load("kundur")
    space = ParameterSpace({"pss_con.K[2]": (1, 50), "pss_con.T1[1]": (0.01, 1),
                            "syn2.alpha": (1, 70)},
                           ties={"pss_con.T3[1]": "pss_con.T1[1]"}, fixed={"exc3.KA": 150.0})
    X = np.array([[10.0, 0.2, 5.0], [20.0, 0.3, 6.0]])
    p = space.params(X, case)
    K = case.pss_con.K
    assert np.array_equal(p["pss_con.K"][:, 0], [K[0], K[0]])
    assert np.array_equal(p["pss_con.K"][:, 1], [10.0, 20.0])
    assert np.array_equal(p["pss_con.T1"][:, 0], [0.2, 0.3])
    assert np.array_equal(p["pss_con.T3"][:, 0], [0.2, 0.3])
    assert np.array_equal(p["syn2.alpha"], [5.0, 6.0])        # passed on for the controllers
    assert np.array_equal(p["exc3.KA"], [150.0, 150.0])
    assert space.as_dict(X[1])["pss_con.T3[1]"] == 0.3
    with pytest.raises(TuningError, match="rows"):
        ParameterSpace({"pss_con.K[9]": (1, 2)}).params([[1.5]], case)
    with pytest.raises(TuningError, match="2 entries; the space has 3"):
        space.params(np.zeros((1, 2)), case)
    with pytest.raises(TuningError, match="min < max"):
        ParameterSpace({"pss1.K": (5, 1)})
    with pytest.raises(TuningError, match="not a tuned parameter"):
        ParameterSpace({"pss1.K": (1, 5)}, ties={"pss1.T3": "pss1.T1"})


def test_controller_spaces_use_math_md_ranges_unless_the_file_names_them(tmp_path):
    space = ParameterSpace.for_controllers(["pss2", "pss3"])
    assert space.names[:6] == [f"pss2.{k}" for k in DEFAULT_RANGES["pss"]]
    assert space.bounds[0].tolist() == [0.1, 100.0]             # K_w in [0.1, 100]
    f = tmp_path / "bounds.toml"
    f.write_text('[bounds]\n"pss.K" = [1, 40]\n"pss3.K" = [2, 30]\n"pss3.T1" = [0.05, 1]\n'
                 '[ties]\n"pss3.T3" = "pss3.T1"\n')
    space = ParameterSpace.from_file(f, ["pss2", "pss3"])
    assert space.names == ["pss2.K", "pss3.K", "pss3.T1"]
    assert space.bounds.tolist() == [[1, 40], [2, 30], [0.05, 1]]
    assert space.ties == {"pss3.T3": "pss3.T1"}
    g = tmp_path / "bounds.json"
    g.write_text(json.dumps({"bounds": {"pss_con.K[1]": [1, 2]}}))
    assert ParameterSpace.from_file(g).names == ["pss_con.K[1]"]
    bad = tmp_path / "bad.toml"
    bad.write_text('[bounds]\n"svc.Ks" = [1, 2]\n')
    with pytest.raises(TuningError, match="bad.toml.*match none of the controllers"):
        ParameterSpace.from_file(bad, ["pss2"])
    with pytest.raises(TuningError, match="no default ranges"):
        ParameterSpace.for_controllers(["foo2"])


def test_batched_swarm_equals_particle_by_particle(pss_objective):
    X = swarm(pss_objective.space, 8, 0)
    together = pss_objective(X)
    one_by_one = np.array([pss_objective(X[k:k + 1])[0] for k in range(len(X))])
    assert np.all(np.isfinite(together))
    assert np.allclose(together, one_by_one, rtol=1e-10, atol=0)


def test_objective_is_the_analysis_index_of_the_simulation(smib, pss_objective):
    """The wrapper adds nothing of its own: J equals ise() of a direct simulate()."""
    case, scenario = smib
    X = swarm(pss_objective.space, 3, 1)
    params = {"pss1.K": X[:, 0], "pss1.Tw": X[:, 1], "pss1.T1": X[:, 2], "pss1.T2": X[:, 3],
              "pss1.T3": X[:, 2], "pss1.T4": X[:, 3]}
    direct = ise(simulate(case, scenario.with_dt(DT), method=METHOD, params=params),
                 t_final=2.0)
    assert np.allclose(pss_objective(X), direct, rtol=1e-12)


def test_process_pool_and_chunked_serial_equal_one_batch(pss_objective):
    X = swarm(pss_objective.space, 6, 2)
    whole = SerialExecutor().evaluate(pss_objective, X)
    chunked = SerialExecutor(chunks=4).evaluate(pss_objective, X)
    assert np.allclose(chunked, whole, rtol=1e-10, atol=0)
    with ProcessExecutor(workers=2) as ex:
        assert np.allclose(ex.evaluate(pss_objective, X), whole, rtol=1e-10, atol=0)


def test_sum_objective_parts_are_scenarios_evaluated_side_by_side(smib, pss_objective):
    case, scenario = smib
    longer = SimulationObjective(case, load_scenario(SCENARIOS / "smib.toml").until(3.0),
                                 pss_objective.space)
    total = SumObjective([(1.0, pss_objective), (0.5, longer)])
    X = swarm(pss_objective.space, 4, 3)
    expected = pss_objective(X) + 0.5 * longer(X)
    assert np.allclose(total(X), expected, rtol=1e-12)
    assert np.allclose(SerialExecutor(chunks=2).evaluate(total, X), expected, rtol=1e-10)


def test_tuned_pss_beats_its_starting_range_and_gains_reload(tmp_path, smib, pss_objective):
    """PSO from a poor range: J falls below every particle of the initial swarm; the saved
    gains simulate to the same J."""
    case, scenario = smib
    first = []
    r = pso(pss_objective, pss_objective.space.bounds, particles=8, tmax=8, seed=4,
            callback=lambda s: first.append(-s["F_best"]) if not first else None)
    assert r.fun <= first[0].min()
    assert r.history[-1] < r.history[0]
    path = tmp_path / "gains.toml"
    save_gains(path, pss_objective.space.as_dict(r.x), {"J": r.fun})
    params = load_gains(path, case)
    assert params["pss1.T3"][0] == params["pss1.T1"][0]
    again = ise(simulate(case, scenario.with_dt(DT), method=METHOD, params=params),
                t_final=2.0)
    assert again[0] == pytest.approx(r.fun, rel=1e-12)
    js = tmp_path / "gains.json"
    save_gains(js, pss_objective.space.as_dict(r.x))
    assert load_gains(js, case).keys() == params.keys()


@pytest.mark.parametrize("svc", [True, False], ids=["with-SVC", "without-SVC"])
def test_default_step_has_converged_and_is_the_comparisons_objective(svc):
    """One objective for tuning and comparison: SimulationObjective's defaults (rk4 at DT,
    own-angle J) give the J of the chapter-3 SMIB synergetic run within 1 % of the run at
    half the step, and exactly the J the comparison (demo.compare) reports."""
    from synergrid.studies.demo import SMIB_GAINS, compare, scenario_path, smib_case
    from synergrid.studies.demo import smib_configurations

    case = smib_case(svc=svc)
    case.tables.pop("pss_con")
    scenario = load_scenario(scenario_path("smib"))
    space = ParameterSpace({"syn1.alpha": (5.0, 15.0)},
                           fixed={f"syn1.{k}": v for k, v in SMIB_GAINS.items() if k != "alpha"})
    start = {"syn1.alpha": SMIB_GAINS["alpha"]}
    ctl = generator_controllers(["syn1"], space, start, variant="B")
    kw = dict(controllers=ctl, models={1: "one_axis"})
    J = SimulationObjective(case, scenario, space, **kw).score_case()
    J_half = SimulationObjective(case, scenario, space, dt=DT / 2, **kw).score_case()
    assert J < 1e3                                  # completed: no loss-of-synchronism penalty
    assert abs(J - J_half) < 0.01 * J_half
    runs = compare(smib_case(svc=svc), scenario_path("smib"), smib_configurations()[2:],
                   controlled=None)
    assert runs[0].J == pytest.approx(J, rel=1e-12)


def test_executor_spellings():
    assert isinstance(make_executor(None), SerialExecutor)
    assert isinstance(make_executor("processes", 2), ProcessExecutor)
    with pytest.raises(TuningError, match="unknown executor"):
        make_executor("threads")
    with pytest.raises(TuningError, match="unknown cost"):
        case = cases.load("smib")
        SimulationObjective(case, load_scenario(SCENARIOS / "smib.toml"),
                            ParameterSpace({"pss1.K": (1, 2)}), cost="h2")
