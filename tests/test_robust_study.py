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
