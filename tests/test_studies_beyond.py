"""Beyond the dissertation: robust tuning over the chapter-5 scenarios, gains sensitivity."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from synergrid.analysis.objectives import T_FINAL
from synergrid.studies import beyond
from synergrid.studies import comparison as C


def test_scenarios_are_the_chapter5_sequences_and_two_unseen_faults():
    """docs/theory.md §9.1: OC1 cleared 0.19 / reclosed 0.24; OC2-I 0.23 / 0.26; OC2-II 0.26, not
    reclosed; OC2 has one 13-101 circuit."""
    sc = beyond.scenarios()
    assert list(sc)[:3] == list(beyond.TUNING_SCENARIOS) and len(sc) == 5
    times = {name: [(e.t, e.kind) for e in s.events] for name, (_, s) in sc.items()}
    assert times["OC1"] == [(0.1, "fault"), (0.19, "trip_line"), (0.24, "reclose_line")]
    assert times["OC2-I"] == [(0.1, "fault"), (0.23, "trip_line"), (0.26, "reclose_line")]
    assert times["OC2-II"] == [(0.1, "fault"), (0.26, "trip_line")]
    for name, (case, s) in sc.items():
        s.validate(case)
        assert s.t_end == T_FINAL
        n13 = sum({int(f), int(t)} == {13, 101} for f, t in zip(case.line.from_bus,
                                                                  case.line.to_bus))
        assert n13 == (1 if name.startswith("OC2") else 2)


def test_seed_gains_are_table_5_2():
    g = beyond.seed_gains()
    assert (g["syn2.alpha"], g["syn2.gamma1"], g["syn2.gamma2"], g["syn2.K"], g["syn2.kc"]) == \
        (21.95, 32.74, 31.75, 0.578, 3.341)
    assert (g["syn3.alpha"], g["syn3.K"], g["syn3.kc"]) == (32.47, 0.706, 8.962)


def test_sensitivity_grid_scales_both_generators_together():
    space, scale, X = beyond.sensitivity_grid(5)
    assert space.names == ["syn2.alpha", "syn3.alpha", "syn2.K", "syn3.K"]
    assert X.shape == (25, 4) and scale[2] == 1.0
    nominal = np.array([19.21, 20.1, 0.775, 0.943])       # docs/theory.md §9.2, chapter 3
    assert np.allclose(X[12], nominal)
    ratio = X / nominal
    assert np.allclose(ratio[:, 0], ratio[:, 1]) and np.allclose(ratio[:, 2], ratio[:, 3])
    assert np.allclose(np.unique(ratio[:, 0]), scale)
    assert np.all((X >= space.bounds[:, 0]) & (X <= space.bounds[:, 1]))


@pytest.mark.slow
def test_the_batched_grid_equals_single_runs(tmp_path):
    """The grid is one batched run; its centre and a corner equal separate runs."""
    from synergrid import cases
    from synergrid.studies.two_area import configurations, scenario

    run, scale = beyond.sensitivity_run(3)
    assert run.result.delta.shape[1] == 9
    space, _, X = beyond.sensitivity_grid(3)
    case = cases.load("kundur")
    for k in (4, 0):
        one = C.run_configuration(case, scenario("kundur"), configurations()["syn"],
                                  models=C.one_axis(case), space=space, X=X[k:k + 1])
        assert run.J[k] == pytest.approx(one.J[0], rel=1e-9)


@pytest.mark.slow
def test_robust_tuning_quick_and_resumed(tmp_path):
    res = beyond.run("robust-tuning", out_dir=tmp_path, quick=True, progress=False)
    assert [c["verdict"] for c in res.claims] == ["new result"]
    rows = list(csv.DictReader((tmp_path / "J.csv").open()))
    assert [r["gains"] for r in rows][0] == "seed (Table 5.2)" and len(rows) == 3
    # the worst case is the largest of the five scenarios
    for r in rows:
        assert float(r["worst"]) == max(float(r[n]) for n in beyond.scenarios())
    again = beyond.run("robust-tuning", out_dir=tmp_path, quick=True, progress=False)
    assert again.claims == res.claims          # resumed from the finished checkpoints


@pytest.mark.slow
def test_sensitivity_quick(tmp_path):
    res = beyond.run("sensitivity", out_dir=tmp_path, quick=True, progress=False)
    (claim,) = res.claims
    assert claim["verdict"] == "new result"
    assert {p.name for p in res.figures} == {"sensitivity.png", "sensitivity.svg"}
    assert len(list(csv.DictReader((tmp_path / "grid.csv").open()))) == beyond.GRID_QUICK ** 2
