"""The Dask executor (a LocalCluster on loopback) gives the serial run, particle for particle."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

from synergrid import cases  # noqa: E402
from synergrid.simulate import load_scenario  # noqa: E402
from synergrid.tuning import DaskExecutor, pso  # noqa: E402
from synergrid.tuning.objective import (ParameterSpace, SimulationObjective,  # noqa: E402
                                        SumObjective)

SCENARIOS = Path(__file__).resolve().parents[1] / "examples" / "scenarios"


def test_dask_equals_serial_for_the_same_seed():
    case = cases.load("smib")
    space = ParameterSpace({"pss1.K": (1.0, 60.0), "pss1.T1": (0.01, 1.5)})
    full = load_scenario(SCENARIOS / "smib.toml")
    objective = SumObjective([(1.0, SimulationObjective(case, full.until(1.5), space)),
                              (2.0, SimulationObjective(case, full.until(2.0), space))])
    settings = dict(particles=6, tmax=4, seed=11)
    serial = pso(objective, space.bounds, **settings)
    with DaskExecutor(workers=2, processes=False) as ex:
        assert ex.chunks == 2
        spread = pso(objective, space.bounds, executor=ex, **settings)
    assert np.allclose(spread.history, serial.history, rtol=1e-10, atol=0)
    assert np.allclose(spread.x, serial.x, rtol=1e-10, atol=0)
    assert spread.nfev == serial.nfev


def test_dask_executor_connects_to_a_running_scheduler():
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://",
                      host="127.0.0.1", dashboard_address=None) as cluster:
        with DaskExecutor(cluster.scheduler_address) as ex:
            X = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
            assert np.array_equal(ex.evaluate(_sum_of_squares, X), [5.0, 25.0, 61.0])


def _sum_of_squares(X):
    return (X ** 2).sum(axis=1)
