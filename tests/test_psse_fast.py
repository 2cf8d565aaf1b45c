"""The PSS/E RAW reader's fast path (whole sections parsed by numpy, converted a column at
a time) against the record-by-record reader, the RAW writer's round trip, and malformed
records inside fast-path sections (issue 21: reader speed)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from synergrid.case import read_matpower, validate
from synergrid.case.psse import parse_raw_text, raw
from synergrid.case.psse.write import dumps_raw
from synergrid.errors import CaseDataError, CaseFormatError
from synergrid.network import powerflow

RAW_FILES = ("kundur", "ieee14", "ieee39", "npcc", "wecc", "wscc9", "wscc9_3wxfr",
             "wscc9_variants", "N44_BC")


def _read(text: str, source: str):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        case = parse_raw_text(text, name="t", source=source)
    return case, sorted(str(w.message) for w in caught)


def _same_case(a, b) -> None:
    assert a.tables.keys() == b.tables.keys()
    for key in a.tables:
        assert np.array_equal(a.tables[key], b.tables[key]), key     # bit for bit
    assert a.origin == b.origin
    pa, pb = a.psse, b.psse
    assert pa.circuits == pb.circuits and pa.star_buses == pb.star_buses
    assert pa.generators == pb.generators


@pytest.mark.parametrize("name", RAW_FILES)
def test_fast_path_reads_what_the_record_reader_reads(data_dir, name, monkeypatch):
    text = (data_dir / "psse" / f"{name}.raw").read_text()
    fast, fast_notes = _read(text, f"{name}.raw")
    monkeypatch.setattr(raw, "_fast_table", lambda *args: None)
    slow, slow_notes = _read(text, f"{name}.raw")
    _same_case(fast, slow)
    assert fast_notes == slow_notes


@pytest.fixture(scope="module")
def activsg200_raw(data_dir):
    case = validate(read_matpower(data_dir / "matpower" / "case_ACTIVSg200.m"))
    return case, dumps_raw(case)


def test_written_raw_reads_back_to_the_same_power_flow(activsg200_raw, monkeypatch):
    case, text = activsg200_raw
    back, notes = _read(text, "activsg200.raw")
    assert not notes
    for sections in (raw.ArrayTable,):
        parsed = raw.parse_raw(text, "activsg200.raw")
        assert all(isinstance(parsed.sections[k], sections)
                   for k in ("bus", "load", "fixed_shunt", "generator", "branch"))
    a = powerflow(case, tol=1e-10, enforce_q_limits=False)
    b = powerflow(validate(back), tol=1e-10, enforce_q_limits=False)
    assert np.abs(a.V - b.V).max() < 1e-12 and np.abs(a.theta - b.theta).max() < 1e-12
    monkeypatch.setattr(raw, "_fast_table", lambda *args: None)
    _same_case(back, _read(text, "activsg200.raw")[0])


def test_written_raw_keeps_load_parts_and_phase_shifts(data_dir):
    """ieee14's constant-current and -admittance load parts (load_con) and a phase shift
    come back from the written file."""
    case, _ = _read((data_dir / "psse" / "ieee14.raw").read_text(), "ieee14.raw")
    line = case.tables["line"]
    k = int(np.flatnonzero((line[:, 5] == 1) & (line[:, 4] != 0))[0])
    line[k, 6] = 2.5                                  # a phase shifter with line charging
    with pytest.warns(UserWarning, match="charging of 1 transformer"):
        text = dumps_raw(case)
    back, _ = _read(text, "ieee14_written.raw")
    assert np.allclose(back.tables["load_con"], case.tables["load_con"], rtol=1e-12, atol=0)
    shifted = back.tables["line"][back.tables["line"][:, 6] == 2.5]   # transformers last
    assert shifted.shape[0] == 1 and shifted[0, 4] == 0
    assert (shifted[0, :2] == line[k, :2]).all()
    a = powerflow(validate(case), tol=1e-10, enforce_q_limits=False)
    b = powerflow(validate(back), tol=1e-10, enforce_q_limits=False)
    assert np.abs(a.V - b.V).max() < 1e-10 and np.abs(a.theta - b.theta).max() < 1e-10


def _edit_record(text: str, section: str, row: int, field: int, new: str) -> tuple[str, int]:
    """``text`` with field ``field`` (0-based) of record ``row`` of ``section`` replaced;
    the line it stands on."""
    lines = text.split("\n")
    start = 3 if section == "BUS" else \
        next(k for k, ln in enumerate(lines) if f"BEGIN {section} DATA" in ln) + 1
    k = start + row
    fields = lines[k].split(",")
    fields[field] = new
    lines[k] = ",".join(fields)
    return "\n".join(lines), k + 1


@pytest.mark.parametrize("section, field, new, kind, words", [
    ("BRANCH", 3, "0.0O5", CaseFormatError, ["R = '0.0O5' is not a number"]),
    ("BRANCH", 4, "", CaseFormatError, ["field X is missing"]),
    ("BRANCH", 1, "99999", CaseDataError, ["bus 99999, which is not in the bus data"]),
    ("LOAD", 5, "1e999", CaseFormatError, ["PL = '1e999' is not a finite number"]),
    ("GENERATOR", 1, "'1", CaseFormatError, ["unterminated quoted text"]),
    ("BUS", 3, "2.5", CaseFormatError, ["IDE = '2.5' is not a whole number"]),
    ("BUS", 3, "8", CaseDataError, ["type IDE = 8"]),
])
def test_a_malformed_record_in_a_fast_path_section_names_its_line(activsg200_raw, section,
                                                                  field, new, kind, words):
    _, text = activsg200_raw
    bad, line = _edit_record(text, section, 57, field, new)
    with pytest.raises(kind) as info:
        _read(bad, "bad.raw")
    assert (info.value.file, info.value.line) == ("bad.raw", line), str(info.value)
    for w in words:
        assert w in str(info.value)


def _dyr_files(data_dir):
    return sorted((data_dir / "psse").glob("*.dyr"))


def test_dyr_fast_path_reads_what_the_record_reader_reads(data_dir, monkeypatch):
    """Every stored DYR file: the records of the fast path are those of the record reader,
    in order, value for value and line for line; only files with ANDES's own records
    (``Line 'Toggle' ...``, noted by the record reader) are left to the record reader."""
    from synergrid.case.psse import dyr

    taken = 0
    for path in _dyr_files(data_dir):
        text = path.read_text()
        fast = dyr._fast_records(text, str(path))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            with monkeypatch.context() as m:
                m.setattr(dyr, "_fast_records", lambda *args: None)
                try:
                    slow = dyr.parse_dyr(text, str(path), "drop").records
                except CaseFormatError:
                    assert fast is None, path.name
                    continue
        assert (fast is None) == ("Toggle" in text), path.name
        if fast is not None:
            taken += 1
            assert fast == slow, path.name
    assert taken >= 15


@pytest.mark.parametrize("old, new, words", [
    ("6.5000 ", "-6.5000 ", ["T'do = -6.5000 must be > 0"]),
    ("6.5000 ", "6.5O00 ", ["is not a number"]),
    ("0.38000  /", "/", ["GENROU at bus 1 has 13 parameters"]),
])
def test_a_bad_dyr_record_is_reported_by_the_record_reader(data_dir, old, new, words):
    from synergrid.case.psse import dyr

    text = (data_dir / "psse" / "ieee14_all.dyr").read_text()
    assert dyr._fast_records(text, "ieee14_all.dyr") is not None
    bad = text.replace(old, new, 1)
    assert bad != text and dyr._fast_records(bad, "bad.dyr") is None
    with pytest.raises((CaseFormatError, CaseDataError)) as info:
        dyr.parse_dyr(bad, "bad.dyr")
    assert info.value.file == "bad.dyr" and info.value.line is not None
    for w in words:
        assert w in str(info.value)


def test_dyr_fortran_exponents_read_as_e_exponents(data_dir):
    from synergrid.case.psse import dyr

    text = (data_dir / "psse" / "ieee14_all.dyr").read_text()
    assert "E-01" in text
    fortran = text.replace("E-01", "D-01").replace("E-02", "d-02")
    assert dyr._fast_records(fortran, "f.dyr") == dyr._fast_records(text, "f.dyr")
    assert dyr.parse_dyr(fortran, "f.dyr").records == dyr.parse_dyr(text, "f.dyr").records


def _respelled(text: str, quotes: bool, blanks: bool) -> str:
    """``text`` with its data lines (after the 3 header lines) in double quotes and/or with
    blank separators instead of commas."""
    head = text.split("\n", 3)
    body = head[3]
    if quotes:
        body = body.replace("'", '"')
    if blanks:
        body = body.replace(",", " ")
    return "\n".join(head[:3] + [body])


@pytest.mark.parametrize("quotes, blanks", [(True, False), (False, True), (True, True)])
def test_double_quotes_and_blank_separators_take_the_fast_path(activsg200_raw, data_dir,
                                                               monkeypatch, quotes, blanks):
    """PSS/E's other spellings, double-quoted text and blank-separated fields: a written
    file so spelled is read by the fast path to the same case as with single quotes and
    commas, and every stored RAW file so spelled reads as the record reader reads it."""
    _, text = activsg200_raw
    spelled = _respelled(text, quotes, blanks)
    assert spelled != text
    parsed = raw.parse_raw(spelled, "spelled.raw")
    assert all(isinstance(parsed.sections[k], raw.ArrayTable)
               for k in ("bus", "load", "fixed_shunt", "generator", "branch"))
    _same_case(_read(spelled, "spelled.raw")[0], _read(text, "spelled.raw")[0])
    for name in RAW_FILES:
        other = _respelled((data_dir / "psse" / f"{name}.raw").read_text(), quotes, blanks)
        try:
            fast = _read(other, f"{name}.raw")
        except (CaseFormatError, CaseDataError) as exc:
            fast = str(exc)
        with monkeypatch.context() as m:
            m.setattr(raw, "_fast_table", lambda *args: None)
            try:
                slow = _read(other, f"{name}.raw")
            except (CaseFormatError, CaseDataError) as exc:
                slow = str(exc)
        if isinstance(slow, str):
            assert fast == slow, name
        else:
            _same_case(fast[0], slow[0])
            assert fast[1] == slow[1], name


def _record_reader(text: str, file: str, monkeypatch):
    from synergrid.case.psse import dyr

    with monkeypatch.context() as m:
        m.setattr(dyr, "_fast_records", lambda *args: None)
        return dyr.parse_dyr(text, file).records


def test_dyr_records_are_stored_by_model_and_read_as_records(data_dir, monkeypatch):
    """The fast path stores each model's records by column (no object per record): the
    columns hold exactly the records' buses, IDs, lines and values, in file order within
    a model; the record sequence reads like the record reader's list (length, positions,
    negative positions, slices, iteration in file order), and counts() agrees."""
    from synergrid.case.psse import dyr

    path = data_dir / "psse" / "ieee14_all.dyr"
    text = path.read_text()
    data = dyr.parse_dyr(text, str(path))
    fast, slow = data.records, _record_reader(text, str(path), monkeypatch)
    assert isinstance(fast, dyr.DyrRecords) and isinstance(slow, list)
    assert len(fast) == len(slow) and len(fast.columns) > 1
    assert fast == slow and slow == list(fast) and list(fast) == slow
    assert fast[-1] == slow[-1] and fast[3:9:2] == slow[3:9:2]
    with pytest.raises(IndexError):
        fast[len(slow)]
    assert [c.model.name for c in fast.columns] == list(dict.fromkeys(r.model for r in slow))
    for col in fast.columns:
        mine = [r for r in slow if r.model == col.model.name]
        assert col.bus.tolist() == [r.bus for r in mine]
        assert col.id == [r.id for r in mine] and col.line.tolist() == [r.line for r in mine]
        assert col.values.tolist() == [[r.values[p.name] for p in col.model.params]
                                       for r in mine]
    counted: dict[str, int] = {}
    for r in slow:
        counted[r.model] = counted.get(r.model, 0) + 1
    assert data.counts() == counted
    assert fast != slow[:-1] and fast != slow[::-1]
    with pytest.raises(ValueError):
        fast.columns[0].values[0, 0] = 1.0          # records are views: immutable


def test_dyr_spellings_the_fast_path_groups_as_the_record_reader_does(monkeypatch):
    """Model names in any case ('gencls' is GENCLS) grouped under one model, interleaved
    models kept in file order, unquoted IDs, an empty ID (read as '1'), a record over
    several lines and a comment: the same records as the record reader."""
    from synergrid.case.psse import dyr

    text = ("1 'GENCLS' 1 4.0 0.0 /\n"
            "2 'gencls' '' 3.0 0.5 /\n"
            "3 'GENROU' 'A' 6.5 0.06 0.2 0.05 4.0 0.0 1.8 1.75 0.6\n"
            "   0.8 0.23 0.15 0.09 0.38 /\n"
            "4 'Gencls' 'B1' 5.0 0.0 /\n"
            "5 'GENCLS' 7 2.0 0.0 / a comment\n")
    fast = dyr._fast_records(text, "mixed.dyr")
    assert fast is not None and [len(c) for c in fast.columns] == [4, 1]
    slow = _record_reader(text, "mixed.dyr", monkeypatch)
    assert fast == slow
    assert [(r.model, r.bus, r.id, r.line) for r in fast] == [
        ("GENCLS", 1, "1", 1), ("GENCLS", 2, "1", 2), ("GENROU", 3, "A", 3),
        ("GENCLS", 4, "B1", 5), ("GENCLS", 5, "7", 6)]


@pytest.mark.parametrize("name", ["case_ACTIVSg200", "case_ACTIVSg500"])
def test_the_typical_rule_s_gencls_file_takes_the_fast_path(data_dir, name, monkeypatch):
    """The one-line GENCLS records the typical-data rule writes for a MATPOWER case (the
    DYR text every screening of such a case reads): the fast path, the record reader's
    records, and the same machines built from either."""
    from synergrid.case.psse import dyr
    from synergrid.case.typical import typical_dyr, with_typical_dynamics

    case = validate(read_matpower(data_dir / "matpower" / f"{name}.m"))
    text, _ = typical_dyr(case)
    fast = dyr._fast_records(text, "rule.dyr")
    assert fast is not None and [c.model.name for c in fast.columns] == ["GENCLS"]
    assert fast == _record_reader(text, "rule.dyr", monkeypatch)
    built = with_typical_dynamics(case)
    with monkeypatch.context() as m:
        m.setattr(dyr, "_fast_records", lambda *args: None)
        again = with_typical_dynamics(case)
    assert np.array_equal(built.tables["mac_con"], again.tables["mac_con"])
    assert built.origin["mac_con"] == again.origin["mac_con"]
