"""The mode-B output-limit readings of the synergetic controller (docs/theory.md §10, M12):
none, the case's PSS limits, the exciter's range."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from synergrid import cases
from synergrid.control import SynergeticExciterController, with_case_limits
from synergrid.control import laws as L
from synergrid.dynamics import build
from synergrid.errors import SimulationError


def rows(case, **kw):
    ctl = SynergeticExciterController(machine=2, alpha=19.21, K=0.775, kc=3.172, **kw)
    return build(case, controllers=[ctl]).ctl.p[0, 0]


def without_pss(case):
    new = case.copy()
    del new.tables["pss_con"]
    return new


def test_none_is_unlimited():
    p = rows(cases.load("kundur"))
    assert p[L.OUTMIN] == -np.inf and p[L.OUTMAX] == np.inf


def test_pss_reading_takes_the_machines_pss_con_row():
    case = cases.load("kundur")
    row = list(case.pss_con.machine).index(2)
    p = rows(case, output_limit="pss")
    assert (p[L.OUTMIN], p[L.OUTMAX]) == (case.pss_con.Vmin[row], case.pss_con.Vmax[row])
    assert (p[L.OUTMIN], p[L.OUTMAX]) == (-0.05, 0.2)


def test_pss_reading_survives_removing_pss_con():
    case = cases.load("kundur")
    ctl = [SynergeticExciterController(machine=2, alpha=19.21, output_limit="pss")]
    with pytest.raises(SimulationError, match="has no pss_con row"):
        build(without_pss(case), controllers=ctl)
    p = build(without_pss(case), controllers=with_case_limits(ctl, case)).ctl.p[0, 0]
    assert (p[L.OUTMIN], p[L.OUTMAX]) == (-0.05, 0.2)


def test_exciter_reading_spans_the_exciters_range():
    """(V_Rmin - E_fd0)/K_A and (V_Rmax - E_fd0)/K_A: a V_s at a limit drives E_fd to
    the exciter's ceiling at the pre-disturbance terminal voltage."""
    case = cases.load("kundur")
    system = build(case)
    efd0 = system.vex0[0, 1]
    p = rows(case, output_limit="exciter")
    assert p[L.OUTMAX] == pytest.approx((10.0 - efd0) / 200.0, rel=1e-12)
    assert p[L.OUTMIN] == pytest.approx((-10.0 - efd0) / 200.0, rel=1e-12)


def test_explicit_limits_win_and_mode_a_refuses_a_reading():
    p = rows(cases.load("kundur"), output_limit="pss", out_max=0.1)
    assert p[L.OUTMAX] == 0.1 and p[L.OUTMIN] == -0.05
    with pytest.raises(SimulationError, match="reading of output mode B"):
        SynergeticExciterController(machine=2, alpha=1.0, output="A", output_limit="pss")
    with pytest.raises(SimulationError, match="output_limit must be one of"):
        SynergeticExciterController(machine=2, alpha=1.0, output_limit="ceiling")


def test_limited_output_stays_inside_during_a_fault():
    from synergrid.simulate import simulate
    from synergrid.studies.two_area import scenario

    case = cases.load("kundur")
    ctl = [dataclasses.replace(c, output_limit="pss") for c in
           (SynergeticExciterController(machine=m, alpha=20.0, K=0.8, kc=3.0, gamma1=20.0,
                                        gamma2=20.0) for m in (2, 3))]
    r = simulate(without_pss(case), scenario("kundur").until(0.6).with_dt(5e-4),
                 method="rk4", controllers=with_case_limits(ctl, case))
    u = r.extra["control"][:, 0, :]
    assert u.min() >= -0.05 and u.max() <= 0.2
    assert u.min() == -0.05    # the limit is reached, so the test can fail
