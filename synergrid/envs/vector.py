"""A Gymnasium VectorEnv on the batch dimension of the engine (next-step autoreset).

N sub-environments of :class:`~synergrid.envs.gym_env.SynergeticTuningEnv` run as
elements of one batched System, advanced by one compiled call per step: the engine
integrates the batch on one event timeline, so sub-environments that (re)start at the
same step form a *cohort* that shares one scenario draw and one Simulation of a System
batched over just its members (each element still has its own gains, actions and
trajectory; elements of a batch are independent, so a sub-environment's trajectory does
not depend on its cohort).  A sub-environment that ends is reset
at its next ``step`` (Gymnasium's default ``AutoresetMode.NEXT_STEP``: that step ignores
its action and returns its first observation with reward 0, not terminated, not
truncated) and joins the new cohort of that step.  With the horizon common to all,
cohorts split only at losses of synchronism.
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from synergrid.envs.core import EnvConfig, Episode, Plant
from synergrid.envs.gym_env import check_others, draw, spaces
from synergrid.envs.policies import SupervisorPolicy, drive
from synergrid.errors import SynergridError


class SynergeticTuningVectorEnv(VectorEnv):
    """``num_envs`` sub-environments of agent ``agent`` (see the module docstring)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int, config: EnvConfig | None = None, agent: str = "syn2",
                 others: str = "fixed"):
        self.config = config or EnvConfig()
        if num_envs < 1:
            raise SynergridError(f"num_envs must be >= 1, got {num_envs}")
        if agent not in self.config.agents:
            raise SynergridError(f"agent {agent!r} is not one of {', '.join(self.config.agents)}")
        check_others(self.config, others)
        self.num_envs = int(num_envs)
        self.agent, self.others = agent, others
        self._a = self.config.agents.index(agent)
        self.single_observation_space, self.single_action_space = spaces(self.config)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._plant = Plant(self.config)
        self._cohorts: list[tuple[Episode, dict, np.ndarray] | None] = []
        self._owner = np.full(self.num_envs, -1)
        self._pending = np.zeros(self.num_envs, dtype=bool)
        self._obs = np.zeros((self.num_envs,) + self.single_observation_space.shape)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._cohorts = []
        self._start(np.ones(self.num_envs, dtype=bool), options)
        self._pending[:] = False
        return self._obs.copy(), self._info()

    def step(self, actions):
        actions = np.asarray(actions)
        reward = np.zeros(self.num_envs)
        terminated = np.zeros(self.num_envs, dtype=bool)
        truncated = np.zeros(self.num_envs, dtype=bool)
        restart = self._pending.copy()
        for c, cohort in enumerate(self._cohorts):
            if cohort is None or cohort[0].done:
                continue
            episode, drivers, idx = cohort
            acts = drive(episode, {self._a: actions[idx]}, drivers)
            obs, r, term, trunc = episode.step(acts)
            # only the members this cohort still owns: one that restarted into a newer
            # cohort (which may sit in an earlier, reused slot) keeps that cohort's values
            mine = self._owner[idx] == c
            own = idx[mine]
            self._obs[own] = obs[mine, self._a]
            reward[own] = r[mine, self._a]
            terminated[own] = term[mine]
            truncated[own] = trunc[mine]
        if restart.any():
            self._start(restart, None)
        self._pending = terminated | truncated
        # A cohort whose members have all moved on to newer cohorts is dropped.
        self._cohorts = [None if k is None or not (self._owner == c).any() else k
                         for c, k in enumerate(self._cohorts)]
        return self._obs.copy(), reward, terminated, truncated, self._info()

    def _start(self, members: np.ndarray, options: dict | None) -> None:
        """A new cohort of ``members``: one draw, one batched Simulation."""
        oc, scenario = draw(self.config, self.np_random, options)
        idx = np.flatnonzero(members)
        episode = Episode(self.config, self._plant.system(oc, idx.size), scenario)
        run = episode.run
        drivers = {} if self.others == "fixed" else {
            a: SupervisorPolicy(run.lam0[:, a], run.K0[:, a])
            for a in range(len(self.config.agents)) if a != self._a}
        c = next((k for k, cohort in enumerate(self._cohorts) if cohort is None),
                 len(self._cohorts))
        if c == len(self._cohorts):
            self._cohorts.append(None)
        self._cohorts[c] = (episode, drivers, idx)
        self._owner[idx] = c
        self._obs[idx] = episode.observations()[:, self._a]

    def _info(self) -> dict:
        t = np.array([self._cohorts[c][0].t for c in self._owner])
        return {"t": t, "_t": np.ones(self.num_envs, dtype=bool)}


__all__ = ["SynergeticTuningVectorEnv"]
