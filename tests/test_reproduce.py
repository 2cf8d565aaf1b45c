"""``synergrid reproduce``: the inventory, the files a study writes, the report.

Two of the chapter-3 studies run at their quick settings (toy through the CLI, c3-9bus
through the API); the claims' verdict fields, the figures (PNG and SVG, produced by the
run), the traces and result.json are checked, and every number of report.md is traced
back to a result.json.
"""

from __future__ import annotations

import json
import re

import pytest
from study_stub import register

from synergrid.cli import main
from synergrid.errors import SynergridError
from synergrid.studies.reproduce import (NOT_RUN, VERDICTS, StudyUnavailable, get, names,
                                         read_result, reproduce, write_report)
from synergrid.studies.reproduce.registry import Study
from synergrid.studies.reproduce.report import fmt
from synergrid.studies.reproduce.result import CLAIM_FIELDS, value_verdict

#: The inventory of issue 13, with the toy examples as one study and the small-signal
#: tables per case, and issue 17's robust-controller study.
INVENTORY = ("toy", "c3-smib", "c3-9bus", "c3-tas-I", "c3-tas-II", "c3-50m", "c4-smib-fault",
             "c4-smib-pgen", "c4-tas-svc", "c5-oc1", "c5-oc2-I", "c5-oc2-II",
             "smallsignal-smib", "smallsignal-wscc9", "smallsignal-kundur", "robust",
             "robust-tuning", "sensitivity")
#: Each wrapped study's module and its leading arguments (what the other parts provide).
WRAPPED = {"c3-tas-I": ("synergrid.studies.two_area", ("c3-tas-I",)),
           "c3-tas-II": ("synergrid.studies.two_area", ("c3-tas-II",)),
           "c3-50m": ("synergrid.studies.fifty_machine", ()),
           "c4-smib-fault": ("synergrid.studies.svc_coordination", ("c4-smib-fault",)),
           "c4-smib-pgen": ("synergrid.studies.svc_coordination", ("c4-smib-pgen",)),
           "c4-tas-svc": ("synergrid.studies.svc_coordination", ("c4-tas-svc",)),
           "c5-oc1": ("synergrid.studies.rl_supervisor", ("oc1",)),
           "c5-oc2-I": ("synergrid.studies.rl_supervisor", ("oc2-I",)),
           "c5-oc2-II": ("synergrid.studies.rl_supervisor", ("oc2-II",)),
           "smallsignal-smib": ("synergrid.studies.smallsignal", ("smib",)),
           "smallsignal-wscc9": ("synergrid.studies.smallsignal", ("wscc9",)),
           "smallsignal-kundur": ("synergrid.studies.smallsignal", ("kundur",)),
           "robust": ("synergrid.studies.robust", ()),
           "robust-tuning": ("synergrid.studies.beyond", ("robust-tuning",)),
           "sensitivity": ("synergrid.studies.beyond", ("sensitivity",))}


def test_every_inventory_entry_is_registered_once():
    assert sorted(names()) == sorted(INVENTORY)
    for name in INVENTORY:
        s = get(name)
        assert s.title and s.chapter and s.figures and s.claims
    for name, (module, args) in WRAPPED.items():
        assert (get(name).module, get(name).args) == (module, args)
    with pytest.raises(SynergridError, match="there is no study 'c9'"):
        get("c9")


def test_a_study_whose_module_is_missing_fails_in_one_line_and_is_not_run(tmp_path):
    absent = Study("c5-oc1", "t", "5", "f", "c", "synergrid.studies.no_such_module")
    with pytest.raises(StudyUnavailable) as info:
        absent.load()
    assert str(info.value) == ("study c5-oc1 needs synergrid.studies.no_such_module, "
                               "not installed")
    md, _ = write_report(tmp_path)                # nothing run: every study "not run"
    text = md.read_text()
    assert text.count(f"| {NOT_RUN} |") == len(INVENTORY)
    assert f"| {NOT_RUN} (studies) | {len(INVENTORY)} |" in text
    for v in VERDICTS:                             # counted zero, in no claim's row
        assert text.count(f"| {v} |") == 1 and f"| {v} | 0 |" in text


def test_a_study_that_fails_is_not_run_with_its_error(tmp_path, monkeypatch, capsys):
    register(tmp_path, monkeypatch, "failing",
             "from synergrid.errors import SynergridError\n"
             "def run(*, out_dir, quick, progress):\n"
             "    raise SynergridError('case file x.m, line 3: no data')\n")
    out = tmp_path / "out"
    assert main(["reproduce", "failing", "--out", str(out), "--no-progress"]) == 1
    assert "failing: case file x.m, line 3: no data" in capsys.readouterr().err
    r = read_result(out / "failing" / "result.json")
    assert r.status == NOT_RUN and "line 3" in r.error and not r.claims


def test_value_verdicts():
    assert value_verdict([2.0, 1.0], [2.2, 0.9]) == "reproduced"
    assert value_verdict([2.0, 1.0], [5.0, 0.3]) == "reproduced in order only"
    assert value_verdict([2.0, 1.0], [1.0, 2.0]) == "differs"
    assert value_verdict([2.0, 1.0], [float("nan"), 1.0]) == "differs"
    assert value_verdict([1.0], [1.3]) == "differs"


@pytest.fixture(scope="module")
def studies(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce")
    assert main(["reproduce", "toy", "--quick", "--out", str(out), "--no-progress"]) == 0
    reproduce("c3-9bus", out_dir=out, quick=True, progress=False)
    return out


@pytest.mark.parametrize("name, figures", [
    ("toy", [f"fig3_{k}" for k in range(1, 8)]),
    ("c3-9bus", ["fig3_13_delta21", "fig3_14_delta31", "fig3_15_speed1", "fig3_16_speed2",
                 "fig3_17_speed3"])])
def test_a_quick_study_writes_its_files_and_verdicts(studies, name, figures):
    folder = studies / name
    r = read_result(folder / "result.json")
    assert r.status == "ok" and r.quick and r.claims
    assert list(r.to_pandas().columns) == list(CLAIM_FIELDS)
    for c in r.claims:
        assert set(CLAIM_FIELDS) <= set(c) and c["verdict"] in VERDICTS
        assert c["reason"] and c["readings"]
    assert sorted(r.figures) == sorted(f"{s}.{e}" for s in figures for e in ("png", "svg"))
    for f in r.figures:
        assert (folder / f).stat().st_size > 5000
        assert (folder / f).stat().st_mtime >= (folder / "result.json").stat().st_mtime - 600
    assert "traces.csv" in r.tables
    header = (folder / "traces.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t_s" and len(header) > len(figures)
    assert not list(folder.glob(".*.tmp"))           # atomic writes leave no temporary


def test_a_result_carries_the_description_of_what_its_study_ran(studies):
    """result.json's System / Scenario / Controllers are the registry's description of the
    study (made from the objects the study runs; tests/test_studies_describe.py)."""
    for name in ("toy", "c3-9bus"):
        r = read_result(studies / name / "result.json")
        assert (r.system, r.scenario, r.controllers) == tuple(get(name).description())
        assert f"System: {r.system}." in write_report(studies)[0].read_text()


def test_table_3_2_keeps_the_synergetic_below_the_pss(studies):
    r = read_result(studies / "c3-9bus" / "result.json")
    main_claim = next(c for c in r.claims if c["id"] == "Table 3.2")
    assert all(s < p for s, p in zip(main_claim["ours"]["synergetic"], main_claim["ours"]["PSS"]))
    assert main_claim["dissertation"]["PSS"] == [0.3238, 0.3231, 0.3269]


def test_every_number_in_the_report_comes_from_a_result_file(studies, tmp_path):
    """Every number of report.md is one a study wrote, a count of the verdicts, or one of
    the report's own text (that of a report with nothing run: the tolerance in words, the
    points of docs/theory.md §10 it names)."""
    from synergrid.studies.reproduce.report import collect, counts

    md, html = write_report(studies)
    text = md.read_text()
    allowed = {d for n in names() for d in re.findall(r"\d+", n)}      # "c3-50m"
    allowed |= set(re.findall(r"\d+(?:\.\d+)?", write_report(tmp_path)[0].read_text()))
    allowed |= {str(n) for n in counts(collect(studies)).values()}
    allowed.add(str(sum(list(counts(collect(studies)).values())[:3])))
    for path in studies.glob("*/result.json"):
        raw = path.read_text()
        allowed |= set(re.findall(r"\d+(?:\.\d+)?", raw))
        for value in _leaves(json.loads(raw)):          # numbers as the report prints them
            allowed |= set(re.findall(r"\d+(?:\.\d+)?", fmt(value)))
    found = set(re.findall(r"\d+(?:\.\d+)?", text))
    assert found and found <= allowed, sorted(found - allowed)
    page = html.read_text()
    assert page.count("data:image/svg+xml;base64,") == 12     # 7 toy + 5 nine-bus figures
    assert re.search(r"\| \[toy\]\(#study-toy\) \| example 3: sliding mode chatters, the "
                     r"synergetic law does not \| n/a \| .* \| reproduced \|", text)
    assert '<a id="study-toy"></a>' in text and '<h2 id="study-toy">' in page


def test_resume_keeps_a_completed_study(studies, capsys):
    path = studies / "toy" / "result.json"
    before = (path.stat().st_mtime_ns, path.read_text())
    assert main(["reproduce", "toy", "--quick", "--resume", "--out", str(studies),
                 "--no-progress"]) == 0
    assert (path.stat().st_mtime_ns, path.read_text()) == before
    assert "chattering: reproduced" in capsys.readouterr().out


def _leaves(value):
    if isinstance(value, dict):
        for v in value.values():
            yield from _leaves(v)
    elif isinstance(value, list):
        for v in value:
            yield from _leaves(v)
    else:
        yield value


def test_cli_errors(capsys, tmp_path):
    assert main(["reproduce", "--out", str(tmp_path)]) == 2
    assert "name the studies" in capsys.readouterr().err
    assert main(["reproduce", "nope", "--out", str(tmp_path)]) == 2
    assert main(["reproduce", "--list"]) == 0
    assert "c5-oc2-II" in capsys.readouterr().out


def test_non_finite_readings_are_written_as_null(tmp_path):
    """A CCT bracket open at the top (t_unstable = inf) must not break result.json."""
    from synergrid.studies.reproduce.result import StudyResult, normalise, write_result

    out = StudyResult("x", claims=[{"id": "x-cct", "claim": "c", "dissertation": None,
                                    "ours": ">= 1000 ms", "verdict": "new result",
                                    "reason": "r",
                                    "readings": {"t_unstable_s": float("inf"), "dt_s": 1e-3}}])
    result = normalise("x", "X", "beyond", out, quick=True, seconds=0.0)
    path = write_result(result, tmp_path)
    assert json.loads(path.read_text())["claims"][0]["readings"] == \
        {"t_unstable_s": None, "dt_s": 1e-3}
