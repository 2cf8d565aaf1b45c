"""The state derivative of a System, f(x, u) of dx/dt = f(x, u), with the network solved.

This is the time-domain stage itself (:func:`synergrid.engine.stage.evaluate`: sources,
network solution, machines, exciters, PSS, governors, SVCs, induction machines and every
controller of :mod:`synergrid.control`), wrapped so that it can be called at any state and
input for one batch element and one network topology.  The small-signal analysis
(:mod:`synergrid.analysis.modal`) differentiates it, so the algebraic network is eliminated
exactly as every integrator stage eliminates it.

Inputs (the supplementary signals of docs/models.md, "Extension points"): ``u_exc`` is
added at each exciter's summing junction, i.e. it is a step of that exciter's V_ref;
``u_svc`` is added to each SVC's voltage reference; ``p_m`` is added to each machine's
mechanical power (machine base).  Each evaluation starts the network's Newton iteration
(retained buses only) from the operating point's voltages, so a result does not depend on
the evaluations before it.  Under ``pst_compat`` that iteration is run to the engine's own
tight tolerance instead of PST's 1e-5 pu: a derivative taken by finite differences needs
the exact solution, not PST's truncated one.
"""

from __future__ import annotations

import numpy as np

from synergrid.engine.controllers import line_status
from synergrid.engine.protocol import NSIG
from synergrid.engine.stage import evaluate
from synergrid.errors import SimulationError
from synergrid.network.topology import Topology


class Derivative:
    """``f(x, u)`` of batch element ``b`` of ``system`` on the network of ``topology``."""

    def __init__(self, system, b: int = 0, topology: Topology = Topology()):
        if not 0 <= b < system.batch_size:
            raise SimulationError(f"batch element {b} does not exist (the system has "
                                  f"{system.batch_size})")
        self.system = system
        self.b = b
        self._S = system.static(nc_tolerance=0.0)     # derivatives need the tight solve
        self._P = system.element(b)
        self.network = system.network(topology)
        self._net = self.network.arrays()
        self._W = system.work_arrays()
        self._W.ctl.lines[:] = line_status(system, topology)
        self._early = not system.pst_compat
        self.n_machines = system.models.size
        self.n_exc = system.exc_mac.size
        self.n_svc = system.u_svc.shape[1]
        self.signals = np.zeros((self.n_machines, NSIG))

    @property
    def x0(self) -> np.ndarray:
        """The operating point (initial state) of this batch element."""
        return self.system.x0[self.b].copy()

    def __call__(self, x: np.ndarray, u_exc: np.ndarray | None = None,
                 u_svc: np.ndarray | None = None, p_m: np.ndarray | None = None) -> np.ndarray:
        """dx/dt at state ``x`` and inputs (None: the system's own, zero ``p_m`` step).

        The machine signals of this evaluation (columns of :data:`~synergrid.engine.protocol.
        NSIG`) are left in :attr:`signals`, the bus voltages in :meth:`bus_voltages`.
        """
        P = self._P
        if u_exc is not None or u_svc is not None:
            P = P._replace(u_exc=P.u_exc if u_exc is None else np.asarray(u_exc, dtype=float),
                           u_svc=P.u_svc if u_svc is None else np.asarray(u_svc, dtype=float))
        dpm = np.zeros(self.n_machines) if p_m is None else np.asarray(p_m, dtype=float)
        self._W.Vr[:] = self.system.v_retained0
        dx = np.zeros(self.system.n_states)
        npss = self.system.pss_mac.size
        it = evaluate(self._S, P, self._net, dpm, np.array(x, dtype=float), dx, self.signals,
                      np.zeros(npss), np.zeros(npss), False, self._early, self._W)
        if it < 0:
            raise SimulationError("the network solution with non-conforming loads did not "
                                  "converge at this state", device=f"case {self.system.case.name}")
        return dx

    def bus_voltages(self) -> np.ndarray:
        """Complex voltage of every bus (system base) at the last evaluation."""
        return self.network.R @ self._W.E + self.network.R2 @ self._W.Vr

    def inputs_zero(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The system's own (u_exc, u_svc) and a zero p_m step, as copies."""
        return (np.array(self._P.u_exc, dtype=float), np.array(self._P.u_svc, dtype=float),
                np.zeros(self.n_machines))
