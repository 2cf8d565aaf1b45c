"""The controller comparisons of the dissertation (docs/theory.md §9.3) and ``make demo``.

References: the results the dissertation reports (SMIB, eq. 3.70: synergetic 0.116 <
PSS 0.1865 < exciter only 2.276, all finite; two-area: the synergetic controllers and
the PSS both stabilise the fault, the synergetic ones better), and an independent
linearisation of the one-axis SMIB written here.  The readings that make the orderings
come out (appendix A's SVC in the SMIB, the seed's printed adaptation law, J with
own-angle deviations) are explained with their evidence in docs/control.md, "Results".
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from synergrid import cases
from synergrid.cli import main
from synergrid.control import SynergeticExciterController
from synergrid.dynamics import build
from synergrid.simulate import Event, Scenario, load_scenario, simulate
from synergrid.studies import demo


@pytest.fixture(scope="module")
def smib_runs():
    runs = demo.compare(demo.smib_case(), demo.scenario_path("smib"),
                        demo.smib_configurations(), controlled=None)
    return {r.label.split(" (")[0]: r for r in runs}


@pytest.fixture(scope="module")
def kundur(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    report = demo.run_demo(out)
    return out, report, {r.label: r for r in report.runs}


def test_smib_objective_orders_as_the_dissertation(smib_runs):
    """J (3.70): synergetic < PSS < exciter only, every run finite (one-axis, M6)."""
    syn, pss, exc = (smib_runs[k] for k in ("synergetic", "PSS", "exciter only"))
    assert all(r.result.status[0].ok for r in (syn, pss, exc))
    assert syn.J < pss.J < exc.J


def smib_eigenvalues(case) -> np.ndarray:
    """Eigenvalues of the one-axis SMIB with its simple exciter and constant P_m, from the
    case's tables alone: a flux-decay machine (x_q, x'_d, T'do) behind the transformer and
    the two lines, and the infinite bus's source reactance; Jacobian by central
    differences."""
    m, e, line = case.mac_con.row(0), case.exc_con.row(0), case.line
    x12 = [x for f, t, x in zip(line.from_bus, line.to_bus, line.x) if {f, t} == {1, 2}]
    x23 = [x for f, t, x in zip(line.from_bus, line.to_bus, line.x) if {f, t} == {2, 3}]
    xe = x12[0] + 1.0 / sum(1.0 / x for x in x23)
    w0 = 2 * np.pi * case.sys_freq
    P, Vt, Vs = case.bus.Pg[0], case.bus.V[0], case.bus.V[2]    # bus 3: swing, angle 0
    V = Vt * np.exp(1j * np.arcsin(P * xe / (Vt * Vs)))
    current = (V - Vs) / (1j * xe)
    source = Vs - 1j * case.mac_con.xdp[1] * current        # the infinite bus's emf
    xt = xe + case.mac_con.xdp[1]
    delta0 = np.angle(V + 1j * m["xq"] * current)
    frame = np.exp(-1j * (delta0 - np.pi / 2))
    eq0 = (V * frame).imag + m["xdp"] * (current * frame).real
    efd0 = eq0 + (m["xd"] - m["xdp"]) * (current * frame).real
    vref = Vt + efd0 / e["KA"]

    def rates(x):
        d, w, eq, efd = x
        u = source * np.exp(-1j * (d - np.pi / 2))
        iq = u.real / (m["xq"] + xt)
        id_ = (eq - u.imag) / (m["xdp"] + xt)
        vd, vq = m["xq"] * iq, eq - m["xdp"] * id_
        pe = vd * id_ + vq * iq
        return np.array([w0 * (w - 1), (P - pe - m["D"] * (w - 1)) / (2 * m["H"]),
                         (efd - eq - (m["xd"] - m["xdp"]) * id_) / m["Tdop"],
                         (e["KA"] * (vref - np.hypot(vd, vq)) - efd) / e["TA"]])

    x0 = np.array([delta0, 1.0, eq0, efd0])
    assert np.max(np.abs(rates(x0))) < 1e-9
    h = 1e-7
    jac = np.column_stack([(rates(x0 + h * col) - rates(x0 - h * col)) / (2 * h)
                           for col in np.eye(4)])
    return np.linalg.eigvals(jac)


def test_smib_without_the_svc_is_oscillatory_unstable_with_the_exciter_alone():
    """Why chapter 3's SMIB needs appendix A's SVC: without it the exciter-only system
    (K_A = 200, T_A = 0.015 s) has a growing electromechanical mode, so no fault sequence
    gives a finite J.  The engine's growth rate after a small pulse of P_m matches the
    independent linearisation."""
    case = demo.smib_case(svc=False)
    for name in ("pss_con", "tg_con"):
        case.tables.pop(name)
    case.tables["mac_con"][0, 4] = 0.0                       # r_a = 0, as linearised
    lam = smib_eigenvalues(case)
    mode = lam[np.argmax(lam.imag)]
    assert mode.real > 0.2 and 6 < mode.imag < 9
    pulse = [Event(t=0.1, kind="pm_step", machine=1, value=1e-4),
             Event(t=0.2, kind="pm_step", machine=1, value=-1e-4)]
    r = simulate(build(case, models={1: "one_axis"}), Scenario(t_end=8.0, dt=1e-3,
                                                                events=pulse), method="rk4")
    dev = r.delta[:, 0, 0] - r.delta[0, 0, 0]
    peaks = [k for k in range(1, dev.size - 1)
             if dev[k] > dev[k - 1] and dev[k] >= dev[k + 1] and r.t[k] > 2.0]
    growth = np.polyfit(r.t[peaks], np.log(dev[peaks]), 1)[0]
    assert growth == pytest.approx(mode.real, rel=0.01)
    with_svc = demo.compare(demo.smib_case(), demo.scenario_path("smib"),
                            demo.smib_configurations()[:1], controlled=None)[0]
    assert with_svc.result.status[0].ok


def test_kundur_pss_stabilises_the_fault(kundur):
    _, _, runs = kundur
    r = runs["PSS (GA-tuned, gens 2, 3)"].result
    assert r.status[0].ok
    rel = r.relative_angles()[:, 0, 2]
    assert np.ptp(rel[r.t > 15]) < 0.1 * np.ptp(rel[r.t < 5])


@pytest.mark.parametrize("label", ["synergetic (chapter 3)", "synergetic, no adaptation"])
def test_kundur_synergetic_stabilises_the_fault_and_beats_the_pss(kundur, label):
    _, _, runs = kundur
    r = runs[label].result
    assert r.status[0].ok
    rel = r.relative_angles()[:, 0, 2]
    assert np.ptp(rel[r.t > 15]) < 0.1 * np.ptp(rel[r.t < 5])
    assert runs[label].J < runs["PSS (GA-tuned, gens 2, 3)"].J < runs["exciter only"].J


def test_synergetic_runs_drive_generators_2_and_3_without_the_case_pss(kundur):
    _, report, _ = kundur
    for run in report.runs:
        r = run.result
        assert ("pss_out" in r.extra) == run.with_pss
        if run.controllers:
            assert list(r.extra_numbers["control"]) == [2, 3]


@pytest.mark.parametrize("sigma, adaptation", [(-1, "literal"), (1, "lyapunov")])
def test_lyapunov_readings_lose_synchronism_with_the_chapter3_gains(sigma, adaptation):
    """docs/theory.md §2.4's pairings of d^ and its law (M3): the estimates wind up and the
    two-area system loses synchronism within 4 s (the default literal reading keeps it,
    test above)."""
    case = cases.load("kundur")
    case.tables.pop("pss_con")
    ctl = [SynergeticExciterController(machine=m, sigma=sigma, adaptation=adaptation, **g)
           for m, g in demo.CHAPTER3_GAINS.items()]
    r = simulate(build(case, models={n: "one_axis" for n in (1, 2, 3, 4)}, controllers=ctl),
                 load_scenario(demo.scenario_path("kundur")).until(4.0)
                 .with_dt(demo.SYNERGETIC_DT), method="rk4")
    assert r.status[0].kind == "lost_synchronism"


@pytest.mark.slow
@pytest.mark.parametrize("model", ["one_axis", None])
def test_every_seed_gain_set_is_stable_with_the_literal_law_only(model):
    """Chapters 3, 4 and 5 (Table 5.2, printed as plain text) give three gain sets for the
    two-area controllers; with the literal reading all three complete the fault, with
    either Lyapunov reading none does (one batch per reading)."""
    sets = [demo.CHAPTER3_GAINS, demo.CHAPTER4_GAINS, demo.CHAPTER5_GAINS]
    params = {f"syn{m}.{k}": np.array([s[m][k] for s in sets])
              for m in (2, 3) for k in sets[0][m]}
    case = cases.load("kundur")
    case.tables.pop("pss_con")
    models = None if model is None else {n: model for n in (1, 2, 3, 4)}
    scenario = load_scenario(demo.scenario_path("kundur")).until(10.0).with_dt(demo.SYNERGETIC_DT)
    for sigma, adaptation, stable in ((1, "literal", True), (-1, "literal", False),
                                      (1, "lyapunov", False)):
        ctl = [SynergeticExciterController(machine=m, sigma=sigma, adaptation=adaptation,
                                           **demo.CHAPTER3_GAINS[m]) for m in (2, 3)]
        r = simulate(build(case, models=models, controllers=ctl, params=params), scenario,
                     method="rk4")
        assert [s.ok for s in r.status] == [stable] * 3


def test_demo_writes_its_figures_and_table(kundur):
    out, report, runs = kundur
    for name in ("relative_angles.png", "speeds.png", "tie_line_power.png", "J.csv"):
        assert (out / name).stat().st_size > 100
    with open(out / "J.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["controller"] for r in rows] == [r.label for r in report.runs]
    for row in rows:
        assert float(row["J_3.76_all"]) == pytest.approx(runs[row["controller"]].J, rel=1e-5)
        assert float(row["J_3.76_rel1"]) == pytest.approx(runs[row["controller"]].J_rel1,
                                                          rel=1e-5)
    assert "exciter only" in report.text()


@pytest.mark.slow
def test_demo_command(tmp_path, capsys):
    """The CLI path (tests/test_cli.py runs it in the fast suite as well)."""
    assert main(["demo", "--out", str(tmp_path), "--no-figures"]) == 0
    text = capsys.readouterr().out
    assert "PSS (GA-tuned" in text and "kundur" in text
    assert (tmp_path / "J.csv").is_file() and not (tmp_path / "speeds.png").exists()


@pytest.mark.slow
def test_api_example_runs(tmp_path, monkeypatch, capsys):
    import runpy
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "examples" / "demo_kundur.py"
    monkeypatch.setattr("sys.argv", [str(script), str(tmp_path)])
    runpy.run_path(str(script), run_name="__main__")
    assert "synergetic controllers:" in capsys.readouterr().out
    assert (tmp_path / "J.csv").is_file()
