"""Device models (machines, exciters, PSS, governors, SVCs, induction machines, non-conforming
loads) assembled into a :class:`System`.

``build(case, op)`` initialises every device backwards from the operating point;
the compiled stage evaluation the integrators call is :func:`synergrid.dynamics.system.evaluate`.
Equations: ``docs/models.md``.
"""

from synergrid.dynamics.system import UNSUPPORTED, System, build

__all__ = ["System", "build", "UNSUPPORTED"]
