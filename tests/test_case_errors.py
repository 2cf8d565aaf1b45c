"""Bad input: every malformed or inconsistent case gets one error naming file, line and item."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from synergrid.case import Case, load_case, parse_pst, read_pst, validate
from synergrid.errors import CaseDataError, CaseFormatError, SynergridError

# A small valid case; line numbers matter (they are asserted below).
GOOD = """\
bus = [ ...
  1 1.04 0 0.7 0 0   0   0 0 1;
  2 1.00 0 0   0 0.5 0.2 0 0 3;
  3 1.00 0 0   0 0.2 0.1 0 0 3];
line = [
  1 2 0.01 0.10 0.02 1 0;
  2 3 0.02 0.20 0.04 1 0;
  1 3 0.02 -0.05 0.00 1 0];
mac_con = [
  1 1 100 0.1 0.003 1.8 0.3 0 8 0 1.7 0.5 0 0.4 0 6.5 0];
exc_con = [
  0 1 0.01 100 0.05 0 0 5 -5];
pss_con = [
  1 1 20 10 0.2 0.02 0.2 0.02 0.1 -0.1];
tg_con = [
  1 1 1 25 1.2 0.1 0.5 0 1.25 5];
svc_con = [
  1 3 100 1 -1 10 0.05];
ind_con = [
  1 2 50 0.01 0.1 3 0.02 0.12 0.6];
mld_con = [
  1 2 0.1 1 0.5 2];
load_con = [
  3 0 0 0.5 0.5];
sw_con = [
  0    0 0 0 0 0 0.01;
  0.1  2 3 0 0 0 0.01;
  0.15 0 0 0 0 0 0.01;
  1.0  0 0 0 0 0 0.01];
"""


def edited(old: str, new: str) -> str:
    assert GOOD.count(old) == 1, old
    return GOOD.replace(old, new)


def data_error(text: str) -> CaseDataError:
    with pytest.raises(CaseDataError) as info:
        validate(parse_pst(text, source="bad.m"))
    return info.value


def format_error(text: str) -> CaseFormatError:
    with pytest.raises(CaseFormatError) as info:
        parse_pst(text, source="bad.m")
    return info.value


def test_the_base_case_is_valid():
    validate(parse_pst(GOOD, source="good.m"))


# ---------------------------------------------------------------------------------------
# Syntax and "not data"


@pytest.mark.parametrize("text, line, words", [
    ("x = 1;\nsystem('rm -rf /')\n", 2, ["calls function 'system': not data"]),
    ("x = 1;\neval('x')\n", 2, ["calls function 'eval': not data"]),
    ("bus = eval('[1 2]');\n", 1, ["function 'eval'"]),
    ("a = 1;\n\nb = exist('a');\n", 3, ["function 'exist'"]),
    ("load case.mat\n", 1, ["command 'load': not data"]),
    ("x = 1;\n!rm -rf /\n", 2, ["shell escape '!': not data"]),
    ("for k = 1:3\n x = k;\nend\n", 1, ["'for' statement: not data"]),
    ("x = 1;\nx\n", 2, ["'x' is not an assignment: not data"]),
    ("x = [1 2;\n 3 4;\n", 1, ["unbalanced '['", "never closed"]),
    ("x = [1 2]];\n", 1, ["unbalanced ']'"]),
    ("x = (1 + 2;\n", 1, ["unbalanced '('"]),
    ("x = [1 2)\n", 1, ["unbalanced brackets", "')' closes '['"]),
    ("bus = [1 2 3;\n 4 5 6;\n 7 8];\n", 3, ["ragged matrix", "2 columns", "line 1 has 3"]),
    ("x = [1 2 3x];\n", 1, ["malformed number '3x'"]),
    ("x = [1 2 $];\n", 1, ["unexpected character '$'"]),
    ("x = [1 2 'abc'];\n", 1, ["non-numeric", "abc"]),
    ("x = [1 2 abc];\n", 1, ["undefined variable 'abc'"]),
    ("z = 2;\nline = [1 2 0.01 .00708/base_Z 0];\n", 2, ["undefined variable 'base_Z'"]),
    ("x = [1 NaN];\n", 1, ["non-finite literal 'NaN'"]),
    ("x = [1;\n Inf];\n", 2, ["non-finite literal 'Inf'"]),
    ("y = 0;\nx = [1 1/y];\n", 2, ["non-finite value"]),
    ("x = [1 2];\ny = x(3);\n", 2, ["index 3 exceeds"]),
    ("if 1\n x = 2;\n", 1, ["'if' without a matching 'end'"]),
    ("bus = [1 1 0 0 0 0 0];\n", 1, ["bus rows have 7 columns", "at least 10"]),
    ("basmva = [100 200];\n", 1, ["basmva must be a scalar"]),
])
def test_format_errors_name_file_line_and_item(text, line, words):
    err = format_error(text)
    assert (err.file, err.line) == ("bad.m", line)
    assert str(err).startswith(f"bad.m:{line}: ")
    for w in words:
        assert w in str(err)


def test_short_row_in_a_file_names_the_path(tmp_path):
    path = tmp_path / "short.m"
    path.write_text(edited("  1 1 100 0.1 0.003 1.8 0.3 0 8 0 1.7 0.5 0 0.4 0 6.5 0];",
                           "  1 1 100 0.1 0.003 1.8 0.3 0 8];"))
    with pytest.raises(CaseFormatError, match=rf"{path}:10: mac_con rows have 9 columns"):
        read_pst(path)


def test_missing_file():
    with pytest.raises(CaseFormatError, match="no such case file"):
        read_pst("/nonexistent/case.m")


# ---------------------------------------------------------------------------------------
# Inconsistent data


@pytest.mark.parametrize("old, new, table, row, line, words", [
    ("  3 1.00 0 0   0 0.2 0.1 0 0 3];", "  2 1.00 0 0   0 0.2 0.1 0 0 3];",
     "bus", 3, 4, ["duplicate bus number 2", "also row 2"]),
    ("  2 3 0.02 0.20 0.04 1 0;", "  2 7 0.02 0.20 0.04 1 0;",
     "line", 2, 7, ["to_bus 7 is not a known bus"]),
    ("  1 1 100 0.1 0.003", "  1 9 100 0.1 0.003", "mac_con", 1, 10, ["bus 9 is not a known bus"]),
    ("  0 1 0.01 100", "  0 4 0.01 100", "exc_con", 1, 12, ["machine 4 is not a known mac_con"]),
    ("  1 1 20 10", "  1 2 20 10", "pss_con", 1, 14, ["machine 2 is not a known mac_con"]),
    ("  1 1 1 25", "  1 3 1 25", "tg_con", 1, 16, ["machine 3 is not a known mac_con"]),
    ("  1 3 100 1 -1", "  1 5 100 1 -1", "svc_con", 1, 18, ["bus 5 is not a known bus"]),
    ("  1 2 50 0.01", "  1 6 50 0.01", "ind_con", 1, 20, ["bus 6 is not a known bus"]),
    ("  1 2 0.1 1 0.5 2];", "  2 2 0.1 1 0.5 2];", "mld_con", 1, 22,
     ["number 2 is not a known ind_con"]),
    ("  3 0 0 0.5 0.5];", "  8 0 0 0.5 0.5];", "load_con", 1, 24, ["bus 8 is not a known bus"]),
    ("  0.1  2 3 0", "  0.1  2 4 0", "sw_con", 2, 27, ["far_bus 4 is not a known bus"]),
    ("  1 2 0.01 0.10 0.02 1 0;", "  1 2 0 0 0.02 1 0;", "line", 1, 6,
     ["branch 1-2 has zero impedance"]),
    ("  1 1.04 0 0.7 0 0   0   0 0 1;", "  1 1.04 0 0.7 0 0   0   0 0 2;", "bus", None, None,
     ["no swing bus"]),
    ("  2 1.00 0 0   0 0.5 0.2 0 0 3;", "  2 1.00 0 0   0 0.5 0.2 0 0 4;", "bus", 2, 3,
     ["type 4"]),
    ("  1 2 0.01 0.10", "  1 2 -0.01 0.10", "line", 1, 6, ["r (column 3", "-0.01 must be >= 0"]),
    ("0.3 0 8 0 1.7", "-0.3 0 8 0 1.7", "mac_con", 1, 10, ["xdp (column 7", "-0.3 must be > 0"]),
    ("0 8 0 1.7 0.5", "0 -8 0 1.7 0.5", "mac_con", 1, 10, ["Tdop (column 9", "-8 must be >= 0"]),
    ("0.4 0 6.5 0];", "0.4 0 0 0];", "mac_con", 1, 10, ["H (column 16", "= 0 must be > 0"]),
    ("  1 1 20 10 0.2", "  1 1 20 0 0.2", "pss_con", 1, 14, ["Tw (column 4", "must be > 0"]),
    ("  1 1 100 0.1 0.003", "  1.5 1 100 0.1 0.003", "mac_con", 1, 10,
     ["number (column 1", "1.5 must be a whole number"]),
    ("  3 0 0 0.5 0.5];", "  3 0 0 1.5 0.5];", "load_con", 1, 24,
     ["p_const_I = 1.5", "[0, 1]"]),
    ("  3 0 0 0.5 0.5];", "  3 0.6 0 0.5 0.5];", "load_con", 1, 24,
     ["p_const_P + p_const_I = 1.1 exceeds 1"]),
])
def test_data_errors_name_table_row_line_and_item(old, new, table, row, line, words):
    err = data_error(edited(old, new))
    assert (err.table, err.row, err.file, err.line) == (table, row, "bad.m", line)
    for w in words:
        assert w in str(err)
    if line is not None:
        assert str(err).startswith(f"bad.m:{line}: {table} row {row}: ")


def test_islanded_buses_are_named():
    text = edited("  1 3 0.02 -0.05 0.00 1 0];", "  2 3 0.02 -0.05 0.00 1 0];")
    text = text.replace("  2 3 0.02 0.20 0.04 1 0;", "  1 2 0.02 0.20 0.04 1 0;")
    text = text.replace("  3 1.00 0 0   0 0.2 0.1 0 0 3];",
                        "  3 1.00 0 0   0 0.2 0.1 0 0 3;\n  4 1 0 0 0 0 0 0 0 3;\n"
                        "  5 1 0 0 0 0 0 0 0 3];")
    text = text.replace("  2 3 0.02 -0.05 0.00 1 0];", "  2 3 0.02 -0.05 0.00 1 0;\n"
                        "  4 5 0.01 0.1 0 1 0];")
    err = data_error(text)
    assert err.table == "bus" and err.row == 4
    assert "islanded network: bus(es) 4, 5 are not connected to any swing bus" in str(err)


def test_allowed_oddities():
    # A series capacitor (x < 0 on line 1-3 of GOOD) and a swing bus without a machine.
    text = edited("  1 1 100 0.1 0.003", "  1 2 100 0.1 0.003")
    case = validate(parse_pst(text))
    assert case.line.x[2] < 0 and case.mac_con.bus[0] != case.bus.number[0]


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_values_in_a_built_case(bad):
    case = parse_pst(GOOD, source="bad.m")
    case.tables["line"][1, 3] = bad
    with pytest.raises(CaseDataError) as info:
        validate(case)
    err = info.value
    assert (err.table, err.row, err.line) == ("line", 2, 7)
    assert f"x (column 4) is {bad}" in str(err)


def test_infinite_bus_flags_beyond_the_machines():
    err = data_error(GOOD + "ibus_con = [0 1];\n")
    assert err.table == "ibus_con" and err.line == 30 and "2 infinite-bus flags for 1" in str(err)


# ---------------------------------------------------------------------------------------
# load_case


def test_load_case_validates_files(tmp_path):
    path = tmp_path / "dup.m"
    path.write_text(edited("  3 1.00 0 0   0 0.2 0.1 0 0 3];", "  2 1.00 0 0   0 0.2 0.1 0 0 3];"))
    with pytest.raises(CaseDataError, match=rf"{path}:4: bus row 3: duplicate bus number 2"):
        load_case(path)
    ok = tmp_path / "ok.m"
    ok.write_text(GOOD)
    assert load_case(str(ok)) == parse_pst(GOOD)
    assert load_case(ok).name == "ok"


def test_load_case_unknown_names_list_the_built_ins(tmp_path):
    from synergrid import cases

    with pytest.raises(SynergridError) as info:
        load_case("no_such_case")
    for name in cases.names():
        assert name in str(info.value)
    with pytest.raises(SynergridError, match="case file not found: .*missing.m; built-in cases"):
        load_case(tmp_path / "missing.m")


def test_load_case_by_built_in_name():
    from synergrid import cases

    name = cases.names()[0]
    assert load_case(name) == cases.load(name)


def test_load_case_detects_matpower(data_dir):
    case = load_case(data_dir / "matpower" / "case9.m")
    assert isinstance(case, Case) and len(case.bus) == 9 and len(case.line) == 9


def test_load_case_reads_gzip(data_dir):
    path: Path = data_dir / "pst" / "pstess_data" / "datasmib.m.gz"
    assert load_case(path) == read_pst(path)


@pytest.mark.parametrize("text, words", [
    ("x = [1e400];", ["1e400 is out of the floating-point range"]),
    ("x = zeros(1e5);", ["1e+10 elements is larger than any case data"]),
    ("x = 1:1e9;", ["1e+09 elements"]),
    ("x = [1 2];\nx(1e300) = 1;", ["index 1e+300 is larger than any case data"]),
    ("x = ones(2000);\nx = [x x\n x];", ["1.2e+07 elements"]),
])
def test_hostile_sizes_are_refused_before_allocating(text, words):
    err = format_error(text)
    for w in words:
        assert w in str(err)


def test_random_edits_of_a_real_file_raise_only_synergrid_errors(data_dir):
    """Damaged files (characters replaced, dropped, inserted) never leak a raw exception."""
    import random

    from conftest import damage

    from synergrid.case import dumps_pst

    text = dumps_pst(read_pst(data_dir / "pst" / "pst3_archive" / "datasmib_svc.m.gz"))
    pieces = list("[](){};,:'=+-*/^.~%0123456789 \n\te!") + ["...", "end", "NaN", "if ",
                                                             "zeros(", "bus(", "1e400", "1e9"]
    rng = random.Random(7)
    outcomes = {"parsed": 0, "refused": 0}
    for _ in range(250):
        try:
            validate(parse_pst(damage(text, rng, pieces), source="damaged.m"))
            outcomes["parsed"] += 1
        except SynergridError as err:
            assert str(err).startswith("damaged.m"), err
            outcomes["refused"] += 1
    assert outcomes["parsed"] > 0 and outcomes["refused"] > 0
