"""The kernel protocol: every structure the compiled engine passes between its kernels.

The compiled kernels (:func:`synergrid.engine.stage.evaluate`, the step loop of
:mod:`synergrid.engine.integrator`, the controller host of :mod:`synergrid.engine.controllers`,
the network solve) take their data as named tuples, which numba compiles with attribute
access, and read every field by name (docs/architecture.md, "The kernel protocol";
``tests/test_kernel_protocol.py``).  They are all declared here, each with its fields,
shapes and units, together with the signal columns the stage writes.  The reduced
network's :class:`~synergrid.network.reduction.Network` is the network layer's own (its
solve runs below the engine) and is re-exported here.

The step loop's arguments are three structures instead of a positional list:
:class:`StepControl` (what one call does: method, step, rows, flags, the out-of-step
check), :class:`SegmentData` (the networks and mechanical-power offsets it runs on) and
:class:`BatchState` (the batch's states and statuses it advances in place).
"""

from __future__ import annotations

import functools

from enum import IntEnum
from typing import NamedTuple

import numpy as np

from synergrid.devices import exciters, machines, registry
from synergrid.network.reduction import Network

__all__ = ["PE", "QE", "VT", "EFD", "VEX", "PM", "ID", "IQ", "VD", "VQ", "NSIG", "IND_TE",
           "IND_P", "IND_Q", "VEX0", "Offsets", "Static", "Element", "BatchParams", "BusInputs",
           "SHARED", "static_type", "element_type", "batch_params_type", "bus_inputs_type", "Work",
           "Stage", "ControllerStatic", "ControllerWork", "Network", "Method", "METHODS",
           "StatusCode", "Out", "OUT_SIGNALS", "N_OUT", "IND_OUT", "Outputs", "AngleReference",
           "StepScratch", "MAX_STAGES", "StepControl", "SegmentData", "BatchState"]

#: Per-machine signals written by :func:`evaluate` (columns of ``sig``).
PE, QE, VT, EFD, VEX, PM, ID, IQ, VD, VQ = range(10)
NSIG = 10
#: Per-induction-machine signals (columns of the ``ind_sig`` work array): T_e, P, Q.
IND_TE, IND_P, IND_Q = range(3)

#: Column of the machine parameter array (``Element.mac``) holding the constant field
#: voltage of machines without an exciter (appended by ``build``).
VEX0 = machines.NP

#: Where each device type's states start: one field per type of the registry
#: (:data:`synergrid.devices.registry.DEVICES`, in its order) and ``ctl``.
Offsets = registry.offsets_type()


_STATIC_HEAD = ("models", "exc_mac", "exc_pss", "pss_mac", "tg_mac", "offsets", "salient")
_STATIC_TAIL = ("bus_inputs", "inj_state", "inj_ret", "rec", "n_ind", "nc_tolerance",
                "pst_compat", "ctl", "psse_models", "user_exc", "user_pss", "user_tg",
                "exc_kinds", "exc_ifd", "subtransient")
_STATIC_DOC = """What :func:`evaluate` reads that is the same for every batch element
(:meth:`System.static`; nmac machines, s salient sources, nsvc SVCs).  Its fields
``<name>_ret`` follow the registry's bus device types (:func:`static_type`).

- ``models``: (nmac,) int64, machine model codes (``machines.MODEL_CODES``).
- ``exc_mac``: (nexc,) int64, machine row of each exciter.
- ``exc_pss``: (nexc,) int64, PSS feeding each exciter (-1: none).
- ``pss_mac``: (npss,) int64, machine row of each PSS.
- ``tg_mac``: (ntg,) int64, machine row of each governor.
- ``offsets``: :class:`Offsets`, where each device type's states start.
- ``salient``: (s,) int64, source rows with a saliency correction (eq. N-2).
{per_device}- ``bus_inputs``: ``BusInputs``, where each bus device type's supplementary inputs
  start in ``Element.u_svc`` (one field per bus device type, registry order).
- ``inj_state``: (k,) int64, the state that is the reactive current a device injects at
  its bus (``DeviceType.injects``; pu, system base, capacitive > 0).
- ``inj_ret``: (k,) int64, the retained-bus index of each of those injections.
- ``rec``: (nrec,) int64, the states recorded as device outputs (``Outputs.states``).
- ``n_ind``: int, number of induction machines (sources after the machines).
- ``nc_tolerance``: float (pu), the non-conforming-load solve's tolerance (0: tight).
- ``pst_compat``: bool, PST 3.0's formulation and quirks.
- ``ctl``: :class:`~ControllerStatic`, None without controllers.
- ``psse_models``: True if a device is a PSS/E model of its own kernel (:data:`PSSE_MODELS`).
- ``user_exc``: (kernels, codes) of the user exciter types of the case
  (``exciters.user_kernels``: first-class functions of ``exciters.USER_SIGNATURE`` and
  their float type codes), None without (docs/architecture.md, "A user model library").
- ``user_pss``: the same for the user stabiliser types (``pss.user_kernels``, of
  ``pss.USER_SIGNATURE``), None without.
- ``user_tg``: the same for the user governor types (``governors.user_kernels``, of
  ``governors.USER_SIGNATURE``), None without.
- ``exc_kinds``: for each built-in exciter module (``exciters.KINDS``) True if an
  exciter of the case runs on it, else None (``exciters.kinds_present``): the modules
  no exciter uses are not compiled.
- ``exc_ifd``: True if an exciter of the case feeds on its machine's field current
  (``exciters.field_current_types``), else None: the field-current kernels are then not
  compiled.
- ``subtransient``: True if a machine of the case is PST's subtransient model, else None:
  that model's kernels are then not compiled.

A device type the case lacks is None instead: ``<name>_ret`` without devices of that bus
type, ``inj_state`` and ``inj_ret`` without current injections, ``rec`` without recorded
states, ``n_ind`` without
induction machines, ``nc_tolerance`` without retained buses (no Newton solve),
``psse_models`` without PSS/E machine, exciter, PSS and governor models (a PST case),
``ctl`` without controllers (the host is then not compiled).  numba types None apart and
drops the code that tests it (``if arg is None``, or a ``_jitcache.guard``), so each set
of device types present compiles its own specialisation of :func:`evaluate` without the
kernels it never runs (the cold start, docs/performance.md; pruning the controllers costs
5-15 % of a stage without controllers, a trade stated there).
"""


@functools.cache
def static_type(devices: tuple = registry.DEVICES) -> type:
    """The ``Static`` structure of a registry: fixed fields and one ``<name>_ret``
    (retained-bus index of each device) per bus device type (``DeviceType.bus``)."""
    bus = registry.bus_devices(devices)
    lines = "".join(f"- ``{d.name}_ret``: (n,) int64, retained-bus index of each {d.title}.\n"
                    for d in bus)
    return registry.generated_type(
        "Static", (*_STATIC_HEAD, *(f"{d.name}_ret" for d in bus), *_STATIC_TAIL),
        _STATIC_DOC.format(per_device=lines), defaults=(None, exciters.ALL_KINDS, True, True))


@functools.cache
def bus_inputs_type(devices: tuple = registry.DEVICES) -> type:
    """``BusInputs``: the first supplementary input (index of ``Element.u_svc``) of each
    bus device type of ``devices``."""
    bus = registry.bus_devices(devices)
    return registry.generated_type(
        "BusInputs", tuple(d.name for d in bus),
        "Where each bus device type's supplementary inputs start in ``Element.u_svc``.\n\n"
        + "".join(f"- ``{d.name}``: first input of the {d.title}s.\n" for d in bus))


#: The fields of ``Element`` after the device types' parameter rows.
_ELEMENT_TAIL = ("lo", "hi", "salient_c", "u_exc", "u_svc", "SP", "SI", "ylv", "brk", "ctl")
#: The fields every batch element shares (no batch axis in ``BatchParams``).
SHARED = ("SP", "SI", "ylv", "brk")
_ELEMENT_DOC = """The parameters of one batch element that :func:`evaluate` reads
(:meth:`System.element`); one field of device parameter rows per registry device type
(:func:`element_type`), in table order, on each device's own columns (``machines.NP`` + 1,
``exciters.NP``, ...).

{per_device}- ``lo``, ``hi``: (nx,) lower and upper limits of every state (+-inf: none).
- ``salient_c``: (s,) the saliency coefficient x_qs - x_net of each salient source
  (system base, eq. N-2).
- ``u_exc``: (nexc,) constant supplementary input of each exciter (pu).
- ``u_svc``: (nbd,) constant supplementary input of each bus device (pu): the SVCs' voltage
  references first, then each further bus device type's (``Static.bus_inputs``).
- ``SP``, ``SI``, ``ylv``: (m,) complex, the retained buses' constant-power load,
  constant-current load and low-voltage admittance (eq. L-1; the same for every
  element).
- ``brk``: (2,) the low-voltage rule of those loads: (0, 0) PST's switch to ``ylv``,
  (PQBRAK, I-break) PSS/E's characteristic (eq. L-2; the same for every element).
- ``ctl``: (nctl, NP) controller parameter rows (``control_laws``).
"""
_BATCH_DOC = """The parameters of the whole batch (:meth:`System.batch_arrays`): the
fields of :class:`Element` with a leading batch axis (B, ...), except ``SP``, ``SI``,
``ylv`` and ``brk``, which every element shares; ``integrator.element`` takes element ``b`` of it.

{per_device}- ``lo``, ``hi``: (B, nx) state limits.
- ``salient_c``: (B, s) saliency coefficients.
- ``u_exc``, ``u_svc``: (B, nexc), (B, nbd) supplementary inputs.
- ``SP``, ``SI``, ``ylv``, ``brk``: the retained-bus loads and their low-voltage rule.
- ``ctl``: (B, nctl, NP) controller parameter rows.
"""


def _device_lines(devices: tuple, batch: bool) -> str:
    lead = "(B, n, NP)" if batch else "(n, NP)"
    out = []
    for d in devices:
        if d.name == "mac":
            out.append(f"- ``mac``: {'(B, nmac, NP + 1)' if batch else '(nmac, NP + 1)'} "
                       "machine parameters, the constant field voltage last (VEX0).\n")
        else:
            out.append(f"- ``{d.name}``: {lead} {d.title} parameters.\n")
    return "".join(out)


@functools.cache
def element_type(devices: tuple = registry.DEVICES) -> type:
    """The ``Element`` structure of a registry: one parameter field per device type, in
    registry order, then the fixed fields."""
    return registry.generated_type("Element", (*(d.name for d in devices), *_ELEMENT_TAIL),
                                   _ELEMENT_DOC.format(per_device=_device_lines(devices, False)))


@functools.cache
def batch_params_type(devices: tuple = registry.DEVICES) -> type:
    """``BatchParams``: the fields of :func:`element_type` with the batch axis; its
    class attribute ``element`` is that ``Element`` type (``integrator.element``)."""
    cls = registry.generated_type("BatchParams", (*(d.name for d in devices), *_ELEMENT_TAIL),
                                  _BATCH_DOC.format(per_device=_device_lines(devices, True)))
    cls.element = element_type(devices)
    return cls


#: The kernel structures of the package's registry (:data:`registry.DEVICES`).
Static = static_type()
BusInputs = bus_inputs_type()
Element = element_type()
BatchParams = batch_params_type()


class Work(NamedTuple):
    """Scratch arrays of one stage evaluation (:meth:`System.work_arrays`; nsrc sources,
    s salient sources, m retained buses, N = 2 m + s Newton unknowns).

    - ``E``: (nsrc,) complex, source emfs (system frame); receives the effective ones
      (saliency included), from which bus voltages follow.
    - ``I``: (nsrc,) complex, source currents (system base).
    - ``dirs``: (nmac,) complex, each machine's d-axis direction exp(j(delta - pi/2)).
    - ``M``: (s, s), ``rhs``: (s,), the saliency correction's dense system (eq. N-2).
    - ``Vr``: (m,) complex, retained-bus voltages: warm start in, solution out.
    - ``Bsh``: (m,) SVC susceptance at each retained bus (pu, system base).
    - ``Iq``: (m,) reactive current injected at each retained bus by the devices that
      inject one (``Static.inj_state``; pu, system base, capacitive > 0; eq. N-4).
    - ``J``: (N, N), ``z``: (N,), ``F``: (N,), the Newton iteration's Jacobian, unknowns
      and residual.
    - ``Ee``: (nsrc,) complex, the effective emfs during the iteration.
    - ``low``: (m,) bool, retained buses below PST's low-voltage switch (eq. L-1).
    - ``ind_sig``: (nind, 3) induction-machine signals (columns IND_TE, IND_P, IND_Q).
    - ``ctl``: :class:`~ControllerWork`.
    - ``Vb``: (nbus,) complex, the bus voltages of a sparse network solve
      (:func:`~synergrid.network.reduction.solve_sparse`).

    Without retained buses (m = 0; ``Static.nc_tolerance`` None, no Newton solve is
    compiled) the retained-bus solve's arrays ``Bsh``, ``Iq``, ``J``, ``z``, ``F``,
    ``Ee`` and ``low`` are None: they are not passed into every stage as empty arrays.
    """

    E: np.ndarray
    I: np.ndarray
    dirs: np.ndarray
    M: np.ndarray
    rhs: np.ndarray
    Vr: np.ndarray
    Bsh: np.ndarray | None
    Iq: np.ndarray | None
    J: np.ndarray | None
    z: np.ndarray | None
    F: np.ndarray | None
    Ee: np.ndarray | None
    low: np.ndarray | None
    ind_sig: np.ndarray
    ctl: ControllerWork
    Vb: np.ndarray


class Stage(NamedTuple):
    """One stage evaluation of every batch element (:func:`initial_stage`).

    - ``x``: (B, nx) the states it was evaluated at.
    - ``sig``: (B, nmac, NSIG) the machine signals.
    - ``work``: list of B :class:`Work`, each element's work arrays after the stage.
    - ``net``: :class:`~synergrid.network.reduction.Network` it was evaluated on.
    """

    x: np.ndarray
    sig: np.ndarray
    work: list
    net: Network


class ControllerStatic(NamedTuple):
    """What the compiled stage reads about the controllers, the same for every batch
    element (the ``C`` of :func:`run` and :func:`gather`; nctl controllers).

    - ``kind``: (nctl,) int64, law kind (:mod:`synergrid.devices.control_laws`).
    - ``signal``: (nctl, 4) int64, input signal code (``SIG_*``), two bus/machine rows,
      and the SVC whose susceptance a SMIB+SVC law measures (-1: none).
    - ``route``: (nctl, 2) int64, destination (``DEST_*``) and exciter/machine/SVC index.
    - ``y``: (nctl, 2) complex, a tie-line signal's branch admittances (self, mutual) at
      the measuring end (system base).
    - ``off_svc``: int, index in the state vector of the first SVC state.
    - ``off_ctl``: int, index of the first controller state (NZ per controller).
    """

    kind: np.ndarray
    signal: np.ndarray
    route: np.ndarray
    y: np.ndarray
    off_svc: int
    off_ctl: int


class ControllerWork(NamedTuple):
    """Scratch arrays of the controllers in one stage evaluation (the ``CW`` of :func:`run`).

    - ``m``: (NM,) the local measurement vector being gathered (laws.M_*).
    - ``u_exc``: (nexc,) the exciters' supplementary inputs, controller outputs included
      (pu).
    - ``u_svc``: (nsvc,) the SVCs' voltage-reference inputs, controller outputs included
      (pu).
    - ``field``: (nmac,) field voltage imposed by an output-mode-A controller (pu), NaN
      where none is.
    - ``out``: (nctl, 2) each controller's output (pu) and macro-variable phi.
    - ``lines``: (nctl,) 1.0 where the controller's tie line is in service, else 0.0 (a
      factor of the measured tie-line power; set per segment by :func:`line_status`).
    """

    m: np.ndarray
    u_exc: np.ndarray
    u_svc: np.ndarray
    field: np.ndarray
    out: np.ndarray
    lines: np.ndarray


class Method(IntEnum):
    """The integration methods (the ``method`` argument of :func:`run_segment`)."""

    PST = 0
    HEUN = 1
    RK4 = 2
    RADAU = 3       # error-controlled, implicit: engine.radau, not run_segment


#: Method names as ``simulate(method=...)`` takes them.
METHODS = {m.name.lower(): m for m in Method}


class StatusCode(IntEnum):
    """What became of a batch element (its entry of ``run_segment``'s ``status``)."""

    RUNNING = 0
    LOST_SYNCHRONISM = 1
    DIVERGED = 2
    NETWORK_FAILED = 3


class Out(IntEnum):
    """Machine output columns of :attr:`Outputs.machine`."""

    DELTA = 0
    OMEGA = 1
    EFD = 2
    VEX = 3
    VT = 4
    PE = 5
    QE = 6


#: Names of the machine output columns, in :class:`Out` order.
OUT_SIGNALS = ("delta", "omega", "Efd", "vex", "Vt", "Pe", "Qe")
N_OUT = len(OUT_SIGNALS)
#: Induction-machine output columns of :attr:`Outputs.ind`: slip, P, Q (system base).
IND_OUT = ("slip", "P", "Q")


class Outputs(NamedTuple):
    """What :func:`run_segment` records, one row per time step (``rows`` x B x ...).

    - ``machine``: (rows, B, nmac, N_OUT) delta (rad), omega (pu), Efd, vex, Vt (pu),
      Pe, Qe (pu, system base) (columns :class:`Out`).
    - ``V``: (rows, B, nbus) complex bus voltages (pu).
    - ``pss``: (rows, B, npss) PSS outputs (pu).
    - ``pm``: (rows, B, nmac) mechanical power (pu, machine base).
    - ``svc``: (rows, B, nsvc) SVC susceptances (pu, system base).
    - ``ind``: (rows, B, nind, 3) induction machines' slip, P, Q (``IND_OUT``).
    - ``ctl``: (rows, B, nctl, 2) each controller's output (pu) and phi.
    - ``states``: (rows, B, nrec) the states recorded as device outputs (``Static.rec``;
      a ``DeviceOutput`` of field ``states``).
    - ``quad``: (rows, B, nmac, NQ) the integrals of the objectives' integrands from t = 0
      (``Result.integrals``, columns ``result.INTEGRALS``), filled by method radau only
      (NQ = 0 unless asked: docs/theory.md eq (13.11)).
    """

    machine: np.ndarray
    V: np.ndarray
    pss: np.ndarray
    pm: np.ndarray
    svc: np.ndarray
    ind: np.ndarray
    ctl: np.ndarray
    states: np.ndarray
    quad: np.ndarray

    @classmethod
    def empty(cls, system, rows: int, fill: float = np.nan,
              voltages: bool = True, integrals: int = 0) -> "Outputs":
        """Output arrays of ``rows`` rows for every element of ``system``, set to ``fill``;
        without ``voltages`` ``V`` has no bus columns and the step skips computing them;
        ``integrals`` the columns of ``quad``."""
        B, nmac = system.batch_size, system.models.size
        nbus = len(system.case.bus) if voltages else 0
        shapes = ((nmac, N_OUT), (nbus,), (system.pss_mac.size,), (nmac,),
                  (system.svc_bus.size,), (system.ind_bus.size, len(IND_OUT)),
                  (len(system.controllers), 2), (system.recorded.size,),
                  (nmac, integrals))
        return cls(*(np.full((rows, B) + shape, fill, dtype=complex if name == "V" else float)
                     for name, shape in zip(cls._fields, shapes)))


class AngleReference(NamedTuple):
    """What the out-of-step check (:func:`_check`) measures rotor angles against.

    - ``machine``: the row of the first infinite-bus machine, the reference when there is
      one (-1: none, the centre of inertia is).
    - ``weights``: (nmac,) each machine's weight in the centre of inertia, H times its
      MVA base (zero for infinite buses, which are not checked).
    """

    machine: int
    weights: np.ndarray

    @classmethod
    def of(cls, system) -> "AngleReference":
        mp = system.mac_p[0]
        infinite = mp[:, machines.INF] != 0
        return cls(machine=int(np.flatnonzero(infinite)[0]) if infinite.any() else -1,
                   weights=np.where(infinite, 0.0, mp[:, machines.H] / mp[:, machines.MPOT]))


class StepScratch(NamedTuple):
    """The scratch arrays of one thread's step loop, allocated by :func:`run_segment` (the
    loop itself allocates nothing).

    - ``d``: (MAX_STAGES, nx) the stage rates, row s for stage s.
    - ``xt``: (nx,) the state of a stage after the first.
    - ``sig``: (nmac, NSIG) the machine signals of the latest stage.
    - ``vs``: (npss,) the PSS outputs of the latest stage.
    - ``first``: (m,) complex, the retained-bus voltages of the step's first stage.
    """

    d: np.ndarray
    xt: np.ndarray
    sig: np.ndarray
    vs: np.ndarray
    first: np.ndarray


#: Stages per step of each method (rk4's four; pst and heun: predictor and corrector).
MAX_STAGES = 4


class StepControl(NamedTuple):
    """What one call of the step loop does (``run_segment``, ``BatchStepper.run``).

    - ``method``: int, a :class:`Method` code.
    - ``h``: float (s), the step.
    - ``nsteps``: int, the steps to take.
    - ``t0``: float (s), the time of the first step (for ``BatchState.t_stop``).
    - ``k0``: int, the output row of the first step.
    - ``fresh_first``: bool, the first step starts a segment (the network changed there).
    - ``compat``: bool, pst_compat's clamping of limited states after their rates.
    - ``compat_hold``: bool, PST's held PSS output at the first stage (pst_compat, method pst).
    - ``record_end``: bool, also record the state after the last step in row ``k0 + nsteps``.
    - ``ref``: int, the out-of-step reference machine (-1: the centre of inertia;
      :class:`AngleReference`).
    - ``weights``: (nmac,) the centre-of-inertia weights (:class:`AngleReference`).
    - ``angle_limit``: float (rad), the largest rotor-angle distance from the reference.
    """

    method: int
    h: float
    nsteps: int
    t0: float
    k0: int
    fresh_first: bool
    compat: bool
    compat_hold: bool
    record_end: bool
    ref: int
    weights: np.ndarray
    angle_limit: float

    @classmethod
    def make(cls, *, method, h, nsteps, t0, k0, fresh_first, compat, compat_hold, record_end,
             reference: AngleReference, angle_limit) -> "StepControl":
        """A StepControl with every scalar of the type the compiled loop is compiled for
        (a numpy integer or a Python int would each compile the loop once more)."""
        return cls(method=int(method), h=float(h), nsteps=int(nsteps), t0=float(t0),
                   k0=int(k0), fresh_first=bool(fresh_first), compat=bool(compat),
                   compat_hold=bool(compat_hold), record_end=bool(record_end),
                   ref=int(reference.machine), weights=reference.weights,
                   angle_limit=float(angle_limit))


class SegmentData(NamedTuple):
    """The network one call of the step loop runs on (constant topology).

    - ``net``: :class:`~synergrid.network.reduction.Network` of this segment.
    - ``net_next``: the next segment's network, which ``pst`` uses for the corrector of
      the last step (PST's "the step ending at a switching time already uses the
      post-switching network"); ``net`` itself when there is none or the call does not
      end the segment.
    - ``dpm``: (nmac,) mechanical-power steps in force (machine base).
    - ``dpm_next``: (nmac,) those of the next segment (with ``net_next``).
    """

    net: Network
    net_next: Network
    dpm: np.ndarray
    dpm_next: np.ndarray


class BatchState(NamedTuple):
    """What the step loop advances, in place, for every batch element.

    - ``x``: (B, nx) the states.
    - ``vr``: (B, m) complex, the retained-bus voltages of the latest first stage, from
      which every network solution starts (PST's warm start), carried across calls.
    - ``alive``: (B,) bool, elements still integrated.
    - ``status``: (B,) int64, each element's :class:`StatusCode`.
    - ``t_stop``: (B,) the time (s) an element stopped (NaN: running).
    - ``vs_hold``: (B, npss) PST's PSS outputs of the previous step (pst_compat).
    """

    x: np.ndarray
    vr: np.ndarray
    alive: np.ndarray
    status: np.ndarray
    t_stop: np.ndarray
    vs_hold: np.ndarray
