"""The PST reader: the MATLAB subset, every PST/PSTess data file, hand-checked values.

Row counts are checked against SUMMARY.md, an independent count made by loading each
file in Octave (copied from ../shared/refs/pst-data into tests/data/pst).  The data
files themselves are in tests/data/pst as rewritten by our writer; where ../shared is
present the originals are read too and must give the same cases.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from synergrid.case import parse_pst, read_pst, validate

COPIES = Path(__file__).resolve().parent / "data" / "pst"
NAMES = sorted(p.relative_to(COPIES).as_posix().removesuffix(".gz")
               for p in COPIES.glob("*/*.m.gz"))


def value(text: str, var: str = "x") -> np.ndarray:
    """The matrix ``var`` a snippet of case text defines."""
    return parse_pst(text, source="snippet.m").extra[var]


def original(name: str, shared_dir: Path) -> Path:
    return shared_dir / "refs" / "pst-data" / name


def test_every_data_file_has_a_copy(shared_dir):
    folder = shared_dir / "refs" / "pst-data"
    assert NAMES == sorted(p.relative_to(folder).as_posix() for p in folder.glob("*/*.m"))
    assert len(NAMES) == 33


# ---------------------------------------------------------------------------------------
# The MATLAB subset, on snippets whose values are known by hand


@pytest.mark.parametrize("text, expected", [
    ("x = [1 -2];", [[1, -2]]),          # sign after a space, none after it: two elements
    ("x = [1 - 2];", [[-1]]),            # binary minus
    ("x = [1 -2 + 3];", [[1, 1]]),
    ("x = [1 , -2];", [[1, -2]]),
    ("x = [1-2];", [[-1]]),
    ("x = [.5 1. 3e-5 0.3e-4 2E2];", [[0.5, 1.0, 3e-5, 0.3e-4, 200.0]]),
    ("x = [1 2\n3 4];", [[1, 2], [3, 4]]),
    ("x = [1 2;\n\n % a comment line\n 3 4;];", [[1, 2], [3, 4]]),
    ("x = [1 2 % a comment after data\n 3 4];", [[1, 2], [3, 4]]),
    ("x = [1 2 ... the rest is a comment\n 3 4];", [[1, 2, 3, 4]]),
    ("x = [1 0.... continued\n 5];", [[1, 0, 5]]),
    ("x = [1 0...\n 5];", [[1, 0, 5]]),
    ("x = [0.088*2  2^-1  -2^2  (1+2)*3  2*3^2  8/2/2];", [[0.176, 0.5, -4, 9, 18, 2]]),
    ("x = [1 2; 3 4]';", [[1, 3], [2, 4]]),
    ("a = [1 2]; x = [a' a'];", [[1, 1], [2, 2]]),
    ("a = [1 2]; x = [a.*a; a./2; a.^2];", [[1, 4], [0.5, 1], [1, 4]]),
    ("a = [1 2; 3 4]; x = a*[1; 1];", [[3], [7]]),
    ("x = [2:4; 1:2:5];", [[2, 3, 4], [1, 3, 5]]),
    ("x = zeros(2,3) + ones(2,3);", [[1, 1, 1], [1, 1, 1]]),
    ("x = eye(2);", [[1, 0], [0, 1]]),
    ("a = [1 2 3; 4 5 6]; x = [size(a) length(a) size(a, 1)];", [[2, 3, 3, 2]]),
    ("x = [abs(-2) sqrt(16) pi];", [[2, 4, math.pi]]),
    ("a = [1 2 3; 4 5 6]; x = a(:, 2)';", [[2, 5]]),
    ("a = [1 2 3; 4 5 6]; x = a(end, 2:end);", [[5, 6]]),
    ("a = [1 2 3; 4 5 6]; x = [a(4)];", [[5]]),
    ("x = [1 2 3]; x(5) = 9;", [[1, 2, 3, 0, 9]]),
    ("x = zeros(2, 2); x(:, 2) = [7; 8];", [[0, 7], [0, 8]]),
    ("x = [1 2; 3 4]; x(:, 1:2) = x(:, 1:2)/100;", [[0.01, 0.02], [0.03, 0.04]]),
    ("x = [true false ~true ~0];", [[1, 0, 0, 1]]),
    ("x = [1 2 3] >= 2;", [[0, 1, 1]]),
])
def test_expressions(text, expected):
    np.testing.assert_array_equal(value(text), np.array(expected, dtype=float))


def test_disp_and_fprintf_are_ignored():
    text = "disp('hello')\nfprintf('%d machines\\n')\nx = [1 2];\ndisp('bye');"
    assert parse_pst(text).extra.keys() == {"x"}


@pytest.mark.parametrize("flag, branch", [("true", 1), ("false", 2)])
def test_if_else(flag, branch):
    text = f"""flag = {flag};
x = [5 5];
if ~flag
  x(1) = 2;   % taken when flag is false
elseif flag
  x(1) = 1;
else
  x(1) = 0;
end
"""
    assert value(text)[0, 0] == branch


def test_base_z_arithmetic_with_variables_of_the_file():
    # An induction-motor row in ohms converted to per unit the way PST files do it.
    text = """rated_voltage = 2;      % kV
rated_power = 0.008;    % MVA
base_Z = rated_voltage^2/(rated_power*1000);   % 4/8 = 0.5 ohm
ind_con = [ ...
 1  7  0.8  .00708/base_Z  0.1/base_Z  2.5  0.005/base_Z  0.1  0.5];
"""
    case = parse_pst(text, source="motor.m")
    row = case.ind_con.row(0)
    assert row["rs"] == pytest.approx(0.01416, rel=1e-15)
    assert row["xs"] == pytest.approx(0.2, rel=1e-15)
    assert row["rr"] == pytest.approx(0.01, rel=1e-15)
    assert row["bus"] == 7 and row["H"] == 0.5
    assert case.extra == {}  # scalar helpers are not kept
    assert case.origin["ind_con"] == [5]  # the row starts on the line after "[ ..."


def test_settings_and_extras():
    text = "basmva = 250;\nsys_freq = 50;\nlmod_con = [1 4 100; 2 5 100];\nstep = 0.01;\n"
    case = parse_pst(text)
    assert (case.basmva, case.sys_freq) == (250.0, 50.0)
    assert case.extra.keys() == {"lmod_con"} and case.origin["lmod_con"] == [3, 3]


def test_tables_are_padded_with_declared_defaults():
    case = parse_pst("bus = [1 1.02 0 0 0 0 0 0 0 1];")
    row = case.bus.row(0)
    assert case.tables["bus"].shape == (1, 15)
    assert (row["Qmax"], row["Qmin"], row["Vmax"], row["Vmin"]) == (9999, -9999, 1.5, 0.5)


# ---------------------------------------------------------------------------------------
# Every PST data file


@pytest.mark.parametrize("name", NAMES)
def test_original_parses_and_equals_its_test_copy(name, shared_dir):
    assert read_pst(original(name, shared_dir)) == read_pst(COPIES / f"{name}.gz")


@pytest.mark.parametrize("name", NAMES)
def test_every_copy_validates(name):
    validate(read_pst(COPIES / f"{name}.gz"))


@pytest.mark.parametrize("name", NAMES)
def test_origin_lines_point_at_the_rows(name, shared_dir):
    """Each recorded line of bus/line/mac_con starts with that row's first number."""
    path = original(name, shared_dir)
    lines = path.read_text().splitlines()
    case = read_pst(path)
    for table in ("bus", "line", "mac_con"):
        for row, at in enumerate(case.origin[table]):
            text = re.sub(r"^\s*\w+\s*=\s*\[", "", lines[at - 1]).strip()
            first = re.split(r"[\s,;]+", text)[0]
            assert float(first) == case.tables[table][row, 0], (table, row, at)


def _summary_rows() -> list[tuple[str, dict[str, str]]]:
    """(folder/file.m, {column: text}) for every row of the SUMMARY.md tables."""
    rows, folder, header = [], None, None
    for line in (COPIES / "SUMMARY.md").read_text().splitlines():
        if line.startswith("### "):
            folder, header = line[4:].strip(), None
        elif line.startswith("| file ") and folder:
            header = [c.strip() for c in line.strip("|").split("|")]
        elif header and line.startswith("| ") and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip("|").split("|")]
            rows.append((f"{folder}/{cells[0]}.m", dict(zip(header, cells))))
        elif not line.startswith("|"):
            header = None
    return rows


SUMMARY = _summary_rows()
_EXCITER = {"smpexc": 0, "DC1": 1, "DC2": 2, "ST3": 3, "smppi": 4}
_FAULT = {"3ph": 0, "LG": 1, "LLG": 2, "LL": 3, "none": 6, "3ph no line loss": 7}


def test_summary_covers_every_file():
    assert sorted(n for n, _ in SUMMARY) == NAMES


@pytest.mark.parametrize("name, row", SUMMARY, ids=[n for n, _ in SUMMARY])
def test_counts_agree_with_octave(name, row):
    case = read_pst(COPIES / f"{name}.gz")
    count = {k: int(row[k]) for k in ("buses", "lines", "PSS", "TG", "SVC", "TCSC",
                                      "ind. motors", "load_con (non-conf.)", "HVDC conv")}
    assert len(case.bus) == count["buses"] and len(case.line) == count["lines"]
    assert len(case.pss_con) == count["PSS"] and len(case.tg_con) == count["TG"]
    assert len(case.svc_con) == count["SVC"] and len(case.ind_con) == count["ind. motors"]
    assert len(case.load_con) == count["load_con (non-conf.)"]
    assert count["TCSC"] == len(case.extra.get("tcsc_con", []))
    assert count["HVDC conv"] == len(case.extra.get("dcsp_con", []))

    m = re.fullmatch(r"(\d+) \(em (\d+), tra (\d+), sub (\d+)\)", row["machines"])
    mac = case.mac_con
    kinds = np.where(mac.xd == 0, 0, np.where(mac.xdpp == 0, 1, 2))
    assert [len(mac), *np.bincount(kinds, minlength=3)] == [int(g) for g in m.groups()]

    exc = {} if row["exciters"] == "none" else {
        _EXCITER[t]: int(k) for k, t in re.findall(r"(\d+) x (\w+)\(\d\)", row["exciters"])}
    types, counts = np.unique(case.exc_con.type, return_counts=True)
    assert dict(zip(types.astype(int).tolist(), counts.tolist())) == exc

    assert case.bus.number[case.bus.type == 1].tolist() == [float(row["swing"])]

    m = re.fullmatch(r"(.+?) at bus (\d+) \(line (\d+)-(\d+)\) t=([\d.]+), clear near ([\d.]+),"
                     r" far ([\d.]+), end ([\d.]+)", row["default sw_con"])
    kind, bus, near, far, t, t_near, t_far, t_end = m.groups()
    sw = case.sw_con
    assert (sw.fault_type[1], sw.bus[1], sw.far_bus[1]) == (_FAULT[kind], int(near), int(far))
    assert int(bus) == int(near)
    for got, want in ((sw.t[1], t), (sw.t[2], t_near), (sw.t[3], t_far), (sw.t[-1], t_end)):
        assert got == pytest.approx(float(want), abs=5e-5)


# ---------------------------------------------------------------------------------------
# Hand-checked values in particular files (the originals, where the quirk is in the text)


def test_data3m9b_line_4_5(data_dir):
    line = read_pst(data_dir / "pst" / "pstess_data" / "data3m9b.m.gz").line
    k = int(np.flatnonzero((line.from_bus == 4) & (line.to_bus == 5))[0])
    # Anderson-Fouad line 4-5: r 0.01, x 0.085, total charging 2 x 0.088 = 0.176 pu.
    assert (line.r[k], line.x[k], line.b[k]) == (0.01, 0.085, 0.176)


def test_quirky_files_give_the_values_their_text_means(data_dir):
    folder = data_dir / "pst"
    # datanp48 gives loads in MW/MVAr and divides bus(:,4:7) by 100: bus 3 is 9.0 + j88.0.
    bus = read_pst(folder / "pst3_archive" / "datanp48.m.gz").bus.row(2)
    assert (bus["number"], bus["Pl"], bus["Ql"], bus["V"]) == (3, 0.09, 0.88, 1.0473)
    # datane: ibus_con = zeros(length(mac_con(:,1)),1); ibus_con(10) = 1;
    assert read_pst(folder / "pst3_archive" / "datane.m.gz").ibus_con.tolist() == [0] * 9 + [1]
    # datane_hiskens: tg_con 1/R entries "0.50*20.0", "0.00*20.0", "20.0"; gov_flag is true.
    droop = [0.5 * 20, 0, 0, 20, 20, 0, 20, 0, 0, 20]
    assert read_pst(folder / "pstess_data" / "datane_hiskens.m.gz").tg_con.R_inv.tolist() == droop


def test_datanp48_loads_are_scaled_from_mva(shared_dir):
    path = original("pst3_archive/datanp48.m", shared_dir)
    case = read_pst(path)
    text = path.read_text().splitlines()
    assert "bus(:,4:7) = bus(:,4:7)/100;" in text[161]
    for row, at in enumerate(case.origin["bus"]):
        raw = [float(v) for v in text[at - 1].split("%")[0].replace(";", " ").split()[:10]]
        np.testing.assert_array_equal(case.tables["bus"][row, 3:7], np.array(raw[3:7]) / 100)
        np.testing.assert_array_equal(case.tables["bus"][row, [0, 1, 2, 7, 8, 9]],
                                      np.array(raw)[[0, 1, 2, 7, 8, 9]])


def test_datane_infinite_bus_flag(shared_dir):
    case = read_pst(original("pst3_archive/datane.m", shared_dir))
    assert case.ibus_con.tolist() == [0] * 9 + [1]
    assert case.origin["ibus_con"] == [156]  # ibus_con = zeros(length(mac_con(:,1)),1);
    # datane_original comments the flag out: no infinite bus.
    assert read_pst(original("pstess_archive_original/datane_original.m", shared_dir)
                    ).ibus_con.tolist() == [0] * 10


def test_hiskens_governor_flag(shared_dir):
    path = original("pstess_data/datane_hiskens.m", shared_dir)
    text = path.read_text()
    droop = [0.5 * 20, 0, 0, 20, 20, 0, 20, 0, 0, 20]  # the "0.50*20.0" entries of tg_con
    assert read_pst(path).tg_con.R_inv.tolist() == droop
    assert "gov_flag = true;" in text
    off = parse_pst(text.replace("gov_flag = true;", "gov_flag = false;"))
    assert off.tg_con.R_inv.tolist() == [0.0] * 10  # tg_con(:,4) = 0.0 inside "if ~gov_flag"
    assert off.tg_con.Tc.tolist() == read_pst(path).tg_con.Tc.tolist()


def test_continuation_rows_in_d2a_tra(shared_dir):
    # Each machine row spans three lines joined by "0...." (the number "0." then "...").
    case = read_pst(original("pst3_archive/d2a_tra.m", shared_dir))
    mac = case.mac_con
    assert case.origin["mac_con"] == [81, 84, 87, 90]
    assert mac.xq.tolist() == [1.7] * 4 and mac.H.tolist() == [6.5] * 4
    assert mac.bus2.tolist() == [1, 2, 11, 12] and mac.Tdopp.tolist() == [0] * 4
