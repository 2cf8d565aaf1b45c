"""What the PSS/E stabilisers (IEEEST, ST2CUT) share: the input signal codes and the
output cut-off on the terminal voltage (docs/theory.md §12.1, eq (12.4)).

PSS/E's input codes (ICS, :data:`synergrid.case.tables.PSS_INPUT_CODES`): the
engine runs 1 (rotor speed deviation) and 3 (electrical power, pu on the machine base),
and 0 (no input) for ST2CUT's second input; the reader refuses the others by line,
:func:`synergrid.case.tables.input_refusal` says why.
"""

from __future__ import annotations

import numpy as np

from synergrid._jitcache import kernel

#: Input codes the engine runs.
SPEED, POWER = 1, 3


def signal0(code: np.ndarray, pe0: np.ndarray) -> np.ndarray:
    """The steady input of each code at the power-flow point (speed deviation 0)."""
    return np.where(code == POWER, pe0, 0.0)


@kernel
def signal(code: float, w: float, pe: float) -> float:
    """Input ``code``'s signal: the speed deviation w - 1, the electrical power, or 0."""
    if code == SPEED:
        return w - 1.0
    if code == POWER:
        return pe
    return 0.0


def cutoff_window(vcu: np.ndarray, vcl: np.ndarray, base: np.ndarray | float = 0.0
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of the terminal voltage inside which the output passes; a threshold of 0
    is no cut-off (PSS/E's convention); ``base`` is added to a given one (ST2CUT)."""
    lo = np.where(vcl == 0.0, -np.inf, vcl + base)
    hi = np.where(vcu == 0.0, np.inf, vcu + base)
    return lo, hi


@kernel
def cutoff(vs: float, vt: float, lo: float, hi: float) -> float:
    """The output ``vs`` while the terminal voltage is inside [lo, hi], else 0 (eq (12.4))."""
    if vt < lo or vt > hi:
        return 0.0
    return vs
