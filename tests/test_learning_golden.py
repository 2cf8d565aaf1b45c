"""The rl1a/rl2 pair by hand (docs/theory.md §8): a written-out sequence of J and dP_e values,
with every Q entry, state, action, lambda and K after each sample computed in this file."""

from __future__ import annotations

import numpy as np
import pytest

from synergrid.learning import Agent, SupervisorConfig, apply_action, state_of
from synergrid.learning.supervisor import SupervisedRun

LAM0, K0 = 20.0, 0.5
#: A carried-over table (R7) with distinct rows, so that the literal and the textbook
#: bootstrap differ from the first sample on.  Rows: states 1..6, columns: actions 1..6.
Q0 = np.array([[-1.0, -2.0, -3.0, -4.0, -5.0, 0.0],
               [-10.0, -5.0, -20.0, -30.0, -40.0, 0.0],
               [-8.0, -6.0, -4.0, -2.0, -9.0, 0.0],
               [-7.0, -3.0, -9.0, -1.0, -8.0, 0.0],
               [0.0] * 6,
               [0.0] * 6])
#: (J, dP_e) at the six sample instants.
SEQUENCE = [(12.0, 0.3), (3.0, -0.2), (7.0, 0.05), (0.05, 0.4), (25.0, -0.5), (6.0, 9.0)]


def q(s: int, j: int, table: np.ndarray) -> float:
    return table[0, s - 1, j - 1]


def run(config: SupervisorConfig, q0=Q0, sequence=SEQUENCE):
    agent = Agent(np.array([LAM0]), np.array([K0]), config, q0)
    out = []
    for J, dpe in sequence:
        d = agent.sample(np.array([J]), np.array([dpe]))
        out.append((agent.Q.copy(), int(d["state"][0]), int(d["action"][0]), float(d["lam"][0]),
                    float(d["K"][0])))
    return out


def test_states_follow_the_thresholds_with_upper_bounds_included():
    J = np.array([25.0, 20.0, 20.0001, 10.0, 10.5, 5.0, 5.5, 0.1, 0.10001, 0.0, -12.0])
    np.testing.assert_array_equal(state_of(J), [1, 2, 1, 3, 2, 4, 3, 5, 4, 5, 2])


def test_literal_sequence_by_hand():
    out = run(SupervisorConfig())
    # k = 1: J = 12 -> state 2, r = -600; the previous pair is the hold pair (6, 6), and the
    # literal bootstrap is the max of row 6 over actions 1-5 (0).
    Q, s, j, lam, K = out[0]
    assert (s, j) == (2, 2)                               # row 2 = [-10, -5, -20, -30, -40]
    assert q(6, 6, Q) == pytest.approx(0.1 * 0 + 0.9 * (-600 + 0.9 * 0))
    assert (lam, K) == pytest.approx((20.0 + 0.3, 0.5))
    # k = 2: J = 3 -> state 4, r = -150; learn Q(2, 2) from row 2 (max -5).
    Q, s, j, lam, K = out[1]
    assert q(2, 2, Q) == pytest.approx(0.1 * -5 + 0.9 * (-150 + 0.9 * -5))     # -139.55
    assert (s, j) == (4, 4)                               # row 4 = [-7, -3, -9, -1, -8]
    assert (lam, K) == pytest.approx((20.3, 1.3 * K0))    # 0.5 + 0.2 >= 0.65: bound
    # k = 3: J = 7 -> state 3, r = -350; Q(4, 4) from row 4 (max -1).
    Q, s, j, lam, K = out[2]
    assert q(4, 4, Q) == pytest.approx(0.1 * -1 + 0.9 * (-350 + 0.9 * -1))     # -315.91
    assert (s, j) == (3, 4)                               # row 3 = [-8, -6, -4, -2, -9]
    assert (lam, K) == pytest.approx((20.3, 0.65))        # 0.65 + 0.05: bound again
    # k = 4: J = 0.05 -> state 5, gate closed: hold (6), gains unchanged; Q(3, 4) learnt.
    Q, s, j, lam, K = out[3]
    assert q(3, 4, Q) == pytest.approx(0.1 * -2 + 0.9 * (-2.5 + 0.9 * -2))      # -4.07
    assert (s, j) == (5, 6)
    assert (lam, K) == pytest.approx((20.3, 0.65))
    # k = 5: J = 25 -> state 1, r = -1250; the previous pair is the hold pair again.
    Q, s, j, lam, K = out[4]
    assert q(6, 6, Q) == pytest.approx(0.1 * -540 + 0.9 * (-1250 + 0.9 * 0))    # -1179
    assert (s, j) == (1, 1)                               # row 1 = [-1, -2, -3, -4, -5]
    assert (lam, K) == pytest.approx((20.3 - 0.5, 0.65))
    # k = 6: J = 6 -> state 3, r = -300; Q(1, 1) from row 1 (max -1); row 3 is now
    # [-8, -6, -4, -4.07, -9]: action 3, K - 9 below 0.7 K0 -> 0.35.
    Q, s, j, lam, K = out[5]
    assert q(1, 1, Q) == pytest.approx(0.1 * -1 + 0.9 * (-300 + 0.9 * -1))      # -270.91
    assert (s, j) == (3, 3)
    assert (lam, K) == pytest.approx((19.8, 0.7 * K0))
    # Only the learnt entries moved.
    changed = np.argwhere(out[-1][0][0] != Q0)
    assert sorted(map(tuple, changed + 1)) == [(1, 1), (2, 2), (3, 4), (4, 4), (6, 6)]


def test_textbook_sequence_by_hand():
    """The same sequence bootstrapping from the NEW state's row (R2)."""
    out = run(SupervisorConfig(textbook=True))
    Q = [o[0] for o in out]
    q66 = 0.9 * (-600 + 0.9 * -5)                                   # row 2's max: -5
    assert q(6, 6, Q[0]) == pytest.approx(q66)                       # -544.05
    assert q(2, 2, Q[1]) == pytest.approx(0.1 * -5 + 0.9 * (-150 + 0.9 * -1))   # row 4: -136.31
    assert q(4, 4, Q[2]) == pytest.approx(0.1 * -1 + 0.9 * (-350 + 0.9 * -2))   # row 3: -316.72
    assert q(3, 4, Q[3]) == pytest.approx(0.1 * -2 + 0.9 * (-2.5 + 0.9 * 0))    # row 5: -2.45
    assert q(6, 6, Q[4]) == pytest.approx(0.1 * q66 + 0.9 * (-1250 + 0.9 * -1))  # -1180.215
    assert q(1, 1, Q[5]) == pytest.approx(0.1 * -1 + 0.9 * (-300 + 0.9 * -2.45))  # -272.0845
    # Row 3 is [-8, -6, -4, -2.45, -9] at k = 6: action 4, K + 9 above 1.3 K0 -> 0.65.
    assert [(o[1], o[2]) for o in out] == [(2, 2), (4, 4), (3, 4), (5, 6), (1, 1), (3, 4)]
    assert (out[5][3], out[5][4]) == pytest.approx((19.8, 0.65))


def test_from_zeros_the_greedy_rule_sweeps_the_actions():
    """Q = 0 (R8), J = 12 throughout (state 2): ties go to the first index, each tried
    action turns negative, so the actions sweep 1..5 and start again."""
    seq = [(12.0, 0.01)] * 7
    out = run(SupervisorConfig(), q0=None, sequence=seq)
    assert [o[2] for o in out] == [1, 2, 3, 4, 5, 1, 2]
    Q6 = out[5][0]
    np.testing.assert_allclose(Q6[0, 1, :5], 0.9 * -600)             # each tried once
    Q7 = out[6][0]
    assert q(2, 1, Q7) == pytest.approx(0.1 * -540 + 0.9 * (-600 + 0.9 * -540))  # -1031.4


def test_act_first_uses_the_table_before_this_samples_update():
    """R6: with the update after the action, the first sample's action sees row 2 of Q0
    unchanged, and so does every sample here (the update touches the previous state)."""
    a = run(SupervisorConfig(order="act_first"))
    assert [o[2] for o in a][:3] == [2, 4, 4]
    # k = 2 acts on row 4 before Q(2, 2) is learnt; the learnt value is the literal one.
    assert q(2, 2, a[1][0]) == pytest.approx(0.1 * -5 + 0.9 * (-150 + 0.9 * -5))


def test_action_5_is_unbounded_and_the_clamp_catches_it():
    lam, K = apply_action(np.array([5]), np.array([20.0]), np.array([0.5]), np.array([20.0]),
                          np.array([0.5]), np.array([4.0]), clamp=False)
    assert (lam[0], K[0]) == pytest.approx((20.0 - 0.6, 0.5 - 0.6))    # K < 0 (R10)
    lam, K = apply_action(np.array([5]), np.array([20.0]), np.array([0.5]), np.array([20.0]),
                          np.array([0.5]), np.array([4.0]), clamp=True)
    assert (lam[0], K[0]) == pytest.approx((19.4, 0.35))
    for j in (1, 2, 3, 4):                  # actions 1-4 stay inside [0.7, 1.3] x nominal
        for z in (0.0, 0.1, 3.0, 100.0):
            lam, K = apply_action(np.array([j]), np.array([20.0]), np.array([0.5]),
                                  np.array([20.0]), np.array([0.5]), np.array([z]), clamp=False)
            assert 14.0 <= lam[0] <= 26.0 and 0.35 <= K[0] <= 0.65


def test_excursions_name_the_samples_outside_the_band():
    lam = np.array([[[20.0]], [[19.0]]])
    K = np.array([[[0.5]], [[-0.1]]])
    r = SupervisedRun(result=None, agents=("syn2",), t=np.array([0.5, 1.0]), J=lam * 0,
                      state=np.ones((2, 1, 1), int), action=np.array([[[1]], [[5]]]),
                      reward=lam * 0, lam=lam, K=K, Q=np.zeros((2, 1, 1, 6, 6)),
                      final_q=np.zeros((1, 1, 6, 6)), lam0=np.array([[20.0]]),
                      K0=np.array([[0.5]]))
    ex = r.excursions()
    assert ex == [{"t": 1.0, "batch": 0, "agent": "syn2", "gain": "K", "value": -0.1,
                   "relative": pytest.approx(-0.2), "action": 5}]


def test_stopped_elements_hold():
    agent = Agent(np.array([LAM0, LAM0]), np.array([K0, K0]), SupervisorConfig())
    d = agent.sample(np.array([12.0, np.nan]), np.array([0.3, np.nan]))
    assert list(d["action"]) == [1, 0] and d["lam"][1] == LAM0
    np.testing.assert_array_equal(agent.Q[1], 0.0)
