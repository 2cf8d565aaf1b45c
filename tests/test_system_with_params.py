"""System.with_params: a rebuild with other batch parameters that keeps the reduced networks.

The rebuilt system must simulate exactly as a fresh build with the same parameters (the
reference here is ``build`` itself, which the parity tests check against PST), and must
share the network cache only when the network is the same.
"""

from __future__ import annotations

import numpy as np
import pytest

from synergrid import cases
from synergrid.dynamics import build
from synergrid.simulate import Event, Scenario, simulate

SCENARIO = Scenario(t_end=0.6, dt=0.01, events=(
    Event(0.1, "fault", line=(3, 101), at=3), Event(0.2, "trip_line", line=(3, 101)),
    Event(0.4, "reclose_line", line=(3, 101))))


@pytest.fixture(scope="module")
def kundur():
    return cases.load("kundur")


def test_rebuilt_system_runs_as_a_fresh_build_and_reuses_the_networks(kundur):
    system = build(kundur)
    simulate(system, SCENARIO)
    built = len(system._networks)
    assert built >= 2  # pre-fault and faulted (the reclosed network is the pre-fault one)
    params = {"exc_con.KA": np.array([120.0, 250.0])}
    new = system.with_params(params)
    assert new._networks is system._networks and new.batch_size == 2
    ours = simulate(new, SCENARIO)
    fresh = simulate(build(kundur, params=params), SCENARIO)
    assert len(system._networks) == built  # nothing was reduced again
    for name in ("delta", "omega", "vex"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(fresh, name))
    assert not np.array_equal(ours.vex[:, 0], ours.vex[:, 1])  # the gains did act


def test_simulate_with_params_goes_through_with_params(kundur):
    system = build(kundur)
    simulate(system, SCENARIO)
    before = dict(system._networks)
    simulate(system, SCENARIO, params={"exc_con.KA": np.array([150.0])})
    assert system._networks == before  # the rebuild found every network in the shared cache


def test_a_different_network_gets_its_own_cache(kundur):
    system = build(kundur)
    simulate(system, SCENARIO)
    other = system.with_params(pst_compat=not system.pst_compat)
    assert other._networks is not system._networks and other.pst_compat != system.pst_compat
