"""Controller tuning: the dissertation's PSO, batched swarm evaluation, executors.

* :func:`pso` / :func:`psomax` / :func:`resume` — appendix E's constriction PSO
  (docs/theory.md §6), minimisation API, checkpoints (:mod:`synergrid.tuning.pso`);
* :class:`SerialExecutor`, :class:`ProcessExecutor`, :class:`DaskExecutor` — where a
  swarm is evaluated (:mod:`synergrid.tuning.executors`);
* :class:`ParameterSpace`, :class:`SimulationObjective`, :class:`SumObjective` — a flat
  parameter vector mapped onto named controller parameters, and a whole swarm scored as
  one batched simulation (:mod:`synergrid.tuning.objective`).
"""

from synergrid.tuning.errors import TuningError
from synergrid.tuning.executors import (DaskExecutor, Executor, ProcessExecutor, SerialExecutor,
                                        make_executor)
from synergrid.tuning.pso import constriction, pso, psomax, resume

__all__ = ["pso", "psomax", "resume", "constriction", "Executor", "SerialExecutor",
           "ProcessExecutor", "DaskExecutor", "make_executor", "TuningError"]
