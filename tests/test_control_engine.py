"""Controllers hosted by the simulation engine: the law on the engine's plant, decentralisation,
flat starts with every controller on, batching, routing and bad configurations."""

from __future__ import annotations

import numpy as np
import pytest

from synergrid import cases
from synergrid.analysis.objectives import tie_line_power
from synergrid.control import (SMIBSVC, BusVoltage, LeadLagPSS, SlidingModeExciterController,
                               Speed, SVCDampingController, SynergeticExciterController,
                               TieLinePower)
from synergrid.control import laws as L
from synergrid.control.design_model import DesignModel, DesignNetwork
from synergrid.dynamics import build
from synergrid.engine import controllers as host
from synergrid.devices import exciters, machines
from synergrid.engine.build import initial_stage
from synergrid.errors import SimulationError
from synergrid.simulate import Scenario, load_scenario, simulate

NS = machines.NS


def without(case, *tables):
    new = case.copy()
    for t in tables:
        new.tables.pop(t, None)
    return new


def design_plant():
    """kundur as the design model: r_a = 0, x_q = x'_d, one-axis, no governors or PSS."""
    case = without(cases.load("kundur"), "tg_con", "pss_con")
    case.tables["mac_con"][:, 4] = 0.0
    return case


def test_engine_reproduces_the_design_model():
    """On a plant that IS the design model (docs/theory.md §1.1-1.2), the hosted laws (machine-base
    conversion, measurement gather, field routing, adaptation states) give the design
    model's trajectories: four machines on 900 MVA bases, a lossy network.  (The design
    model has no field limits, so neither have these controllers.)"""
    case = design_plant()
    ctl = [SynergeticExciterController(machine=n, alpha=a, K=k, kc=kc, gamma1=g1, gamma2=g2,
                                       output="A", variant=v, out_min=-np.inf, out_max=np.inf)
           for n, a, k, kc, g1, g2, v in ((1, 8.0, 0.5, 1.0, 0.0, 0.0, "A"),
                                          (2, 6.0, 0.8, 3.0, 2.0, 1.0, "A"),
                                          (3, 7.0, 0.6, 1.8, 0.5, 3.0, "B"),
                                          (4, 5.0, 1.0, 1.0, 0.0, 0.0, "B"))]
    xdp = case.mac_con.xdp
    system = build(case, models={n: "one_axis" for n in (1, 2, 3, 4)}, controllers=ctl,
                   params={"mac_con.xq": xdp[None, :]})
    model = DesignModel(DesignNetwork.from_case(case), ctl)
    dd, w, de = {1: 0.05, 2: 0.2, 3: -0.1}, {2: 1.002, 4: 0.999}, {3: -0.05, 4: 0.03}
    x0 = model.initial_state(dd, w, de)
    for n in range(4):
        system.x0[0, NS * n + machines.DELTA] = x0[n]
        system.x0[0, NS * n + machines.OMEGA] = x0[4 + n]
        system.x0[0, NS * n + machines.EQP] = x0[8 + n]
    engine = simulate(system, Scenario(t_end=2.0, dt=1e-3), method="rk4")
    design = model.simulate(x0, 2.0, 1e-3)
    assert np.max(np.abs(engine.delta[:, 0] - design.delta)) < 1e-9
    assert np.max(np.abs(engine.omega[:, 0] - design.omega)) < 1e-12
    assert np.max(np.abs(engine.extra["phi"][:, 0] - design.phi)) < 1e-6
    assert np.max(np.abs(engine.Efd[:, 0] - design.Efd)) < 1e-8
    assert np.abs(design.phi[-1]).max() < 0.2 * np.abs(design.phi[0]).max()


def test_a_controller_reads_only_its_own_machine():
    """Decentralisation by construction: the gather for the controller of machine 2 reads
    row 2 of the stage signals and machine 2's states; poisoning everything else (other
    machines' states and signals, the network, bus voltages) leaves its inputs unchanged."""
    case = without(cases.load("kundur"), "pss_con")
    ctl = [SynergeticExciterController(machine=2, alpha=10.0, K=0.5),
           LeadLagPSS(machine=3, K=10.0, Tw=5.0, T1=0.2, T2=0.05, input="power")]
    system = build(case, controllers=ctl)
    stage = initial_stage(system)
    x, sig, W, net = stage.x, stage.sig, stage.work[0], stage.net
    C = system.ctl.static(system.offsets.svc, system.offsets.ctl)
    mp, sp = system.mac_p[0], system.svc_p[0]
    for c, i in ((0, 1), (1, 2)):
        clean = np.zeros(L.NM)
        host.gather(c, C, x[0], sig[0], mp, sp, net, W.E, W.Vr, np.ones(2), clean)
        xp = np.full_like(x[0], np.nan)
        xp[NS * i:NS * (i + 1)] = x[0, NS * i:NS * (i + 1)]
        e = system.offsets.exc + exciters.NS * system.mac_exc[i]     # its own exciter
        xp[e:e + exciters.NS] = x[0, e:e + exciters.NS]
        sp_ = np.full_like(sig[0], np.nan)
        sp_[i] = sig[0, i]
        mpp = np.full_like(mp, np.nan)
        mpp[i] = mp[i]
        bad_net = net._replace(**{name: np.full_like(a, np.nan)
                                  for name, a in net._asdict().items()})
        poisoned = np.zeros(L.NM)
        host.gather(c, C, xp, sp_, mpp, sp, bad_net, np.full_like(W.E, np.nan),
                    np.full_like(W.Vr, np.nan), np.ones(2), poisoned)
        assert np.array_equal(clean, poisoned) and np.all(np.isfinite(clean))
    assert clean[L.M_SIGNAL] == pytest.approx(sig[0, 2, 0] * mp[2, machines.MPOT])


def test_a_controller_is_configured_from_its_own_machine_only(monkeypatch):
    """The Python side hands a controller a LocalMachine of its own generator: its
    constants (machine base) and its own initial measurements, no System."""
    seen = {}
    original = SynergeticExciterController.rows

    def spy(self, local, overrides=None):
        seen[self.machine] = local
        return original(self, local, overrides)

    monkeypatch.setattr(SynergeticExciterController, "rows", spy)
    case = cases.load("kundur")
    system = build(case, controllers=[SynergeticExciterController(machine=3, alpha=10.0)])
    local = seen[3]
    assert local.name == "machine 3"
    assert local.m0.shape == (1, L.NM)
    assert local.m0[0, L.M_DELTA] == system.x0[0, NS * 2 + machines.DELTA]
    assert local.m0[0, L.M_PE] == pytest.approx(7.19 / 9, rel=1e-6)
    for name in ("H", "D", "Tdop", "xd", "xdp", "Efd0", "Bii"):
        assert np.shape(getattr(local, name)) == (1,)
    assert not any(isinstance(v, type(system)) for v in vars(local).values())


def every_controller(case) -> list:
    """One controller of each kind on the machines with exciters (and every SVC)."""
    system = build(case)
    numbers = [int(system.machine_numbers[i]) for i in system.exc_mac
               if system.mac_p[0, i, machines.INF] == 0]
    has_pss = {int(system.machine_numbers[i]) for i in system.pss_mac}
    out = []
    for k, n in enumerate(numbers):
        kind = k % 4
        if kind == 0 or (kind == 2 and n in has_pss):
            out.append(SynergeticExciterController(machine=n, alpha=10.0, K=0.5, kc=2.0,
                                                   gamma1=5.0, gamma2=5.0))
        elif kind == 1:
            out.append(SlidingModeExciterController(machine=n, alpha=8.0, eta=2.0,
                                                    boundary=0.5))
        elif kind == 2:
            out.append(LeadLagPSS(machine=n, K=10.0, Tw=5.0, T1=0.2, T2=0.05, vmax=0.1,
                                  vmin=-0.1))
        else:
            out.append(SynergeticExciterController(machine=n, alpha=6.0, K=0.8, output="A",
                                                   variant="B", gamma1=1.0))
    signals = (lambda: BusVoltage(int(case.bus.number[0])), lambda: Speed(numbers[0]),
               lambda: TieLinePower(int(case.line.from_bus[0]), int(case.line.to_bus[0])))
    # the two-area gains, docs/theory.md §9.2
    for k, bus in enumerate(system.svc_bus_numbers):
        out.append(SVCDampingController(svc_bus=int(bus), KS=3.5949, Tws=10.0, T1=0.7655,
                                        T2=7.655, signal=signals[k % 3]()))
    return out


@pytest.mark.parametrize("name", cases.names())
def test_flat_start_with_every_controller(name):
    """Issue-3 tolerances: |omega - 1| < 1e-8, |delta - delta0| < 1e-6 rad.  The step is
    small because output mode B through K_A = 200 is a stiff loop (docs/control.md)."""
    case = cases.load(name)
    ctl = every_controller(case)
    assert len(ctl) >= 1
    r = simulate(case, Scenario(t_end=2.0, dt=2e-4), method="rk4", controllers=ctl)
    assert r.status[0].ok
    assert np.max(np.abs(r.omega - 1)) < 1e-8
    assert np.max(np.abs(r.delta - r.delta[0])) < 1e-6
    assert r.extra["control"].shape[2] == len(ctl)


def test_pss_controller_equals_the_case_pss():
    """LeadLagPSS.from_case on a case without pss_con reproduces the pss_con device exactly."""
    case = cases.load("kundur")
    scenario = load_scenario_kundur().until(3.0)
    ref = simulate(case, scenario, method="rk4")
    ctl = [LeadLagPSS.from_case(case, 2), LeadLagPSS.from_case(case, 3)]
    r = simulate(without(case, "pss_con"), scenario, method="rk4", controllers=ctl)
    assert np.array_equal(ref.delta, r.delta)
    assert np.array_equal(ref.extra["pss_out"], r.extra["control"])


def load_scenario_kundur():
    from pathlib import Path
    return load_scenario(Path(__file__).resolve().parents[1] / "examples/scenarios/kundur.toml")


def test_batched_controller_parameters_equal_separate_runs():
    case = without(cases.load("kundur"), "pss_con")
    ctl = [SynergeticExciterController(machine=2, alpha=10.0, K=0.8, kc=2.0)]
    scenario = load_scenario_kundur().until(1.5).with_dt(1e-3)
    alphas = np.array([5.0, 10.0, 15.0])
    batch = simulate(case, scenario, method="rk4", controllers=ctl,
                     params={"syn2.alpha": alphas, "syn2.K": np.array([0.8, 0.5, 0.8])})
    for b, (a, K) in enumerate(zip(alphas, (0.8, 0.5, 0.8))):
        one = simulate(case, scenario, method="rk4", controllers=[
            SynergeticExciterController(machine=2, alpha=a, K=K, kc=2.0)])
        assert np.allclose(batch.delta[:, b], one.delta[:, 0], rtol=0, atol=1e-12)
    assert not np.allclose(batch.delta[:, 0], batch.delta[:, 1])


def test_tie_line_signal_is_the_line_flow():
    """An SVC damping controller reading the faulted tie 3-101 (circuit 1): with a pure gain
    (no lead-lag, washout of 1e6 s) its output is K (P - P0); P must equal the flow the
    analysis computes from the bus voltages, and be 0 while the line is out."""
    case = cases.load("kundur_svc")
    K = 1e-6
    ctl = [SVCDampingController(svc_bus=101, KS=K, Tws=1e6, T1=0.0, T2=0.0,
                                signal=TieLinePower(3, 101, 1))]
    scenario = load_scenario_kundur().until(1.0).with_dt(1e-3)
    r = simulate(case, scenario, method="rk4", controllers=ctl)
    p = tie_line_power(r, case, [(3, 101, 1)], scenario)[:, 0]
    measured = r.extra["control"][:, 0, 0] / K + p[0]
    out = (r.t >= 0.19) & (r.t < 0.24)
    assert np.allclose(measured[~out], p[~out], atol=1e-4)
    assert np.allclose(measured[out], 0.0, atol=1e-4) and np.all(p[out] == 0.0)


def test_smib_svc_form_runs_on_the_chapter4_case():
    """The SMIB+SVC configuration measures the SVC at bus 2 and stays flat."""
    case = cases.load("smib_svc")
    X2 = 0.93 * 0.5 / 1.43
    ctl = [SynergeticExciterController(machine=1, alpha=13.5, K=0.75, kc=3.5, gamma1=7.9677,
                                       gamma2=8.4808, variant="B",
                                       svc=SMIBSVC(X1=0.5, X2=X2, bus=2))]
    system = build(case, controllers=ctl)
    b0 = system.ctl.p[0, 0]
    assert b0[L.SVC] == 1.0
    r = simulate(system, Scenario(t_end=1.0, dt=2e-4), method="rk4")
    assert np.max(np.abs(r.omega - 1)) < 1e-8


def test_field_mode_drives_the_machine():
    case = without(cases.load("kundur"), "pss_con")
    ctl = [SynergeticExciterController(machine=2, alpha=5.0, K=1.0, output="A")]
    r = simulate(case, load_scenario_kundur().until(0.5).with_dt(1e-3), method="rk4",
                 controllers=ctl)
    assert np.array_equal(r.Efd[:, 0, 1], r.extra["control"][:, 0, 0])
    assert np.array_equal(r.vex[:, 0, 1], r.Efd[:, 0, 1])
    assert r.Efd[0, 0, 1] == pytest.approx(build(case).vex0[0, 1], rel=1e-12)


@pytest.mark.parametrize("ctl, message", [
    (SynergeticExciterController(machine=9, alpha=1.0), "there is no machine 9"),
    (SynergeticExciterController(machine=2, alpha=1.0), "infinite bus"),
    (LeadLagPSS(machine=1, K=1.0, Tw=1.0, T1=0.1, T2=0.1), "already has a PSS"),
    (SVCDampingController(svc_bus=3, KS=1, Tws=1, T1=0.1, T2=0.1, signal=BusVoltage(2)),
     "no SVC at bus 3"),
])
def test_bad_placement_is_named(ctl, message):
    with pytest.raises(SimulationError, match=message):
        build(cases.load("smib"), controllers=[ctl])


def test_bad_configurations_are_named():
    case = without(cases.load("ieee50"))
    no_exciter = int(case.mac_con.number[-1])
    with pytest.raises(SimulationError, match="has no exciter"):
        build(case, controllers=[SynergeticExciterController(machine=no_exciter, alpha=1.0)])
    kundur = cases.load("kundur")
    two = [SynergeticExciterController(machine=1, alpha=1.0, output="A"),
           SynergeticExciterController(machine=1, alpha=2.0, output="A", name="other")]
    with pytest.raises(SimulationError, match="already driven by syn1"):
        build(kundur, controllers=two)
    same = [SynergeticExciterController(machine=1, alpha=1.0)] * 2
    with pytest.raises(SimulationError, match="share the name 'syn1'"):
        build(kundur, controllers=same)
    with pytest.raises(SimulationError, match="syn1 has no parameter 'beta'"):
        build(kundur, controllers=same[:1], params={"syn1.beta": np.ones(2)})
    with pytest.raises(SimulationError, match="disagree on the batch size"):
        build(kundur, controllers=same[:1], params={"syn1.K": np.ones(2), "exc1.KA": np.ones(3)})
