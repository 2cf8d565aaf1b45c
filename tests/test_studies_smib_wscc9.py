"""The chapter-3 readings: the weights of J decided on every reported number at once, and
every plant the evidence leaves open simulated (docs/theory.md §7, §9.3)."""

from __future__ import annotations

import numpy as np
import pytest

from synergrid.analysis.objectives import ISE_WEIGHTS
from synergrid.studies import smib_wscc9 as c3


@pytest.fixture(scope="module")
def runs():
    return c3.smib_runs(), c3.wscc9_runs()


def test_the_decided_weights_fit_all_nine_reported_numbers_best(runs):
    """ISE_WEIGHTS is the candidate with the lowest mean RMS log10 ratio to the SMIB triple
    and Table 3.2 together (k2 aside: it changes the score by < 1 %); the former k3 = 10
    is clearly worse."""
    table = c3.weight_table(*runs)
    score = {}
    for row in table:
        score.setdefault((row["k1"], row["k2"], row["k3"]), []).append(row["rms_log10_all"])
    mean = {k: np.nanmean(v) for k, v in score.items()}     # readings that complete
    best = min(mean, key=mean.get)
    assert best[2] == ISE_WEIGHTS[2]
    assert mean[tuple(ISE_WEIGHTS)] <= 1.01 * mean[best]
    assert mean[(1.0, 100.0, 10.0)] > 1.5 * mean[tuple(ISE_WEIGHTS)]


def test_the_speed_term_cannot_decide_k2(runs):
    for r in runs[0] + runs[1]:
        if r.ok:
            J = r.J()
            assert np.all(ISE_WEIGHTS[1] * r.terms[:, 1] < 0.05 * J)


def test_every_plant_and_reading_is_simulated(runs):
    smib, wscc9 = runs
    assert {(r.plant, r.fault) for r in smib} == {(p, f) for p in c3.SMIB_PLANTS
                                                   for f in c3.SMIB_FAULTS}
    assert {(r.plant, r.fault) for r in wscc9} == {(p, f) for p in c3.WSCC9_PLANTS
                                                    for f in c3.WSCC9_FAULTS}
    # appendix A's SVC decides whether the exciter-only SMIB survives (docs/control.md)
    exciter = {r.plant.svc: r.ok for r in smib
               if r.controller == "exciter only" and r.fault == c3.SMIB_FAULTS[0]
               and r.plant.model == "one_axis"}
    assert exciter == {True: True, False: False}


def test_smib_triple_at_the_decided_weights(runs):
    """With the SVC, one-axis (M6, M8): all three J within 25 % of 2.276 / 0.1865 / 0.116."""
    main = [r for r in runs[0] if r.plant == c3.SMIB_PLANTS[0] and r.fault == c3.SMIB_FAULTS[0]]
    J = np.array([r.J()[0] for r in main])
    ratio = J / np.array(c3.SMIB_REPORTED)
    assert np.all((ratio > 0.8) & (ratio < 1.25)), ratio
    assert J[2] < J[1] < J[0]
