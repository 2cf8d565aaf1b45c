"""Exciters of issue 4: IEEE DC2 (bus-fed DC1) and ST3 (compound source), as in PST.

Closed forms: the DC2's regulator limits scale with the terminal voltage where the DC1's do
not; the ST3's rectifier regulation F_EX(I_N) is continuous at its breakpoints and its
compound-source load I_N at the operating point is the value PST reports for smib_st3 and
smib_svc (pst-ref .md files).  PST 3.0's data2a.m has one exciter of each type.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from synergrid import cases
from synergrid.case import read_pst
from synergrid.devices import exciters
from synergrid.dynamics import build
from synergrid.errors import SynergridError
from synergrid.simulate import Scenario, scenario_from_sw_con, simulate

DATA = Path(__file__).resolve().parent / "data" / "pst"


def dc_params(kind: int, ta: float) -> np.ndarray:
    p = np.zeros(exciters.NP)
    p[exciters.TYPE], p[exciters.KA], p[exciters.TA] = kind, 100.0, ta
    p[exciters.VRMAX], p[exciters.VRMIN], p[exciters.VREF] = 4.0, -3.0, 1.0
    p[exciters.dc.BUSFED] = float(kind == exciters.DC2)
    return p


@pytest.mark.parametrize("ta", [0.0, 0.05])
@pytest.mark.parametrize("vt", [0.5, 1.0])
def test_dc2_regulator_limits_follow_the_terminal_voltage(ta, vt):
    """With a large error the regulator sits at its ceiling: V_Rmax for the DC1,
    V_Rmax V_t for the DC2 (bus fed, eq. E-7); T_E = 0, so E_fd = V_R."""
    for kind, ceiling in ((exciters.DC1, 4.0), (exciters.DC2, 4.0 * vt)):
        p = dc_params(kind, ta)
        x = np.zeros(exciters.NS)
        x[exciters.VTR], x[exciters.VR] = vt, 10.0
        dx = np.zeros(exciters.NS)
        efd, vex = exciters.evaluate(p, x, dx, 0, vt, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0)
        assert efd == pytest.approx(ceiling) and vex == efd
        if ta > 0:
            assert x[exciters.VR] == pytest.approx(ceiling) and dx[exciters.VR] == 0.0
        x[exciters.VR] = -10.0
        efd, _ = exciters.evaluate(p, x, dx, 0, vt, -5.0, -5.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        assert efd == pytest.approx(-3.0 * (vt if kind == exciters.DC2 else 1.0))


def test_st3_rectifier_regulation_is_continuous_and_pst_init_keeps_its_typos():
    i_n = np.array([0.0, 0.2, 0.433, 0.6, 0.75, 0.9, 1.0, 1.2])
    f = exciters.rectifier.rectifier_factor(i_n)
    np.testing.assert_allclose(f, [1.0, 1 - 0.5771 * 0.2, np.sqrt(0.75 - 0.433 ** 2),
                                   np.sqrt(0.75 - 0.36), 1.732 * 0.25, 1.732 * 0.1, 0.0, 0.0])
    for edge in (0.433, 0.75):
        below, above = exciters.rectifier.rectifier_factor(np.array([edge - 1e-9, edge + 1e-9]))
        assert abs(below - above) < 2e-3
    assert np.all(np.diff(exciters.rectifier.rectifier_factor(np.linspace(0, 1, 500))) <= 0)
    # PST's initialisation: 1.708 in the top branch, and I_N^0.2 > 0.75 all through the
    # middle one (PST's value there is complex; ours is 0, which stops the build).
    typo = exciters.rectifier.rectifier_factor(np.array([0.2, 0.45, 0.6, 0.74, 0.9]), pst_init=True)
    np.testing.assert_allclose(typo, [1 - 0.5771 * 0.2, 0.0, 0.0, 0.0, 1.708 * 0.1])


@pytest.mark.parametrize("stem, file, expect", [("smib_st3", "datasmib.m.gz", 0.246),
                                                 ("smib_svc", "datasmib_svc.m.gz", 0.251)])
def test_st3_compound_source_load_at_the_operating_point_is_pst_s(stem, file, expect):
    """I_N(0) = K_C i_fd/|K_P e^{j theta_P} V_t + j (K_I + K_P e^{j theta_P} X_L) I_t|, with
    the phasors from the load flow and i_fd = E_fd0; PST prints 0.246 and 0.251."""
    case = read_pst(DATA / "pst3_archive" / file)
    system = build(case, pst_compat=True)
    op = system.op
    raw = case.exc_con.array[0]
    pos = op.bus_index(case.mac_con.bus[0])
    V = op.V[pos] * np.exp(1j * op.theta[pos])
    I = np.conj((op.P_mach[0] + 1j * op.Q_mach[0]) / V) * case.basmva / case.mac_con.mva[0]
    kp = raw[12] * np.exp(1j * np.deg2rad(raw[13]))
    ve = abs(kp * V + 1j * (raw[14] + kp * raw[15]) * I)
    i_n = raw[16] * system.vex0[0, 0] / ve
    assert i_n == pytest.approx(expect, abs=5e-4)
    vb = ve * exciters.rectifier.rectifier_factor(np.array([i_n]))[0]
    x_vr = system.x0[0, system.offsets.exc + exciters.VR]
    assert x_vr * vb == pytest.approx(system.vex0[0, 0], rel=1e-12)


@pytest.mark.parametrize("pst_compat", [False, True])
def test_data2a_with_every_exciter_type_is_flat_and_rides_through(pst_compat):
    """PST 3.0's data2a: smpexc, DC1, DC2 and ST3 exciters, two PSS, an SVC and
    constant-current loads.  Flat for 10 s; its own fault sequence runs to the end, the
    ST3 field voltage at most E_fdmax."""
    case = read_pst(DATA / "pst3_archive" / "data2a.m.gz")
    assert sorted(case.exc_con.type.tolist()) == [0, 1, 2, 3]
    system = build(case, pst_compat=pst_compat)
    flat = simulate(system, Scenario(t_end=10.0, dt=0.01))
    assert np.max(np.abs(flat.omega - 1)) < 1e-8
    assert np.max(np.abs(flat.delta - flat.delta[0])) < 1e-6
    r = simulate(system, scenario_from_sw_con(case))
    assert r.status[0].ok
    st3 = int(np.flatnonzero(case.exc_con.type == 3)[0])
    i = int(system.exc_mac[st3])
    efd = r.Efd[:, 0, i]
    assert np.nanmax(efd) <= case.exc_con.array[st3, 17] + 1e-12


def test_bad_st3_data_are_clear_errors():
    case = read_pst(DATA / "pst3_archive" / "datasmib.m.gz")
    for col, value, match in ((4, 0.0, "T_A > 0"), (11, 0.0, "K_J"),
                              (17, 0.5, "exceeds E_fdmax")):
        exc = case.exc_con.array.copy()
        exc[0, col] = value
        with pytest.raises(SynergridError, match=match):
            build(case.with_table("exc_con", exc))
    with pytest.raises(SynergridError, match="ST3 exciter needs a machine with a field"):
        build(case, models={1: "classical"})
    narrow = case.exc_con.array.copy()
    narrow[0, 9] = 1e-4                                # V_Imax below the initial V_I
    with pytest.raises(SynergridError, match="initial ST3 input V_I"):
        build(case.with_table("exc_con", narrow))


def test_static_names_only_the_exciter_modules_a_case_uses():
    """``Static.exc_kinds``: True for a module an exciter runs on, None for the others
    (whose kernels a run then never compiles); several types of one module count once."""
    from synergrid.devices.exciters import dc, smpexc, st3

    def on(types):
        kinds = exciters.kinds_present(np.array(types, dtype=float))
        return {m for m, k in zip(exciters.KINDS, kinds) if k is True}, kinds

    assert on([0, 0])[0] == {smpexc}
    used, kinds = on([exciters.DC1, exciters.IEEET1, exciters.ST3])
    assert used == {dc, st3} and all(k in (True, None) for k in kinds)
    assert len(kinds) == len(exciters.KINDS) == len(exciters.ALL_KINDS)
    assert build(cases.load("kundur")).static().exc_kinds == on([0])[1]
