"""Small-signal analysis: the state matrix of any case with any controllers, and its modes.

:func:`linearise` differentiates the engine's own stage (:class:`synergrid.engine.
derivative.Derivative`: every device and every :mod:`synergrid.control` controller, the
algebraic network solved at each evaluation exactly as an integrator stage solves it) at
the operating point, giving ``dx = A dx + B du``, ``dy = C dx + D du``
(docs/analysis.md, "Linearisation").  The stage is compiled real arithmetic, so
complex-step and automatic differentiation do not apply; the columns are central
differences with a step scaled to each state's magnitude, ``h_j = eps max(|x_j|, 1)``,
optionally refined by one Richardson extrapolation.  Each column is accepted only when
the differences at h and h/4 agree (to 1e-6 of its largest entry); otherwise the step
shrinks.  A perturbation that drives a limiter into its limit (PST's ``svm_mgen`` does
not guard against this) or a guard into its kink gives a wrong column, and the shrinking
step finds the linear one.  Against the hand-assembled classical state matrices of
tests/test_modal.py the central difference with the default ``eps = 1e-5`` is off by
1e-12 of the largest entry (docs/analysis.md, "Step study").

States whose rate is identically zero (the padding of the six-state machine block that a
classical or transient model does not use, the lead-lag state of an exciter without T_B,
an infinite bus) are constants, not dynamics: their rows are zero, so they only add zero
eigenvalues, and they are left out of A (``LinearModel.dropped``), as PST's ``svm_mgen``
leaves them out.

:func:`modes` computes eigenvalues, right and left eigenvectors, participation factors,
speed mode shapes and a classification of every mode into a :class:`ModalResult`.
"""

from __future__ import annotations

import functools
import re
import warnings
from dataclasses import dataclass, field, replace
from typing import NamedTuple

import numpy as np

from synergrid.errors import SimulationError
from synergrid.keys import ParamKey


class Input(NamedTuple):
    """A column of B: where the perturbation enters.

    - ``kind``: ``"exc"`` (an exciter's reference), ``"svc"`` (an SVC's reference) or
      ``"pm"`` (a machine's mechanical power).
    - ``index``: the exciter, SVC or machine row.
    """

    kind: str
    index: int


class Output(NamedTuple):
    """A row of C: what is read after each evaluation.

    - ``kind``: ``"state"`` (x[``index``]), ``"signal"`` (the stage signal ``column`` of
      machine row ``index``) or ``"tie"`` (the active power entering a line at bus row
      ``index`` towards bus row ``column``).
    - ``index``, ``column``: as above (``column`` -1 for a state).
    - ``y_self``, ``y_mutual``: a tie line's branch admittances at the measuring end
      (system base; 0 otherwise).
    """

    kind: str
    index: int
    column: int = -1
    y_self: complex = 0j
    y_mutual: complex = 0j

#: Default relative step of the finite differences (see the module docstring).
DEFAULT_EPS = 1e-5
#: A column is accepted when the central differences at h and h/SHRINK agree to AGREE
#: (relative to the column's largest entry); otherwise h shrinks, at most MAX_SHRINK times.
SHRINK, AGREE, MAX_SHRINK = 4.0, 1e-6, 12
#: |lambda| (1/s) below which a mode is "zero" (angle reference, or the common frequency
#: mode of a system without governors or damping).
ZERO_TOL = 1e-3
#: Frequency band (Hz) of electromechanical modes.
EM_BAND = (0.05, 4.0)
#: Share of a mode's participation in rotor angles and speeds above which it is
#: electromechanical.
EM_SHARE = 0.3
#: Angle + speed participation of a machine, relative to the largest machine's, for it
#: to take part in an electromechanical mode.
SHAPE_SHARE = 0.3
#: Frequency (Hz) below which a mode with machines swinging on both sides is inter-area:
#: the boundary between the inter-area (0.1-0.8 Hz) and local (0.8-2 Hz) ranges of
#: Kundur, "Power System Stability and Control", section 12.1.
INTER_AREA_HZ = 0.8

_DEVICE_LABELS = {"mac": "gen", "exc": "exc", "pss": "pss", "tg": "tg", "svc": "svc",
                  "ind": "ind"}


@dataclass
class LinearModel:
    """The linearised system ``dx' = A dx + B du``, ``dy = C dx + D du`` around ``x0``.

    ``states`` names the rows of A (``"gen 2: omega"``, ``"exc 2: V_TR"``,
    ``"syn2: c1_hat"``), ``index`` their positions in the System's state vector, and
    ``dropped`` the constant states left out.  ``inputs``/``outputs`` name the columns of
    B and rows of C.  Units: angles rad, speeds pu, time s (A in 1/s), powers pu on the
    system base (``P_e``, tie lines) or machine base (``P_m`` input).  ``residual`` is
    max |f(x0)|, the distance of the operating point from an equilibrium.  ``steps`` are
    the perturbations actually used per state (smaller than ``eps max(|x0|, 1)`` where
    the first one reached a kink, see :func:`linearise`; a column that never settled is
    warned about).  A kink exactly at ``x0`` (a limit reached at the operating point)
    gives the mean of its one-sided slopes, as any central difference does.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    states: list[str]
    index: np.ndarray
    inputs: list[str]
    outputs: list[str]
    x0: np.ndarray
    dropped: list[str]
    residual: float
    method: str
    eps: float
    steps: np.ndarray
    machine_numbers: np.ndarray
    speed_rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))

    def to_pandas(self):
        """A as a DataFrame indexed and labelled by state names."""
        import pandas as pd
        return pd.DataFrame(self.A, index=self.states, columns=self.states)


def state_labels(system) -> list[str]:
    """Engine state names in analysis form: ``mac3.omega`` -> ``"gen 3: omega"``,
    controller states as ``"syn2: c1_hat"``."""
    out = []
    for name in system.state_names():
        head, _, state = name.partition(".")
        key = ParamKey.parse(head)          # the device: mac3, exc3, syn2, ...
        known = key.prefix in _DEVICE_LABELS and key.number is not None
        out.append(f"{_DEVICE_LABELS[key.prefix]} {key.number}: {state}" if known
                   else f"{head}: {state}")
    return out


def linearise(system_or_case, *, inputs=(), outputs=(), method: str = "central",
              eps: float = DEFAULT_EPS, batch: int = 0, topology=None, controllers=(),
              models: dict | None = None, pst_compat: bool = False) -> LinearModel:
    """The state matrix A (and B, C, D) of one batch element at its operating point.

    Parameters
    ----------
    system_or_case : a :class:`~synergrid.dynamics.System`, a Case or a built-in case name
        (then built here with ``controllers``, ``models`` and ``pst_compat``).
    inputs : names of the columns of B: ``"V_ref 2"`` (the exciter reference of machine
        2, pu), ``"P_m 2"`` (its mechanical power, pu machine base), ``"u_svc 101"``
        (the voltage reference of the SVC at bus 101, pu).
    outputs : names of the rows of C: ``"speed 2"``, ``"angle 2"`` (rad), ``"P_e 2"``
        (pu system base), ``"V_t 2"`` (pu), ``"tie 101-13"`` or ``"tie 101-13:2"``
        (active power entering circuit 2 of that line at bus 101, pu system base).
    method : ``"central"`` or ``"richardson"`` (the central difference at h and h/2
        extrapolated, error O(h^4)).  Either takes two more evaluations per column for
        the agreement check at h/4 (and more where a column shrinks its step).
    eps : relative step; the step of state j is ``eps max(|x0_j|, 1)``.
    topology : the network (a :class:`~synergrid.network.topology.Topology`; default
        the pre-disturbance one).
    """
    from synergrid.engine.derivative import Derivative
    from synergrid.network.topology import Topology

    if method not in ("central", "richardson"):
        raise SimulationError(f"unknown differentiation method {method!r}; one of central, "
                              "richardson")
    if not eps > 0:
        raise SimulationError(f"eps must be > 0, got {eps}")
    system = _system(system_or_case, controllers, models, pst_compat)
    f = Derivative(system, batch, Topology() if topology is None else topology)
    x0 = f.x0
    u_exc0, u_svc0, pm0 = f.inputs_zero()
    residual = float(np.max(np.abs(f(x0)))) if x0.size else 0.0
    n = x0.size
    h = eps * np.maximum(np.abs(x0), 1.0)
    in_specs = [_input(system, s) for s in inputs]
    out_specs = [_output(system, s) for s in outputs]

    def evaluate(dx=None, du: Input | None = None, value: float = 0.0):
        """(rates, outputs) at x0 + dx with ``value`` added to input ``du``."""
        ue, us, pm = u_exc0.copy(), u_svc0.copy(), pm0.copy()
        if du is not None:
            {"exc": ue, "svc": us, "pm": pm}[du.kind][du.index] += value
        x = x0 if dx is None else x0 + dx
        return f(x, ue, us, pm), _read_outputs(f, x, out_specs)

    def column(perturb, step):
        """Column of (A; C) by central differences, and the step used: the step shrinks
        until two differences agree (a perturbation that drives a limiter or a guard
        into a kink gives a wrong column, not a noisy one)."""
        def central(s):
            fp, yp = perturb(s)
            fm, ym = perturb(-s)
            return (fp - fm) / (2 * s), (yp - ym) / (2 * s)
        a, c = central(step)
        for _ in range(MAX_SHRINK):
            a2, c2 = central(step / SHRINK)
            scale = max(np.max(np.abs(a2), initial=0.0), np.max(np.abs(c2), initial=0.0))
            if max(np.max(np.abs(a2 - a), initial=0.0),
                   np.max(np.abs(c2 - c), initial=0.0)) <= AGREE * scale:
                break
            a, c, step = a2, c2, step / SHRINK
        else:
            step = -step  # marks a column that did not settle
        if method == "richardson" and step > 0:
            a2, c2 = central(0.5 * step)
            a, c = (4 * a2 - a) / 3, (4 * c2 - c) / 3
        return a, c, step

    A = np.zeros((n, n))
    C = np.zeros((len(out_specs), n))
    for j in range(n):
        e = np.zeros(n)

        def perturb(s, j=j, e=e):
            e[j] = s
            return evaluate(dx=e)
        A[:, j], C[:, j], h[j] = column(perturb, h[j])
    kinks = [j for j in range(n) if h[j] < 0]
    h = np.abs(h)
    B = np.zeros((n, len(in_specs)))
    D = np.zeros((len(out_specs), len(in_specs)))
    for k, spec in enumerate(in_specs):
        B[:, k], D[:, k], _ = column(lambda s, spec=spec: evaluate(du=spec, value=s), eps)
    labels = state_labels(system)
    if kinks:
        warnings.warn("linearise: the differences in " + ", ".join(labels[j] for j in kinks)
                      + f" did not settle as the step shrank {MAX_SHRINK} times; their "
                      "columns are those of the smallest step", RuntimeWarning, stacklevel=2)
    keep = np.flatnonzero(np.any(A != 0.0, axis=1))
    dropped = [labels[j] for j in range(n) if j not in set(keep)]
    A = A[np.ix_(keep, keep)]
    names = [labels[j] for j in keep]
    speed_rows = np.array([names.index(f"gen {m}: omega") if f"gen {m}: omega" in names else -1
                           for m in system.machine_numbers], dtype=int)
    return LinearModel(A=A, B=B[keep], C=C[:, keep], D=D, states=names, index=keep,
                       inputs=list(inputs), outputs=list(outputs), x0=x0, dropped=dropped,
                       residual=residual, method=method, eps=eps, steps=h[keep],
                       machine_numbers=system.machine_numbers, speed_rows=speed_rows)


def _system(system_or_case, controllers, models, pst_compat):
    from synergrid.dynamics import System, build

    if isinstance(system_or_case, System):
        if controllers or models:
            raise SimulationError("linearise: pass controllers= and models= to build(), or "
                                  "give a case instead of a System")
        return system_or_case
    case = system_or_case
    if isinstance(case, str):
        from synergrid.case import load_case
        case = load_case(case)
    return build(case, pst_compat=pst_compat, models=models, controllers=controllers)


def _machine_row(system, number: str, what: str) -> int:
    numbers = list(system.machine_numbers)
    if int(number) not in numbers:
        raise SimulationError(f"{what}: case {system.case.name} has no machine {number}")
    return numbers.index(int(number))


def _input(system, spec: str) -> Input:
    m = re.fullmatch(r"\s*(V_ref|P_m|u_svc)\s+(\d+)\s*", spec)
    if not m:
        raise SimulationError(f"input {spec!r}: expected 'V_ref <machine>', 'P_m <machine>' "
                              "or 'u_svc <bus>'")
    kind, number = m.groups()
    if kind == "u_svc":
        hits = np.flatnonzero(system.input_bus_numbers == int(number))
        if hits.size == 0:
            raise SimulationError(f"input {spec!r}: there is no SVC at bus {number} "
                                  "(nor a STATCOM)")
        return Input("svc", int(hits[0]))
    row = _machine_row(system, number, f"input {spec!r}")
    if kind == "P_m":
        return Input("pm", row)
    if system.mac_exc[row] < 0:
        raise SimulationError(f"input {spec!r}: machine {number} has no exciter")
    return Input("exc", int(system.mac_exc[row]))


def _output(system, spec: str) -> Output:
    from synergrid.devices import machines
    from synergrid.engine.protocol import PE, VT
    from synergrid.network.ybus import BusIndex, branch_admittances

    m = re.fullmatch(r"\s*(speed|angle|P_e|V_t)\s+(\d+)\s*", spec)
    if m:
        kind, number = m.groups()
        row = _machine_row(system, number, f"output {spec!r}")
        if kind in ("speed", "angle"):
            state = machines.OMEGA if kind == "speed" else machines.DELTA
            return Output("state", machines.NS * row + state)
        return Output("signal", row, PE if kind == "P_e" else VT)
    t = re.fullmatch(r"\s*tie\s+(\d+)-(\d+)(?::(\d+))?\s*", spec)
    if not t:
        raise SimulationError(f"output {spec!r}: expected 'speed|angle|P_e|V_t <machine>' or "
                              "'tie <from>-<to>[:circuit]'")
    a, b, circuit = int(t.group(1)), int(t.group(2)), int(t.group(3) or 1)
    case = system.case
    f, to = case.line.from_bus, case.line.to_bus
    rows = sorted([(int(r), True) for r in np.flatnonzero((f == a) & (to == b))] +
                  [(int(r), False) for r in np.flatnonzero((f == b) & (to == a))])
    if not 1 <= circuit <= len(rows):
        raise SimulationError(f"output {spec!r}: case {case.name} has no circuit {circuit} "
                              f"between buses {a} and {b}")
    r, forward = rows[circuit - 1]
    br = branch_admittances(case)
    y_self, y_mutual = (br.yff[r], br.yft[r]) if forward else (br.ytt[r], br.ytf[r])
    index = BusIndex.of(case)
    return Output("tie", index.position(a), index.position(b), y_self, y_mutual)


def _read_outputs(f, x: np.ndarray, specs: list[Output]) -> np.ndarray:
    if not specs:
        return np.zeros(0)
    out = np.zeros(len(specs))
    V = None
    for k, s in enumerate(specs):
        if s.kind == "state":
            out[k] = x[s.index]
        elif s.kind == "signal":
            out[k] = f.signals[s.index, s.column]
        else:
            if V is None:
                V = f.bus_voltages()
            vf, vt = V[s.index], V[s.column]
            out[k] = (vf * np.conj(s.y_self * vf + s.y_mutual * vt)).real
    return out


# --------------------------------------------------------------------------- modes

@dataclass
class ModalResult:
    """Eigen-analysis of a :class:`LinearModel`, every array aligned with ``eigenvalues``.

    ``right[:, k]`` and ``left[k, :]`` are the right and left eigenvectors of mode k
    (``left @ right = I``); ``participation[i, k] = left[k, i] right[i, k]`` (complex, the
    sum over states is 1; docs/analysis.md, "Modes"); ``frequency`` (Hz) = |Im lambda|/2 pi;
    ``damping`` = -Re lambda/|lambda| (1 for a zero mode); ``kind`` is "zero",
    "inter-area", "local", "frequency" (a real speed mode: the machines move together),
    "control" or "machine" (flux and stator dynamics); ``shape``
    (n_machines, n_modes) the speed components of the right eigenvectors, each column
    scaled so that its largest entry is 1 at 0 degrees.
    """

    eigenvalues: np.ndarray
    right: np.ndarray
    left: np.ndarray
    participation: np.ndarray
    frequency: np.ndarray
    damping: np.ndarray
    kind: list[str]
    shape: np.ndarray
    states: list[str]
    machine_numbers: np.ndarray
    model: LinearModel | None = None

    def __len__(self) -> int:
        return self.eigenvalues.size

    def subset(self, order) -> "ModalResult":
        """The modes ``order`` (indices or a boolean mask), every field kept aligned."""
        idx = np.arange(len(self))[order]
        return replace(self, eigenvalues=self.eigenvalues[idx], right=self.right[:, idx],
                       left=self.left[idx, :], participation=self.participation[:, idx],
                       frequency=self.frequency[idx], damping=self.damping[idx],
                       kind=[self.kind[i] for i in idx], shape=self.shape[:, idx])

    def sorted(self, by: str = "damping") -> "ModalResult":
        """Sorted by ``"damping"`` (least damped first), ``"frequency"`` or ``"real"``."""
        keys = {"damping": self.damping, "frequency": self.frequency,
                "real": -self.eigenvalues.real}
        if by not in keys:
            raise SimulationError(f"sort by {by!r}: one of {', '.join(keys)}")
        return self.subset(np.lexsort((-self.eigenvalues.imag, keys[by])))

    def electromechanical(self) -> "ModalResult":
        """The electromechanical modes (local and inter-area), Im lambda > 0, least damped first."""
        mask = np.array([k in ("local", "inter-area") for k in self.kind], dtype=bool)
        return self.subset(mask & (self.eigenvalues.imag > 0)).sorted("damping")

    def dominant_states(self, k: int, n: int = 4, share: float = 0.1) -> list[tuple[str, float]]:
        """Up to ``n`` states of mode k with normalised participation |p|/max|p| >= share."""
        p = np.abs(self.participation[:, k])
        p = p / p.max() if p.max() > 0 else p
        order = np.argsort(-p)[:n]
        return [(self.states[i], float(p[i])) for i in order if p[i] >= share]

    def mode_shape(self, k: int):
        """Speed mode shape of mode k: DataFrame of machine, magnitude, angle (deg)."""
        import pandas as pd
        s = self.shape[:, k]
        return pd.DataFrame({"machine": self.machine_numbers, "magnitude": np.abs(s),
                             "angle_deg": np.degrees(np.angle(s))})

    def to_pandas(self):
        """One row per mode: eigenvalue, frequency, damping, kind, dominant states."""
        import pandas as pd
        return pd.DataFrame({
            "real": self.eigenvalues.real, "imag": self.eigenvalues.imag,
            "frequency_Hz": self.frequency, "damping": self.damping, "kind": self.kind,
            "dominant": ["; ".join(f"{s} {p:.2f}" for s, p in self.dominant_states(k))
                         for k in range(len(self))]})


def modes(model_or_system, **linearise_args) -> ModalResult:
    """Eigenvalues, eigenvectors, participation, mode shapes and kinds of a linear model
    (or of a System / case, linearised first with ``linearise_args``)."""
    import scipy.linalg

    model = model_or_system if isinstance(model_or_system, LinearModel) else \
        linearise(model_or_system, **linearise_args)
    # One BLAS thread: for matrices of a few hundred states the threaded LAPACK spends
    # its time synchronising (ieee50's 118 states: 2.5 s threaded on a loaded two-core
    # machine, 0.07 s on one thread).
    with _blas().limit(limits=1, user_api="blas"):
        lam, right = scipy.linalg.eig(model.A)
        left = np.linalg.solve(right, np.eye(right.shape[0]))
    participation = right * left.T
    freq = np.abs(lam.imag) / (2 * np.pi)
    mag = np.abs(lam)
    damping = np.where(mag > ZERO_TOL, -lam.real / np.where(mag > 0, mag, 1.0), 1.0)
    rows = model.speed_rows
    shape = np.zeros((rows.size, lam.size), dtype=complex)
    has = rows >= 0
    shape[has] = right[rows[has]]
    for k in range(lam.size):
        top = np.argmax(np.abs(shape[:, k]))
        if abs(shape[top, k]) > 0:
            shape[:, k] /= shape[top, k]
    mech = [[model.states.index(f"gen {m}: {name}") for name in ("omega", "delta")
             if f"gen {m}: {name}" in model.states] for m in model.machine_numbers]
    machine = np.array([i for i, s in enumerate(model.states) if s.startswith("gen ")], dtype=int)
    infinite_bus = bool(np.any(rows < 0))
    kinds = [_classify(lam[k], np.abs(participation[:, k]), mech, machine, shape[:, k],
                       infinite_bus) for k in range(lam.size)]
    return ModalResult(eigenvalues=lam, right=right, left=left, participation=participation,
                       frequency=freq, damping=damping, kind=kinds, shape=shape,
                       states=model.states, machine_numbers=model.machine_numbers, model=model)


@functools.lru_cache(maxsize=1)
def _blas():
    """The process's threadpoolctl controller (inspecting the loaded libraries costs ~4 ms,
    so it is done once)."""
    from threadpoolctl import ThreadpoolController
    return ThreadpoolController()


def _classify(lam: complex, w: np.ndarray, mech: list, machine: np.ndarray,
              shape: np.ndarray, infinite_bus: bool) -> str:
    """zero / inter-area / local / frequency / control / machine (docs/analysis.md,
    "Classification").

    ``w`` are the participation magnitudes of the mode, ``mech`` the angle and speed
    rows of each machine.  An oscillatory mode in :data:`EM_BAND` whose angle and speed
    states hold at least :data:`EM_SHARE` of its participation, counting each machine's
    angle only up to its speed's (|p_omega| + min(|p_delta|, |p_omega|): a rotor swing
    moves both), is electromechanical.
    The machines that take part in it (angle + speed participation at least
    :data:`SHAPE_SHARE` of the largest machine's) are split into two groups by the sign
    of their speed component along that of the largest participant.  One machine
    alone is a local mode; all of them in phase is the common "frequency" mode (local
    when there is an infinite bus to swing against); machines on both sides below
    :data:`INTER_AREA_HZ` make an inter-area mode, above it a local one.
    """
    if abs(lam) < ZERO_TOL:
        return "zero"
    total = w.sum() or 1.0
    per_machine = np.array([w[rows].sum() for rows in mech])
    # a swing moves angle and speed together (in an oscillation of the rotor their
    # participations are about equal): a machine's angle counts only up to its speed's,
    # |p_omega| + min(|p_delta|, |p_omega|), so a mode that moves angles but hardly speeds
    # (a slow exciter or PSS mode) is not one
    swing = np.array([w[rows[0]] + min(w[rows[0]], w[rows[1]]) if len(rows) == 2
                      else w[rows].sum() for rows in mech])
    f = abs(lam.imag) / (2 * np.pi)
    if EM_BAND[0] <= f <= EM_BAND[1] and swing.sum() / total >= EM_SHARE:
        taking = np.flatnonzero(per_machine >= SHAPE_SHARE * per_machine.max())
        if taking.size == 1:
            return "local"
        top = taking[np.argmax(per_machine[taking])]
        along = (shape[taking] * np.conj(shape[top])).real
        if np.all(along >= 0):
            return "local" if infinite_bus else "frequency"
        return "inter-area" if f < INTER_AREA_HZ else "local"
    # an oscillation's angles count only with their speeds (swing), a real mode's as they are
    rotor = (swing if lam.imag else per_machine).sum()
    held = w[machine].sum() - per_machine.sum() + rotor          # fluxes + rotor
    if held / total < 0.5:
        return "control"
    return "frequency" if rotor >= held - rotor else "machine"
