"""Performance indices and metrics computed from simulation Results.

:mod:`synergrid.analysis.objectives` holds the dissertation's objective functions J
(docs/theory.md §7), each scoring every batch element of a Result at once.
:mod:`synergrid.analysis.modal` (state matrix, modes) and :mod:`synergrid.analysis.cct`
(critical clearing times) are imported from their modules (docs/analysis.md).
"""

from synergrid.analysis.objectives import (ANGLE_REFERENCE, ISE_WEIGHTS, ITAE_WEIGHTS, PENALTY,
                                           SVC_WEIGHT, T_FINAL, angle_deviation, infinite_buses,
                                           integrate, ise, ise_terms, itae, penalise,
                                           tie_line_ise, tie_line_power)

__all__ = ["ise", "ise_terms", "itae", "tie_line_power", "tie_line_ise", "angle_deviation",
           "infinite_buses", "integrate", "penalise", "ISE_WEIGHTS", "ITAE_WEIGHTS",
           "SVC_WEIGHT", "T_FINAL", "PENALTY", "ANGLE_REFERENCE"]
