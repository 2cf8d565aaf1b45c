"""The controller comparisons of the dissertation (math.md 9.3) and ``make demo``.

References: the orderings the dissertation reports (SMIB, eq. 3.70: synergetic 0.116 <
PSS 0.1865 < exciter only 2.276; two-area: the synergetic controller and the PSS both
stabilise the fault, the synergetic one better).  Where our reproduction does not come
out that way, the test is an expected failure whose reason gives the numbers
(docs/control.md, "Results").
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from synergrid.cli import main
from synergrid.studies import demo


@pytest.fixture(scope="module")
def smib_runs():
    runs = demo.compare("smib", demo.scenario_path("smib"), demo.smib_configurations(),
                        controlled=None)
    return {r.label.split(" (")[0]: r for r in runs}


@pytest.fixture(scope="module")
def kundur(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo")
    report = demo.run_demo(out)
    return out, report, {r.label: r for r in report.runs}


def test_smib_objective_orders_as_the_dissertation(smib_runs):
    """J (3.70): synergetic < PSS < exciter only (one-axis machine, math.md M6)."""
    syn, pss, exc = (smib_runs[k] for k in ("synergetic", "PSS", "exciter only"))
    assert syn.result.status[0].ok and pss.result.status[0].ok
    assert syn.J < pss.J < exc.J


@pytest.mark.xfail(strict=True, reason="with the appendix-A exciter (K_A = 200, T_A = 0.015 s) "
                   "and no stabiliser the SMIB loses synchronism at 2.41 s (one-axis; 3.17 s "
                   "two-axis): oscillatory instability, where the dissertation reports a "
                   "finite J = 2.276")
def test_smib_exciter_only_run_completes(smib_runs):
    assert smib_runs["exciter only"].result.status[0].ok


def test_kundur_pss_stabilises_the_fault(kundur):
    _, _, runs = kundur
    r = runs["PSS (GA-tuned, gens 2, 3)"].result
    assert r.status[0].ok
    rel = r.relative_angles()[:, 0, 2]
    assert np.ptp(rel[r.t > 15]) < 0.1 * np.ptp(rel[r.t < 5])


def test_kundur_synergetic_without_adaptation_stabilises_the_fault(kundur):
    """The manifold and the evolution equation alone (Gamma = 0) damp the inter-area swing."""
    _, _, runs = kundur
    r = runs["synergetic, no adaptation"].result
    assert r.status[0].ok
    rel = r.relative_angles()[:, 0, 2]
    assert np.ptp(rel[r.t > 15]) < 0.1 * np.ptp(rel[r.t < 5])
    assert runs["synergetic, no adaptation"].J < runs["exciter only"].J


@pytest.mark.xfail(strict=True, reason="with the chapter-3 gains (math.md 9.2) and the literal "
                   "adaptation law the adaptive estimates wind up during the fault and the "
                   "two-area system loses synchronism at 2.36 s (one-axis; 2.55 s two-axis); "
                   "also on the exact design model; without adaptation J = 1.98 > PSS 1.37")
def test_kundur_synergetic_stabilises_and_beats_the_pss(kundur):
    _, _, runs = kundur
    syn, pss = runs["synergetic (chapter 3)"], runs["PSS (GA-tuned, gens 2, 3)"]
    assert syn.result.status[0].ok
    assert syn.J < pss.J


def test_demo_writes_its_figures_and_table(kundur):
    out, report, runs = kundur
    for name in ("relative_angles.png", "speeds.png", "tie_line_power.png", "J.csv"):
        assert (out / name).stat().st_size > 100
    with open(out / "J.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["controller"] for r in rows] == [r.label for r in report.runs]
    for row in rows:
        assert float(row["J_3.76_all"]) == pytest.approx(runs[row["controller"]].J, rel=1e-5)
    assert "exciter only" in report.text()


def test_demo_command(tmp_path, capsys):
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
