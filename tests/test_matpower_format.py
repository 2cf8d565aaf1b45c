"""The whole MATPOWER case format: names, gencost, Inf, versions 1 and 2, index constants,
the fast path for plain blocks, and power flows against PYPOWER and pandapower.

The references in tests/data/matpower/*_pf.csv were written by
benchmarks/matpower_reference.py (PYPOWER's runpf without reactive limits, pandapower's
runpp with them) on the MATPOWER files copied beside them (PROVENANCE.md there).
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from synergrid.case import mlang, read_matpower, validate
from synergrid.case.matpower import NO_LIMIT, ZERO_LIMIT, parse_matpower
from synergrid.case.pst import read_text
from synergrid.errors import CaseDataError, CaseFormatError
from synergrid.network import powerflow

SAMPLE = ("case4gs", "case39", "case_ieee30", "case118", "case_ACTIVSg200", "case_ACTIVSg500",
          "case1354pegase")
WITH_LIMITS = SAMPLE[:-1]


def reference(data_dir, name):
    with open(data_dir / "matpower" / f"{name}_pf.csv") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.fixture(scope="module")
def sample(data_dir):
    return {name: validate(read_matpower(data_dir / "matpower" / f"{name}.m")) for name in SAMPLE}


def _general_path(monkeypatch, text, file):
    monkeypatch.setattr(mlang, "_fast_block", lambda *args: None)
    return mlang.evaluate(text, file, matpower=True)


@pytest.mark.parametrize("name", SAMPLE + ("case9",))
def test_fast_path_reads_what_the_general_reader_reads(data_dir, name, monkeypatch):
    path = data_dir / "matpower" / f"{name}.m"
    text = read_text(path)
    fast = mlang.evaluate(text, str(path), matpower=True)
    slow = _general_path(monkeypatch, text, str(path))
    assert fast.values.keys() == slow.values.keys() and fast.cells == slow.cells
    for key, value in fast.values.items():
        assert value.shape == slow.values[key].shape
        assert np.array_equal(value, slow.values[key]), key     # bit for bit
        assert fast.lines[key] == slow.lines[key], key
    for key in fast.cells:
        assert fast.lines[key] == slow.lines[key]


@pytest.mark.parametrize("name", SAMPLE)
def test_voltages_match_pypower_without_limits(sample, data_dir, name):
    case, ref = sample[name], reference(data_dir, name)
    op = powerflow(case, tol=1e-10, enforce_q_limits=False)
    assert np.array_equal(op.bus_numbers, ref["bus"])
    assert np.abs(op.V - ref["V_pu"]).max() < 1e-6
    assert np.abs(np.rad2deg(op.theta) - ref["angle_deg"]).max() < 1e-4


@pytest.mark.parametrize("name", WITH_LIMITS)
def test_limits_switch_the_buses_pandapower_switches(sample, data_dir, name):
    case, ref = sample[name], reference(data_dir, name)
    op = powerflow(case, tol=1e-10)                   # MATPOWER's rule for a MATPOWER case
    switched = (case.bus.type == 2) & (op.bus_type == 3)
    assert np.array_equal(switched, ref["limited"] == 1)
    assert np.abs(op.V - ref["V_qlim_pu"]).max() < 1e-6
    assert np.abs(np.rad2deg(op.theta) - ref["angle_qlim_deg"]).max() < 1e-4


def test_pst_rule_differs_and_is_still_available(sample):
    # PST switches after every Newton step (and may release): a different, documented rule.
    op = powerflow(sample["case_ACTIVSg500"], q_limit_rule="pst")
    assert op.max_mismatch < 1e-8
    with pytest.raises(ValueError, match="q_limit_rule"):
        powerflow(sample["case39"], q_limit_rule="andes")


def test_names_gencost_and_fuel_are_kept(sample):
    case = sample["case_ACTIVSg200"]
    mp = case.matpower
    assert mp.version == "2" and len(mp.names["bus_name"]) == len(case.bus) == 200
    assert len(mp.names["genfuel"]) == len(mp.names["gentype"]) == mp.gen.shape[0]
    assert set(mp.names["genfuel"]) <= {"coal", "ng", "nuclear", "hydro", "wind", "solar"}
    assert mp.genfuel(0) == mp.names["genfuel"][0]
    assert mp.gencost.shape[0] == mp.gen.shape[0] and mp.gencost[0, 0] == 2  # polynomial


def test_inf_limits_become_no_limit(sample):
    case = sample["case1354pegase"]
    gen = case.matpower.gen
    assert np.isinf(gen[:, 3]).any()                  # the file gives Inf as a limit
    assert np.isfinite(case.bus.array).all() and (case.bus.Qmax == NO_LIMIT).any()


TINY = """function mpc = tiny
mpc.version = '2';
mpc.baseMVA = 100;
mpc.bus = [
  1 3 0  0  0 0 1 1 0 230 1 1.1 0.9;
  2 2 0  0  0 0 1 1 0 230 1 1.1 0.9;
  3 1 40 10 0 0 1 1 0 230 1 1.1 0.9;
];
mpc.gen = [
  1 0  0 Inf -Inf 1.02 100 1 Inf 0;
  2 20 0 0   0    1.01 100 1 100 0;
];
mpc.branch = [
  1 2 0.01 0.1 0.02 0 0 0 0 0 1;
  2 3 0.01 0.1 0.02 0 0 0 0 0 1;
];
mpc.gentype = {'ST'; 'CT'};
mpc.genfuel = {
  'coal';
  'ng';
};
mpc.bus_name = {'A'; 'B''s'; 'C'};
"""


def test_cells_inf_and_a_zero_limit():
    case = parse_matpower(TINY, source="tiny.m")
    mp = case.matpower
    assert mp.names == {"gentype": ["ST", "CT"], "genfuel": ["coal", "ng"],
                        "bus_name": ["A", "B's", "C"]}
    assert case.bus.Qmax[0] == NO_LIMIT and case.bus.Qmin[0] == -NO_LIMIT
    # MATPOWER's 0 is a limit (PST's 0 would be none): held at zero within ZERO_LIMIT
    assert case.bus.Qmax[1] == ZERO_LIMIT and case.bus.Qmin[1] == -ZERO_LIMIT
    op = powerflow(case)
    assert op.bus_type[1] == 3 and abs(op.Qg[1]) <= ZERO_LIMIT


def test_version_1_and_index_constants():
    text = """function [baseMVA, bus, gen, branch, areas, gencost] = old
[PQ, PV, REF, NONE, BUS_I, BUS_TYPE, PD, QD, GS, BS, BUS_AREA, VM, ...
    VA, BASE_KV, ZONE, VMAX, VMIN, LAM_P, LAM_Q, MU_VMAX, MU_VMIN] = idx_bus;
[GEN_BUS, PG, QG, QMAX, QMIN, VG, MBASE, GEN_STATUS, PMAX, PMIN] = idx_gen;
baseMVA = 100;
bus = [
  1 3 0  0  0 0 1 1 0 230 1 1.1 0.9;
  2 1 40 10 0 0 1 1 0 230 1 1.1 0.9;
];
gen = [1 0 0 50 -50 1.02 100 1 100 0];
branch = [1 2 0.01 0.1 0.02 0 0 0 0 0 1];
bus(:, [PD, QD]) = bus(:, [PD, QD]) * 2;
k = find(isinf(gen(:, QMAX)) | gen(:, PG) > 1e9);
gen(k, QMAX) = 0;
"""
    case = parse_matpower(text, source="old.m")
    assert case.matpower.version == "1" and case.bus.Pl.tolist() == [0, 0.8]
    assert case.bus.Qmax[0] == 0.5


def test_define_constants_reads_a_change_table():
    text = """function chgtab = contab_x
define_constants;
chgtab = [
\t1\t0\tCT_TBRCH\t4\tBR_STATUS\tCT_REP\t0;
];
"""
    script = mlang.evaluate(text, "contab_x.m", matpower=True)
    assert script.values["chgtab"].tolist() == [[1, 0, 3, 4, 11, 1, 0]]


@pytest.mark.parametrize("edit, line, words", [
    (("mpc.gentype = {'ST'; 'CT'};", "mpc.gentype = {'ST'};"), 17,
     ["mpc.gentype has 1 names", "2 rows of mpc.gen"]),
    (("mpc.gentype = {'ST'; 'CT'};", "mpc.gentype = {'ST'; 3};"), 17, ["names ('...') only"]),
    (("mpc.version = '2';", "mpc.version = '3';"), 2, ["version '1' or '2'"]),
    (("  1 2 0.01 0.1 0.02 0 0 0 0 0 1;", "  1 2 Inf 0.1 0.02 0 0 0 0 0 1;"), 14,
     ["mpc.branch row 1", "column 3 is inf", "only for limits"]),
    (("  2 3 0.01 0.1 0.02 0 0 0 0 0 1;", "  2 3 0.01 0.1 0.02 0 0 0 0 0;"), 15,
     ["ragged matrix"]),
    (("mpc.genfuel = {", "mpc.genfuel = {1;"), 18, ["names ('...') only"]),
])
def test_malformed_input_names_file_and_line(edit, line, words):
    text = TINY.replace(*edit)
    assert text != TINY
    with pytest.raises((CaseFormatError, CaseDataError)) as info:
        parse_matpower(text, source="tiny.m")
    err = info.value
    assert (err.file, err.line) == ("tiny.m", line), str(err)
    for w in words:
        assert w in str(err)


def test_a_pst_file_still_refuses_inf():
    with pytest.raises(CaseFormatError, match="non-finite literal 'Inf'"):
        mlang.evaluate("x = [1 Inf];\n", "data.m")


def _case39_with(data_dir, line: int, old: str, new: str) -> str:
    """case39.m's text with ``old`` replaced by ``new`` on (1-based) ``line``."""
    lines = read_text(data_dir / "matpower" / "case39.m").split("\n")
    assert old in lines[line - 1]
    lines[line - 1] = lines[line - 1].replace(old, new, 1)
    return "\n".join(lines)


@pytest.mark.parametrize("old, new, words", [
    ("0.0217", "0.02.17", ["unexpected '.17' in a matrix"]),               # a malformed number
    ("0.0217", "0.0217x", ["malformed number '0.0217x'"]),
    ("0.0217", "1e999", ["1e999 is out of the floating-point range"]),
    ("0.0217", "0.0217 7", ["ragged matrix"]),
    ("360;", "360; 7", ["ragged matrix"]),       # a second row on the line
    ("0.0217", "NaN", ["non-finite literal 'NaN'"]),
])
def test_a_malformed_number_in_a_fast_path_block_names_its_line(data_dir, old, new, words):
    """Rows of mpc.branch are read by the fast path; one bad entry sends the block to the
    general reader, which names the line (line 165 is the 25th branch row)."""
    text = _case39_with(data_dir, 165, old, new)
    with pytest.raises(CaseFormatError) as info:
        parse_matpower(text, source="case39.m")
    assert (info.value.file, info.value.line) == ("case39.m", 165), str(info.value)
    for w in words:
        assert w in str(info.value)


@pytest.mark.parametrize("edit", ["blank line", "comment line", "crlf", "row on the [ line",
                                  "] on the last row", "two rows, one line"])
def test_fast_path_lines_in_other_layouts(data_dir, edit, monkeypatch):
    """Blank and comment lines inside a block, CRLF line ends, rows on the lines of the
    brackets: each row keeps its own line, as the general reader gives it."""
    text = read_text(data_dir / "matpower" / "case39.m")
    if edit == "blank line":
        text = text.replace("-360\t360;\n", "-360\t360;\n\n  \t\n", 1)
    elif edit == "comment line":
        text = text.replace("-360\t360;\n", "-360\t360;\n% a comment ] with a bracket\n", 1)
    elif edit == "crlf":
        text = text.replace("\n", "\r\n")
    elif edit == "row on the [ line":
        text = text.replace("mpc.branch = [\n", "mpc.branch = [", 1)
    elif edit == "] on the last row":
        text = text.replace(";\n];", "];", 1)
    else:
        text = text.replace("-360\t360;\n", "-360\t360; ", 1)
    fast = mlang.evaluate(text, "case39.m", matpower=True)
    slow = _general_path(monkeypatch, text, "case39.m")
    for key, value in slow.values.items():
        assert np.array_equal(fast.values[key], value), key
        assert fast.lines[key] == slow.lines[key], key
