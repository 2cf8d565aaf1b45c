"""Turbine-governors (``tg_con``): the registry of types, their parameters, limits and
initial states, and the one compiled dispatch the stage calls.

Types (``tg_con`` column 1), one module each:

- 1 :mod:`.thermal`: PST's simple thermal governor;
- 2 :mod:`.tgov1`: PSS/E's TGOV1;
- 3 :mod:`.ieeeg1`: PSS/E's IEEEG1 (docs/theory.md §12.3);
- 4 :mod:`.hygov`: PSS/E's HYGOV (docs/theory.md §12.4);
- 5 :mod:`.ieesgo`: PSS/E's IEESGO (docs/models.md, eq. G-3).

Every governor has :data:`NS` state slots (the most any type needs); a type's unused
slots keep a zero rate.  The parameter row is :mod:`.columns`: the ``tg_con`` columns by
name, then P_ref (set by the backward initialisation from the power flow's P_m).  Each
type drives the mechanical power (machine base) of its own machine from its rotor speed.
A governor declared outside the package (a ``ModelSpec`` of kind "governor", type code
from :data:`USER_FIRST` on) joins through ``synergrid.devices.register`` and runs as the
user exciters and stabilisers do (its kernel a first-class function of
:data:`USER_SIGNATURE`, ``Static.user_tg``).
"""

from __future__ import annotations

import numpy as np
from numba import types

from synergrid._jitcache import kernel
from synergrid.devices.governors import hygov, ieeeg1, ieesgo, tgov1, thermal
from synergrid.devices.governors.columns import BATCH_COLUMNS, NP, PREF, TG_CON, TYPE
from synergrid.devices.parameters import fill_columns, padded_state_names
from synergrid.devices.spec import ModelSpec
from synergrid.devices.user import UserType, enter, kernels_among, leave
from synergrid.errors import SimulationError

__all__ = ["BATCH_COLUMNS", "NP", "NS", "PREF", "SPECS", "TYPE", "TYPES", "evaluate",
           "governor_parameters", "init_governors", "state_limits", "state_names",
           "STATE_NAMES", "register", "unregister", "user_kernels", "USER_SIGNATURE",
           "USER_FIRST"]

#: Each type code and the module that runs it.
TYPES = {m.CODE: m for m in (thermal, tgov1, ieeeg1, hygov, ieesgo)}
#: The types whose kernels are compiled only where a case has one (the ``psse`` branch of
#: :func:`evaluate`; ``Static.psse_models``).
PSSE_CODES = (tgov1.CODE, ieeeg1.CODE, hygov.CODE, ieesgo.CODE)
NS = max(m.NS for m in TYPES.values())
#: The declarations of the types, in code order.
SPECS = tuple(m.SPEC for m in TYPES.values())
_NAMES = {thermal.CODE: "simple thermal", tgov1.CODE: "TGOV1", ieeeg1.CODE: "IEEEG1",
          hygov.CODE: "HYGOV", ieesgo.CODE: "IEESGO"}


def state_names(kind: float) -> tuple[str, ...]:
    """The names of a type's NS state slots (``parameters.padded_state_names``)."""
    return padded_state_names(TYPES[int(kind)].STATE_NAMES, NS)


#: The state names of each type's NS slots, by type code (user types join on register).
STATE_NAMES = {code: state_names(code) for code in TYPES}

# ---------------------------------------------------------------------------------------
# User governors: a ModelSpec registered from outside the package
# (synergrid.devices.register), run as the user exciters and stabilisers are
# (docs/architecture.md, "A user model library"): its kernel reaches the stage as a
# first-class function of the one signature below (``Static.user_tg``), so the engine's
# kernels compile once.

#: Type codes from this one on are free for user governors.
USER_FIRST = 100
_A = types.Array(types.float64, 1, "A")
#: A user governor kernel: ``kernel(p, x, dx, o, w) -> P_m``: the parameter row ``p``
#: (the ``tg_con`` columns by name, then P_ref: :mod:`.columns`), the state and rate
#: vectors with its states from ``x[o]`` and the rotor speed ``w``; it writes the rates
#: of its own slots and returns the mechanical power (machine base).
USER_SIGNATURE = types.float64(_A, _A, _A, types.intp, types.float64)


class _UserType(UserType):
    """What the governor registry reads of a type, for a registered ModelSpec
    (:class:`~synergrid.devices.user.UserType`): the powers it holds (any: its
    ``initialise`` refuses what it cannot hold), its initial states
    (``spec.initialise(p, pm0)`` -> (B, ns), setting ``p[..., PREF]``) and its non-windup
    bounds (``spec.limits(p, lo, hi)`` on its (B, NP) rows and (B, NS) bounds)."""

    LIMITED = None

    def __init__(self, spec: ModelSpec):
        super().__init__(spec, "governor", USER_SIGNATURE, USER_FIRST, NS)

    def power_range(self, p):
        return np.full(p.shape[0], -np.inf), np.full(p.shape[0], np.inf), "any"

    def init(self, p, pm0):
        return self.SPEC.initialise(p, pm0)

    def limits(self, p, lo, hi) -> None:
        if self.SPEC.limits is not None:
            self.SPEC.limits(p, lo, hi)


def register(spec: ModelSpec) -> None:
    """Run the governor of ``spec`` (called by :func:`synergrid.devices.register`)."""
    enter(spec, _UserType(spec), TYPES, _NAMES, STATE_NAMES, NS)


def unregister(spec: ModelSpec) -> None:
    leave(spec, TYPES, _NAMES, STATE_NAMES)


def user_kernels(p: np.ndarray):
    """``Static.user_tg``: (kernels, codes) of the user governor types among the rows of
    ``p`` (B, ntg, NP), or None where the case has none (the branch is then not
    compiled)."""
    return kernels_among(TYPES, p[0, :, TYPE], USER_FIRST)


def governor_parameters(case, overrides: dict, batch: int) -> np.ndarray:
    """The (B, ntg, NP) parameter array, checked for each governor by its type's rules
    (P_ref is set by :func:`init_governors`)."""
    tg = case.tg_con
    n = len(tg)
    p = np.zeros((batch, n, NP))
    p[..., :TG_CON.width] = tg.array[:, :TG_CON.width]
    fill_columns(p, tg, BATCH_COLUMNS, overrides)
    for k in range(n):
        kind = p[0, k, TYPE]
        if kind not in TYPES:
            raise SimulationError(f"turbine-governor type {kind:g} is not supported (" +
                                  ", ".join(f"{c}: {name}" for c, name in _NAMES.items()) +
                                  ")", device=_where(case, k))
        for bad, message in TYPES[int(kind)].problems(p[:, k]):
            if np.any(bad):
                raise SimulationError(f"{_NAMES[int(kind)]}: {message}", device=_where(case, k))
    return p


def state_limits(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (B, ntg, NS): the non-windup limited states of each type (TGOV1's
    valve, IEEEG1's valve position, HYGOV's gate command); every other state is free."""
    lo = np.full(p.shape[:2] + (NS,), -np.inf)
    hi = np.full(p.shape[:2] + (NS,), np.inf)
    for k in range(p.shape[1]):
        module = TYPES[int(p[0, k, TYPE])]
        limited = module.LIMITED
        if limited is not None:
            slot, low, high = limited
            lo[:, k, slot], hi[:, k, slot] = p[:, k, low], p[:, k, high]
        elif isinstance(module, _UserType):
            module.limits(p[:, k], lo[:, k], hi[:, k])
    return lo, hi


def _where(case, k: int) -> str:
    return f"governor of machine {int(case.tg_con.machine[k])} {case.where('tg_con', k)}"


def init_governors(case, p: np.ndarray, pm0: np.ndarray) -> np.ndarray:
    """Initial states (B, ntg, NS) that hold the mechanical power ``pm0``; sets ``P_ref``."""
    x = np.zeros(p.shape[:2] + (NS,))
    for k in range(p.shape[1]):
        module = TYPES[int(p[0, k, TYPE])]
        low, high, name = module.power_range(p[:, k])
        if np.any(pm0[:, k] > high) or np.any(pm0[:, k] < low):
            raise SimulationError(f"initial mechanical power {pm0[0, k]:.4g} pu (machine base) "
                                  f"is outside {name} = [{np.min(low):g}, {np.max(high):g}]; "
                                  "check the machine base", device=_where(case, k))
        x[:, k, :module.NS] = module.init(p[:, k], pm0[:, k])
    return x


@kernel
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, w: float,
             psse=True, user=None) -> float:
    """Rates of the governor whose states start at ``x[o]`` (its unused slots: 0);
    returns P_m (machine base) at rotor speed ``w``.  ``psse`` None: the case has no
    PSS/E governor (TGOV1, IEEEG1, HYGOV, IEESGO), whose kernels are then not compiled
    (``Static.psse_models``).  ``user``: ``Static.user_tg``, the kernels and codes of
    the case's user governors (None: none, the branch not compiled)."""
    for k in range(NS):
        dx[o + k] = 0.0
    kind = p[TYPE]
    if user is not None:
        kernels, codes = user
        for j in range(len(kernels)):
            if kind == codes[j]:
                return kernels[j](p, x, dx, o, w)
    if psse is not None:
        if kind == tgov1.CODE:
            return tgov1.evaluate(p, x, dx, o, w)
        if kind == ieeeg1.CODE:
            return ieeeg1.evaluate(p, x, dx, o, w)
        if kind == hygov.CODE:
            return hygov.evaluate(p, x, dx, o, w)
        if kind == ieesgo.CODE:
            return ieesgo.evaluate(p, x, dx, o, w)
    return thermal.evaluate(p, x, dx, o, w)
