"""PSS/E's IEEET1 (IEEE type 1, 1968), exc_con type 10, as the engine runs it.

IEEET1 is the DC exciter diagram of IEEEX1 without its lead-lag: transducer
1/(1 + s T_R), regulator K_A/(1 + s T_A) with non-windup limits [V_Rmin, V_Rmax], the
exciter field T_E dE_fd/dt = V_R - K_E E_fd - B (E_fd - A)^2 (PSS/E's quadratic
saturation through (E_1, S_E(E_1)) and (E_2, S_E(E_2))) and the rate feedback
s K_F/(1 + s T_F) of E_fd (docs/models.md, E-3...E-5, E-10).  The record sits on kundur's
four GENROU machines.  (a) The case stays flat.  (b) The exciter alone (terminal voltage
stepped) follows that diagram written out here from PSS/E's model description and solved
by scipy, with the saturation curve fitted here by a root finder: a small step, and a
large one that drives V_R to V_Rmax, where the non-windup V_R leaves its limit as soon as
the error turns (a windup regulator would not).  (c) RK4 keeps its fourth order.  (d) The
record maps to its ``exc_con`` row.  (e) ANDES's run of its ieee14 case with this IEEET1 on
every machine (stored by benchmarks/andes_reference.py) agrees with ours.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from synergrid.case.tables import exciter_layout
from synergrid.devices import exciters
from synergrid.dynamics import build
from synergrid.engine.build import initial_stage
from synergrid.engine.protocol import ID, IQ, VD, VQ, VT
from synergrid.simulate import simulate
from synergrid.simulate.scenario import Scenario
from test_exciters_psse import FIRST_LINE, kundur_with, lag_limited, quadratic_fit
from test_exciters_psse import test_small_step_follows_the_block_diagram  # noqa: F401
from test_machines_psse import andes_deviation
from test_psse_controls import run_block
from test_psse_models_order import assert_fourth_order

#: TR KA TA VRMAX VRMIN KE TE KF TF SWITCH E1 SE(E1) E2 SE(E2): typical DC1 values (the
#: IEEEX1 record of tests/test_exciters_psse.py without its T_B, T_C), saturation on.
RECORD = "0.02 50.0 0.06 4.0 -4.0 -0.05 0.5 0.08 1.0 0 2.5 0.1 3.5 0.4"
NAMES = ("TR", "KA", "TA", "VRMAX", "VRMIN", "KE", "TE", "KF", "TF", "SWITCH", "E1", "SE(E1)",
         "E2", "SE(E2)")


@pytest.fixture(scope="module")
def system(tmp_path_factory):
    return build(kundur_with("IEEET1", tmp_path_factory.mktemp("dyr"), RECORD))


def test_case_stays_flat(system):
    """(a) 5 s without a disturbance: every output within 1e-9 of its initial value."""
    assert set(system.case.exc_con.type) == {exciters.IEEET1}
    r = simulate(system, Scenario(t_end=5.0, dt=0.01), method="rk4")
    for sig in (r.delta, r.omega, r.Vt, r.Efd, r.Pe):
        assert np.abs(sig - sig[0]).max() < 1e-9


class Diagram:
    """IEEET1's block diagram, y = (V_TR, V_R, E_fd, rate feedback lag state)."""

    def __init__(self, r: dict, vt0: float, efd0: float, windup: bool = False):
        self.r, self.windup = r, windup
        self.A, self.B = quadratic_fit(r["E1"], r["SE(E1)"], r["E2"], r["SE(E2)"])
        vr0 = r["KE"] * efd0 + self.vx(efd0)
        self.vref = vt0 + vr0 / r["KA"]
        self.y0 = [vt0, vr0, efd0, efd0]

    def vx(self, e):
        return self.B * (e - self.A) ** 2 if e > self.A else 0.0

    def rhs(self, t, y, vt_of):
        r = self.r
        vtr, vr, e, rf = y
        feedback = r["KF"] / r["TF"] * (e - rf)
        v, dvr = lag_limited(vr, r["KA"] * (self.vref - vtr - feedback), r["TA"],
                             r["VRMIN"], r["VRMAX"], self.windup)
        return [(vt_of(t) - vtr) / r["TR"], dvr, (v - r["KE"] * e - self.vx(e)) / r["TE"],
                (e - rf) / r["TF"]]

    def solve(self, vt_of, t):
        sol = solve_ivp(self.rhs, (t[0], t[-1]), self.y0, args=(vt_of,), t_eval=t,
                        rtol=1e-10, atol=1e-12, max_step=1e-3)
        return sol.y[2]


def exciter_alone(system):
    """Machine 1's exciter: the diagram (non-windup and windup) and the engine's E_fd as
    a function of the terminal voltage."""
    rec = next(r for r in system.case.psse.dyr.records if r.model == "IEEET1")
    p = system.exc_p[0, 0].copy()
    o = system.offsets.exc
    sl = slice(o, o + exciters.NS)
    sig = initial_stage(system).sig[0, 0]
    vd, vq, idg, iqg, vt0 = sig[VD], sig[VQ], sig[ID], sig[IQ], sig[VT]
    efd0 = system.vex0[0, 0]

    def f(x, dx, vt):
        return exciters.evaluate(p, x, dx, 0, vt, 0.0, 0.0, vd, vq, idg, iqg, efd0)[0]
    return (Diagram(rec.values, vt0, efd0), Diagram(rec.values, vt0, efd0, windup=True), p,
            system.x0[0, sl], system.lo[0, sl], system.hi[0, sl], f)


def test_reference_is_the_diagrams_steady_state(system):
    diagram, _, p, *_ = exciter_alone(system)
    assert p[exciters.VREF] == pytest.approx(diagram.vref, abs=1e-9)
    assert p[exciters.TB] == p[exciters.TC] == 0.0


@pytest.fixture(scope="module")
def alone(system):
    """This module's exciter for the small-step test of tests/test_exciters_psse.py,
    collected here too (imported above): (b) a 10 mV drop of V_t, no limit reached."""
    return exciter_alone(system)


def test_regulator_limit_is_non_windup(system):
    """(b) A 0.3 pu drop of V_t for 0.3 s, then back: V_R reaches V_Rmax (E_fd then rises
    at (V_Rmax - K_E E_fd - V_X)/T_E at most), and the engine follows the non-windup
    diagram, not the windup one, which stays at the limit longer once the error turns."""
    diagram, windup, p, x0, lo, hi, f = exciter_alone(system)
    vt0 = diagram.y0[0]
    assert hi[exciters.VR] == diagram.r["VRMAX"]

    def vt_of(t):
        return vt0 - 0.3 if t < 0.3 else vt0

    t, efd = run_block(f, x0, lo, hi, vt_of, 0.8)
    ref, alt = diagram.solve(vt_of, t), windup.solve(vt_of, t)
    own, wrong = np.abs(efd - ref).max(), np.abs(efd - alt).max()
    assert own < 2e-3 * np.abs(ref - ref[0]).max()
    assert wrong > 10 * own, "a windup regulator would give another trajectory"
    vr = solve_ivp(diagram.rhs, (0, 0.3), diagram.y0, args=(vt_of,), rtol=1e-10,
                   atol=1e-12, max_step=1e-3).y[1]
    assert np.isclose(vr.max(), diagram.r["VRMAX"]), "the step must reach V_Rmax"


def test_rk4_keeps_fourth_order(system):
    """(c) Step halving on a 5 % mechanical power step (tests/test_psse_models_order.py)."""
    assert_fourth_order(system)


def test_record_maps_to_its_exc_con_row(system):
    """(d) Columns 3-9: TR, KA, TA, T_B = T_C = 0 (no lead-lag), VRMAX, VRMIN; 10-17 the
    DC columns by name; the row keeps the record's DYR line."""
    case = system.case
    rec = next(r for r in case.psse.dyr.records if r.model == "IEEET1")
    assert dict(zip(NAMES, map(float, RECORD.split()))) == rec.values
    layout = exciter_layout("IEEET1")
    row = case.exc_con.array[0]
    assert row[0] == layout.code == 10 and row[1] == 1
    assert row[2:9].tolist() == [rec["TR"], rec["KA"], rec["TA"], 0.0, 0.0, rec["VRMAX"],
                                 rec["VRMIN"]]
    for col in layout.columns:
        name = {"SE1": "SE(E1)", "SE2": "SE(E2)"}.get(col.name, col.name)
        assert row[layout.column(col.name)] == rec[name], col.name
    assert case.line_of("exc_con", 0) == rec.line == FIRST_LINE


def test_ieee14_with_ieeet1_equals_andes():
    """(e) ieee14 with its GENROU and TGOV1 records and this IEEET1 on every machine, the
    GENROU run's fault, 20 s at 5 ms against ANDES's implicit trapezoidal rule (ANDES's
    IEEET1: the same diagram, non-windup V_R, quadratic saturation).  Every regulator
    sits at V_Rmax = 4 through the fault, as npcc's IEEEX1 do (0.148 deg there).  Target
    0.5 deg / 1e-4 pu, as the other exciters' ANDES comparisons; measured 0.176 deg /
    7.1e-5 pu."""
    case, angle, speed, swing = andes_deviation("ieee14", "ieeet1")
    assert set(case.exc_con.type) == {exciters.IEEET1} and len(case.exc_con) == 5
    assert angle < 0.5 and speed < 1e-4
    assert swing > 5.0
