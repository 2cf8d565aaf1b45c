"""The small-signal study (synergrid.studies.smallsignal) and the ``modes`` / ``cct`` commands."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from synergrid.cli import main
from synergrid.studies import smallsignal


@pytest.fixture(scope="module")
def wscc9(tmp_path_factory):
    out = tmp_path_factory.mktemp("smallsignal")
    return smallsignal.run("wscc9", out_dir=out, quick=True, progress=False), out


def test_study_reports_claims_tables_and_figures(wscc9):
    r, out = wscc9
    assert len(r.claims) == 6
    for c in r.claims:
        assert set(c) == {"id", "claim", "dissertation", "ours", "verdict", "reason", "readings"}
        assert c["verdict"] == "new result" and c["dissertation"] is None
    assert {p.suffix for p in r.figures} == {".png", ".svg"}
    assert all(p.is_file() and p.stat().st_size > 0 for p in r.figures + r.tables)
    with open(out / "wscc9_cct.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert [row["configuration"] for row in rows] == ["exciter only", "PSS", "synergetic"]


def test_study_cct_agrees_with_plain_simulations(wscc9):
    """Each bracket, checked with simulate() of the same fault cleared just inside and
    just outside it (or at t_max when nothing was unstable)."""
    from synergrid.analysis.cct import parse_fault
    from synergrid.dynamics import build
    from synergrid.simulate import simulate
    from synergrid.simulate.scenario import Scenario

    r, _ = wscc9
    fault = parse_fault(smallsignal.MAIN_FAULT["wscc9"])
    for cfg in r.configurations["wscc9"]:
        case = smallsignal.load("wscc9")
        if not cfg.with_pss:
            case = case.copy()
            case.tables.pop("pss_con", None)
        system = build(case, models={n: "one_axis" for n in (1, 2, 3)},
                       controllers=cfg.controllers)
        f = cfg.cct.faults[0]
        probes = [(f.t_stable, "completed")]
        if np.isfinite(f.t_unstable):
            probes.append((f.t_unstable, "lost_synchronism"))
        for t, kind in probes:
            sc = Scenario(t_end=cfg.cct.horizon, dt=cfg.dt, events=fault.events(t))
            assert simulate(system, sc, method="rk4").status[0].kind == kind


def test_modes_command_table_csv_and_figures(tmp_path, capsys):
    csv_path, png = tmp_path / "m.csv", tmp_path / "s.png"
    assert main(["modes", "kundur", "--controllers", "exciter", "--model", "one_axis",
                 "--csv", str(csv_path),
                 "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "inter-area" in out and "gen 3: omega" in out
    with open(csv_path) as fh:
        rows = list(csv.DictReader(fh))
    assert rows[0]["kind"] == "inter-area" and float(rows[0]["damping_ratio"]) < 0
    assert png.is_file() and (tmp_path / "s_compass.png").is_file()


def test_cct_command(tmp_path, capsys):
    out_csv = tmp_path / "cct.csv"
    assert main(["cct", "kundur", "--fault", "3-101@3", "--fault", "bus4", "--tol", "0.005",
                 "--csv", str(out_csv)]) == 0
    out = capsys.readouterr().out
    assert "3-101@3" in out and "bus4" in out and "centre of inertia" in out
    with open(out_csv) as fh:
        assert len(list(csv.DictReader(fh))) == 2


@pytest.mark.parametrize("argv, message", [
    (["cct", "kundur", "--fault", "3-13@3"], "no line between buses 3 and 13"),
    (["cct", "kundur", "--fault", "nonsense"], "expected"),
    (["modes", "kundur", "--plot", "x.pdf"], ".png or .svg"),
    (["modes", "ieee50", "--controllers", "synergetic"], "seed gives gains"),
])
def test_bad_input_exits_2_without_traceback(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.slow
def test_full_study_every_case(tmp_path):
    r = smallsignal.run("all", out_dir=tmp_path, quick=False, progress=False)
    assert len(r.claims) == 2 * 9 and len(r.tables) == 6
