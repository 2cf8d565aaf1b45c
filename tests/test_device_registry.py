"""The device registry (synergrid.devices.registry) lays out the state vector.

On cases with every device type (kundur, kundur_svc with its TCR, wscc9 with an induction
machine, a PSS/E RAW/DYR case) the offsets and the state names are rebuilt here from the
case tables alone (row counts, machine and bus numbers, type codes) and the device
modules' slot names, and compared with the System's; a named state holds what its name
says (a machine's speed, an exciter's transducer voltage, a governor's servo power).  A
device type registered from this test, one module's worth of functions plus one registry
line, takes its place in the offsets, the state names and x0; every other device then
reads its states at the shifted offsets (its rates are bit-identical to the system
without it) and the system stays flat.
"""

from __future__ import annotations

import pickle
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from synergrid import cases
from synergrid.case import load_case
from synergrid.devices import exciters, governors, induction, machines, pss, svc
from synergrid.devices import registry as devices
from synergrid.dynamics import build
from synergrid.engine.derivative import Derivative
from synergrid.keys import ParamKey
from synergrid.network.topology import Topology

DATA = Path(__file__).resolve().parent / "data"
NAMES = ("kundur", "kundur_svc", "wscc9", "psse_kundur")


def load(name: str):
    if name == "psse_kundur":
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return load_case(DATA / "psse" / "kundur.raw", dyr=DATA / "psse" / "kundur_full.dyr",
                             unsupported="drop")
    return cases.load(name)


@pytest.fixture(scope="module", params=NAMES)
def system(request):
    return build(load(request.param))


def expected_names(case) -> list[str]:
    """Every state's name from the case tables and the device modules' slot names, in
    the order of docs/architecture.md ("How to add a device"): machines, exciters, PSS,
    governors, SVCs (svc_con, then shc_con), induction machines."""
    def num(v):
        return int(round(v))

    out = []
    for n in case.mac_con.number:
        out += [f"mac{num(n)}.{s}" for s in machines.STATE_NAMES]
    exc = case.table("exc_con")
    for n, t in zip(exc.machine, exc.type):
        out += [f"exc{num(n)}.{s}" for s in exciters.STATE_NAMES[num(t)]]
    pss_con = case.table("pss_con")
    for n, t in zip(pss_con.machine, pss_con.type):
        out += [f"pss{num(n)}.{s}" for s in pss.state_names(t)]
    tg_con = case.table("tg_con")
    for n, t in zip(tg_con.machine, tg_con.type):
        out += [f"tg{num(n)}.{s}" for s in governors.state_names(t)]
    for n in case.table("svc_con").bus:
        out += [f"svc{num(n)}.{s}" for s in svc.STATE_NAMES[svc.PST]]
    for n in case.table("shc_con").bus:
        out += [f"svc{num(n)}.{s}" for s in svc.STATE_NAMES[svc.TCR]]
    for n in case.table("ind_con").number:
        out += [f"ind{num(n)}.{s}" for s in induction.STATE_NAMES]
    return out


def test_the_cases_hold_every_device_type():
    held = {t for name in NAMES for t in ("exc_con", "pss_con", "tg_con", "shc_con", "ind_con")
            if load(name).has(t)}
    assert held == {"exc_con", "pss_con", "tg_con", "shc_con", "ind_con"}


def test_offsets_follow_the_registry(system):
    """One Offsets field per registry entry, in its order; each type's block starts where
    the one before ends, its length its table rows times its NS."""
    case, off = system.case, system.offsets
    assert off._fields == (*(d.name for d in devices.DEVICES), "ctl")
    start = 0
    for d in devices.DEVICES:
        assert getattr(off, d.name) == start, d.name
        start += sum(len(case.table(t)) for t in d.tables) * d.ns
    assert off.ctl == start == system.n_states
    # the offsets the kernels read are the ones the state vector is built on
    assert off.exc == machines.NS * len(case.mac_con)
    assert [b.start for b in system.blocks] == list(off)[:-1]


def test_state_names_follow_the_case(system):
    names = system.state_names()
    assert names == expected_names(system.case)
    assert len(names) == system.n_states


def test_every_state_name_is_a_unique_key(system):
    """The modal analysis reads state names as parameter keys (``exc3.V_TR``)."""
    names = system.state_names()
    assert len(set(names)) == len(names)
    keys = [ParamKey.parse(name) for name in names]
    assert all(key.number is not None for key in keys)


def test_every_exciter_type_names_its_slots_as_keys():
    for code, slots in exciters.STATE_NAMES.items():
        assert len(slots) == exciters.NS and len(set(slots)) == exciters.NS, code
        assert all(ParamKey.parse(f"exc1.{s}").name == s for s in slots), code


def test_a_system_pickles_with_its_layout(system):
    """Process-pool executors send systems and their registry entries to workers."""
    copy = pickle.loads(pickle.dumps(system))
    assert copy.state_names() == system.state_names() and copy.offsets == system.offsets
    assert type(copy.offsets) is type(system.offsets)


def test_a_named_state_holds_what_its_name_says(system):
    """Read through the names only: every machine at synchronous speed, every exciter's
    transducer at its machine's terminal voltage, every governor's servo at the machine's
    mechanical power (machine base): the load flow's P plus the armature loss r_a |I|^2."""
    case, op = system.case, system.op
    x0 = dict(zip(system.state_names(), system.x0[0]))
    rows = {int(round(n)): i for i, n in enumerate(case.mac_con.number)}
    pos = op.index.positions(case.mac_con.bus, case=case, table="mac_con")
    mpot = case.basmva / case.mac_con.mva
    current = np.abs((op.P_mach + 1j * op.Q_mach) / op.V[pos]) * mpot
    pm = op.P_mach * mpot + case.mac_con.ra * current ** 2
    for n, i in rows.items():
        assert x0[f"mac{n}.omega"] == 1.0
    for n in case.table("exc_con").machine:
        assert x0[f"exc{int(n)}.V_TR"] == pytest.approx(op.V[pos[rows[int(n)]]], abs=1e-9)
    tg_con = case.table("tg_con")
    for n, t in zip(tg_con.machine, tg_con.type):
        first = governors.state_names(t)[0]         # the valve: PST's servo, TGOV1's valve
        assert first in ("servo", "valve")
        assert x0[f"tg{int(n)}.{first}"] == pytest.approx(pm[rows[int(n)]], abs=1e-9)


def test_recorded_outputs_are_named_where_they_are_recorded():
    """Each declared output names an ``Outputs`` field that ``_record`` fills, with a
    column of it for the induction machines' (``IND_OUT``, the record's column order)."""
    from synergrid.engine.protocol import IND_OUT, Outputs

    declared = [o for d in devices.DEVICES for o in d.outputs]
    assert all(o.field in Outputs._fields and o.unit for o in declared)
    assert len({o.name for o in declared}) == len(declared)
    ind = next(d for d in devices.DEVICES if d.name == "ind")
    assert [(o.name, o.column) for o in ind.outputs] == \
        [(f"{n}_ind", j) for j, n in enumerate(IND_OUT)]


@pytest.mark.parametrize("name", ["kundur_svc", "wscc9"])
def test_result_extras_come_from_the_registry(name):
    """Each device type present in the case has its outputs in the Result, numbered by
    the devices' machine, bus or own numbers, in step with the recorded state."""
    from synergrid.simulate import Scenario, simulate

    case = load(name)
    system = build(case)
    r = simulate(system, Scenario(t_end=0.02, dt=0.002), method="rk4")
    want = {"Pm": case.mac_con.number, "pss_out": case.pss_con.machine}
    if name == "kundur_svc":
        want["B_svc"] = case.shc_con.bus
    else:
        want.update({f"{n}_ind": case.ind_con.number for n in ("slip", "P", "Q")})
    assert set(r.extra) == set(want)
    for key, numbers in want.items():
        assert list(r.extra_numbers[key]) == [int(round(n)) for n in numbers], key
    x0 = dict(zip(system.state_names(), system.x0[0]))
    if name == "wscc9":     # the recorded slip is the slip state, steady
        n = int(round(case.ind_con.number[0]))
        assert r.extra["slip_ind"][-1, 0, 0] == pytest.approx(x0[f"ind{n}.slip"], abs=1e-6)
    else:                   # a flat run: each P_m stays at its governor's servo state
        for i, n in enumerate(case.mac_con.number):
            assert r.extra["Pm"][-1, 0, i] == pytest.approx(x0[f"tg{int(n)}.servo"], abs=1e-9)


def _meter_initial(ctx, p):
    return ctx.pm0[:, ctx.machine_rows["tg_con"], None].copy()


#: A device type written for this test: one state per tg_con row, holding its machine's
#: initial mechanical power (no kernel: the stage writes none of its rates).
def _stage_rates(system, x: np.ndarray) -> np.ndarray:
    """The rates one compiled stage writes at ``x`` into a buffer of NaN (NaN: not written)."""
    from synergrid.engine.protocol import NSIG
    from synergrid.engine.stage import evaluate

    n, npss = system.models.size, system.pss_mac.size
    W = system.work_arrays()
    W.Vr[:] = system.v_retained0
    dx = np.full(system.n_states, np.nan)
    evaluate(system.static(nc_tolerance=0.0), system.element(0),
             system.network(Topology()).arrays(), np.zeros(n), x.copy(), dx,
             np.zeros((n, NSIG)), np.zeros(npss), np.zeros(npss), False,
             not system.pst_compat, W)
    return dx


METER = devices.DeviceType(
    "meter", "power meter", ("tg_con",), 1, ("P_m0",),
    parameters=lambda ctx: np.zeros((ctx.batch, len(ctx.case.tg_con), 1)),
    initialise=_meter_initial, labels=devices.machine_labels("tg_con"))


@pytest.mark.parametrize("name", ["kundur_svc", "wscc9"])
def test_a_registered_device_takes_its_place(monkeypatch, name):
    """The meter, registered after the governors, shifts the SVCs, induction machines and
    controllers by one state per governor; the others' rates at any state are those of
    the system without it, and the system stays flat."""
    case = load(name)
    base = build(case)
    registry = list(devices.DEVICES)
    registry.insert([d.name for d in registry].index("tg") + 1, METER)
    monkeypatch.setattr(devices, "DEVICES", tuple(registry))
    system = build(case)
    ntg = len(case.tg_con)
    off, off0 = system.offsets, base.offsets
    assert off._fields == ("mac", "exc", "pss", "tg", "meter", "svc", "ind", "statcom", "ctl")
    assert off.meter == off0.svc and off.svc == off0.svc + ntg
    assert off.ind == off0.ind + ntg and off.ctl == off0.ctl + ntg == system.n_states
    meter = np.arange(off.meter, off.meter + ntg)
    others = np.setdiff1d(np.arange(system.n_states), meter)
    names = system.state_names()
    assert [names[k] for k in meter] == [f"meter{int(n)}.P_m0" for n in case.tg_con.machine]
    assert [names[k] for k in others] == base.state_names()
    pm0 = system.mac_p[0, system.tg_mac, machines.PM0]
    assert np.array_equal(system.x0[0, meter], pm0)
    assert np.array_equal(system.x0[:, others], base.x0)
    assert np.array_equal(system.lo[:, others], base.lo)
    assert np.all(np.isinf(system.lo[:, meter])) and np.all(np.isinf(system.hi[:, meter]))

    f, f0 = Derivative(system), Derivative(base)
    rng = np.random.default_rng(9)
    x = system.x0[0].copy()
    x[others] += 1e-3 * rng.standard_normal(others.size)
    for state in (system.x0[0], x):
        dx = f(state)
        assert np.array_equal(dx[others], f0(state[others]))
        # The stage writes the rate of every state of a device with a kernel and none of
        # the meter's, which has none: its states are constants.  (Derivative hands back
        # zeros where the stage wrote nothing, so the check reads the stage's own output.)
        written = _stage_rates(system, state)
        assert np.array_equal(written[others], dx[others])
        assert np.all(np.isnan(written[meter]))
    run = solve_ivp(lambda t, y: f(y), (0.0, 2.0), system.x0[0], rtol=1e-10, atol=1e-12)
    assert run.success
    assert np.abs(run.y - system.x0[0][:, None]).max() < 1e-8
