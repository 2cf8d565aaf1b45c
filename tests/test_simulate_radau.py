"""The stiff-stable, error-controlled method ``radau`` (Radau IIA of order 5,
docs/theory.md section 12).

Against closed forms: the order by step halving and L-stability on linear systems
(matrix exponentials).  Against the explicit engine at a step where it has converged
(rk4 at 5e-5 s): trajectories across events and through exciter limits, the J of the
dissertation's studies.  And the interfaces: per-element steps in a batch, statistics,
resume, bad options.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.linalg import expm

from synergrid import cases
from synergrid.dynamics import build
from synergrid.errors import SimulationError
from synergrid.engine import radau
from synergrid.simulate import Scenario, Simulation, load_scenario, simulate
from synergrid.studies.demo import scenario_path


@pytest.fixture(scope="module")
def smib():
    return build(cases.load("smib"))


def _oscillator(n: int) -> np.ndarray:
    """Decaying 2 x 2 rotations on the diagonal (eigenvalues -0.5 +- 2j), -1 for an odd last."""
    A = np.zeros((n, n))
    for k in range(0, n - 1, 2):
        A[k:k + 2, k:k + 2] = [[-0.5, 2.0], [-2.0, -0.5]]
    if n % 2:
        A[-1, -1] = -1.0
    return A


def test_tableau_is_radau_iia_and_its_transformation(smib):
    """Row sums are the nodes, the last row the weights (stiffly accurate), and T
    block-diagonalises A^-1 into the real and the complex eigenvalue (eq. 12.5)."""
    tableau, c = radau.A_RADAU, radau.C
    weights = tableau[-1]
    assert np.allclose(tableau.sum(axis=1), c)
    assert np.allclose(tableau @ c, c ** 2 / 2) and np.allclose(tableau @ c ** 2, c ** 3 / 3)
    assert np.allclose(weights @ c ** 4, 1 / 5)         # order 5 at the nodes' weights
    D = radau.TI_RADAU @ np.linalg.inv(tableau) @ radau.T_RADAU
    mu = radau.MU_COMPLEX
    assert np.allclose(D, [[radau.MU_REAL, 0, 0], [0, mu.real, -mu.imag],
                           [0, mu.imag, mu.real]])


def test_order_five_by_step_halving_on_a_linear_system(smib):
    n = smib.n_states
    A = _oscillator(n)
    x0 = np.linspace(1.0, 2.0, n)
    exact = expm(A) @ x0
    errors = []
    for h in (0.1, 0.05, 0.025):
        x, stats = radau.linear_run(smib, A, x0, 1.0, h=h)
        assert stats[radau.STEPS] == round(1.0 / h) and stats[radau.REJECTED] == 0
        errors.append(np.abs(x - exact).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 5.0) < 0.3), orders


def test_stable_on_lambda_minus_1e5_at_10_ms(smib):
    """L-stability: 100 steps of 10 ms (h lambda = -1000) decay; an explicit method of
    this step would grow by |1 + h lambda| ~ 1000 per step."""
    n = smib.n_states
    A = -1e5 * np.eye(n)
    A[0, 1] = 1.0
    x, stats = radau.linear_run(smib, A, np.ones(n), 1.0, h=0.01)
    assert stats[radau.STEPS] == 100
    assert np.all(np.isfinite(x)) and np.abs(x).max() < 1e-12


def test_error_control_meets_its_tolerance_on_a_linear_system(smib):
    n = smib.n_states
    A = _oscillator(n)
    x0 = np.ones(n)
    exact = expm(2.0 * A) @ x0
    steps = []
    for rtol in (1e-4, 1e-7):
        x, stats = radau.linear_run(smib, A, x0, 2.0, rtol=rtol, atol=rtol * 1e-2)
        assert np.abs(x - exact).max() < 30 * rtol
        steps.append(stats[radau.STEPS])
    assert steps[1] > steps[0]


def test_bad_options_are_refused(smib):
    sc = Scenario(t_end=0.1, dt=0.01)
    with pytest.raises(SimulationError, match="rtol must be a positive number"):
        simulate(smib, sc, method="radau", rtol=-1.0)
    with pytest.raises(SimulationError, match="h_max must be a positive number"):
        simulate(smib, sc, method="radau", h_max=0.0)
    with pytest.raises(SimulationError, match="options of method radau"):
        simulate(smib, sc, method="rk4", rtol=1e-3)
    with pytest.raises(SimulationError, match="physical formulation"):
        simulate(build(cases.load("smib"), pst_compat=True), sc, method="radau")


def test_flat_run_takes_few_steps_and_reports_them(smib):
    r = simulate(smib, Scenario(t_end=10.0, dt=0.01), method="radau")
    assert set(r.stats) == set(radau.STATS)
    assert r.stats["steps"][0] < 30 and r.stats["jacobians"][0] >= 1
    assert np.abs(r.delta - r.delta[0]).max() < 1e-8
    assert "steps" in r.summary()


def _kundur_fault():
    case = cases.load("kundur")
    return case, load_scenario(scenario_path("kundur")).until(3.0)


def test_events_are_hit_and_trajectories_follow_the_converged_explicit_run():
    """kundur with its exciters' clipping, PSSs and governors, through the fault, the
    line's tripping and its reclosing: angles and field voltages agree with rk4 at 5e-5 s
    on the 10 ms rows (a step across an event time would miss the jump of the rates)."""
    case, sc = _kundur_fault()
    system = build(case)
    ref = simulate(system, sc.with_dt(5e-5), method="rk4", voltages=False)
    r = simulate(system, sc.with_dt(0.01), method="radau", voltages=False)
    rows = np.searchsorted(ref.t, r.t - 1e-9)
    assert np.allclose(ref.t[rows], r.t)
    assert np.abs(r.delta - ref.delta[rows]).max() < 2e-4
    efd = np.abs(r.Efd - ref.Efd[rows])
    assert np.nanmax(efd) < 2e-2 * np.nanmax(np.abs(ref.Efd))
    # the clipped field voltage stays inside its limits and reaches them as rk4's does
    limit = np.nanmax(np.abs(ref.Efd))
    assert np.nanmax(np.abs(r.Efd)) <= limit + 1e-9
    assert r.stats["steps"][0] < 0.2 * (ref.t.size - 1)


def test_batch_elements_take_their_own_steps_and_equal_their_single_runs(smib):
    """Two elements of one batch (a mild and a severe exciter gain): different step
    counts, each element's rows bit-identical to a run of that element alone."""
    case = cases.load("smib")
    sc = load_scenario(scenario_path("smib")).until(2.0).with_dt(0.01)
    gains = {"exc_con.KA": np.array([20.0, 400.0])}
    both = simulate(case, sc, method="radau", params=gains, threads=2)
    assert both.stats["steps"][0] != both.stats["steps"][1]
    for b in range(2):
        alone = simulate(case, sc, method="radau",
                         params={k: v[b:b + 1] for k, v in gains.items()})
        assert np.array_equal(alone.delta[:, 0], both.delta[:, b], equal_nan=True)
        assert alone.stats["steps"][0] == both.stats["steps"][b]


def test_resume_with_breaks_continues_bit_identically(smib):
    system = smib
    sc = load_scenario(scenario_path("smib")).until(2.0).with_dt(0.01)
    breaks = (0.5, 1.0, 1.5)
    whole = Simulation(system, sc, method="radau", breaks=breaks).advance().result()
    first = Simulation(system, sc, method="radau", breaks=breaks).advance(1.0)
    resumed = Simulation.resume(system, sc, first.state(), method="radau", breaks=breaks)
    r = resumed.advance().result()
    assert np.array_equal(whole.delta, r.delta)
    assert np.array_equal(whole.stats["steps"], r.stats["steps"])


def test_per_element_event_times_give_the_outcomes_of_separate_runs(smib):
    """simulate_each (the CCT search's batch): each element's own clearing time, with
    radau as with rk4; one element survives, the other loses synchronism."""
    import dataclasses

    from synergrid.simulate.elementwise import simulate_each
    from synergrid.simulate.scenario.events import TripLine

    base = load_scenario(scenario_path("smib")).until(3.0)
    scenarios = [dataclasses.replace(base, events=tuple(
        dataclasses.replace(e, t=t_clear) if isinstance(e, TripLine) else e
        for e in base.events if isinstance(e, TripLine) or e.t < 0.25))
        for t_clear in (0.27, 0.7)]
    system = smib.with_params({"exc_con.KA": np.full(2, 100.0)})
    each = simulate_each(system, scenarios, method="radau")
    one = smib.with_params({"exc_con.KA": np.full(1, 100.0)})
    alone = [simulate(one, sc, method="radau", voltages=False).status[0] for sc in scenarios]
    assert [s.ok for s in alone] == [True, False]
    assert list(each.stable) == [s.ok for s in alone]
    # decided at the end of a step: the steps differ where the other element's events cut
    assert each.t_stop[1] == pytest.approx(alone[1].t, abs=0.02)


def test_cli_prints_the_work_counts(capsys):
    from synergrid.cli import main

    assert main(["simulate", "smib", "--t-end", "1", "--method", "radau", "--rtol",
                 "1e-5"]) == 0
    out = capsys.readouterr().out
    assert "method radau" in out and re.search(r"integrator: \d+ steps, \d+ rejected", out)
    assert main(["simulate", "smib", "--t-end", "1", "--rtol", "1e-5"]) == 2


def _studies():
    """(name, case, scenario file, configurations, controlled machines, index) of every
    dissertation study's J: the chapter-3 SMIB triple with and without the SVC, two-area
    case I (the demo's configurations) and OC1's ITAE with the Table 5.2 controllers."""
    from synergrid.studies import rl_supervisor
    from synergrid.studies.demo import (CHAPTER3_GAINS, DemoRun, kundur_configurations,
                                        smib_case, smib_configurations)

    oc1 = [DemoRun("synergetic, Table 5.2 fixed", rl_supervisor.table52_controllers(), False)]
    return [("c3-smib with SVC", smib_case(svc=True), "smib", smib_configurations(), None,
             "J"),
            ("c3-smib without SVC", smib_case(svc=False), "smib", smib_configurations(), None,
             "J"),
            ("two-area case I", cases.load("kundur"), "kundur", kundur_configurations(),
             tuple(CHAPTER3_GAINS), "J"),
            ("OC1 ITAE", cases.load("kundur"), rl_supervisor.SCENARIOS["oc1"][0], oc1,
             rl_supervisor.CONTROLLED, "itae")]


#: OC1's reference is not converged: rk4's ITAE at 5e-5 / 2.5e-5 / 1.25e-5 s is 41.914 /
#: 42.075 / 42.042 (its chattering E_fd between the clip's limits follows the step), radau's
#: 42.037 at rtol 1e-6 and 42.041 at 1e-8 (docs/theory.md §13.6); see the next test.
_UNCONVERGED = pytest.mark.xfail(strict=True, reason="rk4 at 5e-5 s is itself 3e-3 off "
                                 "its own finer steps on OC1's ITAE")


@pytest.mark.slow
@pytest.mark.parametrize("study", [pytest.param(0, id="smib-svc"), pytest.param(1, id="smib"),
                                   pytest.param(2, id="case-I"),
                                   pytest.param(3, id="oc1-itae", marks=_UNCONVERGED)])
def test_every_study_J_agrees_with_rk4_at_5e_5(study):
    """J (eq 3.76; ITAE eq 5.34 for OC1) at radau's default tolerances within 0.1 % of rk4
    at 5e-5 s (J the trapezoid over its rows 5e-5 s apart).  radau's J is its own
    integral (docs/theory.md eq (13.11)), whatever its rows: they are the objective's
    5e-4 s here."""
    import dataclasses

    from synergrid.studies.demo import compare

    name, case, scenario, runs, controlled, index = _studies()[study]
    path = scenario_path(scenario)
    J = {}
    for method, dt in (("rk4", 5e-5), ("radau", 5e-4)):
        done = compare(case.copy(), path, [dataclasses.replace(r) for r in runs],
                       controlled=controlled, dt=dt, method=method)
        J[method] = np.array([getattr(r, index) for r in done])
        assert (done[0].result.integrals is not None) == (method == "radau")
    assert np.all(np.isfinite(J["rk4"]))
    assert np.abs(J["radau"] / J["rk4"] - 1.0).max() < 1e-3, (name, J)


@pytest.mark.slow
def test_oc1_itae_agrees_with_rk4_where_rk4_has_converged():
    """OC1's ITAE (eq 5.34, Table 5.2 controllers): radau at its defaults within 0.1 % of
    rk4 at 1.25e-5 s, where halving rk4's step from 2.5e-5 s changes it by 8e-4 (from
    5e-5 s by 3.8e-3: the reference of the previous test is not converged there)."""
    import dataclasses

    from synergrid.studies.demo import compare

    name, case, scenario, runs, controlled, index = _studies()[3]
    path = scenario_path(scenario)
    J = {}
    for method, dt in (("rk4", 1.25e-5), ("radau", 5e-4)):
        done = compare(case.copy(), path, [dataclasses.replace(r) for r in runs],
                       controlled=controlled, dt=dt, method=method)
        J[method] = np.array([getattr(r, index) for r in done])
    assert np.abs(J["radau"] / J["rk4"] - 1.0).max() < 1e-3, J


def test_integrals_do_not_depend_on_the_rows_and_match_a_fine_trapezoid(smib):
    """J and ITAE from the method's own integrals (docs/theory.md eq (13.11)): the same on
    rows 0.1 ms and 0.25 s apart (the rows do not change the steps), and, over a window
    without events (0.36 to 3 s, where a trapezoid on rows 0.1 ms apart errs by ~1e-8),
    equal to that trapezoid over the same run's dense rows; over the whole run, with the
    fault's jumps, within the fine trapezoid's own error."""
    from synergrid.analysis.objectives import ise, itae

    sc = load_scenario(scenario_path("smib")).until(3.0)
    fine = simulate(smib, sc.with_dt(1e-4), method="radau", voltages=False)
    coarse = simulate(smib, sc.with_dt(0.25), method="radau", voltages=False)
    assert fine.integrals.shape == fine.delta.shape + (len(radau.INTEGRALS),)
    for cost, options in ((ise, {}), (itae, {}), (itae, {"t_start": 0.36})):
        a = cost(fine, t_final=3.0, **options)
        b = cost(coarse, t_final=3.0, **options)
        assert b == pytest.approx(a, rel=1e-9)
    rows = fine.select(0)
    rows.integrals = None                               # the trapezoid over the rows
    smooth = (itae(fine, t_start=0.36, t_final=3.0), itae(rows, t_start=0.36, t_final=3.0))
    assert smooth[0] == pytest.approx(smooth[1], rel=1e-6)
    whole = (ise(fine, t_final=3.0), ise(rows, t_final=3.0))
    assert whole[0] == pytest.approx(whole[1], rel=1e-3)
    assert whole[0] != pytest.approx(whole[1], rel=1e-9)   # the rows' jump error is seen


def test_field_limit_holds_and_releases_as_with_rk4():
    """The SMIB exciter's E_fd (T_A = 15 ms, K_A = 200, non-windup at +-15) sits on its
    ceiling during the fault and leaves it when the regulator asks for less, at the time
    rk4 at 5e-5 s leaves it (the held-mode Jacobian column, docs/theory.md §13.2: before
    it, radau left 2.5 ms late and the chapter-3 J was 4 % off)."""
    system = build(cases.load("smib"))
    sc = load_scenario(scenario_path("smib")).until(1.0).with_dt(5e-5)
    ref = simulate(system, sc, method="rk4", voltages=False)
    r = simulate(system, sc, method="radau", voltages=False)
    efd, efd_ref = r.Efd[:, 0, 0], ref.Efd[:, 0, 0]
    assert efd.max() <= 15.0 and efd.min() >= -15.0
    on = np.flatnonzero(efd_ref >= 15.0)
    assert on.size > 100
    released = on[-1] + 1                               # the first row below the ceiling
    assert np.all(efd[on] >= 15.0 - 1e-4)               # held wherever rk4 holds it
    assert efd[released + 1] < 15.0 - 1e-5              # and left within a row of rk4
    # (it leaves tangentially: the free rate crosses zero; 2.5 ms late before the fix)
    assert np.abs(efd - efd_ref).max() < 1e-3


def _clip_smib(vrmax: float):
    """The SMIB with a one-axis machine of huge inertia and T'do (its angle and E'q do not
    move within the run, so the terminal voltage only steps at the events), no PSS and no
    governor, and PST's simple exciter with T_A = 0 (E_fd = clip(K_A V_A, +-vrmax), the
    clip of docs/theory.md §13.3a) behind a T_R = 20 ms transducer; a fault through
    0.3j pu at bus 2 from 0.1 to 0.2 s."""
    from synergrid.simulate.scenario import Event

    case = cases.load("smib")
    for table in ("pss_con", "tg_con"):
        del case.tables[table]
    system = build(case, models={1: "one_axis"}, params={
        "exc_con.TA": np.array([0.0]), "exc_con.TR": np.array([0.02]),
        "exc_con.VRmax": np.array([vrmax]), "exc_con.VRmin": np.array([-vrmax]),
        "mac_con.H": np.array([1e9]), "mac_con.Tdop": np.array([1e9])})
    sc = Scenario(t_end=0.4, dt=1e-3, events=(Event(t=0.1, kind="fault", bus=2, impedance=0.3j),
                                              Event(t=0.2, kind="clear_fault", bus=2)))
    return system, sc


def test_clip_switchings_are_located_at_their_closed_form_times():
    """The clipped E_fd of a T_A = 0 exciter (docs/theory.md §13.3a) behind the transducer
    lag: with V_t stepped from V_0 to V_1 at t_f and back at t_c, the argument is
    a(t) = E_fd0 + K_A (V_0 - V_TR(t)), V_TR exponential with T_R, so it reaches the ceiling
    at t_f - T_R ln(1 - (V_max - E_fd0)/(K_A (V_0 - V_1))) and leaves it at
    t_c + T_R ln(K_A (V_0 - V_TR(t_c))/(V_max - E_fd0)).  The method ends a step at each
    (located within 1e-8 s of the closed form, at tolerances that keep the states' error
    below that), holds E_fd at the ceiling exactly in
    between and follows a(t) outside, and the clip costs no rejected step: the run takes
    as many as the same run with a ceiling it never reaches (no step straddles a
    switching, eq (13.14))."""
    vmax = 5.0
    system, sc = _clip_smib(vmax)
    tight = {"rtol": 1e-9, "atol": 1e-11}      # the states' error well below the location's
    sim = Simulation(system, sc, method="radau", voltages=False, breaks=(0.15,), **tight)
    sim.advance(0.15)
    t_on = float(sim._radau.memory.switched[0, 0])
    r = sim.advance().result()
    t_off = float(sim._radau.memory.switched[0, 0])
    assert r.status[0].ok and r.stats["switches"][0] == 2
    t, vt, efd = r.t, r.Vt[:, 0, 0], r.Efd[:, 0, 0]
    KA, TR = 200.0, 0.02
    v0, efd0 = vt[0], efd[0]
    v1 = vt[np.searchsorted(t, 0.15)]
    assert abs(vt[np.searchsorted(t, 0.12)] - v1) < 1e-6        # V_t steps, then stays
    on = 0.1 - TR * np.log(1.0 - (vmax - efd0) / (KA * (v0 - v1)))
    vtr_c = v1 + (v0 - v1) * np.exp(-(0.2 - 0.1) / TR)
    off = 0.2 + TR * np.log(KA * (v0 - vtr_c) / (vmax - efd0))
    assert 0.1 < on < 0.2 < off < 0.4
    assert t_on == pytest.approx(on, abs=1e-8)
    assert t_off == pytest.approx(off, abs=1e-8)
    held = (t > on + 1e-6) & (t < off - 1e-6)
    assert held.sum() > 50 and np.all(efd[held] == vmax)
    vtr = np.where(t < 0.2, v1 + (v0 - v1) * np.exp(-(t - 0.1) / TR),
                   v0 - (v0 - vtr_c) * np.exp(-(t - 0.2) / TR))
    arg = np.where(t < 0.1, efd0, efd0 + KA * (v0 - vtr))
    free = (t > 0.1) & ~held & (np.abs(t - on) > 1e-6) & (np.abs(t - off) > 1e-6)
    assert np.abs(efd[free] - arg[free]).max() < 1e-4 * vmax
    unclipped = Simulation(_clip_smib(100.0)[0], sc, method="radau", voltages=False,
                           breaks=(0.15,), **tight).advance().result()
    assert unclipped.stats["switches"][0] == 0
    assert r.stats["rejected"][0] <= unclipped.stats["rejected"][0]


def _transitions(on: np.ndarray) -> list[np.ndarray]:
    """Per state (columns of ``on``, rows the breaks): the rows where it reaches or leaves
    its limit."""
    return [np.flatnonzero(np.diff(on[:, j].astype(int))) for j in range(on.shape[1])]


@pytest.mark.slow
@pytest.mark.parametrize("model", ["IEEEX1", "EXDC2", "ESDC2A", "ESDC1A", "EXST1", "ESST3A"])
def test_each_exciters_limits_hold_and_release_as_with_rk4(model, tmp_path):
    """Each PSS/E exciter of tests/test_exciters_psse.py's limit tests (its records) on
    the PSS/E kundur, through a bolted fault at bus 8 from 1.0 to 1.1 s cleared without a
    trip (the system stays in synchronism; with the ANDES runs' trip of line 8-9 it loses
    it with IEEEX1): under radau every limited state stays within its bounds and sits
    exactly on the bound while held, at each 10 ms break; each reaches and leaves its
    limit at the breaks where it does so under rk4 at 5e-5 s (within one break); and
    E_fd follows rk4 within 1 % of its swing."""
    from synergrid.simulate.scenario import Event
    from test_exciters_psse import kundur_with      # the limit tests' own records

    system = build(kundur_with(model, tmp_path))
    sc = Scenario(t_end=2.5, dt=5e-5, events=(
        Event(t=1.0, kind="fault", bus=8, impedance=1e-4j),
        Event(t=1.1, kind="clear_fault", bus=8)))
    breaks = tuple(np.round(np.arange(0.01, 2.5, 0.01), 9))
    lo, hi = system.lo[0], system.hi[0]
    limited = np.flatnonzero(np.isfinite(lo) | np.isfinite(hi))
    runs, on_limit = {}, {}
    for method in ("rk4", "radau"):
        sim = Simulation(system, sc, method=method, breaks=breaks, voltages=False)
        rows = []
        for t in breaks + (None,):
            sim.advance(t)
            x = sim.x[0, limited]
            rows.append((x <= lo[limited]) | (x >= hi[limited]))
            if method == "radau":
                assert np.all(x >= lo[limited]) and np.all(x <= hi[limited]), sim.time
                held = rows[-1]
                assert np.all((x[held] == lo[limited][held]) | (x[held] == hi[limited][held]))
        runs[method], on_limit[method] = sim.result(), np.array(rows)
    ref, r = runs["rk4"], runs["radau"]
    assert ref.status[0].ok and r.status[0].ok
    assert on_limit["rk4"].any(), "the fault must drive a limited state onto its limit"
    for a, b in zip(_transitions(on_limit["radau"]), _transitions(on_limit["rk4"])):
        assert a.size == b.size and np.all(np.abs(a - b) <= 1), (a, b)
    efd, efd_ref = r.Efd[:, 0], ref.Efd[:, 0]
    swing = np.abs(efd_ref - efd_ref[0]).max()
    assert np.abs(efd - efd_ref).max() < 1e-2 * swing


def test_sparse_factors_solve_as_the_dense_elimination():
    """The LUs of eq (13.5) over the factors' nonzero entries only (docs/theory.md §13.2):
    on a sparse matrix that needs row exchanges, real and complex, the solution is that
    of a dense solve, and the recorded pattern holds every nonzero of the factors."""
    rng = np.random.default_rng(3)
    n = 12
    A = np.where(rng.random((n, n)) < 0.25, rng.standard_normal((n, n)), 0.0)
    A[np.arange(n), np.arange(n)] = 1e-3          # small pivots: rows are exchanged
    b = rng.standard_normal(n)
    for M in (A.copy(), A + 0.5j * np.where(A != 0.0, 1.0, 0.0)):
        rhs = b.astype(M.dtype)
        expected = np.linalg.solve(M, rhs)
        F, piv = M.copy(), np.zeros(n, np.int64)
        cols, ptr, idx = np.zeros(n, np.int64), np.zeros((2, n + 1), np.int64), \
            np.zeros((2, n * n), np.int64)
        assert radau._lu(F, piv, n, cols, ptr, idx)
        assert np.any(piv != np.arange(n))
        lower = {(i, int(j)) for i in range(n) for j in idx[0, ptr[0, i]:ptr[0, i + 1]]}
        upper = {(i, int(j)) for i in range(n) for j in idx[1, ptr[1, i]:ptr[1, i + 1]]}
        nonzero = {(i, j) for i in range(n) for j in range(n) if i != j and F[i, j] != 0}
        assert lower | upper == nonzero and len(nonzero) < n * (n - 1)
        x = rhs.copy()
        radau._lu_solve(F, piv, ptr, idx, x, n)
        assert np.allclose(x, expected, rtol=1e-10, atol=1e-12)


def test_rows_without_signals_cost_no_evaluation_and_keep_states_and_integrals():
    """``signals=False`` (docs/theory.md §13.4): the same steps and, bit for bit, the same
    angles, speeds and integrals on every row, the signals NaN, and one evaluation fewer
    per row filled inside a step; refused by the explicit methods.  The tuning
    objective's J and ITAE ask for it (they read states and integrals only)."""
    from synergrid.analysis.objectives import ise, itae, reads_signals

    case, sc = _kundur_fault()
    system = build(case)
    sc = sc.with_dt(0.01)
    full = simulate(system, sc, method="radau", voltages=False)
    bare = simulate(system, sc, method="radau", voltages=False, signals=False)
    for k in ("steps", "rejected", "jacobians", "switches"):
        assert np.array_equal(full.stats[k], bare.stats[k])
    assert np.array_equal(full.delta, bare.delta) and np.array_equal(full.omega, bare.omega)
    assert np.array_equal(full.integrals, bare.integrals)
    assert np.isnan(bare.Efd).all() and np.isnan(bare.Pe).all() and np.isnan(bare.Vt).all()
    assert not np.isnan(full.Efd).any()
    saved = int(full.stats["evaluations"][0] - bare.stats["evaluations"][0])
    # every row but the end's own state; and where a row evaluated the stage inside a
    # step, the clips' check could not stand in for the next step's rate (§13.3a)
    assert full.t.size - 1 <= saved <= full.t.size - 1 + int(full.stats["steps"][0])
    assert ise(bare, t_final=3.0) == ise(full, t_final=3.0)
    assert itae(bare, t_final=3.0) == itae(full, t_final=3.0)
    assert not reads_signals(ise, {}) and not reads_signals(itae, {})
    assert reads_signals(ise, {"reference": 1}) and reads_signals(lambda r: 0.0, {})
    with pytest.raises(SimulationError, match="signals=False"):
        simulate(system, sc, method="rk4", signals=False)


def test_clip_check_is_the_next_steps_rate_on_the_band():
    """The clips' check after a step (docs/theory.md §13.3a) is the rate at the new state
    while every clip stays on its band: a run whose ceiling is never reached costs no
    evaluation per step more than the same run with the clip's limits removed (untracked;
    the tracked run adds two per Jacobian and one to set the modes at each call; rows
    without signals, so that no row's evaluation comes in between)."""
    _, sc = _clip_smib(5.0)
    bare = {"method": "radau", "voltages": False, "signals": False}    # no rows evaluated
    tracked = simulate(_clip_smib(100.0)[0], sc, **bare)
    untracked = simulate(_clip_smib(np.inf)[0], sc, **bare)
    for k in ("steps", "rejected", "jacobians"):
        assert tracked.stats[k][0] == untracked.stats[k][0]
    assert tracked.stats["switches"][0] == 0 and tracked.stats["steps"][0] > 20
    extra = int(tracked.stats["evaluations"][0] - untracked.stats["evaluations"][0])
    assert extra <= 2 * int(tracked.stats["jacobians"][0]) + 3      # 3 calls (2 events)
    assert np.array_equal(tracked.delta, untracked.delta)


def test_breaks_continue_the_starting_guess():
    """Each element keeps its last step's collocation polynomial across a break
    (docs/theory.md §13.2): the chapter-5 OC1 run (Table 5.2 synergetic controllers)
    with a break every 10 ms costs at most a quarter more evaluations and no more
    rejected steps than without breaks (from a zero guess at every break: 70 % more
    evaluations, 18 rejected steps against 17)."""
    from synergrid.learning.plant import machine_models, operating_condition, \
        table52_controllers

    case = operating_condition("oc1")
    system = build(case, controllers=table52_controllers(),
                   models=machine_models(case, "one_axis"))
    sc = load_scenario(scenario_path("kundur")).until(1.0).with_dt(0.01)
    breaks = tuple(np.round(np.arange(0.01, 1.0, 0.01), 10))
    whole = simulate(system, sc, method="radau", voltages=False)
    cut = Simulation(system, sc, method="radau", breaks=breaks, voltages=False) \
        .advance().result()
    assert np.abs(cut.delta - whole.delta).max() < 1e-4
    assert cut.stats["rejected"][0] <= whole.stats["rejected"][0]
    assert cut.stats["evaluations"][0] <= 1.25 * whole.stats["evaluations"][0]
