"""STATCOMs: a voltage-source converter behind a reactance, as a controlled current source.

The model is the core of the WECC generic STATCOM, SVSMO3 (PSLF ``svsmo3``, PSS/E
``SVSMO3T2``; docs/models.md "STATCOMs", eqs. S-3...S-6), declared once as :data:`SPEC`
(its ``statcom_con`` layout, :data:`TABLE_SPEC`, and its SVSMO3T2 DYR record derive from
it):

- the bus voltage is measured through a lead-lag (1 + s T_c)/(1 + s T_b) (S-3);
- a PI regulator with droop X_c orders the reactive current from the error
  V_ref + u - V_m - X_c I_q, its order limited to +-I_max and, for a converter of voltage
  |E| = |V| + X_t I_q behind its coupling reactance X_t, to the current that keeps |E|
  within E_max (S-4); the integrator does not wind up;
- the converter's current control follows the order with the lag T_o (S-5).

The current I_q (capacitive positive) is injected in quadrature with the bus voltage
whatever its magnitude (eq. N-4): the STATCOM's reactive power falls as |V|, an SVC's as
|V|^2, which is why a STATCOM of the same rating holds a faulted bus better.  The
SVSMO3 functions this model leaves out are named in docs/models.md (short-term rating,
deadbands, slow reset, voltage-dependent blocking, shunt switching, non-linear droop).

States, three per STATCOM: the measurement lag, the PI integrator (its output, the
current order of zero error; pu) and the current I_q.  Parameters and states are per
unit on the system base (the table's STATCOM-base gains, rating and reactances
converted once).  ``u`` is the supplementary input, added to V_ref, where a damping
controller (:class:`~synergrid.control.SVCDampingController`) puts its signal.

The device's registry line (:data:`synergrid.devices.registry.DEVICES`) takes the
functions :func:`parameters`, :func:`initialise`, :func:`labels`, :func:`bus` and
:func:`state_limits` as they are, and ``engine.stage.evaluate`` calls :func:`stage`.
"""

from __future__ import annotations

import warnings

import numpy as np
from numba import njit

from synergrid._jitcache import guard
from synergrid.devices.blocks import T_MIN, nonwindup
from synergrid.devices.spec import NOT_STORED, Column, DeviceOutput, ModelSpec, Param, TableSpec
from synergrid.errors import SimulationError

TABLE = "statcom_con"
NS = 3
VM, ZI, IQ = 0, 1, 2
STATE_NAMES = ("V_meas", "pi_integrator", "I_q")
#: The parameters ``statcom_con`` stores (declared once: :data:`SPEC` holds them, with the
#: SVSMO3T2 record's others).
_STORED = (
    Param("mva", "MVA", "STATCOM base", 100.0, positive=True, dyr="STBASE"),
    Param("Imax", "pu", "current rating, capacitive and inductive (STATCOM base)",
          1.0, positive=True, dyr="Imax1"),
    Param("Xc", "pu", "droop: reactance of the current compensation (STATCOM base)",
          nonnegative=True, dyr="Xc0"),
    Param("Kp", "pu", "voltage regulator proportional gain (current per voltage)",
          nonnegative=True),
    Param("Ki", "pu/s", "voltage regulator integral gain", nonnegative=True),
    Param("Tc", "s", "voltage measurement lead", nonnegative=True, dyr="Tc1"),
    Param("Tb", "s", "voltage measurement lag (0: none)", nonnegative=True, dyr="Tb1"),
    Param("To", "s", "converter current-control lag", 0.01, positive=True),
    Param("Xt", "pu", "converter coupling reactance (STATCOM base; 0: no converter "
          "voltage limit)", nonnegative=True, dyr=None),
    Param("Emax", "pu", "converter voltage limit (0: none)", nonnegative=True, dyr=None))
#: Parameter slot of each column read from the table: the stored parameters but the base,
#: in declaration order; then the derived V_ref.
_COLUMNS = {p.name: k for k, p in enumerate(q for q in _STORED if q.name != "mva")}
IMAX, XC, KP, KI, TC, TB, TO, XT, EMAX = (
    _COLUMNS[n] for n in ("Imax", "Xc", "Kp", "Ki", "Tc", "Tb", "To", "Xt", "Emax"))
VREF = len(_COLUMNS)
NP = VREF + 1
#: The columns ``params`` may vary over the batch (``statcom_con.Kp``, ...).
BATCH_COLUMNS = ("Imax", "Xc", "Kp", "Ki", "Tc", "Tb", "To")


def bus(ctx) -> np.ndarray:
    """The bus row of each STATCOM (``DeviceType.bus``)."""
    if not ctx.case.has(TABLE):
        return np.zeros(0, dtype=np.int64)
    t = ctx.case.table(TABLE)
    return np.asarray(ctx.op.index.positions(t.bus, case=ctx.case, table=TABLE),
                      dtype=np.int64)


def labels(ctx) -> np.ndarray:
    """Each STATCOM's bus number (its state names: ``statcom101.I_q``)."""
    if not ctx.case.has(TABLE):
        return np.zeros(0, dtype=int)
    return np.rint(ctx.case.table(TABLE).bus).astype(int)


def parameters(ctx) -> np.ndarray:
    """(B, n, NP) parameters on the system base from ``statcom_con`` and the batch
    overrides of its :data:`BATCH_COLUMNS`; refuses a row it cannot run."""
    case, B = ctx.case, ctx.batch
    if not case.has(TABLE):
        return np.zeros((B, 0, NP))
    t = case.table(TABLE)
    n = len(t)
    over = ctx.overrides.get(TABLE, {})
    p = np.zeros((B, n, NP))
    for name, slot in _COLUMNS.items():
        p[..., slot] = over[name] if name in over else np.broadcast_to(t[name], (B, n))
    ratio = (t.mva / case.basmva)[None, :]
    p[..., IMAX] *= ratio          # currents and gains (current per voltage) to system base
    p[..., KP] *= ratio
    p[..., KI] *= ratio
    p[..., XC] /= ratio            # reactances (voltage per current) to system base
    p[..., XT] /= ratio
    for k in range(n):
        w = f"STATCOM at bus {int(t.bus[k])} {case.where(TABLE, k)}"
        row = p[:, k]
        if np.any(row[:, TO] < T_MIN):
            raise SimulationError("the converter's current-control lag T_o (statcom_con "
                                  "column 10) must be > 0: the current is a state", device=w)
        if np.any(row[:, IMAX] <= 0):
            raise SimulationError("the current rating I_max (statcom_con column 4) must be "
                                  "> 0", device=w)
        if np.any(row[:, KP] + row[:, KI] == 0):
            raise SimulationError("the voltage regulator has no gain: K_p = K_i = 0 "
                                  "(statcom_con columns 6-7)", device=w)
        if np.any((row[:, EMAX] > 0) != (row[:, XT] > 0)):
            raise SimulationError("the converter voltage limit needs both X_t and E_max "
                                  "(statcom_con columns 11-12), or neither", device=w)
    return p


def initialise(ctx, p: np.ndarray) -> np.ndarray:
    """(B, n, NS) initial states, and V_ref, from the load flow: the STATCOM takes the
    reactive generation at its bus that no machine takes, I_q0 = Q_g/V_0 (system base);
    the measurement sits at V_0, the integrator at I_q0, and V_ref = V_0 + X_c I_q0 holds
    the error at zero (eqs. S-3...S-5)."""
    rows = bus(ctx)
    x = np.zeros(p.shape[:2] + (NS,))
    if not rows.size:
        return x
    v0 = ctx.op.V[rows]
    iq0 = ctx.q_rest[rows] / v0
    hi = np.min(_capacitive_limit(p, v0[None, :]), axis=0)
    lo = np.max(-p[..., IMAX], axis=0)
    for k in np.flatnonzero((iq0 > hi + 1e-9) | (iq0 < lo - 1e-9)):
        t = ctx.case.table(TABLE)
        raise SimulationError(
            f"the initial current I_q0 = Q_g/V_0 = {iq0[k]:.4g} pu (system base) is outside "
            f"[{lo[k]:.4g}, {hi[k]:.4g}]: the load flow asks for more reactive power than the "
            "STATCOM has", device=f"STATCOM at bus {int(t.bus[k])} {ctx.case.where(TABLE, k)}")
    x[..., VM] = v0
    x[..., ZI] = iq0
    x[..., IQ] = iq0
    p[..., VREF] = v0 + p[..., XC] * iq0
    return x


def _capacitive_limit(p: np.ndarray, v):
    """The largest capacitive current: I_max, and with a converter voltage limit the
    current that keeps |V| + X_t I_q <= E_max (S-4)."""
    xt = np.where(p[..., XT] > 0, p[..., XT], 1.0)
    e = np.where(p[..., EMAX] > 0, np.maximum((p[..., EMAX] - v) / xt, 0.0), np.inf)
    return np.minimum(p[..., IMAX], e)


def state_limits(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi), each (B, n, NS): the integrator and the current within +-I_max."""
    lo = np.full(p.shape[:2] + (NS,), -np.inf)
    hi = np.full(p.shape[:2] + (NS,), np.inf)
    for slot in (ZI, IQ):
        lo[..., slot] = -p[..., IMAX]
        hi[..., slot] = p[..., IMAX]
    return lo, hi


@njit(cache=True)
def evaluate(p: np.ndarray, x: np.ndarray, dx: np.ndarray, o: int, v: float,
             u: float) -> None:
    """Rates of the STATCOM whose states start at ``x[o]``, at bus voltage ``v`` and
    supplementary input ``u`` (eqs. S-3...S-5)."""
    if p[TB] >= T_MIN:
        a = p[TC] / p[TB]
        vm = a * v + (1.0 - a) * x[o + VM]
        dx[o + VM] = (v - x[o + VM]) / p[TB]
    else:
        vm = v
        dx[o + VM] = 0.0
    imax = p[IMAX]
    cap = imax
    if p[EMAX] > 0.0:
        cap = min(imax, max((p[EMAX] - v) / p[XT], 0.0))
    z = min(max(x[o + ZI], -imax), imax)
    err = p[VREF] + u - vm - p[XC] * x[o + IQ]
    order = p[KP] * err + z
    rate = p[KI] * err
    if (order >= cap and rate > 0.0) or (order <= -imax and rate < 0.0):
        rate = 0.0
    dx[o + ZI] = nonwindup(z, rate, -imax, imax)
    order = min(max(order, -imax), cap)
    dx[o + IQ] = (order - x[o + IQ]) / p[TO]


@guard()
def stage(ret, p: np.ndarray, x: np.ndarray, dx: np.ndarray, off: int, Vr: np.ndarray,
          u_bus: np.ndarray, u0: int) -> None:
    """Every STATCOM's rates (``ret``: ``Static.statcom_ret``, None without STATCOMs, when
    nothing is compiled: a guard, inlined into the stage); STATCOM ``k`` reads input
    ``u_bus[u0 + k]``."""
    for k in range(ret.size):
        evaluate(p[k], x, dx, off + NS * k, abs(Vr[ret[k]]), u_bus[u0 + k])


#: SVSMO3T2's record: 20 ICONs, then 44 CONs (PSS/E Model Library 35, "SVSMO3T2", CON(J)
#: ... CON(J+43); docs/models.md "STATCOMs" names the sources of this order).
ICONS = ("RBUS", "ECAP", "FLAG1", "FLAG2",
         *(f"MSS{k}{what}" for k in range(1, 9) for what in ("BUS", "ID")))
CONS = ("Xc0", "Tc1", "Tb1", "Kp", "Ki", "Vemax", "Vemin", "To", "Imax1", "dbd", "Kdbd",
        "Tdbd", "Kpr", "Kir", "Idbd", "Vrmax", "Vrmin", "Ishrt", "UV1", "UV2", "OV1", "OV2",
        "Vtrip", "Tdelay1", "Tdelay2", "Vrefmax", "Vrefmin", "Tc2", "Tb2", "I2t", "Reset",
        "hyst", "Xc1", "Xc2", "Xc3", "V1", "V2", "Tmssbrk", "Tout", "TdelLC", "Iupr", "Ilwr",
        "Sdelay", "STBASE")
#: The record's functions the engine leaves out, each off at the value given (a record
#: with another is refused, naming it): the shunt switching, slow reset, non-linear droop,
#: deadband, transient-gain lead-lag and short-term rating.
OFF = {"ECAP": 0.0, "FLAG1": 0.0, "FLAG2": 0.0, "Kpr": 0.0, "Kir": 0.0, "dbd": 0.0,
       "Tc2": 0.0, "Tb2": 0.0, "Ishrt": 1.0}
#: Thresholds of functions the engine leaves out that act only beyond them (the record is
#: read, with a warning naming them and their values: docs/models.md "STATCOMs").
THRESHOLDS = ("Vemax", "Vemin", "UV1", "UV2", "OV1", "OV2", "Vtrip", "Vrefmax", "Vrefmin")


def _off(name: str) -> Param:
    """A record parameter of a function the engine leaves out (not stored)."""
    icon = name in ICONS
    what = ("MSS device ID" if name.endswith("ID") and icon else
            "MSS device bus" if name.startswith("MSS") else
            {"RBUS": "regulated bus (0: its own)", "ECAP": "shunt switching on (1) / off (0)",
             "FLAG1": "slow reset on (1) / off (0)", "FLAG2": "non-linear droop on (1) / off "
             "(0)"}.get(name, "of a function the engine leaves out (docs/models.md)"))
    if name in OFF:
        what += f"; must be {OFF[name]:g}"
    elif name in THRESHOLDS:
        what += "; its threshold is warned of"
    check = "text" if icon and name.endswith("ID") else "integer" if icon else ""
    return Param(name, "-", what, OFF.get(name, 0.0), column=NOT_STORED, dyr_check=check)


def _dyr_row(values: dict) -> dict:
    """The columns an SVSMO3T2 record gives other than one-to-one (none).  Refuses a
    record with one of the functions the engine leaves out switched on (:data:`OFF`) or a
    remote regulated bus (``RBUS`` other than 0 or the device's bus ``IBUS``), and warns
    of the :data:`THRESHOLDS` of those it reads past."""
    on = [f"{n} = {values[n]:g}" for n, off in OFF.items() if values[n] != off]
    if on:
        raise ValueError(f"{', '.join(on)}: the engine runs SVSMO3T2's core and leaves "
                         "these functions out (they must be " +
                         ", ".join(f"{n} = {v:g}" for n, v in OFF.items()) + ")")
    if values["RBUS"] not in (0.0, values["IBUS"]):
        raise ValueError(f"RBUS = {values['RBUS']:g}: the engine's STATCOM regulates its own "
                         f"bus ({values['IBUS']:g}), not a remote one")
    warnings.warn("read as SVSMO3T2's core, which holds no error limit, undervoltage or "
                  "overvoltage blocking, trip or V_ref limit: the run is the record's only "
                  "while these thresholds are not reached (" +
                  ", ".join(f"{n} = {values[n]:g}" for n in THRESHOLDS) + ")", stacklevel=2)
    return {}


#: The STATCOM's one declaration: its parameters (unit, range, default, ``statcom_con``
#: column, SVSMO3T2 name), the SVSMO3T2 record order, states, equations, functions and
#: recorded signal (its current I_q).  The DYR record names a FACTS device of the RAW
#: file (``ModelSpec.dyr_facts``), not a generator.
_IN_RECORD = {p.dyr_name for p in _STORED}
SPEC = ModelSpec(
    "SVSMO3 (core)", "statcom", TABLE, 0,
    "WECC generic STATCOM: a current source in quadrature behind the converter reactance",
    params=(*_STORED, *(_off(n) for n in (*ICONS, *CONS) if n not in _IN_RECORD)),
    states=STATE_NAMES, equations="docs/models.md S-3...S-6, N-4",
    dyr="SVSMO3T2", dyr_record=(*ICONS, *CONS), dyr_facts=True, dyr_row=_dyr_row,
    parameters=parameters, initialise=initialise, kernel=evaluate,
    outputs=(DeviceOutput("I_statcom", "states", IQ, "pu (system base, capacitive > 0)"),))

#: The ``statcom_con`` layout: number and bus, then :data:`SPEC`'s parameters in order.
TABLE_SPEC = TableSpec(
    TABLE, "STATCOMs: the WECC generic STATCOM SVSMO3 (its core), on the STATCOM base",
    (Column("number", "-", "STATCOM number", positive=True, integer=True),
     Column("bus", "-", "bus number", positive=True, integer=True),
     *(p.as_column() for p in SPEC.params if p.stored is not None)),
    min_columns=7)
