"""Chapter-3 50-machine study (c3-50m): the controllers of Tables 3.3 and 3.4."""

from __future__ import annotations

import csv

import pytest

from synergrid import cases
from synergrid.studies import fifty_machine as s50
from synergrid.studies import comparison as C


def test_pss_are_table_3_4_with_the_p2_reading():
    """Table 3.4 (docs/cases.md, typed here) with T3 = T1, T4 = T2 and +-0.2 (docs/theory.md
    §10 P2)."""
    table = {1: (93.4223, 3.4140, 0.59, 0.39), 2: (28.3032, 1.6609, 1.01, 0.35),
             5: (81.3726, 8.5178, 0.38, 0.28), 6: (7.1390, 0.5353, 0.99, 0.40)}
    pss = s50.configurations()["pss"].controllers
    assert {p.machine: (p.K, p.Tw, p.T1, p.T2) for p in pss} == table
    assert all(p.T3 == p.T1 and p.T4 == p.T2 and p.vmax == 0.2 and p.vmin == -0.2
               and p.input == "speed" for p in pss)


def test_synergetic_are_table_3_3_on_the_detailed_machines():
    syn = s50.configurations()["syn"].controllers
    assert {c.machine: (c.alpha, c.gamma1, c.gamma2, c.K, c.kc) for c in syn} == {
        1: (65, 23.25, 31, 0.895, 3.5), 2: (53.5, 61.3, 28.5, 0.705, 1.75),
        5: (65, 23.25, 31, 0.895, 3.5), 6: (53.5, 61.3, 28.5, 0.705, 1.75)}
    case = cases.load("ieee50")
    buses = dict(zip(case.mac_con.number.astype(int), case.mac_con.bus.astype(int)))
    assert [buses[c.machine] for c in syn] == [93, 104, 110, 111]
    # only the six detailed machines change model; the 44 classical ones stay classical
    assert sorted(C.one_axis(case)) == [1, 2, 3, 4, 5, 6]


@pytest.mark.slow
def test_study_writes_its_figures_tables_and_claims(tmp_path):
    res = s50.run(out_dir=tmp_path, quick=True, progress=False)
    assert [c["id"] for c in res.claims] == [f"c3-50m.{p}" for p in C.PLANTS]
    assert all(c["verdict"] in ("reproduced", "differs") for c in res.claims)
    assert all(p.exists() and p.stat().st_size > 1000 for p in res.figures)
    assert len(res.figures) == 2 * 4 * len(C.PLANTS)
    rows = list(csv.DictReader((tmp_path / "J.csv").open()))
    # the four configurations and the synergetic one under every other reading (M3, M12,
    # M13: the claims' under), each once per plant
    readings = len(s50.BASES) * len(s50.RD.VARIANTS) - 1
    assert len(rows) == len(C.PLANTS) * (len(s50.configurations()) + readings)
    assert all(len(c["under"]) == readings + 1 for c in res.claims)
    # a run that lost synchronism scores the objectives' penalty, never NaN
    assert all(float(r["J"]) > 0 for r in rows)
