"""The batch dimension: B parameter sets in one run, per-element status, frozen elements."""

from __future__ import annotations

import numpy as np
import pytest

from synergrid import cases
from synergrid.dynamics import build
from synergrid.errors import SimulationError
from synergrid.simulate import Event, Scenario, simulate

LINE = (3, 101, 1)
SIGNALS = ("delta", "omega", "Efd", "vex", "Vt", "Pe", "Qe", "V", "theta")


def fault(t_clear: float, t_end: float = 3.0) -> Scenario:
    return Scenario(t_end=t_end, dt=0.01, events=(Event(0.1, "fault", line=LINE, at=3),
                                                  Event(t_clear, "trip_line", line=LINE)))


@pytest.fixture(scope="module")
def kundur():
    return cases.load("kundur")


@pytest.mark.parametrize("method", ["pst", "rk4"])
def test_sixteen_sets_in_one_run_equal_sixteen_runs(kundur, method):
    B = 16
    rng = np.random.default_rng(7)
    params = {"exc_con.KA": rng.uniform(50, 300, B), "pss_con.K": rng.uniform(0, 60, (B, 2)),
              "mac3.H": rng.uniform(5, 8, B), "tg_con.R_inv": rng.uniform(10, 30, B)}
    sc = fault(0.2)
    batch = simulate(kundur, sc, params=params, method=method)
    assert batch.batch_size == B and all(s.ok for s in batch.status)
    for b in range(B):
        one = simulate(kundur, sc, method=method,
                       params={k: np.asarray(v)[b:b + 1] for k, v in params.items()})
        for name in SIGNALS:
            np.testing.assert_allclose(getattr(batch, name)[:, b], getattr(one, name)[:, 0],
                                       rtol=0, atol=1e-10, err_msg=name)
    # The parameters really differ between elements.
    assert np.ptp(batch.Efd[-1, :, 1]) > 1e-3


def test_an_element_out_of_step_is_flagged_and_frozen(kundur):
    H = np.array([6.5, 3.0, 1.5])
    sc = fault(0.2, t_end=3.0)
    r = simulate(kundur, sc, params={"mac_con.H": H})
    assert [s.kind for s in r.status] == ["completed", "completed", "lost_synchronism"]
    t_stop = r.status[2].t
    assert 0.2 < t_stop < 3.0
    after = r.t >= t_stop - 1e-12
    assert np.all(np.isnan(r.delta[after, 2])) and np.all(np.isnan(r.V[after, 2]))
    assert np.all(np.isfinite(r.delta[~after, 2]))
    # The flag is the stated criterion: the same element run alone without the check
    # crosses pi from its centre of inertia in the step ending at t_stop.
    alone = simulate(kundur, sc, params={"mac_con.H": H[2:]}, angle_limit=np.inf)
    w = np.full(4, H[2]) * kundur.mac_con.mva
    d = alone.delta[:, 0]
    dev = np.max(np.abs(d - (d @ w / w.sum())[:, None]), axis=1)
    k = int(np.searchsorted(alone.t, t_stop - 1e-9))
    assert dev[k] > np.pi >= np.max(dev[:k])
    # The others are not spoiled: they equal their own separate runs.
    for b in (0, 1):
        one = simulate(kundur, sc, params={"mac_con.H": H[b:b + 1]})
        np.testing.assert_allclose(r.delta[:, b], one.delta[:, 0], rtol=0, atol=1e-12)


def test_a_diverging_element_is_reported(kundur):
    r = simulate(kundur, fault(0.3, t_end=1.0), params={"mac2.H": np.array([6.5, 0.05])},
                 angle_limit=np.inf)
    assert r.status[0].ok
    assert r.status[1].kind == "diverged" and r.status[1].t < 0.3
    assert np.all(np.isfinite(r.omega[:, 0]))


def test_batch_parameter_errors(kundur):
    with pytest.raises(SimulationError, match="cannot vary over the batch"):
        build(kundur, params={"mac_con.xdp": np.ones(2)})
    with pytest.raises(SimulationError, match="disagree on the batch size"):
        build(kundur, params={"exc_con.KA": np.ones(2), "pss_con.K": np.ones(3)})
    with pytest.raises(SimulationError, match="no machine 9"):
        build(kundur, params={"exc9.KA": np.ones(2)})
    with pytest.raises(SimulationError, match="neither"):
        build(kundur, params={"KA": np.ones(2)})
    with pytest.raises(SimulationError, match=r"shape \(2,\) or \(2, 4\)"):
        build(kundur, params={"exc_con.KA": np.ones((2, 3))})
