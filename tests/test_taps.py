"""Tap changing in the power flow: PST's lftap rule, by hand, as a band property, and
against PST's own load flows that move taps.

PST 3.0's s_simu always runs loadflow, which runs lftap (network.taps), so a PST file's
operating point is the one with the moved taps.  The ``*_taps`` references
(tests/data/pst_ref/<stem>.md, copied from ../shared/refs/pst-ref) are PST's load flows of
synergrid's own built-in kundur (13-14: 1 -> 0.95), of the PST 3.0 archive's d2a_sbeg
(3-4: 1 -> 0.98 -> 0.96) and of kundur_svc with its SVC holding V_ref (no tap moves), each
with ``<stem>_linetaps.csv``, every tap before and after the load flow.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from synergrid import cases
from synergrid.case import load_case, parse_pst, read_pst
from synergrid.engine.build import svc_operating_point
from synergrid.network import powerflow
from synergrid.network.taps import default_taps, step_taps, voltage_band

from conftest import PST_TAP_REFERENCE_FILES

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
    fixed = powerflow(case, taps=False)
    assert fixed.V[1] < 0.95 and not fixed.tap_changes
    op = powerflow(case, taps=True)
    taps = [c.new for c in op.tap_changes]
    assert taps == pytest.approx(1.0 - 0.025 * np.arange(1, len(taps) + 1))
    assert 0.95 < op.V[1] < 1.05
    assert op.case.line.tap[0] == taps[-1] and case.line.tap[0] == 1.0   # input untouched
    assert len(taps) == 3
    line = op.case.line.array.copy()
    line[0, 5] = taps[-2]
    short = powerflow(op.case.with_table("line", line), taps=False)
    assert short.V[1] <= 0.95                                           # one step short: not yet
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


def test_builtin_kundur_moves_its_13_14_tap_by_default(capsys):
    """The dissertation's kundur solves bus 14 at 0.9487 pu with tap 1, below its Vmin 0.95,
    so PST's rule lowers the 13-14 tap one step, and bus 14 solves at 1.0047 pu: the
    default, as PST's s_simu; ``taps=False``, ``Case.taps = False`` and ``--no-taps`` hold
    the data's tap."""
    from synergrid.cli import main

    case = cases.load("kundur")
    op = powerflow(case)
    assert [(c.from_bus, c.to_bus, c.old, c.new) for c in op.tap_changes] == [(13, 14, 1.0, 0.95)]
    assert op.V[op.bus_index(14)] == pytest.approx(1.004744, abs=1e-6)
    held = powerflow(case, taps=False)
    assert not held.tap_changes and held.V[held.bus_index(14)] == pytest.approx(0.948677, abs=1e-6)
    off = case.copy()
    off.taps = False
    assert np.array_equal(powerflow(off).V, held.V)
    assert np.array_equal(powerflow(off, taps=True).V, op.V)     # the argument wins
    assert main(["powerflow", "kundur"]) == 0
    assert "tap change 1: line 11 (13-14) tap 1 -> 0.95" in capsys.readouterr().out
    assert main(["powerflow", "kundur", "--no-taps"]) == 0
    out = capsys.readouterr().out
    assert "tap change" not in out and " 14    PQ   0.94868" in out


def test_the_default_follows_the_program_the_case_comes_from(data_dir):
    """PST files step their taps (PST's s_simu); PSS/E files hold them (their automatic
    controls are not applied)."""
    assert default_taps(cases.load("kundur"))
    raw = load_case(str(data_dir / "psse" / "ieee14.raw"))
    assert raw.psse is not None and not default_taps(raw)
    raw.taps = True
    assert default_taps(raw)


def read_rows(stem: str, kind: str, data_dir) -> list[dict[str, float]]:
    with open(data_dir / "pst_ref" / f"{stem}_{kind}.csv") as fh:
        return [{k: float(v) for k, v in row.items()} for row in csv.DictReader(fh)]


def reference_point(stem: str, data_dir):
    """synergrid's default load flow of a ``*_taps`` reference's data file."""
    path = PST_TAP_REFERENCE_FILES[stem]
    if path is None:                         # kundur_svc: the SVC holds V_ref (a PV bus)
        return svc_operating_point(cases.load("kundur_svc"))
    return powerflow(read_pst(data_dir / path))


#: reference -> the taps PST's lftap moved, in order: (line row, old, new) (<stem>.md)
PST_TAP_MOVES = {"kundur_dissertation_taps": [(11, 1.0, 0.95)],
                 "d2a_sbeg_taps": [(3, 1.0, 0.98), (3, 0.98, 0.96)],
                 "kundur_svc_taps": []}


@pytest.mark.parametrize("stem", sorted(PST_TAP_REFERENCE_FILES))
def test_taps_match_pst(stem, data_dir):
    """Every tap before and after the load flow is PST's, exactly (the moved taps are
    1 - 0.05 and (1 - 0.02) - 0.02 in double precision, as PST computes them)."""
    op = reference_point(stem, data_dir)
    rows = read_rows(stem, "linetaps", data_dir)
    line = op.case.line
    assert len(rows) == len(line)
    for k, row in enumerate(rows):
        assert (line.from_bus[k], line.to_bus[k]) == (row["from_bus"], row["to_bus"])
        assert line.tap[k] == row["tap_after_loadflow"], row
        assert (line.tapmax[k], line.tapmin[k], line.tapstep[k]) == (
            row["tapmax"], row["tapmin"], row["tapstep"])
    chain = [(c.line + 1, c.old, c.new) for c in op.tap_changes]
    assert chain == PST_TAP_MOVES[stem]


@pytest.mark.parametrize("stem", sorted(PST_TAP_REFERENCE_FILES))
def test_load_flow_matches_pst_to_its_printed_digits(stem, data_dir):
    """PST prints 10 significant digits; the solution agrees to their rounding."""
    op = reference_point(stem, data_dir)
    got = op.table()
    rows = read_rows(stem, "loadflow", data_dir)
    assert got["bus"].tolist() == [r["bus"] for r in rows]
    assert got["bus_type"].tolist() == [r["bus_type"] for r in rows]
    for col in ("V_pu", "angle_deg", "Pgen_pu", "Qgen_pu", "Pload_pu", "Qload_pu",
                "G_shunt_pu", "B_shunt_pu"):
        ref = np.array([r[col] for r in rows])
        assert np.max(np.abs(got[col] - ref)) <= 5e-9 * np.maximum(1.0, np.abs(ref)).max(), col
