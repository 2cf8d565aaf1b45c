"""The user model library: an exciter, a stabiliser and a governor declared in this file,
outside the package, join through ``synergrid.devices.register(spec)`` without an edit
to synergrid, and run.

The model, "LAGD": the transducer, then a regulator lag with a field-voltage droop,

    T_A dE_fd/dt = K_A (V_ref - V_TR + V_s) - (1 + K_D) E_fd,   E_fd non-windup in
    [V_Rmin, V_Rmax],

one column of its own (K_D, ``exc_con`` column 10).  With K_D = 0 it is PST's simple
exciter with T_B = T_C = 0 (docs/models.md E-2), which the engine runs built in: the two
give the same trajectories through a fault that drives E_fd into both limits.  Its DYR
record (``LAGD``: TR KA TA VRMAX VRMIN KD) reads into its ``exc_con`` row, and a case of
four machines with it stays flat.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from synergrid import cases, devices
from synergrid.case import load_case
from synergrid.case.psse import MODELS
from synergrid.devices import catalog, exciters
from synergrid.devices.blocks import nonwindup
from synergrid.devices.exciters import HEAD, KA, TA, VREF, VRMAX, VRMIN
from synergrid.devices.exciters.base import common
from synergrid.devices.governors import PREF, tgov1
from synergrid.devices.governors.columns import TG_CON
from synergrid.devices.spec import ModelSpec, Param
from synergrid.dynamics import build
from synergrid.errors import CaseFormatError
from synergrid.simulate import simulate
from synergrid.simulate.scenario import ClearFault, Fault, Scenario

#: numba calls its first-class functions, which carry a user kernel, experimental.
pytestmark = pytest.mark.filterwarnings("ignore:First-class function type feature")
DATA = Path(__file__).resolve().parent / "data" / "psse"
CODE = 100
KD = HEAD          # its own column, the first past the common ones
EFD = 1            # its state slot for E_fd


def kernel(p, x, dx, o, vtr, vt, vs):
    e = x[o + EFD]
    rate = (p[KA] * (p[VREF] - vtr + vs) - (1.0 + p[KD]) * e) / p[TA]
    dx[o + EFD] = nonwindup(e, rate, p[VRMIN], p[VRMAX])
    return e


def initialise(case, p, x, rows, efd0, vt0):
    x[:, rows, EFD] = efd0[:, rows]
    p[:, rows, VREF] = vt0[:, rows] + (1.0 + p[:, rows, KD]) * efd0[:, rows] / p[:, rows, KA]


def limits(p, lo, hi):
    lo[..., EFD], hi[..., EFD] = p[..., VRMIN], p[..., VRMAX]


SPEC = ModelSpec(
    "LAGD", "exciter", "exc_con", CODE, "a regulator lag with a field-voltage droop",
    (common("TR"), common("KA"), common("TA", positive=True), common("VRmax"),
     common("VRmin"), Param("KD", "-", "field-voltage droop", nonnegative=True)),
    states=("V_TR", "Efd"), dyr="LAGD", dyr_record=("TR", "KA", "TA", "VRMAX", "VRMIN", "KD"),
    dyr_ordered=(("VRMAX", "VRMIN"),), initialise=initialise, kernel=kernel, limits=limits)


@pytest.fixture
def registered():
    devices.register(SPEC)
    yield SPEC
    catalog.unregister(SPEC)


def smib_with(code: int, kd: float = 0.0):
    case = cases.load("smib")
    exc = case.exc_con.array.copy()
    exc[:, 0], exc[:, 9] = code, kd
    return case.with_table("exc_con", exc)


def fault_run(case):
    bus = int(case.mac_con.bus[0])
    scenario = Scenario(t_end=3.0, dt=0.005, events=(Fault(0.1, bus=bus),
                                                     ClearFault(0.2, bus=bus)))
    return simulate(build(case, pst_compat=False), scenario, method="rk4")


def test_registered_exciter_runs_as_the_built_in_it_reduces_to(registered):
    """K_D = 0: LAGD's equations are smpexc's with T_B = T_C = 0; the fault at the
    generator bus takes E_fd to both limits, and the runs agree to rounding."""
    assert cases.load("smib").exc_con.TB[0] == cases.load("smib").exc_con.TC[0] == 0
    user = fault_run(smib_with(CODE))
    built_in = fault_run(smib_with(exciters.SMPEXC))
    efd = np.asarray(user.Efd)[:, 0, 0]                   # the machine with the exciter
    vrmax, vrmin = cases.load("smib").exc_con.VRmax[0], cases.load("smib").exc_con.VRmin[0]
    assert efd.max() == pytest.approx(vrmax) and efd.min() == pytest.approx(vrmin)
    for name in ("delta", "omega", "Efd", "Vt"):
        a, b = np.asarray(getattr(user, name)), np.asarray(getattr(built_in, name))
        assert np.nanmax(np.abs(a - b)) < 1e-9, name      # (the infinite bus: nan)


def test_its_own_column_and_states_are_named_from_the_declaration(registered):
    case = smib_with(CODE, kd=0.5)
    system = build(case, pst_compat=False)
    names = [n for n in system.state_names() if n.startswith("exc")]
    assert names[:2] == ["exc1.V_TR", "exc1.Efd"]
    assert system.exc_p[0, 0, KD] == 0.5
    # the droop changes the steady state V_ref - V_t0 = (1 + K_D) E_fd0 / K_A; flat
    r = simulate(system, Scenario(t_end=2.0, dt=0.01), method="rk4")
    for sig in (r.delta, r.omega, r.Efd, r.Vt):
        assert np.nanmax(np.abs(np.asarray(sig) - np.asarray(sig)[0])) < 1e-9
    with pytest.raises(ValueError, match="LAGD's"):
        devices.register(ModelSpec("other", "exciter", "exc_con", CODE, "", ()))


def dyr_text() -> str:
    base = (DATA / "kundur_genrou.dyr").read_text()
    lagd = "".join(f"{bus} 'LAGD' 1  0.01 100.0 0.05 5.0 -5.0 0.2 /\n" for bus in (1, 2, 3, 4))
    return base + lagd


def test_its_dyr_records_read_into_rows_and_run_flat(registered, tmp_path):
    path = tmp_path / "kundur_lagd.dyr"
    path.write_text(dyr_text())
    assert [p.name for p in MODELS["LAGD"].params] == list(SPEC.dyr_record)
    case = load_case(DATA / "kundur.raw", dyr=path)
    exc = case.exc_con
    assert set(exc.type) == {CODE} and len(exc) == 4
    assert exc.array[0, 2:9].tolist() == [0.01, 100.0, 0.05, 0.0, 0.0, 5.0, -5.0]
    assert exc.array[0, 9] == 0.2                                  # K_D, column 10
    r = simulate(build(case), Scenario(t_end=1.0, dt=0.01), method="rk4")
    for sig in (r.delta, r.omega, r.Efd):
        assert np.abs(np.asarray(sig) - np.asarray(sig)[0]).max() < 1e-8


def test_an_unregistered_model_is_unknown_to_the_reader(tmp_path):
    path = tmp_path / "kundur_lagd.dyr"
    path.write_text(dyr_text())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        with pytest.raises(CaseFormatError, match="LAGD"):
            load_case(DATA / "kundur.raw", dyr=path)


# ---------------------------------------------------------------------------------------
# A user stabiliser, "WOLL": the washout, the gain and one lead-lag on the rotor speed,
# within [V_min, V_max] (pss_con columns K, Tw, T1, T2, Vmax, Vmin):
#
#     V_s = clip(K (s T_w/(1 + s T_w)) ((1 + s T_1)/(1 + s T_2)) omega, V_min, V_max)
#
# which is PST's PSS of type 1 with T_3 = T_4 = 0 (docs/theory.md §5.1), built in.

PSS_CODE = 100
PK, PTW, PT1, PT2, PVMAX, PVMIN = 2, 3, 4, 5, 8, 9     # pss_con columns, 0-based


def pss_kernel(p, x, dx, o, w, pe, vt):
    y1 = w - x[o]
    dx[o] = y1 / p[PTW]
    a = p[PT1] / p[PT2]
    u = p[PK] * y1
    dx[o + 1] = ((1.0 - a) * u - x[o + 1]) / p[PT2]
    return min(max(a * u + x[o + 1], p[PVMIN]), p[PVMAX])


def pss_initialise(row, pe0, vt0):
    """At rest: the washout holds the speed 1, the lead-lag's input and output are 0."""
    return np.stack([np.ones_like(pe0), np.zeros_like(pe0)], axis=-1)


PSS_SPEC = ModelSpec(
    "WOLL", "pss", "pss_con", PSS_CODE, "a washout and one lead-lag on the speed",
    (Param("K", "pu", "gain"), Param("Tw", "s", "washout", positive=True),
     Param("T1", "s", "lead", nonnegative=True), Param("T2", "s", "lag", positive=True),
     Param("Vmax", "pu", "output upper limit"), Param("Vmin", "pu", "output lower limit")),
    states=("washout", "leadlag"), initialise=pss_initialise, kernel=pss_kernel)


def smib_pss(code: int):
    """smib with its PSS of type ``code`` and T_3 = T_4 = 0 (one lead-lag)."""
    case = cases.load("smib")
    pss = case.pss_con.array.copy()
    pss[:, 0], pss[:, 6], pss[:, 7] = code, 0.0, 0.0
    return case.with_table("pss_con", pss)


@pytest.fixture
def registered_pss():
    devices.register(PSS_SPEC)
    yield PSS_SPEC
    catalog.unregister(PSS_SPEC)


def test_a_registered_stabiliser_runs_as_the_built_in_it_reduces_to(registered_pss):
    """WOLL against PST's type-1 PSS with T_3 = T_4 = 0 through the fault: its output
    reaches its limit and the runs agree to rounding; its states are named from its
    declaration and it starts at rest."""
    user, built_in = fault_run(smib_pss(PSS_CODE)), fault_run(smib_pss(1))
    vs = np.asarray(user.extra["pss_out"])[:, 0, 0]
    vmax = cases.load("smib").pss_con.Vmax[0]
    assert vs[0] == 0.0 and np.max(np.abs(vs)) == pytest.approx(vmax)
    np.testing.assert_allclose(vs, np.asarray(built_in.extra["pss_out"])[:, 0, 0], atol=1e-9)
    for name in ("delta", "omega", "Efd", "Vt"):
        a, b = np.asarray(getattr(user, name)), np.asarray(getattr(built_in, name))
        assert np.nanmax(np.abs(a - b)) < 1e-9, name
    names = [n for n in build(smib_pss(PSS_CODE)).state_names() if n.startswith("pss")]
    assert names[:2] == ["pss1.washout", "pss1.leadlag"]


def test_an_unregistered_stabiliser_is_refused_by_the_build():
    from synergrid.errors import SimulationError

    with pytest.raises(SimulationError, match="PSS type 100 is not supported"):
        build(smib_pss(PSS_CODE))


# ---------------------------------------------------------------------------------------
# A user governor, "STEAM1": TGOV1's equations written out here, outside the package, in
# tg_con's TGOV1 columns (1/R, T_1 in Ts, V_max in Tmax, V_min, T_2 in T3, T_3 in Tc, D_t):
#
#     T_1 dv/dt = P_ref - (w - 1)/R - v,   v non-windup in [V_min, V_max]
#     P_m = ((1 + s T_2)/(1 + s T_3)) v - D_t (w - 1)
#
# the built-in TGOV1 (tg_con type 2, docs/models.md "TGOV1") is the same model.

TG_CODE = 100
TGC = TG_CON.names
RINV, TS, VMAX, VMIN, TLEAD, TLAG, DT = (TGC[n] for n in ("R_inv", "Ts", "Tmax", "Vmin",
                                                          "T3", "Tc", "Dt"))


def tg_kernel(p, x, dx, o, w):
    dw = w - 1.0
    v = x[o]
    dx[o] = nonwindup(v, (p[PREF] - dw * p[RINV] - v) / p[TS], p[VMIN], p[VMAX])
    a = p[TLEAD] / p[TLAG]
    dx[o + 1] = ((1.0 - a) * v - x[o + 1]) / p[TLAG]
    return a * v + x[o + 1] - p[DT] * dw


def tg_initialise(p, pm0):
    """At rated speed: the valve at P_m0, the lead-lag's state (1 - T_2/T_3) P_m0."""
    p[..., PREF] = pm0
    return np.stack([pm0, (1.0 - p[..., TLEAD] / p[..., TLAG]) * pm0], axis=-1)


def tg_limits(p, lo, hi):
    lo[..., 0], hi[..., 0] = p[..., VMIN], p[..., VMAX]


TG_SPEC = ModelSpec(
    "STEAM1", "governor", "tg_con", TG_CODE, "TGOV1's equations, as a user model",
    (Param("R_inv", "pu", "1/R", nonnegative=True), Param("Ts", "s", "valve lag T_1",
                                                           positive=True),
     Param("Tmax", "pu", "valve upper limit"), Param("Vmin", "pu", "valve lower limit"),
     Param("T3", "s", "turbine lead T_2", nonnegative=True),
     Param("Tc", "s", "turbine lag T_3", positive=True), Param("Dt", "pu", "turbine damping")),
    states=("valve", "turbine"), initialise=tg_initialise, kernel=tg_kernel, limits=tg_limits)


@pytest.fixture
def registered_tg():
    devices.register(TG_SPEC)
    yield TG_SPEC
    catalog.unregister(TG_SPEC)


def smib_governor(code: int, band: float | None):
    """smib with a TGOV1-style governor of type ``code``: 1/R = 25, T_1 = 0.1 s, T_2 =
    0.3 s, T_3 = 0.5 s, D_t = 0.1, the valve within P_m0 -+ ``band`` (None: +-10 pu)."""
    case = cases.load("smib")
    tg = case.tg_con.array.copy()
    pm0 = build(case, pst_compat=False).tg_p[0, 0, PREF]
    lo, hi = (-10.0, 10.0) if band is None else (pm0 - band, pm0 + band)
    for name, value in (("type", code), ("R_inv", 25.0), ("Ts", 0.1), ("Tmax", hi),
                        ("Vmin", lo), ("T3", 0.3), ("Tc", 0.5), ("Dt", 0.1)):
        tg[:, TGC[name]] = value
    return case.with_table("tg_con", tg)


def test_a_registered_governor_runs_as_the_built_in_it_equals(registered_tg):
    """STEAM1 against the built-in TGOV1 through the fault, the valve within +-0.05 pu of
    P_m0: the limits bind (the run differs from the unlimited one by far more than the
    tolerance) and the two agree within 1e-9; its states are named from its declaration
    and held by its limits."""
    user = fault_run(smib_governor(TG_CODE, 0.05))
    built_in = fault_run(smib_governor(tgov1.CODE, 0.05))
    free = fault_run(smib_governor(tgov1.CODE, None))
    pm, pm_free = np.asarray(built_in.extra["Pm"])[:, 0, 0], np.asarray(free.extra["Pm"])[:, 0, 0]
    assert np.max(np.abs(pm - pm_free)) > 1e-2                  # the valve limits bind
    for name in ("delta", "omega", "Efd", "Vt"):
        a, b = np.asarray(getattr(user, name)), np.asarray(getattr(built_in, name))
        assert np.nanmax(np.abs(a - b)) < 1e-9, name
    np.testing.assert_allclose(np.asarray(user.extra["Pm"])[:, 0, 0], pm, rtol=0, atol=1e-9)
    system = build(smib_governor(TG_CODE, 0.05), pst_compat=False)
    names = [n for n in system.state_names() if n.startswith("tg")]
    assert names[:2] == ["tg1.valve", "tg1.turbine"]
    k = system.offsets.tg
    pm0 = system.tg_p[0, 0, PREF]
    assert system.lo[0, k] == pytest.approx(pm0 - 0.05) and system.hi[0, k] == \
        pytest.approx(pm0 + 0.05)


def test_an_unregistered_governor_is_refused_by_the_build():
    from synergrid.errors import SimulationError

    with pytest.raises(SimulationError, match="turbine-governor type 100 is not supported"):
        build(smib_governor(TG_CODE, 0.05))
