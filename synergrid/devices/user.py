"""What the user model library's kinds share (docs/architecture.md, "A user model
library"): a model registered from outside the package (``synergrid.devices.register``)
runs through its kind's compiled dispatch as a *first-class function* of the kind's one
signature (:class:`UserKernel`), so that the engine's kernels are typed on the signature,
not on the function, compile once and stay in numba's cache.

- :class:`UserKernel`: the wrapper of a user kernel (exciters, stabilisers, governors);
- :func:`check`: the rules every registered declaration of a kind that runs obeys;
- :class:`UserType`: what a kind's type table reads of a registered stabiliser or
  governor (its states, its checks, its kernel);
- :func:`enter`, :func:`leave`: a registered type into and out of its kind's tables;
- :func:`kernels_among`: ``Static.user_exc``, ``user_pss``, ``user_tg`` of a case.
"""

from __future__ import annotations

import warnings

import numpy as np
from numba import cfunc
from numba.core.types import WrapperAddressProtocol

from synergrid.devices.parameters import padded_state_names
from synergrid.devices.spec import ModelSpec

# numba marks first-class functions experimental; the engine relies on them only for
# user models, and tests/test_user_model.py runs one of each kind.
warnings.filterwarnings("ignore", message="First-class function type feature is experimental")


class UserKernel(WrapperAddressProtocol):
    """A user kernel compiled as a cfunc of its kind's one fixed ``signature`` (an
    exciter's ``exciters.USER_SIGNATURE``, a stabiliser's ``pss.USER_SIGNATURE``, a
    governor's ``governors.USER_SIGNATURE``), as numba passes a first-class function (its
    type is the signature, so the callers' cache holds)."""

    def __init__(self, func, signature):
        py = getattr(func, "py_func", func)
        self.sig = signature
        try:     # numba's own cache, by the function's file (a stale entry is recompiled)
            self.cfunc = cfunc(signature, cache=True)(py)
        except RuntimeError:    # defined where numba cannot cache (no source file)
            self.cfunc = cfunc(signature)(py)

    def __wrapper_address__(self) -> int:
        return self.cfunc.address

    def signature(self):
        return self.sig


def check(spec: ModelSpec, kind: str, first: int) -> None:
    """Refuse a declaration of ``kind`` that cannot run: no kernel or no initialise, or a
    type code below the kind's first free one."""
    if spec.kernel is None or spec.initialise is None:
        raise ValueError(f"{spec.name}: a user {kind} needs a kernel and an initialise")
    if spec.code < first:
        raise ValueError(f"{spec.name}: user {kind} type codes start at {first}")


class UserType:
    """What a kind's type table reads of a registered stabiliser or governor: its
    declaration, its states (1 to ``ns``), its checks (none beyond its parameters'
    ranges) and its kernel; the kind's subclass adds its initialisation."""

    def __init__(self, spec: ModelSpec, kind: str, signature, first: int, ns: int):
        check(spec, kind, first)
        if not 0 < len(spec.states) <= ns:
            raise ValueError(f"{spec.name}: a {kind} has 1 to {ns} states")
        self.SPEC, self.NS, self.STATE_NAMES = spec, len(spec.states), tuple(spec.states)
        self.kernel = UserKernel(spec.kernel, signature)

    def problems(self, row):
        return ()


def enter(spec: ModelSpec, entry, types: dict, names: dict, state_names: dict,
          ns: int) -> None:
    """Type ``spec.code`` of a kind runs ``entry``: its tables of types, names and state
    names (padded to the kind's ``ns`` slots) gain it."""
    types[spec.code] = entry
    names[spec.code] = spec.name
    state_names[spec.code] = padded_state_names(entry.STATE_NAMES, ns)


def leave(spec: ModelSpec, *tables: dict) -> None:
    """Type ``spec.code`` out of a kind's ``tables`` again."""
    for table in tables:
        table.pop(spec.code, None)


def kernels_among(types: dict, codes, first: int):
    """(kernels, float codes) of the user types of ``types`` (code -> its entry, with a
    ``kernel``; user codes from ``first`` on) among the type ``codes`` of a case's rows,
    or None where it has none (the branch of the dispatch is then not compiled):
    ``Static.user_exc``, ``user_pss``, ``user_tg``."""
    found = sorted({int(c) for c in codes} & {c for c in types if c >= first})
    if not found:
        return None
    return (tuple(types[c].kernel for c in found), np.array(found, dtype=np.float64))
