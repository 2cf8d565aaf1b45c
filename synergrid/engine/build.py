"""Assembly of the device blocks into one System.

:func:`build` reads a case and its operating point into a :class:`System`: parameter
arrays of every device type with a leading batch axis, the initial state of every batch
element (initialised backwards so that an undisturbed run stays exactly flat), the
Norton admittances of the sources (synchronous and induction machines), the constant
load admittances, the retained buses (non-conforming loads and SVCs) and a cache of
reduced networks keyed by :class:`~synergrid.network.topology.Topology`.  The device
types, their order in the state vector and how each is built are the registry's
(:mod:`synergrid.devices.registry`).  A System hands the compiled kernels their
structures (:mod:`synergrid.engine.protocol`): :meth:`System.static`,
:meth:`System.element`, :meth:`System.batch_arrays`, :meth:`System.work_arrays`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from synergrid.case.validate import check_runnable, validate
from synergrid.devices import exciters, governors, loads, machines, pss, registry
from synergrid.engine import controllers as ctlhost
from synergrid.engine.protocol import (NSIG, SHARED, Offsets, Stage, Work, batch_params_type,
                                       bus_inputs_type, static_type)
from synergrid.engine.stage import evaluate
from synergrid.errors import SimulationError
from synergrid.keys import COLUMN, ROW
from synergrid.network.powerflow import powerflow
from synergrid.network.reduction import PST_NC_TOLERANCE, ReducedNetwork, reduce_network
from synergrid.network.taps import with_solved_taps
from synergrid.network.topology import Topology

#: Tables of devices the engine does not model; ``ignore=`` skips them.
#: (PST's load-modulation tables ``lmod_con``/``rlmod_con`` are inert without a user
#: modulation signal, in PST as here, and are not listed.)
UNSUPPORTED = ("tcsc_con", "dcsp_con", "dcl_con", "dcc_con", "igen_con")
#: Modelled device tables that ``ignore=`` may leave out (with their companions).
IGNORABLE = {"svc_con": ("svc_con",), "shc_con": ("shc_con", "svcm_ctrl"),
             "ind_con": ("ind_con", "mld_con"), "load_con": ("load_con",)}

@dataclass
class System:
    """A case ready to simulate: B parameter sets of the same network and devices.

    Per-device arrays are in table row order.  ``x0`` is (B, nx); the state of machine
    ``i`` is at ``6 i``, of exciter ``k`` at ``off_exc + 5 k``, of PSS ``k`` at
    ``off_pss + pss.NS k``, of governor ``k`` at ``off_tg + governors.NS k``, of SVC ``k`` at
    ``off_svc + 3 k``, of induction machine ``k`` at ``off_ind + 3 k``, of controller ``k``
    at ``off_ctl + 3 k`` (``offsets``, an :class:`Offsets`): the layout of the device
    registry (:data:`synergrid.devices.registry.DEVICES`), whose ``blocks`` (one
    :class:`~synergrid.devices.registry.Block` per type) name the states.
    Sources are the machines, then the induction machines.  ``u_exc`` (B, nexc) and
    ``u_svc`` (B, nsvc) are the supplementary inputs of the exciters (added to the PSS
    output) and of the bus devices (the SVCs' V_ref, then each further bus device type's
    input, ``input_bus_numbers``), constant over a run (docs/models.md, "Extension
    points"); the ``controllers`` add their outputs to them.  ``ctl`` holds the
    controllers' compiled-stage arrays and parameter rows.  The per-device fields of the
    kernel structures are generic, from the registry (``device_types``): ``device_p``
    {type name: (B, n, NP) parameters}, ``device_ret`` {bus device type: retained-bus
    index of each device}, ``inj_state``/``inj_ret`` (the reactive-current injections,
    ``DeviceType.injects``), ``recorded`` (the states recorded as outputs) and
    ``recorded_columns`` {output name: its columns of ``Outputs.states``}.
    """

    case: object
    op: object
    pst_compat: bool
    models: np.ndarray
    mac_p: np.ndarray
    exc_p: np.ndarray
    pss_p: np.ndarray
    tg_p: np.ndarray
    exc_mac: np.ndarray
    pss_mac: np.ndarray
    tg_mac: np.ndarray
    mac_exc: np.ndarray
    mac_tg: np.ndarray
    exc_pss: np.ndarray
    offsets: Offsets
    x0: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    vex0: np.ndarray
    source_bus: np.ndarray
    source_y: np.ndarray
    load_admittance: np.ndarray
    salient: np.ndarray
    salient_c: np.ndarray
    svc_p: np.ndarray
    svc_bus: np.ndarray
    svc_ret: np.ndarray
    ind_p: np.ndarray
    ind_bus: np.ndarray
    retained: np.ndarray
    retained_loads: loads.RetainedLoads
    v_retained0: np.ndarray
    u_exc: np.ndarray
    u_svc: np.ndarray
    device_p: dict = field(default_factory=dict)
    device_ret: dict = field(default_factory=dict)
    inj_state: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    inj_ret: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    recorded: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    recorded_columns: dict = field(default_factory=dict)
    device_types: tuple = registry.DEVICES
    blocks: tuple = ()
    controllers: tuple = ()
    ctl: ctlhost.ControllerArrays | None = None
    params: dict | None = None
    torque: str = "power"
    network_solve: str = "auto"
    _networks: dict = field(default_factory=dict, repr=False)

    @property
    def batch_size(self) -> int:
        return self.x0.shape[0]

    @property
    def n_states(self) -> int:
        return self.x0.shape[1]

    @property
    def machine_numbers(self) -> np.ndarray:
        return np.rint(self.case.mac_con.number).astype(int)

    @property
    def svc_bus_numbers(self) -> np.ndarray:
        """Bus number of each SVC (``pst`` SVCs first, then ``tcr``)."""
        return np.rint(self.case.bus.number[self.svc_bus]).astype(int)

    @property
    def input_bus_numbers(self) -> np.ndarray:
        """Bus number of each bus device, in the order of their supplementary inputs
        (``u_svc``): the SVCs, then each further bus device type of the registry."""
        rows = [self.device_ret[d.name] for d in registry.bus_devices(self.device_types)]
        ret = np.concatenate(rows) if rows else np.zeros(0, dtype=np.int64)
        return np.rint(self.case.bus.number[self.retained[ret]]).astype(int)

    @property
    def induction_numbers(self) -> np.ndarray:
        return np.rint(self.case.ind_con.number).astype(int) if self.ind_bus.size else \
            np.zeros(0, dtype=int)

    def network(self, topology: Topology,
                pst_ghosts: tuple[tuple[int, int], ...] = ()) -> ReducedNetwork:
        """The reduced network of ``topology`` (built once, then cached).

        ``pst_ghosts``: see :func:`~synergrid.network.reduction.reduce_network` (used
        under pst_compat only).  ``network_solve`` picks the dense reduced network, the
        sparse retained one or (``"auto"``, the default without controllers) the cheaper
        (:func:`~synergrid.network.reduction.prefer_sparse`); a system with controllers
        is dense (their measurements read the reduced matrices).
        """
        key = (topology, pst_ghosts if self.pst_compat else ())
        net = self._networks.get(key)
        if net is None:
            net = reduce_network(self.case, topology, self.load_admittance, self.source_bus,
                                 self.source_y, self.op.V, self.pst_compat, key[1],
                                 retained=self.retained, solve=self.network_solve,
                                 salient=self.salient)
            self._networks[key] = net
        return net

    def with_params(self, params: dict | None = None, *, controllers=None,
                    pst_compat: bool | None = None, ignore: tuple[str, ...] = (),
                    torque: str | None = None) -> "System":
        """This system rebuilt with other batch ``params`` (and/or ``controllers``,
        ``pst_compat``, ``torque``), None keeping the current ones; same case, operating
        point and machine models.

        The reduced networks already built are shared with the new system when its network
        is the same one (same formulation, source admittances, load admittances and retained
        buses; the batch parameters cannot change them), so a study that sweeps gains pays
        the network reductions once.
        """
        models = {int(n): machines.MODEL_NAMES[int(m)]
                  for n, m in zip(self.machine_numbers, self.models)}
        new = build(self.case, self.op,
                    pst_compat=self.pst_compat if pst_compat is None else bool(pst_compat),
                    params=self.params if params is None else params, ignore=ignore,
                    models=models,
                    controllers=self.controllers if controllers is None else controllers,
                    torque=self.torque if torque is None else torque)
        same = new.pst_compat == self.pst_compat and all(
            np.array_equal(getattr(new, name), getattr(self, name))
            for name in ("source_bus", "source_y", "load_admittance", "retained")) \
            and new.network_solve == self.network_solve
        if same:
            new._networks = self._networks
        return new

    def static(self, nc_tolerance: float | None = None):
        """The batch-independent arrays :func:`evaluate` needs (``Static``).

        ``nc_tolerance``: the non-conforming-load solve's tolerance (None: PST's loose one
        under ``pst_compat``, else 0, a tight solve)."""
        if nc_tolerance is None:
            nc_tolerance = PST_NC_TOLERANCE if self.pst_compat else 0.0
        C = self.ctl.static(self.offsets.svc, self.offsets.ctl)
        bus = registry.bus_devices(self.device_types)
        rets = {f"{d.name}_ret": self.device_ret[d.name] if self.device_ret[d.name].size
                else None for d in bus}
        starts = np.cumsum([0] + [self.device_ret[d.name].size for d in bus])
        inputs = bus_inputs_type(self.device_types)(
            **{d.name: int(starts[j]) for j, d in enumerate(bus)})
        injecting = self.inj_state.size > 0
        return static_type(self.device_types)(
            models=self.models, exc_mac=self.exc_mac, exc_pss=self.exc_pss,
            pss_mac=self.pss_mac, tg_mac=self.tg_mac, offsets=self.offsets,
            salient=self.salient, **rets, bus_inputs=inputs,
            inj_state=self.inj_state if injecting else None,
            inj_ret=self.inj_ret if injecting else None,
            rec=self.recorded if self.recorded.size else None,
            n_ind=int(self.ind_bus.size) if self.ind_bus.size else None,
            nc_tolerance=float(nc_tolerance) if self.retained.size else None,
            pst_compat=bool(self.pst_compat), ctl=C if C.kind.size else None,
            psse_models=True if self._has_psse_models() else None,
            user_exc=exciters.user_kernels(self.exc_p), user_pss=pss.user_kernels(self.pss_p),
            user_tg=governors.user_kernels(self.tg_p),
            exc_kinds=exciters.kinds_present(self.exc_p[0, :, exciters.TYPE]),
            exc_ifd=True if _any_of(self.exc_p[0, :, exciters.TYPE],
                                    exciters.FIELD_CURRENT_CODES) else None,
            subtransient=True if _any_of(self.models, (machines.SUBTRANSIENT,)) else None)

    def _has_psse_models(self) -> bool:
        """Whether a device of the case is a PSS/E model (:data:`PSSE_MODELS`)."""
        codes = (self.models, self.exc_p[0, :, exciters.TYPE], self.pss_p[0, :, pss.TYPE],
                 self.tg_p[0, :, governors.TYPE])
        return any(_any_of(c, table) for c, table in zip(codes, PSSE_MODELS))

    def element(self, b: int):
        """The parameters :func:`evaluate` reads for batch element ``b`` (``Element``)."""
        A = self.batch_arrays()
        return type(A).element(**{name: getattr(A, name) if name in SHARED else
                                  getattr(A, name)[b] for name in A._fields})

    def batch_arrays(self):
        """The parameters of the whole batch (``BatchParams``, one parameter field per
        device type of the registry)."""
        rl = self.retained_loads
        return batch_params_type(self.device_types)(
            **{d.name: self.device_p[d.name] for d in self.device_types},
            lo=self.lo, hi=self.hi, salient_c=self.salient_c, u_exc=self.u_exc,
            u_svc=self.u_svc, SP=rl.SP, SI=rl.SI, ylv=rl.ylv, brk=rl.brk, ctl=self.ctl.p)

    def work_arrays(self) -> Work:
        """Scratch arrays of one stage evaluation (:class:`Work`)."""
        nmac = self.models.size
        nsrc = self.source_bus.size
        s = self.salient.size
        m = self.retained.size
        N = 2 * m + s
        newton = dict(Bsh=np.zeros(m), Iq=np.zeros(m), J=np.empty((N, N)), z=np.empty(N),
                      F=np.empty(N), Ee=np.empty(nsrc, dtype=np.complex128),
                      low=np.zeros(m, dtype=np.bool_)) if m else \
            dict.fromkeys(("Bsh", "Iq", "J", "z", "F", "Ee", "low"))
        return Work(E=np.empty(nsrc, dtype=np.complex128), I=np.empty(nsrc, dtype=np.complex128),
                    dirs=np.zeros(nmac, dtype=np.complex128), M=np.empty((s, s)),
                    rhs=np.empty(s), Vr=np.zeros(m, dtype=np.complex128), **newton,
                    ind_sig=np.zeros((self.ind_bus.size, 3)), ctl=ctlhost.work(self),
                    Vb=np.zeros(len(self.case.bus), dtype=np.complex128))

    def state_names(self) -> list[str]:
        """A name per state, e.g. ``mac3.omega``, ``exc3.Efd``, ``svc101.alpha``: the
        device types' blocks in registry order (:mod:`synergrid.devices.registry`), then
        the controllers."""
        names = [name for block in self.blocks for name in block.names]
        for c in self.controllers:
            names += [f"{c.key}.{s}" for s in c.state_names]
        return names


def build(case, op=None, *, pst_compat: bool = False, params: dict | None = None,
          batch: int | None = None, models: dict | None = None,
          ignore: tuple[str, ...] = (), controllers=(), torque: str | None = None,
          load_rule: str | None = None) -> System:
    """Build the :class:`System` of ``case`` at operating point ``op`` (solved if None).

    Parameters
    ----------
    pst_compat : reproduce PST 3.0's formulation and quirks (docs/models.md lists them)
        instead of the physical defaults.
    params : per-batch-element parameter overrides, named by the keys of
        :mod:`synergrid.keys`: ``"table.column"`` (all devices of the table),
        ``"table.column[row]"`` or ``"<dev><machine number>.column"`` (``mac3.H``,
        ``exc3.KA``, ``pss3.K``, ``tg3.R_inv``) -> array of shape (B,) or, for a column
        key, (B, n).
    batch : B when ``params`` is empty (all elements equal); checked against ``params``.
    models : per-machine model override, machine number -> ``"classical"``,
        ``"one_axis"``, ``"two_axis"`` or ``"subtransient"``.
    ignore : device tables to leave out: the unsupported ones (``"tcsc_con"``, ...) and
        any of ``"svc_con"``, ``"shc_con"``, ``"ind_con"``, ``"load_con"`` (the last
        makes every load constant impedance).
    controllers : controllers of :mod:`synergrid.control` (synergetic, sliding-mode, PSS,
        SVC damping), each attached to its own generator or SVC; their parameters vary
        over the batch as ``params={"<key>.<name>": (B,) array}``, e.g. ``"syn2.alpha"``.
    torque : the swing equation's convention, ``"power"`` (powers treated as torques,
        PST), ``"speed"`` (T = P/omega, PSS/E) or ``"shaft"`` (T_m = P_m/omega, the
        stator at rated speed: PowerFactory); None: ``"speed"`` for
        a case read from PSS/E files, ``"power"`` otherwise (docs/models.md, "Torque
        convention").
    load_rule : the low-voltage behaviour of the constant-power and constant-current
        loads, ``"pst"`` (constant impedance at or below 0.5 pu, PST's ``nc_load``) or
        ``"psse"`` (PSS/E's characteristic below PQBRAK = 0.7 pu and 0.5 pu); None:
        ``"psse"`` for a case read from PSS/E files, ``"pst"`` otherwise (docs/models.md,
        "Loads at low voltage").

    Without ``op``, the load flow is solved with every ``shc_con`` SVC that asks for it
    (column 8 = 1) holding its V_ref (:func:`svc_operating_point`).
    """
    case = _drop_ignored(case, ignore)
    _check_supported(case, ignore)
    check_runnable(case)
    if not case.has("mac_con"):
        psse = getattr(case, "psse", None)
        hint = ("; a RAW file holds the power flow only: read its dynamic models with it "
                "(read_psse(raw, dyr), CLI --dyr FILE.dyr)"
                if psse is not None and psse.dyr is None else "")
        raise SimulationError(f"case {case.name} has no machines (mac_con){hint}")
    if op is None:
        op = svc_operating_point(case)
    case = with_solved_taps(case, op)     # the taps the power flow moved (network.taps)
    nmac = len(case.mac_con)
    numbers = np.rint(case.mac_con.number).astype(int)
    mac_rows = {int(n): i for i, n in enumerate(numbers)}
    controllers = tuple(controllers)
    engine_params, ctl_params = ctlhost.split_params(params, controllers)
    sizes = {np.shape(v)[0] for v in (params or {}).values() if np.ndim(v) >= 1}
    if len(sizes) > 1:
        raise SimulationError(f"params: the arrays disagree on the batch size ({sorted(sizes)})")
    if batch is not None and sizes and batch != min(sizes):
        raise SimulationError(f"params give {min(sizes)} parameter sets but batch={batch}")
    B, over = _overrides(case, engine_params, min(sizes) if sizes else batch, mac_rows)
    model = machines.default_models(case)
    for number, name in (models or {}).items():
        if int(number) not in mac_rows:
            raise SimulationError(f"models: there is no machine {number}")
        if name not in machines.MODEL_CODES:
            raise SimulationError(f"models: unknown model {name!r} for machine {number}; one of "
                                  f"{', '.join(machines.MODEL_CODES)}")
        model[mac_rows[int(number)]] = machines.MODEL_CODES[name]
    _check_models(case, model)
    ib = np.zeros(nmac, dtype=bool) if pst_compat else case.ibus_con.astype(bool)
    torque = default_torque(case) if torque is None else torque
    machine_rows = {t: _device_machines(case, t, mac_rows) for t in registry.MACHINE_TABLES}
    exc_mac, pss_mac, tg_mac = (machine_rows[t] for t in ("exc_con", "pss_con", "tg_con"))
    mac_exc = _inverse(exc_mac, nmac, case, "exc_con")
    mac_tg = _inverse(tg_mac, nmac, case, "tg_con")
    exc_pss = np.full(exc_mac.size, -1, dtype=np.int64)
    for k, i in enumerate(pss_mac):
        if mac_exc[i] < 0:
            raise SimulationError(f"machine {numbers[i]} has a PSS (pss_con row {k + 1}) but no "
                                  "exciter: the PSS output has nowhere to go")
        if exc_pss[mac_exc[i]] >= 0:
            raise SimulationError(f"machine {numbers[i]} has more than one PSS")
        exc_pss[mac_exc[i]] = k

    bus_pos = op.index.positions(case.mac_con.bus, case=case, table="mac_con")
    ctx = registry.BuildContext(
        case=case, op=op, batch=B, pst_compat=pst_compat, overrides=over, model=model, ib=ib,
        torque=torque, numbers=numbers, bus_pos=bus_pos, machine_rows=machine_rows,
        q_rest=_generation_not_taken(op, bus_pos, pst_compat)[1])
    types = registry.DEVICES
    layout = registry.lay_out(ctx, types)
    mp, vex0, svc_bus, ind_bus = layout.p["mac"], ctx.efd0, ctx.svc_bus, ctx.ind_bus
    Pl, Ql = op.Pl.copy(), op.Ql.copy()
    np.add.at(Pl, ind_bus, -ctx.ind_taken.real)
    np.add.at(Ql, ind_bus, -ctx.ind_taken.imag)
    at_bus = _bus_device_rows(case, layout)
    retained = loads.retained_buses(case, op, at_bus)
    rloads, Pz, Qz = loads.split_loads(case, op, Pl, Ql, retained,
                                       loads.load_rule(case, load_rule))
    device_ret = {name: np.array([int(np.flatnonzero(retained == b)[0]) for b in rows],
                                 dtype=np.int64) for name, rows in layout.buses.items()}
    svc_ret = device_ret["svc"]
    inj_state, inj_ret, recorded, columns = _generic_indices(layout, device_ret)

    ra = case.mac_con.ra
    xnet = mp[0, :, machines.XNET]
    mac_y = 1.0 / ((ra + 1j * xnet) * mp[0, :, machines.MPOT])
    load = _load_admittance(op, bus_pos, pst_compat, Pz, Qz, at_bus)
    c = (mp[..., machines.XQS] - mp[..., machines.XNET]) * mp[..., machines.MPOT]
    salient = np.flatnonzero(np.any(np.abs(c) > 1e-12, axis=0))
    mp_vex = np.concatenate([mp, vex0[..., None]], axis=2)
    system = System(
        case=case, op=op, pst_compat=pst_compat, models=model.astype(np.int64),
        mac_p=np.ascontiguousarray(mp_vex), exc_p=layout.p["exc"], pss_p=layout.p["pss"],
        tg_p=layout.p["tg"], exc_mac=exc_mac, pss_mac=pss_mac, tg_mac=tg_mac, mac_exc=mac_exc,
        mac_tg=mac_tg, exc_pss=exc_pss, offsets=layout.offsets, x0=layout.x0, lo=layout.lo,
        hi=layout.hi, vex0=vex0, source_bus=np.concatenate([bus_pos, ind_bus]).astype(np.int64),
        source_y=np.concatenate([mac_y, ctx.ind_y]), load_admittance=load,
        salient=salient.astype(np.int64), salient_c=np.ascontiguousarray(c[:, salient]),
        svc_p=layout.p["svc"], svc_bus=svc_bus, svc_ret=svc_ret, ind_p=layout.p["ind"],
        ind_bus=ind_bus, blocks=layout.blocks, retained=retained, retained_loads=rloads,
        v_retained0=(op.V * np.exp(1j * op.theta))[retained],
        u_exc=np.zeros((B, exc_mac.size)), u_svc=np.zeros((B, at_bus.size)), params=params,
        device_p={**layout.p, "mac": np.ascontiguousarray(mp_vex)}, device_ret=device_ret,
        inj_state=inj_state, inj_ret=inj_ret, recorded=recorded, recorded_columns=columns,
        device_types=types, ctl=ctlhost.empty(B), torque=torque,
        network_solve="dense" if controllers else "auto")
    if controllers:
        ctl = ctlhost.attach(system, controllers, ctl_params, initial_stage(system))
        nz = ctl.z0.shape[1]
        system.x0 = np.concatenate([system.x0, ctl.z0], axis=1)
        system.lo = np.concatenate([system.lo, np.full((B, nz), -np.inf)], axis=1)
        system.hi = np.concatenate([system.hi, np.full((B, nz), np.inf)], axis=1)
        system.controllers = controllers
        system.ctl = ctl
    return system


def initial_stage(system) -> Stage:
    """One stage evaluation of every batch element at ``x0`` on the pre-disturbance
    network (:class:`Stage`)."""
    net = system.network(Topology()).arrays()
    B = system.batch_size
    n = system.models.size
    x = system.x0.copy()
    sig = np.zeros((B, n, NSIG))
    S = system.static()
    W = []
    for b in range(B):
        w = system.work_arrays()
        w.Vr[:] = system.v_retained0
        npss = system.pss_mac.size
        evaluate(S, system.element(b), net, np.zeros(n), x[b], np.zeros(system.n_states),
                 sig[b], np.zeros(npss), np.zeros(npss), False, True, w)
        W.append(w)
    return Stage(x=x, sig=sig, work=W, net=net)


#: The PSS/E model codes of machines, exciters, PSS and governors that have kernels of
#: their own, which a case without any of them (a PST case) does not compile.
PSSE_MODELS = ((machines.GENROU, machines.GENSAL), exciters.PSSE_CODES, pss.PSSE_CODES,
               governors.PSSE_CODES)


def _any_of(codes: np.ndarray, table) -> bool:
    """Whether any of the type ``codes`` is one of ``table``'s (``np.isin(...).any()``
    on a few codes, without its cost: System.static runs at every Simulation)."""
    return not set(np.asarray(codes).tolist()).isdisjoint(np.asarray(table).ravel().tolist())

def _bus_device_rows(case, layout) -> np.ndarray:
    """The bus rows of every bus device (``DeviceType.bus``), in input order; one bus
    holds at most one of them (its load-flow reactive generation is that device's)."""
    rows = list(layout.buses.values())
    at_bus = np.concatenate(rows).astype(np.int64) if rows else np.zeros(0, dtype=np.int64)
    seen, dup = np.unique(at_bus, return_counts=True)
    if (dup > 1).any():
        bus = int(case.bus.number[seen[dup > 1][0]])
        raise SimulationError(f"bus {bus} holds more than one shunt device (SVC, STATCOM); "
                              "one bus takes one", device=f"case {case.name}")
    return at_bus


def _generic_indices(layout, device_ret: dict):
    """The state and retained-bus indices of the reactive-current injections
    (``DeviceType.injects``), the states recorded as outputs (``DeviceOutput`` of field
    ``states``) and each such output's columns of ``Outputs.states``."""
    inj_state, inj_ret, recorded, columns = [], [], [], {}
    for block in layout.blocks:
        d, n = block.device, block.count
        states = block.start + d.ns * np.arange(n)
        if d.injects is not None and n:
            inj_state += (states + d.injects).tolist()
            inj_ret += device_ret[d.name].tolist()
        for out in d.outputs:
            if out.field == "states":
                columns[out.name] = np.arange(len(recorded), len(recorded) + n)
                recorded += (states + out.column).tolist()
    as_int = lambda v: np.asarray(v, dtype=np.int64)    # noqa: E731
    return as_int(inj_state), as_int(inj_ret), as_int(recorded), columns



def default_torque(case) -> str:
    """The torque convention of the program a case comes from: PSS/E's for RAW/DYR files,
    PST's otherwise."""
    return "speed" if getattr(case, "psse", None) is not None else "power"


def _drop_ignored(case, ignore: tuple[str, ...]):
    """The case without the modelled device tables named in ``ignore``."""
    drop = [t for name in ignore for t in IGNORABLE.get(name, ()) if t in case.tables]
    if not drop:
        return case
    new = case.copy()
    for t in drop:
        new.tables.pop(t)
    return new


def _check_supported(case, ignore) -> None:
    for name in UNSUPPORTED:
        arr = case.tables.get(name, case.extra.get(name))
        if arr is not None and np.size(arr) > 0 and name not in ignore:
            raise SimulationError(f"{name} is not supported by the simulation engine; pass "
                                  f"build(..., ignore=({name!r},)) to simulate without these "
                                  "devices", device=f"case {case.name}")


def _generation_not_taken(op, bus_pos: np.ndarray, pst_compat: bool):
    """(Pg, Qg) per bus that no machine takes; PST drops it at machine buses (quirk 10)."""
    nbus = op.V.size
    share_p = np.zeros(nbus)
    share_q = np.zeros(nbus)
    np.add.at(share_p, bus_pos, op.P_mach)
    np.add.at(share_q, bus_pos, op.Q_mach)
    has_mac = np.zeros(nbus, dtype=bool)
    has_mac[bus_pos] = True
    if pst_compat:
        return np.where(has_mac, 0.0, op.Pg), np.where(has_mac, 0.0, op.Qg)
    return op.Pg - share_p, op.Qg - share_q


def _load_admittance(op, bus_pos: np.ndarray, pst_compat: bool, Pl: np.ndarray,
                     Ql: np.ndarray, at_bus: np.ndarray) -> np.ndarray:
    """Constant admittance per bus: the loads ``Pl``, ``Ql`` (what machines and
    non-conforming loads leave), and generation not taken by a machine or a bus device
    (SVC, STATCOM; eq. N-3)."""
    gp, gq = _generation_not_taken(op, bus_pos, pst_compat)
    gq = gq.copy()
    gq[at_bus] = 0.0
    return ((Pl - gp) - 1j * (Ql - gq)) / op.V ** 2


def _check_models(case, model: np.ndarray) -> None:
    mac = case.mac_con
    for i, m in enumerate(model):
        if m != machines.CLASSICAL and mac.xd[i] <= 0:
            raise SimulationError(f"machine {int(mac.number[i])}: the "
                                  f"{machines.MODEL_NAMES[int(m)]} model needs x_d > 0")
        if m == machines.SUBTRANSIENT and mac.xdpp[i] <= 0:
            raise SimulationError(f"machine {int(mac.number[i])}: the subtransient model needs "
                                  "x''_d > 0")


def _device_machines(case, table: str, mac_rows: dict) -> np.ndarray:
    t = case.table(table)
    if len(t) == 0:
        return np.zeros(0, dtype=np.int64)
    out = []
    for k, n in enumerate(t.machine):
        if int(round(n)) not in mac_rows:
            line = case.line_of(table, k)
            raise SimulationError(f"refers to machine {int(round(n))}, which is not in mac_con",
                                  device=f"{table} row {k + 1}"
                                  + (f" ({case.source}:{line})" if case.source and line else ""))
        out.append(mac_rows[int(round(n))])
    return np.asarray(out, dtype=np.int64)


def _inverse(dev_mac: np.ndarray, nmac: int, case, table: str) -> np.ndarray:
    inv = np.full(nmac, -1, dtype=np.int64)
    for k, i in enumerate(dev_mac):
        if inv[i] >= 0:
            raise SimulationError(f"machine {int(case.mac_con.number[i])} has more than one "
                                  f"{table} row ({inv[i] + 1} and {k + 1})")
        inv[i] = k
    return inv


def _overrides(case, params: dict | None, batch: int | None,
               mac_rows: dict) -> tuple[int, dict]:
    """``params`` ({ParamKey: value}, the table keys of :func:`ctlhost.split_params`) as
    {table: {column: (B, n) array}}, and B.  Column keys apply first, so a row key
    (``pss_con.K[2]``, ``exc3.KA``) wins over its column's key whatever their order."""
    batch_columns = registry.batch_columns(registry.DEVICES)
    over: dict[str, dict[str, np.ndarray]] = {t: {} for t in batch_columns}
    items = sorted((params or {}).items(), key=lambda item: item[0].kind != COLUMN)
    sizes = {np.shape(v)[0] for _, v in items if np.ndim(v) >= 1}
    if len(sizes) > 1:
        raise SimulationError(f"params: the arrays disagree on the batch size ({sorted(sizes)})")
    B = sizes.pop() if sizes else (batch or 1)
    if batch is not None and batch != B:
        raise SimulationError(f"params give {B} parameter sets but batch={batch}")
    for key, value in items:
        table, col = key.table, key.name
        if table not in batch_columns:
            raise SimulationError(f"params[{str(key)!r}]: table {table} cannot vary over the "
                                  f"batch (tables that can: {', '.join(batch_columns)})")
        if col not in batch_columns[table]:
            allowed = ", ".join(batch_columns[table])
            if case.has(table) and col not in case.table(table).spec.names:
                raise SimulationError(f"params[{str(key)!r}]: {table} has no parameter {col!r} "
                                      f"(those that can vary over the batch: {allowed})")
            raise SimulationError(f"params: {table} column {col!r} cannot vary over the batch "
                                  f"(allowed: {allowed}); columns that change "
                                  "the network (r_a, x'_d, x''_d, base, bus) need separate runs")
        t = case.table(table)
        n = len(t)
        arr = np.asarray(value, dtype=float)
        if arr.ndim == 0:
            arr = np.full(B, float(arr))
        base = over[table].get(col)
        if base is None:
            base = np.broadcast_to(t[col], (B, n)).astype(float).copy()
        if key.kind == COLUMN:
            if arr.shape == (B,):
                arr = np.repeat(arr[:, None], n, axis=1)
            if arr.shape != (B, n):
                raise SimulationError(f"params[{str(key)!r}] must have shape ({B},) or "
                                      f"({B}, {n}), got {arr.shape}")
            base = arr
        else:
            if arr.shape != (B,):
                raise SimulationError(f"params[{str(key)!r}] must have shape ({B},), "
                                      f"got {arr.shape}")
            base[:, _override_row(case, key, t, mac_rows)] = arr
        over[table][col] = base
    return B, over


def _override_row(case, key, t, mac_rows: dict) -> int:
    """The row of ``t`` a ROW key (by position) or MACHINE key (by machine number) names."""
    if key.kind == ROW:
        if not 1 <= key.row <= len(t):
            raise SimulationError(f"params[{str(key)!r}]: {key.table} has {len(t)} rows, "
                                  f"not row {key.row}")
        return key.row - 1
    number = key.number
    if number not in mac_rows:
        raise SimulationError(f"params[{str(key)!r}]: there is no machine {number}")
    if key.table == "mac_con":
        return mac_rows[number]
    rows = [k for k, nm in enumerate(t.machine) if int(round(nm)) == number]
    if not rows:
        raise SimulationError(f"params[{str(key)!r}]: machine {number} has no {key.table} row")
    return rows[0]


def svc_operating_point(case, **options):
    """The load flow with each ``shc_con`` SVC that asks for it (column 8 = 1, voltage
    control on) holding its V_ref: its bus becomes a PV bus without reactive limits.
    ``options`` go to :func:`synergrid.network.powerflow` (``enforce_q_limits``,
    ``taps``, ...)."""
    validate(case)
    if not case.has("shc_con"):
        return powerflow(case, **options)
    shc = case.shc_con
    table = case.bus.array.copy()
    numbers = case.bus.number
    for k in range(len(shc)):
        if shc.lf[k] != 1 or shc.control[k] != 1:
            continue
        row = int(np.flatnonzero(numbers == shc.bus[k])[0])
        if table[row, 9] == 1:
            raise SimulationError(f"shc_con row {k + 1}: the SVC bus {int(shc.bus[k])} is the "
                                  "swing bus; it cannot also regulate its voltage")
        table[row, 1], table[row, 9], table[row, 10], table[row, 11] = shc.Vref[k], 2, 0.0, 0.0
    return powerflow(case.with_table("bus", table), **options)
