"""The STATCOM read from a DYR record: PSS/E's SVSMO3T2 (the WECC generic STATCOM as PSS/E's
FACTS-device model; record order of PSS/E's Model Library 35, docs/models.md "STATCOMs").

A record ``'NAME' 'SVSMO3T2' ICON(1..20) CON(1..44) /`` names a shunt FACTS device of the
RAW file; it becomes a ``statcom_con`` row at the device's bus.  Checked: the run of the
RAW + DYR case is the run of the same case given the PST-style table row by hand, bit for
bit; the record's fields land in the columns PSS/E's order gives them (each a different
value, so a shifted order cannot pass); a short record, a malformed number, a value out of
range, a function the engine leaves out, a remote bus, a missing or series FACTS device
are each refused in one line naming the file and line.  The STATCOM bus has no generator:
the FACTS device itself holds its voltage in the load flow, as PSS/E solves it, and the
STATCOM starts from that reactive power.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from synergrid.case.model import pad_table
from synergrid.case.psse import read_psse
from synergrid.devices import statcom
from synergrid.dynamics import build
from synergrid.errors import CaseDataError, CaseFormatError
from synergrid.simulate import Scenario, simulate

RAW = """0, 100.00, 33, 0, 1, 60.00     / two buses: an infinite bus feeding a STATCOM bus
STATCOM DYR test
x = 0.2
1,'INF', 230.0, 3, 1, 1, 1, 1.0, 0.0, 1.1, 0.9, 1.1, 0.9
2,'STAT', 230.0, 2, 1, 1, 1, 1.02, 0.0, 1.1, 0.9, 1.1, 0.9
0 / END OF BUS DATA, BEGIN LOAD DATA
0 / END OF LOAD DATA, BEGIN FIXED SHUNT DATA
0 / END OF FIXED SHUNT DATA, BEGIN GENERATOR DATA
1,'1', 0.0, 0.0, 999.0, -999.0, 1.0, 0, 100.0, 0.0, 0.001, 0.0, 0.0, 1.0, 1, 100.0, 999.0, -999.0
0 / END OF GENERATOR DATA, BEGIN BRANCH DATA
1, 2,'1', 0.0, 0.2, 0.0, 100.0, 100.0, 100.0, 0.0, 0.0, 0.0, 0.0, 1, 1, 0.0
0 / END OF BRANCH DATA, BEGIN TRANSFORMER DATA
0 / END OF TRANSFORMER DATA, BEGIN AREA DATA
0 / END OF AREA DATA, BEGIN TWO-TERMINAL DC DATA
0 / END OF TWO-TERMINAL DC DATA, BEGIN VSC DC LINE DATA
0 / END OF VSC DC LINE DATA, BEGIN IMPEDANCE CORRECTION DATA
0 / END OF IMPEDANCE CORRECTION DATA, BEGIN MULTI-TERMINAL DC DATA
0 / END OF MULTI-TERMINAL DC DATA, BEGIN MULTI-SECTION LINE DATA
0 / END OF MULTI-SECTION LINE DATA, BEGIN ZONE DATA
0 / END OF ZONE DATA, BEGIN INTER-AREA TRANSFER DATA
0 / END OF INTER-AREA TRANSFER DATA, BEGIN OWNER DATA
0 / END OF OWNER DATA, BEGIN FACTS DEVICE DATA
'STAT1', 2, 0, 1, 0.0, 0.0, 1.02, 40.0, 9999.0, 0.9, 1.1, 1.0, 0.0, 0.05, 100.0, 1, 0.0, 0.0, 0, 0
'TCSC1', 1, 2, 1, 0.0, 0.0, 1.0, 0.0, 9999.0, 0.9, 1.1, 1.0, 0.0, 0.05, 100.0, 1, 0.0, 0.0, 0, 0
'OFF1', 2, 0, 0, 0.0, 0.0, 1.02, 40.0, 9999.0, 0.9, 1.1, 1.0, 0.0, 0.05, 100.0, 1, 0.0, 0.0, 0, 0
0 / END OF FACTS DEVICE DATA, BEGIN SWITCHED SHUNT DATA
0 / END OF SWITCHED SHUNT DATA
0 / END OF GNE DEVICE DATA
0 / END OF INDUCTION MACHINE DATA
Q
"""

#: The STATCOM, as the PST-style table gives it (statcom_con after number and bus).
ROW = dict(mva=50.0, Imax=0.8, Xc=0.02, Kp=2.0, Ki=60.0, Tc=0.02, Tb=0.05, To=0.03, Xt=0.0,
           Emax=0.0)
#: The same STATCOM's SVSMO3T2 CONs in record order (the core's, the rest off or wide).
CONS = dict(Xc0=0.02, Tc1=0.02, Tb1=0.05, Kp=2.0, Ki=60.0, Vemax=10.0, Vemin=-10.0, To=0.03,
            Imax1=0.8, dbd=0.0, Kdbd=0.0, Tdbd=0.0, Kpr=0.0, Kir=0.0, Idbd=1.0, Vrmax=10.0,
            Vrmin=-10.0, Ishrt=1.0, UV1=0.0001, UV2=0.0, OV1=5.0, OV2=6.0, Vtrip=7.0,
            Tdelay1=10.0, Tdelay2=10.0, Vrefmax=10.0, Vrefmin=0.0, Tc2=0.0, Tb2=0.0,
            I2t=100.0, Reset=1.0, hyst=0.01, Xc1=0.0, Xc2=0.0, Xc3=0.0, V1=1.1, V2=0.9,
            Tmssbrk=0.0, Tout=10.0, TdelLC=10.0, Iupr=1.0, Ilwr=-1.0, Sdelay=0.0, STBASE=50.0)
ICONS = ["0", "0", "0", "0"] + ["0", "'1'"] * 8


def record(name: str = "STAT1", icons=None, **cons) -> str:
    """An SVSMO3T2 record over three lines (ICONs on the first)."""
    values = [f"{v:g}" if isinstance(v, float) else v for v in {**CONS, **cons}.values()]
    return (f"'{name}' 'SVSMO3T2' {' '.join(icons or ICONS)}\n {' '.join(values[:22])}\n"
            f" {' '.join(values[22:])} /\n")


GENCLS = "1 'GENCLS' '1' 1000.0 0.0 /\n"


def read(tmp_path, dyr: str):
    (tmp_path / "t.raw").write_text(RAW)
    (tmp_path / "t.dyr").write_text(dyr)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return read_psse(tmp_path / "t.raw", tmp_path / "t.dyr")


def test_the_record_order_is_psse_s():
    """SVSMO3T2's 64 fields in PSS/E's order: 20 ICONs (regulated bus, the switching,
    slow-reset and non-linear-droop flags, eight shunt (bus, ID) pairs), then 44 CONs
    from Xc0 to STBASE; the stored ones by the names the record gives them."""
    spec = statcom.SPEC
    assert spec.dyr == "SVSMO3T2" and spec.dyr_facts
    assert len(spec.dyr_record) == 64 and spec.dyr_record[:4] == ("RBUS", "ECAP", "FLAG1",
                                                                    "FLAG2")
    assert spec.dyr_record[20:] == tuple(CONS)
    assert {p.name: p.dyr_name for p in spec.params if p.stored is not None} == {
        "mva": "STBASE", "Imax": "Imax1", "Xc": "Xc0", "Kp": "Kp", "Ki": "Ki", "Tc": "Tc1",
        "Tb": "Tb1", "To": "To", "Xt": None, "Emax": None}


def test_each_field_lands_in_its_column(tmp_path):
    """Every stored CON a different value: the row holds each where PSS/E's order puts it."""
    cons = dict(Xc0=0.031, Tc1=0.011, Tb1=0.043, Kp=1.7, Ki=47.0, To=0.027, Imax1=0.77,
                STBASE=63.0)
    case = read(tmp_path, GENCLS + record(**cons))
    t = case.table("statcom_con")
    assert len(t) == 1 and (t.number[0], t.bus[0]) == (1, 2)
    got = {c: float(t[c][0]) for c in ROW}
    assert got == dict(mva=63.0, Imax=0.77, Xc=0.031, Kp=1.7, Ki=47.0, Tc=0.011, Tb=0.043,
                       To=0.027, Xt=0.0, Emax=0.0)
    assert case.origin["statcom_con"] == [2]


def test_a_dyr_read_runs_as_the_table_case(tmp_path):
    """RAW + DYR against the same RAW case given the PST-style statcom_con row: the same
    parameters, states and trajectory (a V_ref step that moves the current), bit for bit."""
    from_dyr = read(tmp_path, GENCLS + record())
    table = read(tmp_path, GENCLS)
    assert not table.has("statcom_con")
    table.tables["statcom_con"] = pad_table("statcom_con",
                                            np.array([[1, 2, *ROW.values()]], float))
    runs = []
    for case in (from_dyr, table):
        system = build(case)
        system.u_svc[:] = 0.01
        runs.append((system, simulate(system, Scenario(t_end=0.5, dt=1e-3), method="rk4")))
    (a, ra), (b, rb) = runs
    assert a.state_names() == b.state_names() and "statcom2.I_q" in a.state_names()
    np.testing.assert_array_equal(a.x0, b.x0)
    i = ra.extra["I_statcom"][:, 0, 0]
    assert np.ptp(i) > 0.02                       # the step moves the current
    np.testing.assert_array_equal(i, rb.extra["I_statcom"][:, 0, 0])
    np.testing.assert_array_equal(ra.V, rb.V)


def _one_line(err, line: int) -> None:
    text = str(err.value)
    assert "\n" not in text and "t.dyr" in text and str(line) in text, text


@pytest.mark.parametrize("dyr, line, words, error", [
    (record().replace(" 50 /", " /"), 2,
     "SVSMO3T2 of FACTS device 'STAT1' has 63 parameters", CaseFormatError),
    (record(Kp="2.x"), 3, "Kp", CaseFormatError),
    (record(Imax1="0"), 3, "Imax1 = 0 must be > 0", CaseDataError),
    (record(dbd="0.01"), 2, "dbd = 0.01", CaseDataError),
    (record(icons=["0", "1"] + ICONS[2:]), 2, "ECAP = 1", CaseDataError),
    (record(icons=["1"] + ICONS[1:]), 2, "RBUS = 1", CaseDataError),
    (record(name="NONE"), 2, "FACTS device 'NONE', which is not in t.raw", CaseDataError),
    (record(name="TCSC1"), 2, "a series device", CaseDataError),
])
def test_bad_records_are_refused_in_one_line(tmp_path, dyr, line, words, error):
    with pytest.raises(error, match=words) as err:
        read(tmp_path, GENCLS + dyr)
    _one_line(err, line)


def test_a_device_out_of_service_is_left_out_and_the_thresholds_are_named(tmp_path):
    (tmp_path / "t.raw").write_text(RAW)
    (tmp_path / "t.dyr").write_text(GENCLS + record() + record(name="OFF1"))
    with pytest.warns(UserWarning) as said:
        case = read_psse(tmp_path / "t.raw", tmp_path / "t.dyr")
    text = [str(w.message) for w in said]
    assert any("t.dyr:5: SVSMO3T2 of FACTS device 'OFF1' (out of service" in m for m in text)
    assert any(m.startswith(f"{tmp_path / 't.dyr'}:2: SVSMO3T2 of FACTS device 'STAT1'")
               and "UV1 = 0.0001" in m and "Vemax = 10" in m for m in text)
    assert len(case.table("statcom_con")) == 1


def test_the_facts_device_holds_its_bus_in_the_load_flow_and_starts_the_statcom(tmp_path):
    """Bus 2 has no generator: the in-service shunt FACTS device STAT1 makes it a PV bus at
    its VSET (1.02) within +-SHMX (40 Mvar), the series TCSC1 and the out-of-service OFF1
    stay out (the series one with a warning); the DYR reader warns of no generator without
    a machine model, the STATCOM takes the load flow's reactive power at its bus, I_q0 =
    Q_2/V_2 = (V_2 - V_1 cos theta) V_2/x, and an undisturbed run stays flat."""
    (tmp_path / "t.raw").write_text(RAW)
    (tmp_path / "t.dyr").write_text(GENCLS + record())
    with pytest.warns(UserWarning) as said:
        case = read_psse(tmp_path / "t.raw", tmp_path / "t.dyr")
    text = [str(w.message) for w in said]
    assert not any("no machine model" in m or "negative load" in m for m in text), text
    assert any("series FACTS device 'TCSC1' (buses 1-2) left out" in m for m in text), text
    bus = case.bus.array[case.bus.number == 2][0]
    assert (bus[9], bus[1], bus[10], bus[11]) == (2.0, 1.02, 0.4, -0.4)
    system = build(case)
    v = system.op.V[system.op.bus_index(2)]
    theta = system.op.theta[system.op.bus_index(2)] - system.op.theta[system.op.bus_index(1)]
    q = (v * v - v * 1.0 * np.cos(theta)) / 0.2                # system base, into the line
    assert v == pytest.approx(1.02, abs=1e-9)
    k = system.offsets.statcom + statcom.IQ
    assert system.x0[0, k] == pytest.approx(q / v, rel=1e-6)
    r = simulate(system, Scenario(t_end=0.3, dt=1e-3), method="rk4")
    i = r.extra["I_statcom"][:, 0, 0]
    assert np.max(np.abs(i - i[0])) < 1e-9


def test_a_facts_device_without_a_dynamic_model_is_named(tmp_path):
    """STAT1 in the load flow but no SVSMO3T2 record: its reactive power becomes a negative
    load, and the reader says so naming it."""
    (tmp_path / "t.raw").write_text(RAW)
    (tmp_path / "t.dyr").write_text(GENCLS)
    with pytest.warns(UserWarning) as said:
        case = read_psse(tmp_path / "t.raw", tmp_path / "t.dyr")
    assert any("no dynamic model for FACTS device(s) 'STAT1'" in str(w.message) for w in said)
    assert not case.has("statcom_con")
