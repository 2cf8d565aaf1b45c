"""Tap changing in the power flow: PST's lftap rule, worked by hand and as a band property.

No PST reference of a load flow that changes taps is stored (../shared/refs/pst-ref has
none: its two-area runs, d2atra and d2asbegp, have tap ranges whose voltages stay in
band, and the data files that do move taps, datane and data2a, have no reference run),
so the rule is checked against lftap.m's arithmetic worked by hand, against the property
it is for, and against PST's own two-area load flows (no tap moves, as in PST).
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from synergrid.case import parse_pst, read_pst
from synergrid.network import powerflow
from synergrid.network.taps import step_taps, voltage_band

LINE = np.array([[1, 2, 0.0, 0.1, 0.0, 1.0, 0.0, 1.1, 0.9, 0.025]])


@pytest.mark.parametrize("V, old, new", [
    # low: (0.95 - 0.90)/0.95 = 0.0526 > step: 1 - 0.0526 = 0.9474, fix((0.9474 - 0.9)/0.025)
    # = 1 step above the minimum -> 0.925
    (0.90, 1.0, 0.925),
    # low by less than a step: one step down
    (0.945, 1.0, 0.975),
    # at the limit (PST's clamped iterate): one step down
    (0.95, 1.0, 0.975),
    # high: (1.2 - 1.05)/1.05 = 0.1429: ceil((1.1429 - 0.9)/0.025) = 10 steps -> 1.15, clipped 1.1
    (1.20, 1.0, 1.1),
    # high by less than a step, from 1.05: one step up
    (1.06, 1.05, 1.075),
    # inside the band: nothing
    (1.00, 1.0, 1.0),
])
def test_step_follows_lftap(V, old, new):
    line = LINE.copy()
    line[0, 5] = old
    out, changes = step_taps(line, np.array([1, 2]), np.array([1.0, V]), np.array([1.5, 1.05]),
                             np.array([0.5, 0.95]))
    assert out[0, 5] == pytest.approx(new, abs=1e-12)
    assert len(changes) == (0 if new == old else 1)


def test_a_bus_is_left_alone_unless_every_line_ending_there_has_a_tap_range():
    line = np.vstack([LINE, [3, 2, 0.0, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]])
    out, changes = step_taps(line, np.array([1, 2, 3]), np.array([1.0, 0.9, 1.0]),
                             np.full(3, 1.05), np.full(3, 0.95))
    assert not changes and np.array_equal(out, line)


TWO_BUS = """\
bus = [1 1.00 0 0 0 0    0    0 0 1 0 0 1 1.5  0.5;
       2 1.00 0 0 0 {p} {q} 0 0 3 0 0 1 1.05 0.95];
line = [1 2 0.0 0.1 0.0 1.0 0.0 1.1 0.9 0.025];
"""


def test_taps_step_until_the_voltage_is_back_in_its_band():
    """A load pulls bus 2 below Vmin = 0.95; each solve lowers the tap one step (PST clamps
    the iterate at the limit) until V2 is inside the band; the round before, it was not."""
    case = parse_pst(TWO_BUS.format(p=2.0, q=1.0))
    fixed = powerflow(case)
    assert fixed.V[1] < 0.95 and not fixed.tap_changes
    op = powerflow(case, taps=True)
    taps = [c.new for c in op.tap_changes]
    assert taps == pytest.approx(1.0 - 0.025 * np.arange(1, len(taps) + 1))
    assert 0.95 < op.V[1] < 1.05
    assert op.case.line.tap[0] == taps[-1] and case.line.tap[0] == 1.0   # input untouched
    assert len(taps) == 3
    line = op.case.line.array.copy()
    line[0, 5] = taps[-2]
    assert powerflow(op.case.with_table("line", line)).V[1] <= 0.95   # one step short: not yet
    for c in op.tap_changes:
        assert (c.to_bus, c.limit, c.voltage) == (2, 0.95, 0.95) and "voltage low" in c.describe()


def test_taps_stop_at_the_end_of_their_range():
    case = parse_pst(TWO_BUS.format(p=3.0, q=1.5))
    op = powerflow(case, taps=True)
    assert op.case.line.tap[0] == pytest.approx(0.9) and op.V[1] < 0.95
    assert len(op.tap_changes) == 4                     # 1 -> 0.975 -> 0.95 -> 0.925 -> 0.9


def test_pst_data_that_moves_taps(data_dir):
    """datane.m: the 31-6 transformer regulates bus 6 (band [0.98, ...]); taps move, bus 6
    ends inside its band, and nothing else about the case changes."""
    case = read_pst(data_dir / "pst" / "pst3_archive" / "datane.m.gz")
    op = powerflow(case, taps=True)
    assert op.tap_changes and {c.to_bus for c in op.tap_changes} == {6}
    vmax, vmin = voltage_band(op.case)
    k = op.bus_index(6)
    assert vmin[k] < op.V[k] < vmax[k]
    changed = np.flatnonzero(op.case.line.array[:, 5] != case.line.array[:, 5])
    assert changed.tolist() == [c.line for c in op.tap_changes[-1:]]


@pytest.mark.parametrize("ref, data", [("twoarea_tra_smpexc", "pstess_data/d2atra.m.gz"),
                                       ("twoarea_pss4", "pstess_data/d2asbegp.m.gz")])
def test_pst_two_area_load_flows_move_no_tap(data_dir, shared_dir, ref, data):
    """PST's own load flow of these files (lftap active) is reproduced with taps on."""
    case = read_pst(data_dir / "pst" / data)
    assert np.any(case.line.tapmax != 0)
    op = powerflow(case, taps=True)
    assert not op.tap_changes
    path = shared_dir / "refs" / "pst-ref" / f"{ref}_loadflow.csv"
    with open(path) as fh:
        rows = list(csv.DictReader(fh))
    for row in rows:
        k = op.bus_index(float(row["bus"]))
        assert op.V[k] == pytest.approx(float(row["V_pu"]), abs=1e-6)


def test_builtin_kundur_would_move_its_13_14_tap(capsys):
    """The dissertation's kundur solves bus 14 at 0.9487 pu, below its Vmin 0.95, so PST's
    rule lowers the 13-14 tap one step; the power flow holds taps unless asked."""
    from synergrid import cases
    from synergrid.cli import main

    case = cases.load("kundur")
    assert powerflow(case).V[powerflow(case).bus_index(14)] < 0.95
    op = powerflow(case, taps=True)
    assert [(c.from_bus, c.to_bus, c.old, c.new) for c in op.tap_changes] == [(13, 14, 1.0, 0.95)]
    assert main(["powerflow", "kundur", "--taps"]) == 0
    assert "tap change 1: line 11 (13-14) tap 1 -> 0.95" in capsys.readouterr().out
