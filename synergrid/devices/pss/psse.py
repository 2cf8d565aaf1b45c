"""What the PSS/E stabilisers (IEEEST, ST2CUT) share: the input signal codes and the
output cut-off on the terminal voltage (docs/theory.md §12.1, eq (12.4)).

PSS/E's input codes (ICS, :data:`PSS_INPUT_CODES`): the
engine runs 1 (rotor speed deviation) and 3 (electrical power, pu on the machine base),
and 0 (no input) for ST2CUT's second input; the reader refuses the others by line,
:func:`input_refusal` says why.
"""

from __future__ import annotations

import numpy as np

from synergrid._jitcache import kernel

#: Input codes the engine runs.
SPEED, POWER = 1, 3

#: PSS/E's stabiliser input codes (ICS), and those the engine runs (docs/models.md, "PSS/E
#: stabilisers and governors"); 0 (none) only where a second input may be absent.
PSS_INPUT_CODES = {0: "none", 1: "rotor speed deviation", 2: "bus frequency deviation",
                   3: "electrical power", 4: "accelerating power", 5: "bus voltage",
                   6: "derivative of the bus voltage"}
PSS_INPUTS_RUN = (1, 3)


def input_refusal(code: float, allow_none: bool = False) -> str | None:
    """Why PSS/E input code ``code`` cannot be run, or None when it can."""
    ok = PSS_INPUTS_RUN + ((0,) if allow_none else ())
    if code in ok:
        return None
    return (f"{code:g} is not a supported input (" +
            ", ".join(f"{c} {PSS_INPUT_CODES[c]}" for c in sorted(ok)) + ")")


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


def check_record_input(r, code: str, bus: str, allow_none: bool = False) -> None:
    """Refuse (ValueError, the DYR conversion names the record's line) a record's input
    ``r[code]`` unless the engine runs it from the own bus (``r[bus]`` = 0)."""
    if r[bus] != 0:
        raise ValueError(f"{bus} = {r[bus]:g}: an input from a remote bus is not supported")
    why = input_refusal(r[code], allow_none)
    if why is not None:
        raise ValueError(f"{code} = {why}")
