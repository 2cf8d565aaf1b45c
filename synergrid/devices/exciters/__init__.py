"""Exciters: one module per type behind one interface, and the registry that dispatches.

Types (``exc_con`` column 1; each module's ``SPEC`` declares its parameters once, with
units, ranges, columns and DYR names, and :data:`SPECS` collects them; equations in
docs/models.md, "Exciters"):

- 0 smpexc, :mod:`.smpexc`: PST's simple static exciter (E-2);
- 1, 2 DC1, DC2, :mod:`.dc`: IEEE DC1/DC2 as PST runs them (E-3...E-7);
- 3 ST3, :mod:`.st3`: PST's ST3 with a compound source (E-8, E-9);
- 5, 6, 7, 10, 13 IEEEX1, EXDC2, ESDC2A, IEEET1, ESDC1A, :mod:`.dc`: PSS/E's DC types,
  quadratic saturation (E-10);
- 8 EXST1, :mod:`.exst1`: PSS/E's ST1 (E-11);
- 9 ESST3A, :mod:`.esst3a`: PSS/E's ST3A with its inner loop (E-12);
- 11 SCRX, :mod:`.scrx`: PSS/E's bus- or solid-fed static exciter (E-13);
- 12 IEEET2, :mod:`.ieeet2`: PSS/E's IEEE type 2, rate feedback of V_R (E-14);
- 100 on: user exciters, registered with :func:`synergrid.devices.register` (below).

Every type shares the transducer lag V_TR = V_t/(1 + s T_R) (E-1, computed here) and
five state slots (:data:`NS`); each module declares its code, its ``STATE_NAMES``, its
parameter slots, the columns it reads (``SLOTS``), ``parameters`` and ``initialise``
(backwards from the machine's field voltage), a compiled ``evaluate``, ``efd_is_state``
and ``state_limits``, and whether it feeds on the machine's field current.  numba cannot
call through a table, so :func:`evaluate`, :func:`efd_state` and
:func:`uses_field_current` are one explicit branch chain over :data:`MODULES`.

Limits are physical by default: a non-windup state is held within its limits before a
stage and its outward rate zeroed; ``pst_compat`` reproduces PST's ordering and quirks
for PST's own types (docs/models.md, "PST 3.0 behaviours") and leaves PSS/E's alone.
"""

from __future__ import annotations

import numpy as np
from numba import njit, types

from synergrid._jitcache import guard, kernel
from synergrid.devices.blocks import lag
from synergrid.devices.exciters import dc, esst3a, exst1, ieeet2, scrx, smpexc, st3
from synergrid.devices.exciters.base import (COMMON_COLUMNS, COMPAT, EFD, HEAD, KA, LL, NS,
                                              RF, TA, TB, TC, TR, TYPE, VR, VREF, VRMAX, VRMIN,
                                              VTR, EXC_CON, column_slots, common, layout,
                                              read_columns, where)
from synergrid.devices.parameters import fill_columns, padded_state_names
from synergrid.devices.spec import ModelSpec
from synergrid.devices.user import UserKernel, check, kernels_among
from synergrid.errors import SimulationError

__all__ = ["NS", "NP", "VTR", "LL", "VR", "EFD", "RF", "TYPE", "COMPAT", "VREF", "TR", "KA",
           "TA", "TB", "TC", "VRMAX", "VRMIN", "HEAD", "BATCH_COLUMNS", "MODULES", "NAMES",
           "STATE_NAMES", "SPECS", "EXCITER_TYPES", "EXC_CON",
           "SMPEXC", "DC1", "DC2", "ST3", "IEEEX1", "EXDC2", "ESDC2A", "IEEET1", "EXST1",
           "ESST3A", "SCRX", "IEEET2",
           "exciter_parameters", "init_exciters", "evaluate", "efd_is_state", "efd_state",
           "state_limits", "uses_field_current", "field_current_types", "where", "register",
           "unregister", "user_kernels", "USER_SIGNATURE", "USER_FIRST"]

#: The registry: type code -> the module that runs it (every DC variant runs on :mod:`.dc`).
MODULES = dict(sorted({smpexc.CODE: smpexc, **{code: dc for code in dc.CODES}, st3.CODE: st3,
                       exst1.CODE: exst1, esst3a.CODE: esst3a, scrx.CODE: scrx,
                       ieeet2.CODE: ieeet2}.items()))
#: PST's smppi: declared so that a PST file holding it reads; the engine refuses to run it.
SMPPI_SPEC = ModelSpec("smppi", "exciter", "exc_con", 4,
                       "PST's simple PI exciter (not run by the engine)",
                       tuple(common(n) for n in ("TR", "KA", "TA", "TB", "TC", "VRmax",
                                                 "VRmin")), pst="smppi")
#: Every exciter declaration, by type code (the case layer's EXCITER_TYPES are their
#: layouts).
SPECS: dict[int, ModelSpec] = dict(sorted(
    {**{s.code: s for s in dc.SPECS}, SMPPI_SPEC.code: SMPPI_SPEC,
     **{m.CODE: m.SPEC for m in (smpexc, st3, exst1, esst3a, scrx, ieeet2)}}.items()))
EXCITER_TYPES = {code: layout(spec) for code, spec in SPECS.items()}
_CODE = {EXCITER_TYPES[code].name: code for code in MODULES}
SMPEXC, DC1, DC2, ST3 = _CODE["smpexc"], _CODE["DC1"], _CODE["DC2"], _CODE["ST3"]
IEEEX1, EXDC2, ESDC2A = _CODE["IEEEX1"], _CODE["EXDC2"], _CODE["ESDC2A"]
IEEET1 = _CODE["IEEET1"]
EXST1, ESST3A = _CODE["EXST1"], _CODE["ESST3A"]
SCRX, IEEET2 = _CODE["SCRX"], _CODE["IEEET2"]
#: PSS/E's types with kernels of their own: a case holding one has ``Static.psse_models``
#: (whether the PSS/E machine, PSS and governor kernels compile; the exciter kernels
#: themselves compile by :func:`kinds_present`).
PSSE_CODES = (EXST1, ESST3A, SCRX, IEEET2)
#: The name of each type (EXCITER_TYPES), by type code.
NAMES = {code: EXCITER_TYPES[code].name for code in MODULES}
#: State names of each type's five slots, by type code.
STATE_NAMES = {code: m.STATE_NAMES for code, m in MODULES.items()}
#: Parameter slots per exciter: the common ones and the longest type's own.
NP = max(m.NP for m in MODULES.values())
#: The types that feed on their machine's field current (its module's USES_FIELD_CURRENT).
FIELD_CURRENT_CODES = np.array([c for c, m in MODULES.items() if m.USES_FIELD_CURRENT],
                               dtype=np.float64)
#: ``params`` keys ``exc_con.<name>`` that may vary over the batch: the common columns and
#: the DC types' K_E, T_E, K_F, T_F.
BATCH_COLUMNS = (*COMMON_COLUMNS, "KE", "TE", "KF", "TF")

# ---------------------------------------------------------------------------------------
# User exciters: a ModelSpec registered from outside the package
# (synergrid.devices.register).  The compiled chains below cannot name a module that does
# not exist yet, so a user exciter's kernel reaches the stage as a first-class function
# (a numba cfunc of the one signature below, passed in ``Static.user_exc``): the engine's
# kernels are typed on that signature, not on the function, so they compile once and stay
# in numba's cache for every user exciter (docs/architecture.md, "A user model library").

#: Type codes from this one on are free for user exciters.
USER_FIRST = 100
_A = types.Array(types.float64, 1, "A")
#: A user exciter kernel: ``kernel(p, x, dx, o, vtr, vt, vs) -> E_fd``, the parameter row
#: ``p``, the state and rate vectors with its states from ``x[o]``, the transducer output
#: ``vtr``, the terminal voltage ``vt`` and the supplementary input ``vs``; it writes the
#: rates of its own slots from 1 on (slot 0 is the transducer, E-1).
USER_SIGNATURE = types.float64(_A, _A, _A, types.intp, types.float64, types.float64,
                               types.float64)
class _UserModule:
    """What the exciter registry reads of a module, for a registered ModelSpec: its
    columns 10 on are read into the slots from HEAD on, in its parameters' order."""

    USES_FIELD_CURRENT = False

    def __init__(self, spec: ModelSpec):
        check(spec, "exciter", USER_FIRST)
        if len(spec.states) > NS or spec.states[:1] != ("V_TR",):
            raise ValueError(f"{spec.name}: an exciter has at most {NS} states, the first "
                             "the transducer V_TR")
        self.SPEC, self.CODE, self.LAYOUT = spec, spec.code, layout(spec)
        self.SLOTS = column_slots(spec.params)
        self.NP = HEAD + len(self.SLOTS)
        self.STATE_NAMES = padded_state_names(tuple(spec.states), NS)
        self.kernel = UserKernel(spec.kernel, USER_SIGNATURE)

    def parameters(self, case, p, rows, overrides) -> None:
        read_columns(p, case, rows, self.LAYOUT, self.SLOTS, overrides)
        if self.SPEC.parameters is not None:
            self.SPEC.parameters(case, p, rows, overrides)

    def initialise(self, case, p, x, rows, efd0, vt0, vt_ph, it_ph) -> None:
        self.SPEC.initialise(case, p, x, rows, efd0, vt0)

    def state_limits(self, p, lo, hi) -> None:
        if self.SPEC.limits is not None:
            self.SPEC.limits(p, lo, hi)


def register(spec: ModelSpec) -> None:
    """Run the exciter of ``spec`` (called by :func:`synergrid.devices.register`)."""
    module = _UserModule(spec)
    if module.NP > NP:
        raise ValueError(f"{spec.name}: at most {NP - HEAD} columns of its own")
    MODULES[spec.code] = module
    SPECS[spec.code] = spec
    EXCITER_TYPES[spec.code] = module.LAYOUT
    NAMES[spec.code] = spec.name
    STATE_NAMES[spec.code] = module.STATE_NAMES


def unregister(spec: ModelSpec) -> None:
    for table in (MODULES, SPECS, EXCITER_TYPES, NAMES, STATE_NAMES):
        table.pop(spec.code, None)


def user_kernels(p: np.ndarray):
    """``Static.user_exc``: (kernels, codes) of the user exciter types among the rows of
    ``p`` (B, nexc, NP), or None where the case has none (the branch is then not
    compiled)."""
    return kernels_among(MODULES, p[0, :, TYPE], USER_FIRST)


def exciter_parameters(case, overrides: dict, batch: int, pst_compat: bool) -> np.ndarray:
    """The (B, nexc, NP) parameter array (V_ref is set by :func:`init_exciters`)."""
    exc = case.exc_con
    types = np.rint(exc.type).astype(int)
    for k, t in enumerate(types):
        if t not in MODULES:
            lay = EXCITER_TYPES.get(int(t))
            name = lay.name if lay is not None else f"type {t}"
            known = ", ".join(f"{c} ({EXCITER_TYPES[c].name})" for c in MODULES)
            raise SimulationError(f"exciter {name} (exc_con type {t}) is not supported; "
                                  f"supported: {known}", device=where(case, k))
    p = np.zeros((batch, len(exc), NP))
    p[..., TYPE] = types
    fill_columns(p, exc, COMMON_COLUMNS, overrides)
    pst_types = np.isin(types, (SMPEXC, DC1, DC2, ST3))
    p[..., COMPAT] = np.where(pst_types, 1.0 if pst_compat else 0.0, 0.0)
    for module, rows in _groups(types):
        module.parameters(case, p, rows, overrides)
    return p


def _groups(types: np.ndarray):
    """(module, exciter rows) for each module with exciters of its types in the case."""
    for module in dict.fromkeys(MODULES.values()):
        rows = np.flatnonzero([MODULES[int(t)] is module for t in types])
        if rows.size:
            yield module, rows


def init_exciters(case, p: np.ndarray, efd0: np.ndarray, vt0: np.ndarray,
                  vt_ph: np.ndarray | None = None,
                  it_ph: np.ndarray | None = None) -> np.ndarray:
    """Initial states (B, nexc, NS) from each machine's field voltage ``efd0`` and terminal
    voltage ``vt0``; sets ``p[..., VREF]`` (and the data-derived slots such as a K_E of 0).

    Each type initialises backwards through its own chain (its module's ``initialise``);
    ``vt_ph``, ``it_ph`` are the terminal voltage and current phasors (machine base) the
    compound sources need.  Unused slots hold E_fd0 with zero rates.  PST's quirks
    follow each exciter's ``COMPAT`` slot (set by :func:`exciter_parameters`).
    """
    x = np.zeros(p.shape[:2] + (NS,))
    x[..., VTR] = vt0
    x[..., VR] = efd0
    x[..., EFD] = efd0
    x[..., RF] = efd0
    for k in range(p.shape[1]):
        if np.any(p[:, k, KA] == 0):
            raise SimulationError("K_A = 0: the regulator gain must be non-zero",
                                  device=where(case, k))
    for module, rows in _groups(np.rint(p[0, :, TYPE]).astype(int)):
        module.initialise(case, p, x, rows, efd0, vt0, vt_ph, it_ph)
    return x


def state_limits(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (B, nexc, NS): the fixed bounds of the non-windup limited states
    (+-inf elsewhere; bounds that move with V_t or I_fd are applied by :func:`evaluate`)."""
    lo = np.full(p.shape[:2] + (NS,), -np.inf)
    hi = np.full(p.shape[:2] + (NS,), np.inf)
    for module, rows in _groups(np.rint(p[0, :, TYPE]).astype(int)):
        sub_lo, sub_hi = lo[:, rows], hi[:, rows]
        module.state_limits(p[:, rows], sub_lo, sub_hi)
        lo[:, rows], hi[:, rows] = sub_lo, sub_hi
    return lo, hi


def efd_is_state(p: np.ndarray) -> np.ndarray:
    """Whether E_fd is a state, per exciter of a (..., NP) parameter array."""
    flat = p.reshape(-1, p.shape[-1])
    return np.array([efd_state(row) for row in flat], dtype=bool).reshape(p.shape[:-1])


def field_current_types(p: np.ndarray) -> np.ndarray:
    """Whether each exciter (of a (..., NP) parameter array) feeds on its machine's field
    current."""
    return np.isin(p[..., TYPE], FIELD_CURRENT_CODES)


@njit(cache=True)
def efd_state(p: np.ndarray) -> bool:
    """Whether the exciter with parameter row ``p`` holds E_fd as its state slot EFD."""
    kind = p[TYPE]
    if kind == SMPEXC:
        return smpexc.efd_is_state(p)
    if kind == ST3:
        return st3.efd_is_state(p)
    if kind == EXST1:
        return exst1.efd_is_state(p)
    if kind == ESST3A:
        return esst3a.efd_is_state(p)
    if kind == SCRX:
        return scrx.efd_is_state(p)
    if kind == IEEET2:
        return ieeet2.efd_is_state(p)
    return dc.efd_is_state(p)


@kernel
def uses_field_current(p: np.ndarray) -> bool:
    """Whether the exciter needs its machine's field current at every stage."""
    for code in FIELD_CURRENT_CODES:
        if p[TYPE] == code:
            return True
    return False


#: The built-in modules, in the order of :func:`kinds_present`'s tuple.
KINDS = tuple(dict.fromkeys(m for c, m in MODULES.items() if c < USER_FIRST))
_SMPEXC_K, _DC_K, _ST3_K, _EXST1_K, _ESST3A_K, _SCRX_K, _IEEET2_K = (
    KINDS.index(m) for m in (smpexc, dc, st3, exst1, esst3a, scrx, ieeet2))
#: :func:`evaluate`'s default: every built-in module compiled.
ALL_KINDS = (True,) * len(KINDS)


def kinds_present(types: np.ndarray) -> tuple:
    """For each module of :data:`KINDS`, True if an exciter of type codes ``types`` runs
    on it, else None: ``Static.exc_kinds``, the ``kinds`` of :func:`evaluate` (user types
    are ``Static.user_exc``'s)."""
    used = {MODULES[int(c)] for c in np.rint(types).astype(int) if c < USER_FIRST}
    return tuple(True if m in used else None for m in KINDS)


@kernel
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, vt: float,
             vs: float, vs_vex: float, vd: float, vq: float, idg: float, iqg: float,
             ifd: float, kinds=ALL_KINDS, user=None) -> tuple[float, float]:
    """Rates of the exciter whose states start at ``x[o]``; returns (E_fd, field voltage).

    ``vs`` is the supplementary input (PSS output plus any controller signal) at this
    stage; ``vs_vex`` the one that PST's simple exciter with T_A = 0 uses for the applied
    field voltage (the same value except under pst_compat at the first stage of a PST
    step).  ``vd, vq, idg, iqg`` (machine frame, machine base) and the field current
    ``ifd`` feed the static exciters' sources and limits.  ``kinds``: which built-in
    modules the case uses (:func:`kinds_present`, ``Static.exc_kinds``); a module whose
    entry is None is not compiled (its guard below compiles to a constant; the cold
    start, docs/performance.md).  ``user``: ``Static.user_exc``, the kernels and codes of
    the case's user exciters (None: none, the branch not compiled).
    """
    vtr, dx[o + VTR] = lag(x[o + VTR], vt, 1.0, p[TR])
    dx[o + LL] = 0.0
    dx[o + VR] = 0.0
    dx[o + EFD] = 0.0
    dx[o + RF] = 0.0
    kind = p[TYPE]
    if kind == SMPEXC:
        return _smpexc(kinds[_SMPEXC_K], p, x, dx, o, vtr, vs, vs_vex)
    if kind == ST3:
        efd = _st3(kinds[_ST3_K], p, x, dx, o, vtr, vs, vd, vq, idg, iqg, ifd)
        return efd, efd
    if kind == EXST1:
        efd = _exst1(kinds[_EXST1_K], p, x, dx, o, vtr, vt, vs, ifd)
        return efd, efd
    if kind == ESST3A:
        efd = _esst3a(kinds[_ESST3A_K], p, x, dx, o, vtr, vs, vd, vq, idg, iqg, ifd)
        return efd, efd
    if kind == SCRX:
        efd = _scrx(kinds[_SCRX_K], p, x, dx, o, vtr, vt, vs, ifd)
        return efd, efd
    if kind == IEEET2:
        efd = _ieeet2(kinds[_IEEET2_K], p, x, dx, o, vtr, vs)
        return efd, efd
    if user is not None:
        kernels, codes = user
        for j in range(len(kernels)):
            if kind == codes[j]:
                efd = kernels[j](p, x, dx, o, vtr, vt, vs)
                return efd, efd
    efd = _dc(kinds[_DC_K], p, x, dx, o, vtr, vt, vs)
    return efd, efd


# One guard per built-in module: ``on`` None (no exciter of the module in the case)
# compiles to a constant, and numba never compiles the module's kernel; otherwise the
# module's kernel is called from evaluate directly (the guard is inlined, _jitcache.guard).

@guard((0.0, 0.0))
def _smpexc(on, p, x, dx, o, vtr, vs, vs_vex):
    return smpexc.evaluate(p, x, dx, o, vtr, vs, vs_vex)


@guard(0.0)
def _dc(on, p, x, dx, o, vtr, vt, vs):
    return dc.evaluate(p, x, dx, o, vtr, vt, vs)


@guard(0.0)
def _st3(on, p, x, dx, o, vtr, vs, vd, vq, idg, iqg, ifd):
    return st3.evaluate(p, x, dx, o, vtr, vs, vd, vq, idg, iqg, ifd)


@guard(0.0)
def _exst1(on, p, x, dx, o, vtr, vt, vs, ifd):
    return exst1.evaluate(p, x, dx, o, vtr, vt, vs, ifd)


@guard(0.0)
def _esst3a(on, p, x, dx, o, vtr, vs, vd, vq, idg, iqg, ifd):
    return esst3a.evaluate(p, x, dx, o, vtr, vs, vd, vq, idg, iqg, ifd)


@guard(0.0)
def _scrx(on, p, x, dx, o, vtr, vt, vs, ifd):
    return scrx.evaluate(p, x, dx, o, vtr, vt, vs, ifd)


@guard(0.0)
def _ieeet2(on, p, x, dx, o, vtr, vs):
    return ieeet2.evaluate(p, x, dx, o, vtr, vs)
