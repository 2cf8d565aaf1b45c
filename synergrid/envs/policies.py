"""The appendix-E supervisor as a policy of the environments (docs/theory.md §8).

:class:`SupervisorPolicy` is one literal ``rl1a``/``rl2`` agent (a batched
:class:`~synergrid.learning.Agent`) that acts from an environment's observation: its J
(observation 0) and |dP_e| (observation 1), nothing else.  It returns the discrete
action index (seed action - 1); the environment applies that action with the same rule,
so a run through an environment reproduces :func:`synergrid.learning.run_supervised`.
"""

from __future__ import annotations

import numpy as np

from synergrid.learning import Agent, SupervisorConfig


class SupervisorPolicy:
    """One agent over B elements: ``policy(obs (B, 5)) -> actions (B,)`` in 0..5."""

    def __init__(self, lam0, K0, config: SupervisorConfig | None = None, q0=None):
        self.agent = Agent(np.atleast_1d(lam0), np.atleast_1d(K0),
                           config or SupervisorConfig(), q0)

    def __call__(self, obs: np.ndarray, active: np.ndarray | None = None) -> np.ndarray:
        obs = np.atleast_2d(obs)
        decided = self.agent.sample(obs[:, 0], obs[:, 1], active=active)
        # A stopped element (action 0 in the log) holds.
        return np.where(decided["action"] > 0, decided["action"], 6) - 1

    @property
    def Q(self) -> np.ndarray:
        """(B, 6, 6) the agent's table."""
        return self.agent.Q


def drive(episode, acting: dict[int, np.ndarray], others: dict[int, SupervisorPolicy]):
    """The (B, n_agents[, 2]) actions of one step: the acting agents' own, each other
    agent's policy's from its own observation, holds elsewhere."""
    actions = episode.hold_actions()
    obs = episode.observations()
    live = episode.run.alive
    for a, policy in others.items():
        actions[:, a] = policy(obs[:, a], active=live)
    for a, act in acting.items():
        actions[:, a] = act
    return actions


__all__ = ["SupervisorPolicy", "drive"]
