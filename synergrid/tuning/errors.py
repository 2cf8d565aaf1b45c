"""The error the tuning layer raises for bad settings, objectives and checkpoints."""

from __future__ import annotations

from synergrid.errors import SynergridError


class TuningError(SynergridError):
    """A tuning run cannot start or continue (bounds, objective output, checkpoint)."""
