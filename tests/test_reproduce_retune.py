"""``reproduce --retune``: the PSO re-tunes a study's gains on the study's own objective and
the comparison runs with them.

The checks are properties, not stored numbers: the tuned gains lie in the docs/theory.md §6
ranges and differ from the seed's; the PSO's global best never worsens from the swarm's
starting point (appendix E keeps a best only on a strictly better fitness); the J the
comparison reports for the retuned configuration is the J the PSO found for it (so the
tuning objective is the comparison's, and the gains reached the study); the seed's J the
retune reports is the comparison's J of the seed configuration; a retune interrupted
after an iteration and resumed ends with the gains of the uninterrupted run.  The
default-suite checks use c4-smib-pgen (the coordinated synergetic + SVC pair: 9 gains, 8
short SMIB runs) with a 3-particle swarm; the quick budget through the CLI is a slow
check.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from study_stub import register

from synergrid.cli import main
from synergrid.errors import SynergridError
from synergrid.studies.reproduce import get, read_result, reproduce, write_report
from synergrid.studies.reproduce.retune import (BUDGET_FULL, BUDGET_QUICK, Target, apply_gains,
                                                retune, with_gains)

STUDY = "c4-smib-pgen"
#: A swarm small enough for the default suite: 3 particles, 2 iterations.
SMALL = (3, 2)


@pytest.fixture(scope="module")
def retuned(tmp_path_factory):
    out = tmp_path_factory.mktemp("retune")
    r = reproduce(STUDY, out_dir=out, retune=True, budget=SMALL, progress=False)
    return out, r


def test_the_tuned_gains_lie_in_their_ranges_and_differ_from_the_seed(retuned):
    out, r = retuned
    assert r.retuned["status"] == "retuned"
    rows = r.retuned["gains"]
    assert {g["parameter"] for g in rows} == {f"syn1.{p}" for p in
                                             ("alpha", "K", "kc", "gamma1", "gamma2")} | \
        {f"svcd2.{p}" for p in ("KS", "Tws", "T1", "T2")}
    for g in rows:
        assert g["min"] <= g["retuned"] <= g["max"], g
    assert any(not np.isclose(g["retuned"], g["seed"]) for g in rows)
    with open(out / STUDY / "retuned_gains.csv") as fh:
        table = list(csv.DictReader(fh))
    assert [t["parameter"] for t in table] == [g["parameter"] for g in rows]
    assert [float(t["retuned"]) for t in table] == pytest.approx([g["retuned"] for g in rows],
                                                                 rel=1e-7)
    assert [float(t["seed"]) for t in table] == pytest.approx([g["seed"] for g in rows],
                                                              rel=1e-7)
    assert "retuned_gains.csv" in r.tables


def test_the_global_best_never_worsens_and_the_comparison_uses_the_tuned_gains(retuned):
    out, r = retuned
    (target,) = r.retuned["targets"]
    assert target["configuration"] == "coordinated"
    assert target["J_tuned"] <= target["J_start"]
    assert target["iterations"] == SMALL[1] and target["evaluations"] == SMALL[0] * SMALL[1]
    # the level P = 0.9 is the case's own operating point, the one the gains were tuned on
    with open(out / STUDY / "J.csv") as fh:
        rows = {(row["plant"], row["run"]): float(row["J"]) for row in csv.DictReader(fh)}
    assert rows[("one-axis", "P = 0.9")] == pytest.approx(target["J_tuned"], rel=1e-5)


def test_the_seed_j_of_the_retune_is_the_comparisons_seed_j(retuned):
    from synergrid import cases
    from synergrid.studies import svc_coordination
    from synergrid.studies import comparison as C

    _, r = retuned
    (target,) = r.retuned["targets"]
    case = cases.load("smib_svc")
    run = C.run_configuration(case, svc_coordination._scenario("smib_svc"),
                              svc_coordination.smib_configurations()["coordinated"],
                              models=C.one_axis(case, "one_axis"), options={"svc_bus": 2})
    assert target["J_seed"] == pytest.approx(float(run.J[0]), rel=1e-9)


def test_result_json_and_the_report_say_retuned(retuned):
    out, r = retuned
    data = json.loads((out / STUDY / "result.json").read_text())
    assert data["retuned"]["status"] == "retuned"
    assert data["retuned"]["budget"]["particles"] == SMALL[0]
    assert "retuned by the PSO" in data["controllers"]
    md, html = write_report(out)
    text = md.read_text()
    front = text.split("## Claims", 1)[1].split("## Readings matrix", 1)[0]   # front table
    rows = [line for line in front.splitlines() if line.startswith(f"| [{STUDY}](#")]
    assert rows and all(line.rstrip().endswith("| retuned |") for line in rows)
    assert "Gains: retuned by the PSO (3 particles x 2 iterations" in text
    assert "svcd2.KS" in text and "svcd2.KS" in html.read_text()


def test_a_study_without_tuned_gains_ignores_the_flag_and_says_so(tmp_path, monkeypatch, capsys):
    register(tmp_path, monkeypatch, "plain",
             "from synergrid.studies.reproduce.result import StudyResult, claim\n"
             "def run(*, out_dir, quick, progress):\n"
             "    return StudyResult('plain', claims=[claim('x', 'c', 1.0, 1.0, 'reproduced', "
             "'r', [])])\n")
    out = tmp_path / "out"
    assert main(["reproduce", "plain", "--retune", "--out", str(out), "--no-progress"]) == 0
    assert "--retune ignored" in capsys.readouterr().out
    r = read_result(out / "plain" / "result.json")
    assert r.retuned == {"status": "ignored",
                         "reason": "--retune ignored: it compares no tuned gains"}
    from synergrid.studies.reproduce.report import blocks, to_markdown

    text = to_markdown(blocks([r]))
    assert "| [plain](#study-plain) | c | 1 | 1 | reproduced | seed (--retune ignored) |" in text
    assert "Gains: --retune ignored: it compares no tuned gains." in text


def test_every_study_with_tuned_gains_declares_them_and_the_rest_say_why_not():
    declared = {"c3-smib", "c3-9bus", "c3-tas-I", "c3-tas-II", "c3-50m", "c4-smib-fault",
                "c4-smib-pgen", "c4-tas-svc"}
    from synergrid.studies.reproduce import STUDIES

    for study in STUDIES:
        decl = study.declaration()
        assert (decl is not None) == (study.name in declared), study.name
        if decl is None:
            assert study.no_retune
    pss = get("c3-50m").declaration().targets[1]
    assert pss.ties["pss1.T3"] == "pss1.T1" and pss.ties["pss6.T4"] == "pss6.T2"


def test_a_killed_retune_resumes_to_the_same_gains(tmp_path, monkeypatch):
    """Killed after the checkpoint of iteration 2 (the write of iteration 3 fails as a
    SIGKILL would stop it), resumed with resume=True: the gains of the uninterrupted run."""
    from synergrid.tuning import checkpoint

    decl = get(STUDY).declaration()
    budget = (3, 3)
    whole = retune(decl, tmp_path / "whole", budget=budget, progress=False)

    write = checkpoint.write_state
    calls = {"n": 0}

    class Killed(Exception):
        pass

    def dies_after_two(directory, state):
        calls["n"] += 1
        if calls["n"] > 2:
            raise Killed
        return write(directory, state)

    monkeypatch.setattr(checkpoint, "write_state", dies_after_two)
    with pytest.raises(Killed):
        retune(decl, tmp_path / "killed", budget=budget, progress=False)
    monkeypatch.setattr(checkpoint, "write_state", write)
    saved = checkpoint.read_state(tmp_path / "killed" / "retune" / "coordinated")
    assert saved["state"]["t"] == 2
    again = retune(decl, tmp_path / "killed", budget=budget, resume=True, progress=False)
    assert again.gains == whole.gains
    assert again.targets[0]["J_tuned"] == whole.targets[0]["J_tuned"]


def test_gains_for_an_unknown_configuration_or_device_are_clear_errors():
    from synergrid.studies import svc_coordination

    configs = svc_coordination.smib_configurations()
    with pytest.raises(SynergridError, match="'nope', a configuration the study does not"):
        with_gains(configs, {"nope": {"syn1.alpha": 2.0}})
    with pytest.raises(SynergridError, match="syn7, which the configuration does not have"):
        apply_gains(configs["coordinated"].controllers, {"syn7.alpha": 2.0})
    tuned = with_gains(configs, {"svc": {"svcd2.KS": 5.0}})
    assert tuned["svc"].controllers[0].KS == 5.0 and configs["svc"].controllers[0].KS != 5.0
    assert tuned["svc"].label == configs["svc"].label + " (retuned)"
    assert tuned["syn"] == configs["syn"]
    from synergrid.studies.reproduce.retune import Retuning, space_for

    with pytest.raises(SynergridError, match="pss1 is not a tunable controller"):
        space_for(Target("svc", ("pss1",)), configs["svc"])
    assert isinstance(get(STUDY).declaration(), Retuning)


def test_the_budgets_are_the_dissertations_and_the_quick_one():
    from synergrid.tuning.pso import PARTICLES, TMAX

    assert BUDGET_FULL == (PARTICLES, TMAX) == (20, 50)
    assert BUDGET_QUICK == (6, 5)


@pytest.mark.slow
def test_quick_retune_of_the_coordinated_design_through_the_cli(tmp_path, capsys):
    """c4-smib-fault --retune --quick: the SVC damping, synergetic and coordinated designs
    at the quick budget through the CLI; every global best at most its starting point."""
    out = tmp_path / "out"
    assert main(["reproduce", "c4-smib-fault", "--retune", "--quick", "--out", str(out),
                 "--no-progress"]) == 0
    assert "[retuned gains]" in capsys.readouterr().out
    r = read_result(out / "c4-smib-fault" / "result.json")
    assert [t["configuration"] for t in r.retuned["targets"]] == ["svc", "syn", "coordinated"]
    for t in r.retuned["targets"]:
        assert t["J_tuned"] <= t["J_start"]
        assert t["evaluations"] == BUDGET_QUICK[0] * t["iterations"]
