"""The registry of device types: the one list that lays out the state vector.

Each device type of the engine is one module (its case table, its state slots and their
names, its parameter builder, its backward initialisation, its state limits, its compiled
kernel) plus one :class:`DeviceType` line in :data:`DEVICES`.  The registry's order is the
order of the state vector: the states of every device of the first type, then of the
second, and so on, each device ``NS`` consecutive slots in table order; the controllers of
:mod:`synergrid.engine.controllers` follow the last type.  :func:`lay_out` (called by
:func:`~synergrid.engine.build.build`) loops over the registry to make the parameter
arrays, the initial states, the limits and the offsets; ``System.state_names`` reads the
:class:`Block` list it returns.

The order in which the kernels are *evaluated* is a different one, PST's (the parity with
PST needs it, docs/models.md, "Evaluation order"): it is written out once, explicitly, in
:func:`synergrid.engine.stage.evaluate`, where each device's kernel is called.

Inputs that one type's initialisation needs from an earlier type travel through one
:class:`BuildContext`: the machines hand on their field voltage, terminal voltage and
phasors, electrical and mechanical power; the exciters, PSS and governors read them for
their own machines.  Each registry entry wraps the device module's own functions, whose
signatures stay as they are.
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass, field
from functools import partial
from typing import Callable, Mapping, NamedTuple

import numpy as np

from synergrid.devices import exciters, governors, induction, machines, pss, statcom, svc
from synergrid.devices.spec import DeviceOutput
from synergrid import keys
from synergrid.errors import SimulationError


@dataclass
class BuildContext:
    """What a device type's build reads: the case and its operating point, the build's
    options, and what the types before it hand on.

    Set by ``build`` before the registry loop: ``case``, ``op``, ``batch`` (B),
    ``pst_compat``, ``overrides`` ({table: {column: (B, n) array}}), ``model`` (machine
    model codes), ``ib`` (machines on an infinite bus), ``torque``, ``numbers`` (machine
    numbers), ``bus_pos`` (each machine's bus row), ``machine_rows`` ({table: the machine
    row of each of its rows} for the tables whose rows name a machine), ``q_rest`` (the
    reactive generation per bus that no machine takes, system base).

    Set by the machines' initialisation (B, nmac): ``efd0`` (field voltage), ``vt0``
    (terminal voltage magnitude), ``vt_ph``, ``it_ph`` (terminal voltage and current
    phasors, system frame, current on the machine base), ``pe0`` (electrical power),
    ``pm0`` (mechanical power), both on the machine base.

    Set by the SVCs' and induction machines' parameter builders: ``svc_bus`` (bus row of
    each SVC), ``svc_where`` (each SVC's description for messages), ``ind_bus`` (bus row
    of each induction machine), ``ind_taken`` (the power each takes from its bus load,
    complex, system base), ``ind_y`` (their Norton admittances, system base).
    """

    case: object
    op: object
    batch: int
    pst_compat: bool
    overrides: dict
    model: np.ndarray
    ib: np.ndarray
    torque: str
    numbers: np.ndarray
    bus_pos: np.ndarray
    machine_rows: dict
    q_rest: np.ndarray
    efd0: np.ndarray | None = None
    vt0: np.ndarray | None = None
    vt_ph: np.ndarray | None = None
    it_ph: np.ndarray | None = None
    pe0: np.ndarray | None = None
    pm0: np.ndarray | None = None
    svc_bus: np.ndarray | None = None
    svc_where: list = field(default_factory=list)
    ind_bus: np.ndarray | None = None
    ind_taken: np.ndarray | None = None
    ind_y: np.ndarray | None = None
    _ind_x0: np.ndarray | None = field(default=None, repr=False)


@dataclass(frozen=True, eq=False)
class DeviceType:
    """One device type of the engine: where its data is, how many states each device
    has and what they are called, and the module functions that build it.

    - ``name``: the prefix of its state names and parameter keys (``exc`` ->
      ``exc3.Efd``) and its field of ``Offsets``.
    - ``title``: what a power engineer calls it (``exciter``), for messages and docs.
    - ``tables``: the case tables its devices come from.
    - ``ns``: state slots per device (its module's ``NS``).
    - ``state_names``: the names of its ``ns`` slots, or, for a module with types, a
      mapping type code -> names, the code read from parameter slot ``type_slot``.
    - ``parameters(ctx)``: the (B, n, NP) parameter array.
    - ``initialise(ctx, p)``: the (B, n, ns) initial states (backwards from the
      operating point, so that an undisturbed run stays flat); may complete ``p``
      (references such as V_ref, P_ref).
    - ``state_limits(p)``: (lo, hi), each (B, n, ns), the fixed bounds of its non-windup
      states; None: all free.
    - ``labels(ctx)``: (n,) the number naming each device in its state names (its
      machine's number, its bus number, its own number).
    - ``batch_columns``: the columns of its first table that ``params`` may vary over the
      batch (``table.column`` keys; its module's ``BATCH_COLUMNS``); empty: none.
    - ``outputs``: the :class:`~synergrid.devices.spec.DeviceOutput` signals (its
      model's ``ModelSpec.outputs``) recorded per device (besides the
      machine signals that are ``Result`` fields), in ``Result.extra`` when the case has
      a device of the type.
    - ``bus(ctx)``: (n,) the bus row of each device, for a device at a bus (a shunt
      device); None for a device of a machine or a source.  Its buses are retained in the
      reduced network, the load flow's reactive generation there is its own (not a
      negative load), its devices have a supplementary input each (``Element.u_svc``, in
      registry order of the bus device types) and ``Static.<name>_ret`` holds their
      retained-bus indices.
    - ``injects``: for a bus device, the state slot that is the reactive current it
      injects at its bus (pu, system base, capacitive > 0), which the network solve takes
      (eq. N-4); None: it injects nothing that way.
    - ``table``: the layout of its own case table (a ``TableSpec`` its module derives from
      its ``ModelSpec``), which the case layer reads (``synergrid.case.tables.SPECS``:
      PST files, padding, range checks, the writer's headers); None: the types PST has,
      whose tables the case layer lists in PST's file order (their modules derive them
      from their specs too: ``svc.SVC_CON``, ``induction.IND_CON``, ...).
    """

    name: str
    title: str
    tables: tuple[str, ...]
    ns: int
    state_names: tuple[str, ...] | Mapping[int, tuple[str, ...]]
    parameters: Callable[[BuildContext], np.ndarray]
    initialise: Callable[[BuildContext, np.ndarray], np.ndarray]
    labels: Callable[[BuildContext], np.ndarray]
    state_limits: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
    type_slot: int | None = None
    batch_columns: tuple[str, ...] | Mapping[str, int] = ()
    outputs: tuple[DeviceOutput, ...] = ()
    bus: Callable[[BuildContext], np.ndarray] | None = None
    injects: int | None = None
    table: object | None = None

    def slot_names(self, p: np.ndarray, k: int) -> tuple[str, ...]:
        """The state names of device ``k`` of parameter array ``p`` (B, n, NP)."""
        if self.type_slot is None:
            return self.state_names
        return self.state_names[int(p[0, k, self.type_slot])]


class Block(NamedTuple):
    """Where one device type's states sit in the state vector (:func:`lay_out`).

    - ``device``: its :class:`DeviceType`.
    - ``start``: its first state (its ``Offsets`` field).
    - ``count``: its number of devices n (n * ``device.ns`` states).
    - ``labels``: (n,) int, the number naming each device (``DeviceType.labels``).
    - ``names``: (n * ns,) its state names, ``<name><label>.<slot>``.
    """

    device: DeviceType
    start: int
    count: int
    labels: np.ndarray
    names: tuple[str, ...]


class Layout(NamedTuple):
    """Every device type built, in registry order (:func:`lay_out`).

    - ``blocks``: one :class:`Block` per type.
    - ``p``: {type name: (B, n, NP) parameter array}.
    - ``x0``, ``lo``, ``hi``: (B, nx) the initial states and the state limits (+-inf:
      none) of every device.
    - ``offsets``: ``Offsets`` (:func:`offsets_type` of the registry), each type's
      ``start`` and ``ctl`` = nx.
    - ``buses``: {type name: (n,) bus rows} of the bus device types
      (``DeviceType.bus``), in registry order.
    """

    blocks: tuple[Block, ...]
    p: dict
    x0: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    offsets: tuple
    buses: dict


def _labels_of_machines(table: str, ctx: BuildContext) -> np.ndarray:
    return ctx.numbers[ctx.machine_rows[table]]


def machine_labels(table: str) -> Callable[[BuildContext], np.ndarray]:
    """Labels of a table whose rows name a machine: that machine's number (a partial, so
    that a registry entry pickles with the System that holds it)."""
    return partial(_labels_of_machines, table)


def _machine_numbers(ctx: BuildContext) -> np.ndarray:
    return ctx.numbers


def _terminal_phasors(ctx: BuildContext, mp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each machine's terminal voltage and current phasors (system frame, current on the
    machine base), each (B, nmac)."""
    op, pos = ctx.op, ctx.bus_pos
    V = op.V[pos] * np.exp(1j * op.theta[pos])
    Ig = np.conj((op.P_mach + 1j * op.Q_mach) / V) * mp[..., machines.MPOT]
    return np.broadcast_to(V, (ctx.batch, V.size)), Ig


def _machine_parameters(ctx: BuildContext) -> np.ndarray:
    return machines.machine_parameters(ctx.case, ctx.model, ctx.ib, ctx.overrides["mac_con"],
                                       ctx.batch, ctx.pst_compat, ctx.torque)


def _init_machines(ctx: BuildContext, mp: np.ndarray) -> np.ndarray:
    """The machines' states; hands on what the exciters, PSS and governors start from."""
    x, ctx.efd0, ctx.vt0 = machines.init_machines(ctx.case, ctx.op, ctx.model, mp,
                                                  ctx.pst_compat)
    ctx.vt_ph, ctx.it_ph = _terminal_phasors(ctx, mp)
    ctx.pe0 = ctx.op.P_mach[None, :] * mp[..., machines.MPOT]
    ctx.pm0 = mp[..., machines.PM0]
    return x


def _check_field_winding(ctx: BuildContext, ep: np.ndarray) -> None:
    """The static exciters feed on the machine's field current, which a classical machine
    lacks."""
    needs = exciters.field_current_types(ep[0])
    for k, i in enumerate(ctx.machine_rows["exc_con"]):
        if needs[k] and ctx.model[i] == machines.CLASSICAL:
            name = exciters.NAMES[int(ep[0, k, exciters.TYPE])]
            raise SimulationError(f"the {name} exciter needs a machine with a field winding, "
                                  "not the classical model", device=exciters.where(ctx.case, k))


def _exciter_parameters(ctx: BuildContext) -> np.ndarray:
    ep = exciters.exciter_parameters(ctx.case, ctx.overrides["exc_con"], ctx.batch,
                                     ctx.pst_compat)
    _check_field_winding(ctx, ep)
    return ep


def _init_exciters(ctx: BuildContext, ep: np.ndarray) -> np.ndarray:
    rows = ctx.machine_rows["exc_con"]
    return exciters.init_exciters(ctx.case, ep, ctx.efd0[:, rows], ctx.vt0[:, rows],
                                  ctx.vt_ph[:, rows], ctx.it_ph[:, rows])


def _init_pss(ctx: BuildContext, pp: np.ndarray) -> np.ndarray:
    """Steady states from each machine's electrical power and terminal voltage (each type
    reads its own input)."""
    rows = ctx.machine_rows["pss_con"]
    return pss.init_pss(pp, ctx.pe0[:, rows], ctx.vt0[:, rows])


def _pss_parameters(ctx: BuildContext) -> np.ndarray:
    return pss.pss_parameters(ctx.case, ctx.overrides["pss_con"], ctx.batch)


def _governor_parameters(ctx: BuildContext) -> np.ndarray:
    return governors.governor_parameters(ctx.case, ctx.overrides["tg_con"], ctx.batch)


def _init_governors(ctx: BuildContext, tp: np.ndarray) -> np.ndarray:
    """States that hold each machine's mechanical power."""
    return governors.init_governors(ctx.case, tp, ctx.pm0[:, ctx.machine_rows["tg_con"]])


def _svc_parameters(ctx: BuildContext) -> np.ndarray:
    p, _, ctx.svc_bus, ctx.svc_where = svc.svc_parameters(ctx.case, ctx.op, ctx.batch,
                                                          ctx.pst_compat)
    return p


def _init_svcs(ctx: BuildContext, p: np.ndarray) -> np.ndarray:
    x = np.zeros(p.shape[:2] + (svc.NS,))
    svc.init_svcs(p, x, ctx.q_rest[ctx.svc_bus], ctx.op.V[ctx.svc_bus], ctx.svc_where)
    return x


def _svc_bus(ctx: BuildContext) -> np.ndarray:
    return ctx.svc_bus


def _svc_labels(ctx: BuildContext) -> np.ndarray:
    return np.rint(ctx.case.bus.number[ctx.svc_bus]).astype(int)


def _motor_parameters(ctx: BuildContext) -> np.ndarray:
    """PST's routine makes the parameters and the states together (the slip that draws
    the motor's share of the bus load); the states wait here for :func:`_init_motors`."""
    B = ctx.batch
    if ctx.case.has("ind_con"):
        p, ctx._ind_x0, ctx.ind_bus, ctx.ind_taken, ctx.ind_y = \
            induction.motor_parameters(ctx.case, ctx.op, B)
        return np.ascontiguousarray(p)
    ctx._ind_x0 = np.zeros((B, 0, induction.NS))
    ctx.ind_bus = np.zeros(0, dtype=np.int64)
    ctx.ind_taken = ctx.ind_y = np.zeros(0, dtype=complex)
    return np.zeros((B, 0, induction.NP))


def _init_motors(ctx: BuildContext, p: np.ndarray) -> np.ndarray:
    return ctx._ind_x0


def _motor_labels(ctx: BuildContext) -> np.ndarray:
    if not ctx.case.has("ind_con"):
        return np.zeros(0, dtype=int)
    return np.rint(ctx.case.ind_con.number).astype(int)


#: The device types in state-vector order (PST's: machines, exciters, PSS, governors,
#: SVCs, induction machines).
DEVICES: tuple[DeviceType, ...] = (
    DeviceType("mac", "machine", ("mac_con",), machines.NS, machines.STATE_NAMES,
               parameters=_machine_parameters, initialise=_init_machines,
               labels=_machine_numbers, batch_columns=machines.BATCH_COLUMNS,
               outputs=(DeviceOutput("Pm", "pm", None, "pu (machine base)"),)),
    DeviceType("exc", "exciter", ("exc_con",), exciters.NS, exciters.STATE_NAMES,
               parameters=_exciter_parameters, initialise=_init_exciters,
               labels=machine_labels("exc_con"), state_limits=exciters.state_limits,
               type_slot=exciters.TYPE, batch_columns=exciters.BATCH_COLUMNS),
    DeviceType("pss", "power system stabiliser", ("pss_con",), pss.NS,
               pss.STATE_NAMES, type_slot=pss.TYPE,
               parameters=_pss_parameters, initialise=_init_pss,
               labels=machine_labels("pss_con"), batch_columns=pss.BATCH_COLUMNS,
               outputs=(DeviceOutput("pss_out", "pss", None, "pu"),)),
    DeviceType("tg", "turbine-governor", ("tg_con",), governors.NS,
               governors.STATE_NAMES, type_slot=governors.TYPE,
               parameters=_governor_parameters, initialise=_init_governors,
               labels=machine_labels("tg_con"), state_limits=governors.state_limits,
               batch_columns=governors.BATCH_COLUMNS),
    DeviceType("svc", "static var compensator", ("svc_con", "shc_con"), svc.NS,
               svc.STATE_NAMES, parameters=_svc_parameters, initialise=_init_svcs,
               labels=_svc_labels, state_limits=svc.state_limits, type_slot=svc.TYPE,
               outputs=svc.OUTPUTS, bus=_svc_bus),
    DeviceType("ind", "induction machine", ("ind_con",), induction.NS, induction.STATE_NAMES,
               parameters=_motor_parameters, initialise=_init_motors, labels=_motor_labels,
               outputs=induction.OUTPUTS),
    DeviceType("statcom", "STATCOM", (statcom.TABLE,), statcom.NS, statcom.STATE_NAMES,
               parameters=statcom.parameters, initialise=statcom.initialise,
               labels=statcom.labels, state_limits=statcom.state_limits, bus=statcom.bus,
               injects=statcom.IQ, batch_columns=statcom.BATCH_COLUMNS,
               table=statcom.TABLE_SPEC,
               outputs=statcom.SPEC.outputs),
)

#: The tables whose rows name their machine (column ``machine``): the machine-device
#: tables of the key grammar (``exc3.KA``) other than ``mac_con`` itself.
MACHINE_TABLES = tuple(t for t in keys.MACHINE_TABLES.values() if t != "mac_con")


def batch_columns(devices: tuple[DeviceType, ...]) -> dict:
    """{table: the columns ``params`` may vary over the batch} of the types that have any."""
    return {d.tables[0]: d.batch_columns for d in devices if d.batch_columns}


def device_tables(devices: tuple[DeviceType, ...] = DEVICES) -> dict:
    """{table name: TableSpec} of the types that declare their own table
    (``DeviceType.table``), for the case layer."""
    return {d.table.name: d.table for d in devices if d.table is not None}


def bus_devices(devices: tuple[DeviceType, ...] = DEVICES) -> tuple[DeviceType, ...]:
    """The types of ``devices`` whose devices sit at a bus (``DeviceType.bus``)."""
    return tuple(d for d in devices if d.bus is not None)


_OFFSETS_TYPES: dict[tuple[str, ...], type] = {}
_GENERATED: dict[tuple, type] = {}


def generated_type(name: str, fields: tuple[str, ...], doc: str,
                   defaults: tuple = ()) -> type:
    """The named tuple ``name`` of ``fields`` (one class per name and field list, so that
    the compiled kernels see one type per registry), documented by ``doc``, which lists
    every field (``tests/test_kernel_protocol.py``).  The kernel structures whose
    per-device fields follow the registry (``Element``, ``BatchParams``, ``Static``) are
    made by it, as :func:`offsets_type` makes ``Offsets``; ``defaults`` are those of its
    last fields."""
    key = (name, fields)
    cls = _GENERATED.get(key)
    if cls is None:
        cls = namedtuple(name, fields, module="synergrid.engine.protocol", defaults=defaults)
        cls.__doc__ = doc
        _GENERATED[key] = cls
    return cls


def offsets_type(devices: tuple[DeviceType, ...] = DEVICES) -> type:
    """The named tuple of the first state of each type of ``devices`` (one field per
    type, in registry order) and of the controllers (``ctl``, the devices' state count).

    One class per list of names, so that a System built from the same registry always
    hands the compiled kernels the same type."""
    names = tuple(d.name for d in devices)
    cls = _OFFSETS_TYPES.get(names)
    if cls is None:
        cls = namedtuple("Offsets", (*names, "ctl"), module="synergrid.engine.protocol")
        cls.__doc__ = (
            "Where each device type's states start in the state vector (the registry's "
            "order, :data:`synergrid.devices.registry.DEVICES`); device ``k`` of a type "
            "starts at its offset plus ``k`` times the type's NS.\n\n"
            + "".join(f"- ``{d.name}``: first {d.title} state.\n" for d in devices)
            + "- ``ctl``: first controller state (the device states' count nx: controllers "
              "are appended after every device).\n")
        _OFFSETS_TYPES[names] = cls
    return cls


def lay_out(ctx: BuildContext, devices: tuple[DeviceType, ...] = DEVICES) -> Layout:
    """Build every device type of ``devices`` in order, each block after the one before."""
    blocks, params, x0, lo, hi, buses = [], {}, [], [], [], {}
    start = 0
    B = ctx.batch
    for d in devices:
        p = d.parameters(ctx)
        x = d.initialise(ctx, p)
        n = p.shape[1]
        if x.shape != (B, n, d.ns):
            raise SimulationError(f"the {d.title} initialisation gave states of shape "
                                  f"{x.shape}, not {(B, n, d.ns)}")
        if d.state_limits is None:
            low, high = np.full(x.shape, -np.inf), np.full(x.shape, np.inf)
        else:
            low, high = d.state_limits(p)
        labels = d.labels(ctx)
        if d.bus is not None:
            buses[d.name] = np.asarray(d.bus(ctx), dtype=np.int64)
        names = tuple(f"{d.name}{labels[k]}.{s}" for k in range(n) for s in d.slot_names(p, k))
        blocks.append(Block(device=d, start=start, count=n, labels=labels, names=names))
        params[d.name] = p
        x0.append(x.reshape(B, -1))
        lo.append(low.reshape(B, -1))
        hi.append(high.reshape(B, -1))
        start += n * d.ns
    off = offsets_type(devices)(**{b.device.name: b.start for b in blocks}, ctl=start)
    return Layout(blocks=tuple(blocks), p=params, x0=np.concatenate(x0, axis=1),
                  lo=np.concatenate(lo, axis=1), hi=np.concatenate(hi, axis=1), offsets=off,
                  buses=buses)
