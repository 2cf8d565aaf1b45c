"""Critical clearing time: the equal-area criterion, step halving, batched bracketing against
serial bisection, a contingency list in one call, and the per-element event runner against
separate simulate() runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from synergrid import cases
from synergrid.analysis.cct import Fault, critical_clearing_time, parse_fault
from synergrid.dynamics import build
from synergrid.errors import SimulationError

TOL = 1e-3


def smib_classical():
    """SMIB, classical machine with r_a = 0 and D = 0, no controls: the textbook system of
    the equal-area criterion."""
    case = cases.load("smib").copy()
    for table in ("exc_con", "pss_con", "tg_con"):
        case.tables.pop(table, None)
    mac = case.mac_con.array.copy()
    names = case.mac_con.spec.names
    mac[0, names["ra"]] = 0.0
    mac[0, names["D"]] = 0.0
    return build(case.with_table("mac_con", mac), models={1: "classical"},
                 ignore=("load_con",))


#: The bolted fault at bus 2 on the x = 0.93 line, cleared by tripping that line.
SMIB_FAULT = Fault(line=(2, 3, 1), at=2)


def equal_area_cct(system) -> float:
    """Closed form: with the fault at bus 2 the machine delivers no power, so
    delta(t) = delta0 + w_b Pm t^2/(4H); the post-fault network is x'_d + 0.2 + 0.5 +
    x'_d(inf) and the critical angle follows from equal areas."""
    case, op = system.case, system.op
    mac = case.mac_con
    V = op.V * np.exp(1j * op.theta)
    I1 = np.conj((op.Pg[0] + 1j * op.Qg[0]) / V[0])
    I2 = np.conj((op.Pg[2] + 1j * op.Qg[2]) / V[2])
    E1 = V[0] + 1j * mac.xdp[0] * I1
    E2 = V[2] + 1j * mac.xdp[1] * I2
    Pm = op.Pg[0]
    d0 = np.angle(E1) - np.angle(E2)
    pmax = abs(E1) * abs(E2) / (mac.xdp[0] + 0.2 + 0.5 + mac.xdp[1])
    dmax = math.pi - math.asin(Pm / pmax)
    dc = math.acos((Pm * (dmax - d0) + pmax * math.cos(dmax)) / pmax)
    wb = 2 * math.pi * case.sys_freq
    return math.sqrt(4 * mac.H[0] * (dc - d0) / (wb * Pm))


@pytest.fixture(scope="module")
def smib():
    return smib_classical()


def test_equal_area_criterion(smib):
    exact = equal_area_cct(smib)
    r = critical_clearing_time(smib, [SMIB_FAULT], tol=TOL, horizon=5.0, dt=0.005)
    f = r.faults[0]
    assert f.t_unstable - f.t_stable <= TOL * (1 + 1e-9)
    assert abs(f.cct - exact) <= TOL
    assert f.t_stable - 1e-4 <= exact <= f.t_unstable + 1e-4
    assert "infinite bus" in r.criterion and r.runs == 3


def test_batched_bracketing_equals_serial_bisection(smib):
    for system, fault in ((smib, SMIB_FAULT), (build(cases.load("kundur")), "3-101@3")):
        batched = critical_clearing_time(system, [fault], tol=TOL)
        serial = critical_clearing_time(system, [fault], tol=TOL, candidates=1)
        b, s = batched.faults[0], serial.faults[0]
        assert abs(b.cct - s.cct) <= TOL
        assert max(b.t_stable, s.t_stable) <= min(b.t_unstable, s.t_unstable) + 1e-4
        assert batched.runs < serial.runs


def test_halving_the_step_moves_the_cct_by_at_most_the_tolerance():
    system = build(cases.load("kundur"))
    a = critical_clearing_time(system, ["3-101@3"], tol=TOL, dt=0.01).faults[0].cct
    b = critical_clearing_time(system, ["3-101@3"], tol=TOL, dt=0.005).faults[0].cct
    assert abs(a - b) <= TOL


def test_contingency_list_in_one_call():
    system = build(cases.load("kundur"))
    faults = ["3-101@3", "13-101@13", "bus4"]
    together = critical_clearing_time(system, faults, tol=TOL)
    assert together.runs == max(f.runs for f in together.faults)
    for fault, row in zip(faults, together.faults):
        alone = critical_clearing_time(system, [fault], tol=TOL).faults[0]
        assert abs(alone.cct - row.cct) <= TOL
    df = together.to_pandas()
    assert list(df.fault) == faults and (df.t_unstable_s > df.t_stable_s).all()


def test_per_element_scenarios_match_separate_runs():
    from synergrid.simulate import simulate
    from synergrid.simulate.elementwise import simulate_each
    from synergrid.simulate.scenario import Scenario

    case = cases.load("kundur")
    clear = [0.05, 0.3, 0.12]
    scenarios = [Scenario(t_end=3.0, dt=0.01, events=Fault(line=(3, 101, 1), at=3).events(t))
                 for t in clear]
    out = simulate_each(build(case, batch=3), scenarios)
    for k, sc in enumerate(scenarios):
        r = simulate(build(case), sc, method="rk4")
        assert (r.status[0].kind == "completed") == out.stable[k]
        if not out.stable[k]:
            assert abs(r.status[0].t - out.t_stop[k]) <= 0.02
    assert list(out.stable) == [True, False, True]


def test_fault_forms_and_errors():
    assert parse_fault("3-101:2@3") == Fault(line=(3, 101, 2), at=3, name="3-101:2@3")
    assert parse_fault("bus3/3-101").trip == (3, 101, 1)
    with pytest.raises(SimulationError, match="expected"):
        parse_fault("3to101")
    with pytest.raises(SimulationError, match="no line between buses 3 and 13"):
        critical_clearing_time("kundur", ["3-13@3"])
    with pytest.raises(SimulationError, match="horizon"):
        critical_clearing_time("kundur", ["3-101@3"], horizon=1.5)


def test_automatic_step_follows_the_fastest_mode():
    from synergrid.analysis.cct import MAX_DT, automatic_step
    from synergrid.analysis.modal import modes
    from synergrid.studies.demo import smib_case

    assert automatic_step(build(cases.load("kundur"))) == MAX_DT
    system = build(smib_case())             # appendix A's SVC: a fast voltage loop
    h = automatic_step(system)
    fastest = np.max(np.abs(modes(system).eigenvalues))
    assert h < MAX_DT and h * fastest == pytest.approx(2.0)
    assert automatic_step(system, "heun") == pytest.approx(0.7 * h)


def test_a_system_with_parameter_overrides_keeps_them():
    """A System built with params= (one set) is searched with those parameters: a lower
    inertia gives a shorter CCT."""
    case = cases.load("kundur")
    base = critical_clearing_time(build(case), ["3-101@3"], tol=5e-3).faults[0].cct
    light = build(case, params={"mac_con.H": np.array([4.0])})
    assert critical_clearing_time(light, ["3-101@3"], tol=5e-3).faults[0].cct < base - 0.01


def test_an_interrupted_search_resumes_from_its_checkpoint(tmp_path, monkeypatch):
    import synergrid.simulate.elementwise as ew

    system = build(cases.load("kundur"))
    whole = critical_clearing_time(system, ["3-101@3"], tol=TOL)
    path = tmp_path / "cct.json"
    real = ew.simulate_each
    calls = []

    def stop_after_one(*args, **kwargs):
        if calls:
            raise KeyboardInterrupt
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(ew, "simulate_each", stop_after_one)
    with pytest.raises(KeyboardInterrupt):
        critical_clearing_time(system, ["3-101@3"], tol=TOL, checkpoint=path)
    monkeypatch.setattr(ew, "simulate_each", real)
    resumed = critical_clearing_time(system, ["3-101@3"], tol=TOL, checkpoint=path)
    assert resumed.runs == whole.runs
    assert resumed.faults[0].t_stable == whole.faults[0].t_stable
    assert resumed.faults[0].t_unstable == whole.faults[0].t_unstable
    with pytest.raises(SimulationError, match="another search"):
        critical_clearing_time(system, ["3-101@3"], tol=2 * TOL, checkpoint=path)
