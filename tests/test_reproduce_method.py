"""``synergrid reproduce --method/--rtol/--dt``: the integrator a study runs, and the one
its result records (issue 18).

The integrator imposed on a study reaches every run that takes a study's default one
(:func:`synergrid.tuning.objective.chosen`); the runs are watched at
:func:`synergrid.simulate.simulate` itself, so the test fails if a study records one
integrator and runs another.
"""

from __future__ import annotations

import pytest

import synergrid.simulate
from synergrid.cli import main
from synergrid.studies.reproduce import read_result
from synergrid.tuning.errors import TuningError
from synergrid.tuning.objective import (DT, METHOD, Integrator, SimulationObjective, chosen,
                                        integrator)


@pytest.fixture
def watched(monkeypatch):
    """Every call of synergrid.simulate.simulate: (method, rtol, the scenario's step)."""
    calls = []
    real = synergrid.simulate.simulate

    def spy(system, scenario=None, **kw):
        calls.append((kw.get("method", "pst"), kw.get("rtol"), scenario.dt))
        return real(system, scenario, **kw)

    monkeypatch.setattr(synergrid.simulate, "simulate", spy)
    return calls


def test_the_method_reaches_every_run_and_is_what_the_result_records(tmp_path, watched,
                                                                     capsys):
    """c3-9bus (quick) with rk4 at 1 ms, twice the default step: every run of the study
    is rk4 at 1 ms, result.json records it as asked for and as run, the description and
    the CLI's line name it, and the Js differ from the default step's (so the option is
    not ignored)."""
    out = tmp_path / "out"
    assert main(["reproduce", "c3-9bus", "--quick", "--method", "rk4", "--dt", "1e-3",
                 "--out", str(out), "--no-progress"]) == 0
    assert "[rk4 at 0.001 s]" in capsys.readouterr().out
    assert watched and set(watched) == {("rk4", None, 1e-3)}
    r = read_result(out / "c3-9bus" / "result.json")
    assert r.integrator["requested"] == {"method": "rk4", "rtol": None, "dt": 1e-3}
    assert [(u["method"], u["dt"], u["rtol"]) for u in r.integrator["ran"]] == \
        [("rk4", 1e-3, None)]
    assert "rk4 at 0.001 s" in r.scenario and f"at {DT:g} s" not in r.scenario

    watched.clear()
    assert main(["reproduce", "c3-9bus", "--quick", "--out", str(tmp_path / "default"),
                 "--no-progress"]) == 0
    assert set(watched) == {(METHOD, None, DT)}
    d = read_result(tmp_path / "default" / "c3-9bus" / "result.json")
    assert d.integrator == {"requested": None,
                            "ran": [{**Integrator(METHOD, DT).as_dict(),
                                     "text": Integrator(METHOD, DT).describe()}]}
    assert [c["ours"] for c in r.claims] != [c["ours"] for c in d.claims]


@pytest.mark.slow
def test_radau_with_its_tolerance_reaches_every_run(tmp_path, watched):
    """The same with --method radau --rtol 1e-5: radau at the rows of the objective."""
    out = tmp_path / "out"
    assert main(["reproduce", "c3-9bus", "--quick", "--method", "radau", "--rtol", "1e-5",
                 "--out", str(out), "--no-progress"]) == 0
    assert watched and set(watched) == {("radau", 1e-5, DT)}
    r = read_result(out / "c3-9bus" / "result.json")
    assert [(u["method"], u["dt"], u["rtol"]) for u in r.integrator["ran"]] == \
        [("radau", DT, 1e-5)]
    assert f"radau (rtol 1e-05), rows every {DT:g} s" in r.scenario


def test_resume_reruns_a_study_run_with_another_integrator(tmp_path, capsys):
    """--resume keeps a completed study only if it ran with the integrator asked for."""
    out = tmp_path / "out"
    assert main(["reproduce", "toy", "--quick", "--method", "rk4", "--out", str(out),
                 "--no-progress"]) == 0
    path = out / "toy" / "result.json"
    before = path.read_text()
    assert main(["reproduce", "toy", "--quick", "--method", "rk4", "--resume", "--out",
                 str(out), "--no-progress"]) == 0
    assert path.read_text() == before
    assert main(["reproduce", "toy", "--quick", "--resume", "--out", str(out),
                 "--no-progress"]) == 0
    assert read_result(path).integrator["requested"] is None
    # the toy examples integrate their own plants (docs/theory.md §4.3): nothing to record
    assert read_result(path).integrator["ran"] == []


@pytest.mark.parametrize("argv, message", [
    (["--rtol", "1e-5"], "--rtol and --dt go with --method"),
    (["--dt", "1e-3"], "--rtol and --dt go with --method"),
    (["--method", "rk4", "--rtol", "1e-5"], "--rtol must be > 0, and is an option of "
                                            "--method radau"),
    (["--method", "radau", "--rtol", "-1"], "--rtol must be > 0"),
    (["--method", "rk4", "--dt", "0"], "--dt must be > 0")])
def test_bad_integrator_options_are_one_line_errors(tmp_path, capsys, argv, message):
    assert main(["reproduce", "toy", "--out", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "toy").exists()


def test_chosen_imposes_records_and_keeps_a_searchs_own():
    assert chosen() == Integrator(METHOD, DT)
    with integrator("radau", rtol=1e-5) as used:
        assert chosen() == Integrator("radau", DT, 1e-5)
        assert chosen("rk4", None, rows=0.01) == Integrator("radau", 0.01, 1e-5)
        assert chosen("rk4", 2e-4, own=True) == Integrator("rk4", 2e-4)
        assert chosen() == Integrator("radau", DT, 1e-5)        # recorded once
    assert used == [Integrator("radau", DT, 1e-5), Integrator("radau", 0.01, 1e-5),
                    Integrator("rk4", 2e-4)]
    with integrator("rk4") as used:
        assert chosen("radau", 5e-4, explicit_dt=5e-5) == Integrator("rk4", 5e-5)
        assert chosen("radau", 5e-4) == Integrator("rk4", 5e-4)
    with integrator("heun", dt=1e-4):
        assert chosen("radau", 5e-4, explicit_dt=5e-5) == Integrator("heun", 1e-4)
    with integrator() as used:                                 # records only
        assert chosen("radau", 5e-4) == Integrator("radau", 5e-4)
    assert used == [Integrator("radau", 5e-4)]
    assert chosen() == Integrator(METHOD, DT)                   # nothing left imposed
    with pytest.raises(TuningError, match="unknown method"):
        with integrator("euler"):
            pass


def test_an_objective_takes_the_imposed_integrator_unless_it_names_one():
    from synergrid import cases
    from synergrid.simulate import Scenario
    from synergrid.tuning.objective import ParameterSpace

    case = cases.load("smib")
    space = ParameterSpace({"exc_con.KA[1]": (10.0, 20.0)})
    sc = Scenario(t_end=1.0, dt=0.01)
    with integrator("radau", rtol=1e-5):
        o = SimulationObjective(case, sc, space)
        assert (o.method, o.rtol, o.scenario.dt) == ("radau", 1e-5, DT)
        own = SimulationObjective(case, sc, space, method="rk4", dt=2e-4)
        assert (own.method, own.rtol, own.scenario.dt) == ("rk4", None, 2e-4)
        keep = SimulationObjective(case, sc, space, dt=None)
        assert (keep.method, keep.scenario.dt) == ("radau", 0.01)
    o = SimulationObjective(case, sc, space)
    assert (o.method, o.rtol, o.scenario.dt) == (METHOD, None, DT)


def test_the_chapter5_runs_and_ccts_take_the_imposed_integrator():
    """Chapter 5's runs under an explicit method run at the synergetic step (radau's rows
    are not a step an explicit method follows the loop at); the CCT searches under radau
    record rows MAX_DT apart."""
    from synergrid.analysis.cct import MAX_DT
    from synergrid.studies import rl_supervisor, robust, smallsignal
    from synergrid.studies.demo import SYNERGETIC_DT

    assert rl_supervisor._integrator() == Integrator(rl_supervisor.METHOD, rl_supervisor.STEP)
    with integrator("rk4"):
        assert rl_supervisor._integrator() == Integrator("rk4", SYNERGETIC_DT)
        assert smallsignal.cct_integrator() == Integrator("rk4", None)
        assert robust.cct_integrator() == Integrator("rk4", DT)
        assert "rk4 at 5e-05 s" in rl_supervisor.describe("oc1").scenario
    with integrator("radau"):
        assert smallsignal.cct_integrator() == Integrator("radau", MAX_DT)
        assert robust.cct_integrator() == Integrator("radau", MAX_DT)
        assert "radau (rtol 1e-06), rows every 0.01 s" in smallsignal.describe("smib").scenario


@pytest.mark.slow
def test_a_cct_search_under_radau_brackets_the_explicit_searchs_cct():
    """critical_clearing_time(method="radau"): the SMIB's bracket at 10 ms is that of rk4
    at its automatic step (both 103.1-112.5 ms when measured), rows 10 ms apart."""
    from synergrid import cases
    from synergrid.analysis.cct import MAX_DT, critical_clearing_time

    found = {m: critical_clearing_time(cases.load("smib"), ["2-3@2"], tol=1e-2, t_max=0.6,
                                       method=m, progress=False) for m in ("rk4", "radau")}
    rk4, radau = (found[m].faults[0] for m in ("rk4", "radau"))
    assert found["radau"].dt == MAX_DT and found["radau"].method == "radau"
    assert rk4.t_unstable < 1.0 and abs(radau.cct - rk4.cct) < 1e-2
    assert radau.t_stable < rk4.t_unstable and rk4.t_stable < radau.t_unstable
