"""Power system stabilisers (``pss_con``): the registry of types, their parameters and
initial states, and the one compiled dispatch the stage calls.

Types (``pss_con`` column 1), one module each:

- 1, 2 :mod:`.conventional`: PST's washout and two lead-lags on the speed (1) or the
  electrical power (2) (docs/theory.md §5.1); STAB1 records become type 1;
- 3 :mod:`.ieeest`: PSS/E's IEEEST (docs/theory.md §12.1);
- 4 :mod:`.st2cut`: PSS/E's ST2CUT (docs/theory.md §12.2);
- 5 :mod:`.stab2a`: PSS/E's STAB2A (docs/models.md, eq. P-2).

Every PSS has :data:`NS` state slots (the most any type needs); a type's unused slots
keep a zero rate.  The parameter row is :mod:`.columns`: the ``pss_con`` columns by name,
then the slots derived here.  The stage hands every PSS the same local signals (rotor
speed, electrical power on the machine base, terminal voltage); the type picks its input.
"""

from __future__ import annotations

import numpy as np
from numba import types

from synergrid._jitcache import kernel
from synergrid.devices.user import UserType, enter, kernels_among, leave
from synergrid.devices.parameters import fill_columns, padded_state_names
from synergrid.devices.spec import ModelSpec
from synergrid.devices.pss import conventional, ieeest, st2cut, stab2a
from synergrid.devices.pss.columns import BATCH_COLUMNS, INPUT, INPUT2, NP, PSS_CON, TYPE
from synergrid.devices.pss.psse import input_refusal
from synergrid.errors import SimulationError

__all__ = ["BATCH_COLUMNS", "NP", "NS", "SPECS", "STAB2A", "TYPE", "TYPES", "evaluate", "init_pss",
           "pss_parameters", "state_names", "STATE_NAMES", "register", "unregister",
           "user_kernels", "USER_SIGNATURE", "USER_FIRST"]

IEEEST, ST2CUT, STAB2A = ieeest.CODE, st2cut.CODE, stab2a.CODE
#: The types whose kernels are compiled only where a case has one (the ``psse`` branch of
#: :func:`evaluate`; ``Static.psse_models``).
PSSE_CODES = (IEEEST, ST2CUT, STAB2A)
#: Each type code and the module that runs it.
TYPES = {conventional.SPEED: conventional, conventional.POWER: conventional,
         IEEEST: ieeest, ST2CUT: st2cut, STAB2A: stab2a}
NS = max(m.NS for m in TYPES.values())
#: The declarations of the types, in code order.
SPECS = (conventional.SPEED_SPEC, conventional.POWER_SPEC, ieeest.SPEC, st2cut.SPEC,
         stab2a.SPEC)
_NAMES = {1: "speed input", 2: "power input", IEEEST: "IEEEST", ST2CUT: "ST2CUT",
          STAB2A: "STAB2A"}


def state_names(kind: float) -> tuple[str, ...]:
    """The names of a type's NS state slots (``parameters.padded_state_names``)."""
    return padded_state_names(TYPES[int(kind)].STATE_NAMES, NS)


#: The state names of each type's NS slots, by type code (user types join on register).
STATE_NAMES = {code: state_names(code) for code in TYPES}

# ---------------------------------------------------------------------------------------
# User stabilisers: a ModelSpec registered from outside the package
# (synergrid.devices.register), run as the user exciters are (docs/architecture.md, "A
# user model library"): its kernel reaches the stage as a first-class function of the
# one signature below (``Static.user_pss``), so the engine's kernels compile once.

#: Type codes from this one on are free for user stabilisers.
USER_FIRST = 100
_A = types.Array(types.float64, 1, "A")
#: A user PSS kernel: ``kernel(p, x, dx, o, w, pe, vt) -> V_s``: the parameter row ``p``
#: (the ``pss_con`` columns by name, :mod:`.columns`), the state and rate vectors with its
#: states from ``x[o]``, the rotor speed ``w``, the electrical power ``pe`` (machine
#: base) and the terminal voltage ``vt``; it writes the rates of its own slots.
USER_SIGNATURE = types.float64(_A, _A, _A, types.intp, types.float64, types.float64,
                               types.float64)


class _UserType(UserType):
    """What the PSS registry reads of a type, for a registered ModelSpec
    (:class:`~synergrid.devices.user.UserType`) and its initial states
    (``spec.initialise(row, pe0, vt0)`` -> (B, ns), the output 0 at rest)."""

    def __init__(self, spec: ModelSpec):
        super().__init__(spec, "PSS", USER_SIGNATURE, USER_FIRST, NS)

    def init(self, row, pe0, vt0):
        return self.SPEC.initialise(row, pe0, vt0)


def register(spec: ModelSpec) -> None:
    """Run the stabiliser of ``spec`` (called by :func:`synergrid.devices.register`)."""
    enter(spec, _UserType(spec), TYPES, _NAMES, STATE_NAMES, NS)


def unregister(spec: ModelSpec) -> None:
    leave(spec, TYPES, _NAMES, STATE_NAMES)


def user_kernels(p: np.ndarray):
    """``Static.user_pss``: (kernels, codes) of the user PSS types among the rows of ``p``
    (B, npss, NP), or None where the case has none (the branch is then not compiled)."""
    return kernels_among(TYPES, p[0, :, TYPE], USER_FIRST)


def pss_parameters(case, overrides: dict, batch: int) -> np.ndarray:
    """The (B, npss, NP) parameter array, checked for each PSS by its type's rules."""
    pss = case.pss_con
    n = len(pss)
    p = np.zeros((batch, n, NP))
    p[..., :PSS_CON.width] = pss.array[:, :PSS_CON.width]
    fill_columns(p, pss, BATCH_COLUMNS, overrides)
    for k in range(n):
        where = _where(case, k)
        kind = p[0, k, TYPE]
        if kind not in TYPES:
            raise SimulationError(f"PSS type {kind:g} is not supported (" + ", ".join(
                f"{c} {name}" for c, name in _NAMES.items()) + ")", device=where)
        row = p[:, k]
        if kind == IEEEST:
            ieeest.derive(row)
        for code, second in ((row[0, INPUT], False), (row[0, INPUT2], True)):
            why = input_refusal(code, allow_none=second) if kind in (IEEEST, ST2CUT) else None
            if why is not None:
                raise SimulationError(f"{_NAMES[int(kind)]}: input code {why}", device=where)
        for bad, message in TYPES[int(kind)].problems(row):
            if np.any(bad):
                raise SimulationError(message, device=where)
    return p


def _where(case, k: int) -> str:
    return f"PSS of machine {int(case.pss_con.machine[k])} {case.where('pss_con', k)}"


def init_pss(p: np.ndarray, pe0: np.ndarray, vt0: np.ndarray) -> np.ndarray:
    """Initial states (B, npss, NS) at the power-flow point (speed 1, electrical power
    ``pe0`` and terminal voltage ``vt0``, each (B, npss)): every output starts at 0."""
    x = np.zeros(p.shape[:2] + (NS,))
    for k in range(p.shape[1]):
        kind = int(p[0, k, TYPE])
        row = p[:, k]
        if TYPES[kind] is conventional:
            u0 = conventional.input_signal(row, np.ones_like(pe0[:, k]), pe0[:, k])
            x[:, k, :conventional.NS] = conventional.init(row, u0)
        else:
            x[:, k, :TYPES[kind].NS] = TYPES[kind].init(row, pe0[:, k], vt0[:, k])
    return x


@kernel
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, w: float, pe: float,
             vt: float, psse=True, user=None) -> float:
    """Rates of the PSS whose states start at ``x[o]`` (its unused slots: 0) and its
    output V_s; ``w`` rotor speed, ``pe`` electrical power (machine base), ``vt``
    terminal voltage.  ``psse`` None: the case has no PSS/E stabiliser (IEEEST,
    ST2CUT, STAB2A), whose kernels are then not compiled (``Static.psse_models``).
    ``user``: ``Static.user_pss``, the kernels and codes of the case's user stabilisers
    (None: none, the branch not compiled)."""
    for k in range(NS):
        dx[o + k] = 0.0
    kind = p[TYPE]
    if user is not None:
        kernels, codes = user
        for j in range(len(kernels)):
            if kind == codes[j]:
                return kernels[j](p, x, dx, o, w, pe, vt)
    if psse is not None:
        if kind == IEEEST:
            return ieeest.evaluate(p, x, dx, o, w, pe, vt)
        if kind == ST2CUT:
            return st2cut.evaluate(p, x, dx, o, w, pe, vt)
        if kind == STAB2A:
            return stab2a.evaluate(p, x, dx, o, pe)
    return conventional.evaluate(p, x, dx, o, pe if kind == conventional.POWER else w)
