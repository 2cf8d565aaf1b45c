"""Chapter-4 studies: the Table 4.2 controllers, the generation levels, the two-area SVC."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from synergrid.network import powerflow
from synergrid.studies import svc_coordination as c4
from synergrid.studies import comparison as C


def test_smib_reactances_are_table_4_1():
    """docs/theory.md §3.1: X2 = 0.32517, x'_ds(B = 0) = X1 + X2 = 0.82517."""
    assert c4.X2 == pytest.approx(0.32517, abs=5e-6)
    assert c4.X1 + c4.X2 == pytest.approx(0.82517, abs=5e-6)


def test_configurations_are_the_columns_of_table_4_2():
    cfg = c4.smib_configurations()
    (svc,) = cfg["svc"].controllers
    assert (svc.KS, svc.Tws, svc.T1, svc.T2, svc.svc_bus) == (80.1749, 6.4087, 0.1687, 0.4753, 2)
    (syn,) = cfg["syn"].controllers
    assert (syn.alpha, syn.K, syn.kc, syn.gamma1, syn.variant, syn.svc) == (
        10.3131, 0.228, 1.0, 0.0, "B", None)
    syn4, svc4 = cfg["coordinated"].controllers
    assert (syn4.alpha, syn4.K, syn4.kc, syn4.gamma1, syn4.gamma2) == (13.5, 0.75, 3.5, 7.9677,
                                                                       8.4808)
    assert syn4.svc.bus == 2 and syn4.variant == "B"
    assert (svc4.KS, svc4.Tws, svc4.T1, svc4.T2) == (3.3564, 9.9978, 0.7009, 7.009)
    # docs/theory.md §9.2: in both coordinated cases T2 = 10 T1
    assert svc4.T2 == pytest.approx(10 * svc4.T1)
    assert cfg["pss"].pss and not cfg["coordinated"].pss


def test_two_area_coordinated_gains_and_the_tie_line_input():
    cfg = c4.tas_configurations()
    *syn, damping = cfg["coordinated"].controllers
    assert [(c.machine, c.alpha, c.K) for c in syn] == [(2, 30.2376, 1.5801), (3, 29.2058, 1.2720)]
    assert damping.svc_bus == 101 and (damping.signal.from_bus, damping.signal.to_bus) == (3, 101)
    assert cfg["syn"].case.name == "kundur" and not cfg["syn"].case.has("shc_con")


@pytest.mark.parametrize("level", c4.LEVELS)
def test_generation_levels_resolve_the_load_flow(level):
    """The SMIB closed form (docs/cases.md): one source behind X = 0.2 + 0.93 || 0.5 with
    V = 1 at both ends gives sin(theta1) = P X."""
    case = c4.generation_case(level)
    op = powerflow(case)
    X = 0.2 + 0.93 * 0.5 / 1.43
    k = int(np.flatnonzero(case.bus.number == 1)[0])
    assert op.Pg[k] == pytest.approx(level, abs=1e-9)
    assert np.sin(op.theta[k] - op.theta[2]) == pytest.approx(level * X, abs=1e-8)


def test_pgen_study_quick(tmp_path):
    res = c4.run("c4-smib-pgen", out_dir=tmp_path, quick=True, progress=False)
    assert [c["id"] for c in res.claims] == [f"c4-smib-pgen.{p}" for p in C.PLANTS]
    for claim in res.claims:
        assert claim["verdict"] in ("reproduced", "differs")
        assert all(f"P = {p:g}" in claim["ours"] for p in c4.LEVELS)
    rows = list(csv.DictReader((tmp_path / "J.csv").open()))
    # every level under the default controller reading, then under each other one
    # (synergrid.studies.readings.VARIANTS: the runs of the claims' "under")
    from synergrid.studies.readings import VARIANTS

    tags = [""] + [f" {v.tag}" for v in VARIANTS[1:]]
    assert [r["run"] for r in rows] == [f"P = {p:g}{t}" for p in c4.LEVELS
                                        for t in tags] * len(C.PLANTS)
    # the initial electrical power of each run is its generation level (the load flow
    # was solved again for it): the traces of Fig 4.6 start there
    traces = list(csv.DictReader((tmp_path / "traces.csv").open()))
    first = {}
    for row in traces:
        if row["figure"].startswith("Fig 4.6"):
            first.setdefault((row["figure"], row["trace"]), float(row["value"]))
    assert len(first) == len(c4.LEVELS) * len(C.PLANTS)
    assert all(v == pytest.approx(float(trace[4:]), abs=1e-6) for (_, trace), v in first.items())
    assert {p.stem for p in res.figures} == {f"fig4_{n}_{p.replace('-', '_')}"
                                            for n in (6, 7, 8) for p in C.PLANTS}


@pytest.mark.slow
@pytest.mark.parametrize("study, figures", [("c4-smib-fault", 2), ("c4-tas-svc", 5)])
def test_study_writes_its_figures_tables_and_claims(study, figures, tmp_path):
    res = c4.run(study, out_dir=tmp_path, quick=True, progress=False)
    assert [c["id"] for c in res.claims] == [f"{study}.{p}" for p in C.PLANTS]
    assert all(c["verdict"] in ("reproduced", "differs") for c in res.claims)
    assert len(res.figures) == 2 * figures * len(C.PLANTS)
    assert all(p.exists() and p.stat().st_size > 1000 for p in res.figures)


def test_an_unwritable_output_folder_is_a_clear_error(tmp_path):
    from synergrid.errors import SynergridError

    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(SynergridError, match="cannot write"):
        C.write_csv(blocker / "J.csv", [{"a": 1.0}])
    fig_dir = blocker / "figs"
    from synergrid.studies.figures import new_figure, save_both

    with pytest.raises(SynergridError):
        save_both(new_figure(1, "t"), fig_dir / "x")


def test_a_study_scores_a_gain_set_as_the_tuning_does():
    """run_configuration's J is the SimulationObjective's own J of the same rows (what PSO
    minimises), so a study and a tuning run never disagree on a gain set."""
    from synergrid import cases
    from synergrid.studies.two_area import scenario
    from synergrid.tuning.objective import ParameterSpace

    case = cases.load("smib_svc")
    sc = scenario("smib_svc").until(1.0)
    config = c4.smib_configurations()["coordinated"]
    space = ParameterSpace({"syn1.alpha": (5.0, 30.0), "svcd2.KS": (0.5, 20.0)})
    X = np.array([[13.5, 3.3564], [20.0, 10.0]])
    models = C.one_axis(case)
    run = C.run_configuration(case, sc, config, models=models, space=space, X=X,
                              options={"svc_bus": 2})
    objective = C.objective_for(case, sc, config, models=models, space=space,
                                options={"svc_bus": 2})
    assert np.array_equal(run.J, objective(X))
    assert run.J[0] != run.J[1]
