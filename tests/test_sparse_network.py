"""The sparse solve of the retained network (synergrid.network.reduction, "Two solves"):
the same trajectories and bus voltages as the dense reduced network to solver precision,
under every kind of switching (bolted and impedance faults, stub faults with their dummy
bus, line trips), with salient machines; and the rule that picks one of the two."""

from __future__ import annotations

import numpy as np
import pytest

from synergrid.case import load_case, read_matpower, validate
from synergrid.case.typical import with_typical_dynamics
from synergrid.dynamics import build
from synergrid.errors import SimulationError
from synergrid.network.reduction import prefer_sparse
from synergrid.network.topology import Topology
from synergrid.simulate import Event, Scenario, simulate


def _both(case, scenario, method="rk4"):
    out = {}
    for solve in ("dense", "sparse"):
        system = build(case)
        system.network_solve = solve
        out[solve] = simulate(system, scenario, method=method, progress=False)
        assert {n.solve for n in system._networks.values()} == {solve}
    return out["dense"], out["sparse"]


def _agree(a, b, angle=1e-9, volt=1e-9):
    assert np.array_equal(a.status, b.status)
    assert np.nanmax(np.abs(a.delta - b.delta)) <= angle
    assert np.nanmax(np.abs(a.omega - b.omega)) <= angle
    assert np.nanmax(np.abs(a.V - b.V)) <= volt
    assert np.nanmax(np.abs(a.V)) > 0.5          # the voltages were recorded


def test_salient_machines_stub_and_impedance_faults_agree():
    """kundur (four salient two-axis machines): a fault with impedance at a bus, a
    bolted fault on a line whose near end then opens (a stub fault on a dummy bus), the
    line tripped; dense and sparse agree to rounding over the whole run."""
    case = load_case("kundur")
    line = case.line
    f, t = int(line.from_bus[3]), int(line.to_bus[3])
    scenario = Scenario(t_end=1.5, dt=0.01, events=(
        Event(0.0, "fault", bus=int(case.bus.number[6]), impedance=0.02j),
        Event(0.05, "clear_fault", bus=int(case.bus.number[6])),
        Event(0.1, "fault", line=(f, t, 1), at=f, impedance=0j),
        Event(0.15, "open_line", line=(f, t, 1), end="near"),
        Event(0.2, "trip_line", line=(f, t, 1))))
    dense, sparse = _both(case, scenario)
    _agree(dense, sparse)


def test_many_machines_bolted_fault_agree(data_dir):
    """ieee50 (50 machines, 6 salient) with a bolted bus fault cleared by tripping a
    line, under PST's method."""
    case = load_case("ieee50")
    line = case.line
    f, t = int(line.from_bus[20]), int(line.to_bus[20])
    scenario = Scenario(t_end=1.0, dt=0.01, events=(
        Event(0.0, "fault", line=(f, t, 1), at=f, impedance=0j),
        Event(0.08, "trip_line", line=(f, t, 1))))
    dense, sparse = _both(case, scenario, method="pst")
    _agree(dense, sparse)


def test_a_matpower_case_with_typical_dynamics_agrees(data_dir):
    case = with_typical_dynamics(validate(read_matpower(data_dir / "matpower" / "case39.m")))
    line = case.line
    f, t = int(line.from_bus[5]), int(line.to_bus[5])
    scenario = Scenario(t_end=2.0, dt=0.01, events=(
        Event(0.0, "fault", line=(f, t, 1), at=t, impedance=0j),
        Event(0.1, "trip_line", line=(f, t, 1))))
    dense, sparse = _both(case, scenario)
    _agree(dense, sparse)


def test_the_rule_prefers_dense_for_few_machines_and_sparse_for_many():
    # 39 buses, 10 machines, about 150 nonzeros in the factors: the dense 10 x 10 wins
    assert not prefer_sparse(10, 39, 150, 0)
    # ACTIVSg2000's pre-fault network: 2,000 buses, 334 machines, 16,000 nonzeros
    assert prefer_sparse(334, 2000, 16000, 0)
    # more machines make the dense path dearer; more fill makes the sparse one dearer
    assert prefer_sparse(200, 1000, 8000, 0) and not prefer_sparse(200, 1000, 800000, 0)


def test_auto_picks_dense_on_a_small_case_and_systems_with_controllers_stay_dense():
    system = build(load_case("kundur"))
    assert system.network_solve == "auto"
    assert system.network(Topology()).solve == "dense"


def test_retained_buses_need_the_dense_solve():
    system = build(load_case("kundur_svc"))
    system.network_solve = "sparse"
    with pytest.raises(SimulationError, match="retained buses"):
        system.network(Topology())
    system.network_solve = "auto"
    assert system.network(Topology()).solve == "dense"


@pytest.mark.parametrize("unloaded", [False, True])
def test_a_radial_branch_trip_de_energises_the_part_it_cuts_off(data_dir, unloaded):
    """case118's branch 12-117 is bus 117's only tie: after the trip bus 117 is held at
    zero voltage by both solves (without its load the cut-off bus has no shunt at all,
    which made the network singular before)."""
    case = with_typical_dynamics(validate(read_matpower(data_dir / "matpower" / "case118.m")))
    if unloaded:
        case = case.copy()
        bus = case.tables["bus"]
        bus[np.flatnonzero(bus[:, 0] == 117), 5:7] = 0.0
    scenario = Scenario(t_end=0.5, dt=0.01, events=(
        Event(0.0, "fault", line=(12, 117, 1), at=12, impedance=0j),
        Event(0.1, "trip_line", line=(12, 117, 1))))
    dense, sparse = _both(case, scenario)
    _agree(dense, sparse)
    k = int(np.flatnonzero(case.bus.number == 117)[0])
    assert np.all(sparse.V[sparse.t > 0.11, 0, k] == 0)
