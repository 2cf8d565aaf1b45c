"""The robust study: summary.csv's columns, the target checks on rows whose verdicts are
known, and the one-tuning rule (the study never tunes; its constants are the class's)."""

from __future__ import annotations

import math

import pytest

from synergrid.studies import robust as R
from synergrid.studies.reproduce.registry import get


def row(study, plant, scenario, controller, outcome="completed", J=math.nan,
        cct=math.nan, damping=math.nan):
    return {"study": study, "plant": plant, "scenario": scenario, "controller": controller,
            "outcome": outcome, "J": J, "cct_ms": cct, "damping": damping}


def table(robust_J=1.0, robust_outcome="completed", robust_cct=300.0, robust_damping=0.2):
    rows = []
    for plant in ("one-axis", "two-axis"):
        for c, J in (("exciter", 9.0), ("pss", 2.0), ("synergetic", 1.5)):
            rows.append(row("c3-tas-I", plant, "kundur", c, J=J))
        rows.append(row("c3-tas-I", plant, "kundur", "robust", robust_outcome,
                        robust_J if robust_outcome == "completed" else math.nan))
        for name in R.CCT_CASES:
            sc = R._cct_scenario(name)
            for c, cct, d in (("exciter", 200.0, 0.01), ("pss", 250.0, 0.1),
                              ("synergetic", 100.0, 0.15)):
                rows.append(row(f"smallsignal-{name}", plant, sc, c, cct=cct, damping=d))
            rows.append(row(f"smallsignal-{name}", plant, sc, "robust", cct=robust_cct,
                            damping=robust_damping))
    return rows


def verdicts(rows):
    return {c.id: c.met for c in R.targets(rows)}


def test_every_target_met():
    assert all(verdicts(table()).values())
    assert len(verdicts(table())) == 8          # four targets on two plants


def test_each_target_fails_on_its_own_rows():
    got = verdicts(table(robust_outcome="lost"))
    assert not got["survive.one-axis"] and not got["J.one-axis"]
    assert got["cct.one-axis"] and got["damping.one-axis"]
    got = verdicts(table(robust_J=2.5))
    assert got["survive.two-axis"] and not got["J.two-axis"]
    got = verdicts(table(robust_cct=249.0))
    assert not got["cct.one-axis"] and got["J.one-axis"]
    got = verdicts(table(robust_damping=0.09))
    assert not got["damping.two-axis"] and got["cct.two-axis"]


def test_a_scenario_every_controller_loses_fails_no_target():
    rows = [r if r["study"] != "c3-tas-I" else {**r, "outcome": "lost", "J": math.nan}
            for r in table()]
    got = verdicts(rows)
    assert got["survive.one-axis"] and got["J.one-axis"]


def test_summary_columns_and_registry():
    assert R.COLUMNS == ("study", "plant", "scenario", "controller", "outcome", "J",
                         "cct_ms", "damping")
    assert R.CONTROLLERS == ("exciter", "pss", "synergetic", "robust")
    study = get("robust")
    assert study.module == "synergrid.studies.robust" and study.retuning is None


def test_the_robust_configuration_keeps_the_faithful_gains():
    from synergrid.control import RobustSynergeticExciterController as Rob

    for e in R.ENTRIES:
        cfg = R.configurations(e)
        faithful = [c for c in cfg["synergetic"].controllers if c.prefix == "syn"]
        robust = [c for c in cfg["robust"].controllers if c.prefix == "rsyn"]
        assert len(faithful) == len(robust) >= 1
        for f, r in zip(faithful, robust):
            assert (f.machine, f.alpha, f.K, f.kc, f.gamma1, f.gamma2, f.variant, f.sigma) == \
                (r.machine, r.alpha, r.K, r.kc, r.gamma1, r.gamma2, r.variant, r.sigma)
            assert all(getattr(r, n) == getattr(Rob, n) for n in R.ROBUST_RANGES)


@pytest.mark.slow
def test_quick_study_writes_the_summary(tmp_path):
    import csv

    from synergrid.studies.reproduce import reproduce

    r = reproduce("robust", out_dir=tmp_path, quick=True, progress=False)
    with open(tmp_path / "robust" / "summary.csv") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == R.COLUMNS
    assert {x["controller"] for x in rows} == set(R.CONTROLLERS)
    assert {x["outcome"] for x in rows} <= {"completed", "lost"}
    assert len(r.claims) == 8


def _least_damped(name, key, plant, kc=None, **constants):
    """The least-damped electromechanical mode of ``key`` on ``name``; ``kc`` replaces the
    faithful controllers' k_c."""
    from dataclasses import replace

    from synergrid.analysis.modal import modes
    from synergrid.control import SynergeticExciterController
    from synergrid.dynamics import build
    from synergrid.studies import comparison as C
    from synergrid.studies import smallsignal

    case = smallsignal.load(name)
    cfg = R.stability_configurations(name, **constants)[key]
    base = C.configuration_case(case, cfg)
    ctl = tuple(replace(c, kc=kc) if kc is not None and type(c) is SynergeticExciterController
                else c for c in cfg.controllers)
    return smallsignal._least_damped(modes(build(base, models=C.one_axis(base, C.PLANTS[plant]),
                                                 controllers=ctl)))


@pytest.mark.parametrize("plant", ["one-axis", "two-axis"])
def test_the_reactive_power_term_damps_the_inter_area_mode_beyond_the_pss(plant):
    """The damping target's direction (kundur, the study's CCT case): without its
    reactive-power term the robust law has the modes of the faithful law read with
    k_c := K_A (R.12; kundur's exciters have K_A = 200), below the PSS's inter-area
    damping; with its default term, above it."""
    pss = _least_damped("kundur", "pss", plant)
    faithful = _least_damped("kundur", "synergetic", plant, kc=200.0)
    bare = _least_damped("kundur", "robust", plant, q_damp=0.0)
    robust = _least_damped("kundur", "robust", plant)
    assert bare.kind[0] == robust.kind[0] == pss.kind[0] == "inter-area"
    assert bare.damping[0] == pytest.approx(faithful.damping[0], abs=1e-9)
    assert bare.damping[0] < pss.damping[0] < robust.damping[0]


def test_the_common_swing_splits_the_angle_term_of_J_exactly():
    """k1 Σ_i ∫ (δ_i − δ_i0)² = k1 Σ_i ∫ (δ_i − δ_i0 − m)² + k1 N ∫ m², m the mean."""
    import numpy as np

    from synergrid import cases
    from synergrid.analysis.objectives import ISE_WEIGHTS, integrate, ise_terms
    from synergrid.simulate import Event, Scenario, simulate

    r = simulate(cases.load("kundur"), Scenario(t_end=10.0, dt=0.01, events=(
        Event(0.1, "fault", bus=3), Event(0.2, "clear_fault", bus=3))), method="rk4",
        progress=False)
    total = ISE_WEIGHTS[0] * ise_terms(r)[0, :, 0].sum()
    m = np.radians(R.common_swing(r))
    d = r.delta[:, 0] - r.delta[:1, 0]
    rel = ISE_WEIGHTS[0] * integrate(r.t, ((d - m[:, None]) ** 2).sum(axis=1), 0.0, 10.0)
    assert R.common_part(r) > 0
    assert R.common_part(r) + rel == pytest.approx(total, rel=1e-12)


@pytest.mark.slow
def test_wscc9_two_axis_survives_a_one_second_fault_like_the_exciter_alone():
    """The CCT target's direction on wscc9 (two-axis): the exciter alone survives the main
    fault held 1 s (the CCT search's t_max); so does the robust controller."""
    from synergrid.analysis.cct import parse_fault
    from synergrid.dynamics import build
    from synergrid.simulate import simulate
    from synergrid.simulate.scenario import Scenario
    from synergrid.studies import comparison as C
    from synergrid.studies import smallsignal

    case = smallsignal.load("wscc9")
    sc = Scenario(t_end=5.0, dt=R.DT, events=parse_fault(smallsignal.MAIN_FAULT["wscc9"])
                  .events(1.0))
    for key in ("exciter", "robust"):
        cfg = R.stability_configurations("wscc9")[key]
        base = C.configuration_case(case, cfg)
        system = build(base, models=C.one_axis(base, C.PLANTS["two-axis"]),
                       controllers=cfg.controllers)
        assert simulate(system, sc, method=R.METHOD, progress=False).status[0].ok, key


@pytest.mark.parametrize("name, bus, tol", [("ieee50", 6, 0.01), ("kundur", 3, 0.02)])
def test_braking_is_the_swing_equation_summed_over_the_machines(name, bus, tol):
    """Σ_i 2 H_i (S_i/S_b) Δω_i = −braking − ∫ Σ_i D_i (S_i/S_b) Δω_i dt after a fault.
    ieee50 (r_a = 0, 100 MVA machines, no governors): to 0.23 % of the swing, the
    trapezoid across the fault's two jumps of P_e at 0.5 ms; kundur (900 MVA machines on
    100 MVA, so the machine-base P_m is converted): to 0.9 %, the change of the armature
    losses that the terminal power P_e leaves out.  Leaving out D misses by 7 % (kundur)
    and 100 % (ieee50, whose three largest units have D = 1474-5000), the base by 25x."""
    import numpy as np
    from scipy.integrate import cumulative_trapezoid

    from synergrid import cases
    from synergrid.simulate import Event, Scenario, simulate

    case = cases.load(name)
    r = simulate(case, Scenario(t_end=3.0, dt=5e-4, events=(
        Event(0.1, "fault", bus=bus), Event(0.2, "clear_fault", bus=bus))), method="rk4",
        progress=False)
    mac = case.mac_con
    scale = np.asarray(mac.mva, float) / case.basmva
    w = r.omega[:, 0] - 1.0
    momentum = (2.0 * np.asarray(mac.H, float) * scale * (w - w[0])).sum(axis=1)
    damped = cumulative_trapezoid((np.asarray(mac.D, float) * scale * w).sum(axis=1), r.t,
                                  initial=0.0)
    b = R.braking(r, case)
    assert np.abs(momentum).max() > 1.0
    assert np.abs(momentum + b + damped).max() < tol * np.abs(momentum).max()


def test_the_why_figure_labels_stay_beside_their_own_panels():
    """Every y label of the robust study's "why" figure fits the height of its panel, so
    no label runs into its neighbour's (the labels are broken onto lines)."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from synergrid.studies import comparison as C

    t = np.linspace(0.0, 10.0, 50)
    fig = C.panel_figure("Why: test", [(label, [("a", t, np.sin(t))]) for label in
                                       R.WHY_LABELS], C.Traces())
    renderer = FigureCanvasAgg(fig).get_renderer()
    fig.draw(renderer)
    boxes = []
    for ax in fig.axes:
        label = ax.yaxis.label.get_window_extent(renderer)
        assert label.height <= ax.get_window_extent(renderer).height
        boxes.append(label)
    for upper, lower in zip(boxes, boxes[1:]):
        assert lower.y1 < upper.y0
