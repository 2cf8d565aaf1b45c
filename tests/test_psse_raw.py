"""PSS/E RAW reader: power flows against ANDES, closed forms of the conversions, bad files.

The references in tests/data/andes/ are ANDES 2.0.0's Newton-Raphson solutions of the RAW
files ANDES ships (copied to tests/data/psse/), written by benchmarks/andes_reference.py.
"""

from __future__ import annotations

import csv
import random
import warnings

import numpy as np
import pytest
from conftest import damage

from synergrid.case import load_case, validate
from synergrid.case.psse import parse_raw_text, read_raw
from synergrid.cli import main
from synergrid.errors import CaseDataError, CaseFormatError, SynergridError
from synergrid.network import powerflow

SOLVED = ("kundur", "ieee14", "npcc", "wecc", "wscc9", "ieee39", "wscc9_variants")
#: ANDES adds this to every branch r and x (andes.models.line.Line: yhk = 1/((r+1e-8) + j(x+1e-8))).
ANDES_REGULARISATION = 1e-8


def andes_reference(data_dir, name):
    buses, gens = {}, {}
    with open(data_dir / "andes" / f"{name}_pf.csv") as fh:
        for row in csv.DictReader(fh):
            if row["kind"] == "bus":
                buses[int(row["bus"])] = (float(row["V_pu"]), float(row["angle_deg"]))
            else:
                key = (int(row["bus"]), row["id"].strip())
                gens[key] = (float(row["P_pu"]), float(row["Q_pu"]))
    return buses, gens


def read_quietly(path):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_raw(path)


@pytest.mark.parametrize("name", SOLVED)
def test_power_flow_equals_andes(data_dir, name):
    """|V| within 1e-6 pu and angles within 1e-4 deg of ANDES, generator P and Q within 1e-6.

    ANDES solves each branch with r + 1e-8 and x + 1e-8; the same is added here, and then
    the two solutions agree to about 1e-10.  Without it they differ by up to 2e-6 pu and
    5e-4 deg on wecc (its 68-71 branches have x = 3e-4 pu, so 1e-8 changes them by 3e-5).
    """
    case = read_quietly(data_dir / "psse" / f"{name}.raw")
    case.tables["line"][:, 2:4] += ANDES_REGULARISATION
    op = powerflow(case, enforce_q_limits=False, tol=1e-10)
    buses, gens = andes_reference(data_dir, name)
    assert sorted(buses) == sorted(int(b) for b in op.bus_numbers)
    for bus, (v, angle) in buses.items():
        k = op.bus_index(bus)
        assert op.V[k] == pytest.approx(v, abs=1e-6), bus
        assert np.degrees(op.theta[k]) == pytest.approx(angle, abs=1e-4), bus
    per_bus: dict[int, np.ndarray] = {}
    for (bus, _), pq in gens.items():
        per_bus[bus] = per_bus.get(bus, 0.0) + np.array(pq)
    for bus, (p, q) in per_bus.items():          # generation summed per bus, as PST holds it
        k = op.bus_index(bus)
        assert op.Pg[k] == pytest.approx(p, abs=1e-6) and op.Qg[k] == pytest.approx(q, abs=1e-6)


@pytest.mark.parametrize("name", ["kundur", "npcc", "wecc", "wscc9"])
def test_power_flow_reproduces_the_solution_stored_in_the_file(data_dir, name):
    """These files hold PSS/E's solved voltages (5 decimals): ours agree to that precision."""
    case = read_quietly(data_dir / "psse" / f"{name}.raw")
    op = powerflow(case, enforce_q_limits=False)
    assert np.abs(op.V - case.bus.V).max() < 2e-5
    assert np.degrees(np.abs(op.theta - np.radians(case.bus.angle))).max() < 3e-3


def test_transformer_codes_and_phase_shift_follow_andes(data_dir):
    """wscc9_variants: a ratio in kV (CW 2), X on a 250 MVA base (CZ 2), ANG1 = 5 deg."""
    case = read_quietly(data_dir / "psse" / "wscc9_variants.raw")
    line = case.line
    k = next(i for i in range(len(line)) if (line.from_bus[i], line.to_bus[i]) == (4, 1))
    assert line.tap[k] == pytest.approx(232.3 / 230.0)
    assert line.x[k] == pytest.approx(0.144 * 100 / 250)
    k = next(i for i in range(len(line)) if (line.from_bus[i], line.to_bus[i]) == (2, 7))
    assert (line.tap[k], line.phase[k]) == (pytest.approx(1.02), pytest.approx(-5.0))
    # the power flow with these is test_power_flow_equals_andes[wscc9_variants]


def test_three_winding_transformer_is_a_star_of_three_lines(data_dir):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        case = read_raw(data_dir / "psse" / "wscc9_3wxfr.raw")
    star = case.psse.star_buses[(4, 5, 6, "1")]
    assert star == 10 and case.bus.type[-1] == 3
    rows = case.psse.circuits[(4, 5, 6, "1")]
    line = case.line
    # Z12 = 0.01 + 0.1j, Z23 = 0.02 + 0.2j, Z31 = 0.03 + 0.3j: star Z1 = (Z12 + Z31 - Z23)/2 ...
    expected = {4: (0.01, 0.1), 5: (0.0, 1e-4), 6: (0.02, 0.2)}
    for r in rows:
        assert line.to_bus[r] == star
        assert (line.r[r], line.x[r]) == pytest.approx(expected[int(line.from_bus[r])], abs=1e-15)
    assert any("zero-impedance" in str(w.message) for w in caught)   # Z2 = 0 -> X = 1e-4


RAW33 = """\
0, 100.00, 33, 0, 0, 50.00 / test
heading one
heading two
1,'A', 230.0, 3, 1, 1, 1, 1.02, 0.0
2,'B', 230.0, 1, 1, 1, 1, 0.98, -3.0
3,'C', 230.0, 2, 1, 1, 1, 1.01, -1.0
0 / END OF BUS DATA, BEGIN LOAD DATA
2,'1', 1, 1, 1, 10.0, 5.0, 20.0, 0.0, 30.0, -10.0, 1, 1, 0
2,'2', 0, 1, 1, 99.0, 99.0, 0.0, 0.0, 0.0, 0.0, 1, 1, 0
0 / END OF LOAD DATA, BEGIN FIXED SHUNT DATA
2,'1', 1, 1.0, 12.0
0 / END OF FIXED SHUNT DATA, BEGIN GENERATOR DATA
1,'1', 50.0, 0.0, 100.0, -100.0, 1.02, 0, 200.0, 0.0, 0.3
3,'1', 20.0, 5.0, 40.0, -40.0, 1.01, 0, 100.0, 0.0, 0.25
0 / END OF GENERATOR DATA, BEGIN BRANCH DATA
1, 2,'1', 0.01, 0.10, 0.02
1, 2,'2', 0.01, 0.10, 0.02, 0, 0, 0, 0.0, 0.05, 0.0, 0.03, 1
2, 3,'1', 0.02, 0.20, 0.04
0 / END OF BRANCH DATA, BEGIN TRANSFORMER DATA
0 / END OF TRANSFORMER DATA, BEGIN AREA DATA
Q
"""


def test_loads_shunts_and_generators_convert_to_the_bus_table():
    case = parse_raw_text(RAW33, name="t", source="t.raw")
    assert (case.basmva, case.sys_freq) == (100.0, 50.0)
    bus = case.bus
    v = 0.98                                     # the file's VM at bus 2
    assert bus.Pl[1] == pytest.approx((10 + 20 * v + 30 * v * v) / 100)
    assert bus.Ql[1] == pytest.approx((5 + 10 * v * v) / 100)       # -YQ V^2 with YQ = -10
    assert (bus.G[1], bus.B[1]) == (pytest.approx(0.01), pytest.approx(0.12 + 0.03))  # + BJ
    assert bus.B[0] == pytest.approx(0.05)                       # BI of branch 1-2 '2'
    assert bus.type.tolist() == [1, 3, 2] and bus.V[2] == 1.01
    assert (bus.Qmax[2], bus.Qmin[2]) == (0.4, -0.4)
    fp_p, fp_i = 10 / (10 + 20 * v + 30 * v * v), 20 * v / (10 + 20 * v + 30 * v * v)
    row = case.load_con.row(0)
    assert (row["bus"], row["p_const_P"], row["p_const_I"]) == (2, pytest.approx(fp_p),
                                                              pytest.approx(fp_i))
    assert row["q_const_P"] == pytest.approx(5 / (5 + 10 * v * v)) and row["q_const_I"] == 0
    assert case.line_of("line", 1) == 17 and case.line_of("bus", 2) == 6


def test_circuit_ids_map_to_scenario_line_names():
    case = parse_raw_text(RAW33, name="t", source="t.raw")
    assert case.psse.circuit_number(case, 1, 2, "2") == (1, 2, 2)
    assert case.psse.circuit_number(case, 2, 1, "1") == (2, 1, 1)
    with pytest.raises(CaseDataError, match="circuits there: 1-2 '1', 1-2 '2'"):
        case.psse.circuit_number(case, 1, 2, "3")


def to_v34(text: str) -> str:
    """RAW33 rewritten in the version-34 layout (system-wide and switching-device sections,
    NREG and BASLOD in generators, NAME and twelve ratings in branches)."""
    out, section = [], "bus"
    for line in text.splitlines():
        if line.startswith("0, 100.00, 33"):
            line = line.replace(", 33,", ", 34,")
        elif line == "heading two":
            out += [line, "GENERAL, THRSHZ=0.0001", "0 / END OF SYSTEM-WIDE DATA"]
            continue
        elif line.startswith("0 /"):
            section = line.split("BEGIN ")[-1].split(" DATA")[0].lower() if "BEGIN" in line else ""
            if section == "transformer":
                out += ["0 / END OF BRANCH DATA, BEGIN SYSTEM SWITCHING DEVICE DATA",
                        "3, 2,'S1', 0.0002, " + ", ".join(["0"] * 12) + ", 1, 1",
                        "0 / END OF SYSTEM SWITCHING DEVICE DATA, BEGIN TRANSFORMER DATA"]
                continue
        elif section == "generator":
            f = line.split(",")
            line = ",".join(f[:8] + ["0"] + f[8:])
        elif section == "branch":
            f = line.split(",")
            extra = f[6:9] + ["0"] * 9 if len(f) > 6 else ["0"] * 12
            line = ",".join(f[:6] + ["'name'"] + extra + f[9:])
        out.append(line)
    return "\n".join(out) + "\n"


def test_version_34_layout_reads_the_same_network():
    v33 = parse_raw_text(RAW33, name="t", source="t33.raw")
    v34 = parse_raw_text(to_v34(RAW33), name="t", source="t34.raw")
    assert np.array_equal(v33.bus.array, v34.bus.array)
    assert np.array_equal(v33.line.array, v34.line.array[:-1])
    assert v34.line.array[-1, :4].tolist() == [3, 2, 0.0, 0.0002]   # the switching device
    assert v34.psse.generators[(3, "1")].mbase == 100.0


@pytest.mark.parametrize("old, new, kind, line, words", [
    (", 33, ", ", 35, ", CaseFormatError, 1, ["RAW version 35 is not supported"]),
    ("0, 100.00, 33, 0, 0, 50.00 / test", "hello", CaseFormatError, 1, ["IC, SBASE, REV"]),
    ("2, 3,'1', 0.02, 0.20, 0.04", "2, 4,'1', 0.02, 0.20, 0.04", CaseDataError, 18,
     ["bus 4, which is not in the bus data"]),
    ("2, 3,'1', 0.02, 0.20, 0.04", "2, 3,'1', 0.02", CaseFormatError, 18, ["field X is missing"]),
    ("3,'1', 20.0, 5.0", "3,'1', 2O.0, 5.0", CaseFormatError, 14, ["PG = '2O.0' is not a number"]),
    ("2,'B', 230.0, 1,", "2,'B, 230.0, 1,", CaseFormatError, 5, ["unterminated quoted text"]),
    ("2,'B', 230.0, 1,", "2,'B', 230.0, 7,", CaseDataError, 5, ["type IDE = 7"]),
    ("0 / END OF TRANSFORMER DATA, BEGIN AREA DATA\nQ\n", "", CaseFormatError, 19,
     ["ends inside the transformer data"]),
    ("0 / END OF BRANCH DATA, BEGIN TRANSFORMER DATA\n", "", CaseFormatError, 20,
     ["'Q' ends the file before the end of the transformer data"]),
    ("1,'1', 50.0", "3,'1', 50.0", CaseDataError, 14, ["generator '1' at bus 3 appears twice"]),
])
def test_malformed_files_name_file_line_and_record(old, new, kind, line, words):
    assert RAW33.count(old) == 1, old
    with pytest.raises(kind) as info:
        validate(parse_raw_text(RAW33.replace(old, new), source="bad.raw"))
    err = info.value
    assert (err.file, err.line) == ("bad.raw", line), str(err)
    for w in words:
        assert w in str(err)


def test_random_edits_of_a_raw_file_raise_only_synergrid_errors(data_dir):
    """Damaged RAW files (characters replaced, dropped, inserted; lines dropped) never leak
    a raw exception, and every error names the file."""
    text = (data_dir / "psse" / "kundur.raw").read_text()
    pieces = list("0123456789,./' -QE\n") + ["'", "0 /", "1e400", "nan", "Q\n"]
    rng = random.Random(11)
    outcomes = {"parsed": 0, "refused": 0}
    for _ in range(300):
        damaged = damage(text, rng, pieces)
        if rng.random() < 0.2:
            lines = damaged.splitlines()
            del lines[rng.randrange(len(lines))]
            damaged = "\n".join(lines)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                validate(parse_raw_text(damaged, source="damaged.raw"))
            outcomes["parsed"] += 1
        except SynergridError as err:
            assert str(err).startswith("damaged.raw"), err
            outcomes["refused"] += 1
    assert outcomes["refused"] > 50 and outcomes["parsed"] > 20, outcomes


def test_load_case_and_cli_read_raw_files(data_dir, capsys, tmp_path):
    path = data_dir / "psse" / "ieee14.raw"
    assert load_case(path).summary()["buses"] == 14
    assert main(["powerflow", str(path), "--no-q-limits"]) == 0
    assert "converged" in capsys.readouterr().out
    bad = tmp_path / "bad.raw"
    bad.write_text(RAW33.replace(", 33, ", ", 31, "))
    assert main(["powerflow", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "bad.raw:1" in err and "RAW version 31" in err and "Traceback" not in err


def test_transformer_load_loss_and_exciting_current_codes():
    """CZ 3: R from the load loss (W) on SBASE1-2, X from |Z|; CM 2: G from the no-load loss
    (W) on the system base, |Y| from the exciting current on SBASE1-2, B = -sqrt(|Y|^2 - G^2)."""
    xf = ("1, 3, 0,'1', 1, 3, 2, 250000.0, 0.01, 2,' ', 1\n"
          "500000.0, 0.12, 200.0\n"
          "1.0, 0.0, 0.0\n"
          "1.0, 0.0\n")
    text = RAW33.replace("0 / END OF TRANSFORMER DATA", xf + "0 / END OF TRANSFORMER DATA")
    case = parse_raw_text(text, source="xf.raw")
    k = len(case.line) - 1
    r_w = 500000.0 / 1e6 / 200.0                     # 0.0025 pu on 200 MVA
    x_w = np.sqrt(0.12 ** 2 - r_w ** 2)
    assert (case.line.r[k], case.line.x[k]) == (pytest.approx(r_w * 100 / 200),
                                                pytest.approx(x_w * 100 / 200))
    g = 250000.0 / 1e6 / 100.0
    y = 0.01 * 200 / 100
    assert case.bus.G[0] == pytest.approx(g)
    assert case.bus.B[0] == pytest.approx(0.05 - np.sqrt(y * y - g * g))   # + BI of 1-2 '2'
    assert case.psse.circuits[(1, 3, "1")] == (k,)
