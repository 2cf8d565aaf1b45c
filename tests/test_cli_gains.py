"""``--gains FILE`` of ``synergrid simulate`` / ``synergrid demo`` and the SVC damping
controllers of ``synergrid tune``: a gains file alone rebuilds the tuned configuration."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from synergrid import cases
from synergrid.analysis import ise
from synergrid.cli import main
from synergrid.cli.simulate import tuned_configuration
from synergrid.control import (SMIBSVC, SVCDampingController, SynergeticExciterController,
                               TieLinePower)
from synergrid.dynamics import build
from synergrid.simulate import load_scenario, simulate
from synergrid.tuning import objective
from synergrid.tuning.objective import load_gains

SCENARIOS = Path(__file__).resolve().parents[1] / "examples" / "scenarios"
SMIB_SVC = str(SCENARIOS / "smib_svc.toml")
SMIB = str(SCENARIOS / "smib.toml")
T_END = 1.0
#: Table 4.1: X2 = x_L1 || x_L2 (docs/theory.md §3.1).
X2 = 0.93 * 0.5 / 1.43
#: Table 4.2, column 4: the coordinated synergetic + SVC gains (docs/theory.md §9.2).
START = {"syn1.alpha": 13.5, "syn1.K": 0.75, "syn1.kc": 3.5, "syn1.gamma1": 7.9677,
         "syn1.gamma2": 8.4808, "svcd2.KS": 3.3564, "svcd2.Tws": 9.9978, "svcd2.T1": 0.7009,
         "svcd2.T2": 7.009}


def write(path: Path, table: str, values: dict) -> Path:
    path.write_text(f"[{table}]\n" + "".join(f'"{k}" = {v!r}\n' for k, v in values.items()))
    return path


@pytest.fixture(scope="module")
def coordinated(tmp_path_factory):
    """A tiny coordinated tuning of syn1 (SMIB+SVC form) + svcd2 on smib_svc (alpha and
    K_S tuned)."""
    tmp = tmp_path_factory.mktemp("coord")
    start = write(tmp / "start.toml", "params", START)
    bounds = write(tmp / "bounds.toml", "bounds", {"syn.alpha": [5.0, 30.0],
                                                   "svcd.KS": [0.5, 20.0]})
    out = tmp / "out"
    assert main(["tune", "smib_svc", "--controllers", "syn1,svcd2", "--svc-signal",
                 "2=line:2-3-2", "--smib-svc", "0.5", repr(X2), "2", "--bounds", str(bounds),
                 "--start", str(start),
                 "--without-pss", "--variant", "B", "--model", "one_axis", "--scenario",
                 SMIB_SVC, "--t-end", str(T_END), "--particles", "3", "--iters", "2",
                 "--out", str(out), "--no-plot"]) == 0
    return out


def test_tune_attaches_the_svc_damping_controller_by_name(coordinated):
    meta = json.loads((coordinated / "gains.json").read_text())
    assert meta["tuning"]["svc_signals"] == ["2=line:2-3-2"]
    assert meta["tuning"]["J"] <= meta["tuning"]["J_start"]
    # tuned values inside their bounds; the untuned gains are the starting values
    assert 0.5 <= meta["params"]["svcd2.KS"] <= 20.0
    assert meta["params"]["svcd2.T2"] == START["svcd2.T2"]


def test_the_gains_file_alone_rebuilds_the_tuned_run(coordinated):
    """Controllers built by hand from the file's numbers (not by synergrid.tuning.devices)
    give exactly the J the tuning reported."""
    meta = json.loads((coordinated / "gains.json").read_text())
    g = meta["params"]
    case = cases.load("smib_svc")
    del case.tables["pss_con"]
    by_hand = (SynergeticExciterController(machine=1, variant="B", output="B",
                                           svc=SMIBSVC(X1=0.5, X2=X2, bus=2),
                                           alpha=g["syn1.alpha"], K=g["syn1.K"],
                                           kc=g["syn1.kc"], gamma1=g["syn1.gamma1"],
                                           gamma2=g["syn1.gamma2"]),
               SVCDampingController(svc_bus=2, KS=g["svcd2.KS"], Tws=g["svcd2.Tws"],
                                    T1=g["svcd2.T1"], T2=g["svcd2.T2"],
                                    signal=TieLinePower(2, 3, 2)))
    sc = load_scenario(SMIB_SVC).until(T_END)
    r = simulate(build(case, models={1: "one_axis"}, controllers=by_hand), sc,
                 method=objective.METHOD, dt=objective.DT)
    assert ise(r, t_final=T_END)[0] == pytest.approx(meta["tuning"]["J"], rel=1e-12)
    rebuilt, params, model, bare = tuned_configuration(cases.load("smib_svc"),
                                                       str(coordinated / "gains.toml"))
    assert rebuilt == by_hand and params is None and model == "one_axis" and bare


def test_simulate_gains_runs_the_tuned_configuration(coordinated, tmp_path, capsys):
    csv_gains, csv_plain = tmp_path / "g.csv", tmp_path / "p.csv"
    args = ["simulate", "smib_svc", "--scenario", SMIB_SVC, "--t-end", str(T_END)]
    assert main(args + ["--gains", str(coordinated / "gains.toml"), "--csv", str(csv_gains)]) == 0
    assert "SVCDampingController svcd2" in capsys.readouterr().out
    assert main(args + ["--csv", str(csv_plain)]) == 0
    tuned = np.genfromtxt(csv_gains, delimiter=",", names=True)
    plain = np.genfromtxt(csv_plain, delimiter=",", names=True)
    meta = json.loads((coordinated / "gains.json").read_text())
    rebuilt, _, _, _ = tuned_configuration(cases.load("smib_svc"),
                                           str(coordinated / "gains.toml"))
    case = cases.load("smib_svc")
    del case.tables["pss_con"]
    r = simulate(build(case, models={1: "one_axis"}, controllers=rebuilt),
                 load_scenario(SMIB_SVC).until(T_END))
    assert np.allclose(tuned["delta_1"], r.delta[:, 0, 0], rtol=0, atol=1e-9)
    assert not np.allclose(tuned["delta_1"], plain["delta_1"], atol=1e-3)
    assert meta["tuning"]["without_pss"] is True


def assert_gains_route_equals_params_route(case, out, tmp_path):
    """``simulate --gains`` of the tuned file equals ``simulate(params=load_gains(...))``
    over 1 s of the SMIB scenario, and differs from the untuned case."""
    sc = load_scenario(SMIB).until(1.0)
    ref = simulate(case, sc, params=load_gains(out / "gains.toml", case))
    csv_path = tmp_path / "t.csv"
    assert main(["simulate", "smib", "--scenario", SMIB, "--t-end", "1", "--gains",
                 str(out / "gains.toml"), "--csv", str(csv_path)]) == 0
    got = np.genfromtxt(csv_path, delimiter=",", names=True)
    assert np.allclose(got["delta_1"], ref.delta[:, 0, 0], rtol=0, atol=1e-9)
    assert not np.allclose(got["delta_1"], simulate(case, sc).delta[:, 0, 0], atol=1e-6)


def test_a_pss_gains_file_equals_the_params_route(tmp_path):
    """Tuned case-PSS gains: simulate --gains (the PSS rows as LeadLagPSS controllers) and
    simulate(params=load_gains(...)) on the case's own pss_con are the same run."""
    out = tmp_path / "pss"
    assert main(["tune", "smib", "--controllers", "pss1", "--scenario", SMIB, "--t-end", "1",
                 "--particles", "3", "--iters", "2", "--out", str(out), "--no-plot"]) == 0
    case = cases.load("smib")
    assert_gains_route_equals_params_route(case, out, tmp_path)


def test_a_pss_con_row_gains_file_keeps_the_case_table(tmp_path):
    """Row names (tune without --controllers) tune the case's pss_con in place: simulate
    --gains equals simulate(params=load_gains(...))."""
    bounds = write(tmp_path / "b.toml", "bounds", {"pss_con.K[1]": [1.0, 40.0]})
    out = tmp_path / "rows"
    assert main(["tune", "smib", "--bounds", str(bounds), "--scenario", SMIB, "--t-end", "1",
                 "--particles", "3", "--iters", "2", "--out", str(out), "--no-plot"]) == 0
    case = cases.load("smib")
    controllers, params, _, bare = tuned_configuration(case, str(out / "gains.toml"))
    assert controllers == () and not bare and set(params) == {"pss_con.K"}
    assert_gains_route_equals_params_route(case, out, tmp_path)


def test_demo_gains_adds_the_tuned_controllers(tmp_path):
    from synergrid.cli.demo import tuned_run
    from synergrid.studies.demo import CHAPTER5_GAINS, SYNERGETIC_DT

    path = write(tmp_path / "g.toml", "params", {f"syn{m}.{k}": v for m, g in
                                                 CHAPTER5_GAINS.items() for k, v in g.items()})
    run = tuned_run(str(path))
    assert run.dt == SYNERGETIC_DT and not run.with_pss
    assert run.controllers == tuple(SynergeticExciterController(machine=m, **g)
                                    for m, g in CHAPTER5_GAINS.items())


@pytest.mark.slow
def test_demo_cli_with_gains(tmp_path, capsys):
    from synergrid.studies.demo import CHAPTER5_GAINS

    path = write(tmp_path / "g.toml", "params", {f"syn{m}.{k}": v for m, g in
                                                 CHAPTER5_GAINS.items() for k, v in g.items()})
    assert main(["demo", "--out", str(tmp_path / "d"), "--no-figures", "--gains",
                 str(path)]) == 0
    assert "tuned (g.toml)" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["simulate", "smib", "--gains", "nope.toml"], "cannot read nope.toml"),
    (["tune", "smib_svc", "--controllers", "svcd2", "--scenario", SMIB_SVC],
     "svcd2: give its input signal"),
    (["tune", "smib_svc", "--controllers", "svcd2", "--svc-signal", "2=line:2",
      "--scenario", SMIB_SVC], "expected line:FROM-TO[-CIRCUIT]"),
    (["tune", "smib_svc", "--controllers", "svcd2", "--svc-signal", "line:2-3",
      "--scenario", SMIB_SVC], "expected BUS=SIGNAL"),
])
def test_bad_input_exits_2_with_a_message(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_bad_gains_files_exit_2(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path / "svc.toml", "params", {"svcd2.KS": 1.0, "svcd2.Tws": 1.0,
                                            "svcd2.T1": 0.1, "svcd2.T2": 0.2})
    assert main(["simulate", "smib_svc", "--gains", "svc.toml"]) == 2
    assert "svcd2: give its input signal" in capsys.readouterr().err
    write(tmp_path / "bad.toml", "params", {"syn1.alpha": 10.0, "syn1.beta": 1.0})
    assert main(["simulate", "smib", "--gains", "bad.toml"]) == 2
    assert "syn1: no parameter beta" in capsys.readouterr().err
    write(tmp_path / "case.toml", "params", {"exc_con.KA": 100.0})
    assert main(["demo", "--no-figures", "--out", "d", "--gains", "case.toml"]) == 2
    assert "exc_con.KA are case parameters" in capsys.readouterr().err
