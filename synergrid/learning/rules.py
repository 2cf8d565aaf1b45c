"""The two rules of one agent of the chapter-5 supervisor: ``rl2`` learns, ``rl1a`` acts.

docs/theory.md §8 (the appendix-E code, table by table).  Everything is vectorised over
the batch: arrays of shape (B,), Q-tables (B, 6, 6).  States and actions carry the
dissertation's labels 1..6 (6 = hold); ``Q[b, s - 1, j - 1]`` is Q(s, j).

States from y = |J| (the code keeps "<=" on the upper bounds):
1: y > 20, 2: 10 < y <= 20, 3: 5 < y <= 10, 4: 0.1 < y <= 5, 5: y <= 0.1.

Actions with z = |dP_e| at the sample instant (machine base, R4), nominal gains lam0, K0:
1: lam - z (not below 0.7 lam0), 2: lam + z (not above 1.3 lam0), 3: K - z (not below
0.7 K0), 4: K + z (not above 1.3 K0), 5: K - 0.15 z and lam - 0.15 z with no bound
(R3, R10), 6: hold.
"""

from __future__ import annotations

import numpy as np

#: Number of states and of actions, hold included.
N_STATES = N_ACTIONS = 6
#: The hold state and action.
HOLD = 6
#: Upper bounds of |J| of states 5, 4, 3, 2 (a value above the last is state 1).
STATE_BOUNDS = (0.1, 5.0, 10.0, 20.0)
#: Bounds of actions 1-4, relative to the nominal gain.
LOWER, UPPER = 0.7, 1.3
#: Step of action 5, relative to z.
ACTION5_STEP = 0.15


def state_of(J: np.ndarray) -> np.ndarray:
    """The state 1..5 of ``|J|`` (rl2's thresholds)."""
    y = np.abs(np.asarray(J, dtype=float))
    s = np.full(y.shape, 5, dtype=np.int64)
    for bound, label in zip(STATE_BOUNDS, (4, 3, 2, 1)):
        s = np.where(y > bound, label, s)
    return s


def greedy(Q: np.ndarray, s: np.ndarray) -> np.ndarray:
    """argmax over actions 1..5 of Q(s, .), the first index winning ties (rl1a's strict
    ">" scan from column 1)."""
    rows = np.take_along_axis(Q[..., :5], (np.asarray(s) - 1)[..., None, None], axis=-2)[..., 0, :]
    return np.argmax(rows, axis=-1).astype(np.int64) + 1


def best_value(Q: np.ndarray, s: np.ndarray) -> np.ndarray:
    """max over actions 1..5 of Q(s, .) (rl2's bootstrap term)."""
    rows = np.take_along_axis(Q[..., :5], (np.asarray(s) - 1)[..., None, None], axis=-2)[..., 0, :]
    return rows.max(axis=-1)


def learn(Q: np.ndarray, J: np.ndarray, s_prev: np.ndarray, j_prev: np.ndarray, *,
          rate: float, discount: float, reward_scale: float, textbook: bool,
          active: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """rl2: ``(Q', s, r)`` after the sample with performance ``J``.

    r = reward_scale |J| (eq 5.5, -50 |J|); Q(s_prev, j_prev) <- (1 - rate) Q(s_prev,
    j_prev) + rate (r + discount max_a Q(., a)), the max over the row of the previous
    state ``s_prev`` (literal, R2) or of the new state s (``textbook``).  Only that entry
    changes.  Elements with ``active`` False keep their table.
    """
    Q = np.array(Q, dtype=float, copy=True)
    s = state_of(J)
    r = reward_scale * np.abs(np.asarray(J, dtype=float))
    boot = best_value(Q, s if textbook else s_prev)
    b = np.arange(Q.shape[0])
    si, ji = np.asarray(s_prev) - 1, np.asarray(j_prev) - 1
    new = (1.0 - rate) * Q[b, si, ji] + rate * (r + discount * boot)
    if active is not None:
        new = np.where(active, new, Q[b, si, ji])
    Q[b, si, ji] = new
    return Q, s, r


def act(J: np.ndarray, Q: np.ndarray, s: np.ndarray, lam: np.ndarray, K: np.ndarray,
        lam0: np.ndarray, K0: np.ndarray, z: np.ndarray, *, gate: float, clamp: bool,
        active: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                   np.ndarray]:
    """rl1a: ``(lam', K', j, s_out)``.

    If J > ``gate`` the greedy action j of state ``s`` is applied (:func:`apply_action`)
    and s_out = s; otherwise j = 6, s_out = 6 and the gains pass through.  Elements with
    ``active`` False hold.
    """
    J = np.asarray(J, dtype=float)
    go = J > gate
    if active is not None:
        go = go & active
    j = np.where(go, greedy(Q, s), HOLD)
    lam2, K2 = apply_action(j, lam, K, lam0, K0, z, clamp=clamp)
    return lam2, K2, j, np.where(go, s, HOLD)


def apply_action(j: np.ndarray, lam: np.ndarray, K: np.ndarray, lam0: np.ndarray,
                 K0: np.ndarray, z: np.ndarray, *, clamp: bool) -> tuple[np.ndarray, np.ndarray]:
    """The gain update of action ``j`` (1..6) with step ``z`` = |dP_e| (table in the module
    docstring); ``clamp`` (R3/R10) clips both gains to [0.7, 1.3] x nominal afterwards."""
    j = np.asarray(j)
    lam = np.asarray(lam, dtype=float)
    K = np.asarray(K, dtype=float)
    z = np.abs(np.asarray(z, dtype=float))
    lam_new = np.select([j == 1, j == 2, j == 5],
                        [np.where(lam - z <= LOWER * lam0, LOWER * lam0, lam - z),
                         np.where(lam + z >= UPPER * lam0, UPPER * lam0, lam + z),
                         lam - ACTION5_STEP * z], lam)
    K_new = np.select([j == 3, j == 4, j == 5],
                      [np.where(K - z <= LOWER * K0, LOWER * K0, K - z),
                       np.where(K + z >= UPPER * K0, UPPER * K0, K + z),
                       K - ACTION5_STEP * z], K)
    if clamp:
        lam_new = np.clip(lam_new, LOWER * lam0, UPPER * lam0)
        K_new = np.clip(K_new, LOWER * K0, UPPER * K0)
    return lam_new, K_new


__all__ = ["state_of", "greedy", "best_value", "learn", "act", "apply_action", "N_STATES",
           "N_ACTIONS", "HOLD", "STATE_BOUNDS", "LOWER", "UPPER", "ACTION5_STEP"]
