"""Reinforcement-learning environments over the batched engine (chapter 5; docs/learning.md).

- :class:`SynergeticTuningEnv`: Gymnasium, one agent = one generator's controller;
- :class:`SynergeticTuningVectorEnv`: N of them as one batch (next-step autoreset);
- :class:`SynergeticTuningParallelEnv`: PettingZoo, every controlled generator an agent;
- :class:`SupervisorPolicy`: the appendix-E supervisor as a policy of these.

Needs the ``rl`` extra (gymnasium, pettingzoo).
"""

from synergrid.envs.core import EnvConfig, ScenarioDistribution
from synergrid.envs.gym_env import SynergeticTuningEnv
from synergrid.envs.parallel import SynergeticTuningParallelEnv
from synergrid.envs.policies import SupervisorPolicy
from synergrid.envs.vector import SynergeticTuningVectorEnv

__all__ = ["SynergeticTuningEnv", "SynergeticTuningVectorEnv", "SynergeticTuningParallelEnv",
           "SupervisorPolicy", "EnvConfig", "ScenarioDistribution", "ENV_ID"]

#: The Gymnasium id of :class:`SynergeticTuningEnv` (``gymnasium.make(ENV_ID, config=...)``).
ENV_ID = "synergrid/SynergeticTuning-v0"


def _register() -> None:
    import gymnasium

    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="synergrid.envs.gym_env:SynergeticTuningEnv")


_register()
