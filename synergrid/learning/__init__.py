"""Decentralized Q-learning re-tuning of the synergetic controllers (chapter 5).

docs/learning.md.  :func:`run_supervised` runs a scenario with one agent per synergetic
controller (the appendix-E ``rl1a``/``rl2`` pair, :mod:`.rules`), each seeing only its own
generator (:mod:`.performance`) and writing only its own controller's lambda and K;
:mod:`.training` runs many episodes with atomic checkpoints.
"""

from synergrid.learning.performance import KAPPA, LocalWindow, local_window, performance
from synergrid.learning.rules import act, apply_action, greedy, learn, state_of
from synergrid.learning.sampled import IndexSettings, SampledRun, sample_times
from synergrid.learning.supervisor import (Agent, SupervisedRun, SupervisorConfig,
                                           run_supervised, synergetic_keys)

__all__ = ["run_supervised", "SupervisorConfig", "SupervisedRun", "Agent", "synergetic_keys",
           "SampledRun", "IndexSettings", "sample_times", "LocalWindow", "local_window",
           "performance", "KAPPA", "state_of", "greedy", "learn", "act", "apply_action"]
