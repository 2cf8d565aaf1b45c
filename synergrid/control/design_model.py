"""The one-axis design model the synergetic law was derived on (docs/theory.md §1.1-§1.3, §9.5).

n machines, each a transient emf E'_q behind x'_d with x_q = x'_d and r_a = 0 (the
flux-decay model 3.32-3.34), on a network reduced to their internal nodes
(Y_red = G + jB, row i on machine i's base), plus fixed sources (an infinite bus).
Controlled machines get E_fd = k_c u_f + bias from their controller (output mode A; the
bias is zero here, the test of u_f0 = E_fd0/k_c); the others keep E_fd0.

It exists to test the law against its own mathematics:

- **oracle coupling**: the exact lumped term d_i of docs/theory.md §1.3 (variant A) or 1.4
  (variant B), including a time-varying network (the SMIB+SVC term of 3.2), is handed to
  the law as its estimate; then phi_i(t) = phi_i(0) e^{-t/K_i} exactly (C5).  On a lossy
  network d_i contains G_ii dE'_qi/dt, which depends on u_fi itself; the stage solves
  that small linear system.
- **matched disturbance**: d_i = c1 x3 + c2 x3^2 is injected into dx3/dt (through the
  field, dE'_q += sigma d/I_q) and the adaptation law estimates it; then the Lyapunov
  function of 2.4 never increases.

Integration is classical RK4 with a fixed step (the control is re-evaluated at every
stage), written plainly: the per-stage work is a few compiled law calls.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from synergrid.control import laws as L
from synergrid.control.controllers import LocalMachine, SynergeticExciterController
from synergrid.errors import SimulationError

#: A time-varying network: t -> (Y, dY/dt), or an SVC profile t -> (B, dB/dt).
Profile = Callable[[float], tuple]


@dataclass
class DesignNetwork:
    """Machines on a reduced network: Y (N x N, row i on machine i's base) and their data.

    ``fixed`` marks constant sources (an infinite bus: E, delta held).  ``delta0``,
    ``Eq0`` are the equilibrium, ``Pm0`` the mechanical power (= P_e0), ``Efd0`` the field
    voltage that holds it.  ``admittance(t)`` gives (Y, dY/dt); ``bsvc(t)`` the SVC
    susceptance a SMIB+SVC controller measures.
    """

    Y0: np.ndarray
    H: np.ndarray
    D: np.ndarray
    Tdop: np.ndarray
    xd: np.ndarray
    xdp: np.ndarray
    fixed: np.ndarray
    delta0: np.ndarray
    Eq0: np.ndarray
    numbers: np.ndarray
    w0: float = 2 * np.pi * 60.0
    varying: Profile | None = None
    bsvc: Callable[[float], float] | None = None
    Pm0: np.ndarray = field(init=False)
    Efd0: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        Id, Iq = self.currents(self.delta0, self.Eq0, self.Y0)
        self.Pm0 = self.Eq0 * Iq
        self.Efd0 = self.Eq0 + (self.xd - self.xdp) * Id

    @property
    def n(self) -> int:
        return self.delta0.size

    def admittance(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(Y, dY/dt) at time t."""
        if self.varying is None:
            return self.Y0, np.zeros_like(self.Y0)
        return self.varying(t)

    @staticmethod
    def frame(delta: np.ndarray, Y: np.ndarray) -> np.ndarray:
        """T_ij = j e^{-j delta_i} Y_ij e^{j delta_j} = b_ij + j a_ij (docs/theory.md §1.2)."""
        return 1j * np.exp(-1j * delta)[:, None] * Y * np.exp(1j * delta)[None, :]

    def currents(self, delta: np.ndarray, Eq: np.ndarray,
                 Y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(I_d, I_q) of every node: I_di = sum_j b_ij E'_qj, I_qi = sum_j a_ij E'_qj (1.2)."""
        c = self.frame(delta, Y) @ Eq
        return c.real, c.imag

    def local(self, i: int) -> LocalMachine:
        """What a controller of node ``i`` may know: its constants and its equilibrium."""
        m0 = self.measurements(i, self.delta0, np.ones(self.n), self.Eq0, self.Y0, 0.0)
        return LocalMachine(name=f"machine {self.numbers[i]}", m0=m0[None, :],
                            H=np.array([self.H[i]]), D=np.array([self.D[i]]),
                            Tdop=np.array([self.Tdop[i]]), xd=np.array([self.xd[i]]),
                            xdp=np.array([self.xdp[i]]), w0=self.w0,
                            Efd0=np.array([self.Efd0[i]]), Bii=np.array([self.Y0[i, i].imag]))

    def measurements(self, i: int, delta: np.ndarray, omega: np.ndarray, Eq: np.ndarray,
                     Y: np.ndarray, t: float) -> np.ndarray:
        """The local measurement vector of node ``i`` (laws.M_*), machine base."""
        Id, Iq = self.currents(delta, Eq, Y)
        x = self.xdp[i]
        vd, vq = x * Iq[i], Eq[i] - x * Id[i]
        m = np.zeros(L.NM)
        m[L.M_DELTA], m[L.M_OMEGA] = delta[i], omega[i]
        m[L.M_PE] = Eq[i] * Iq[i]
        m[L.M_QE] = vq * Id[i] - vd * Iq[i]
        m[L.M_ID], m[L.M_IQ] = Id[i], Iq[i]
        m[L.M_VT] = m[L.M_VTR] = np.hypot(vd, vq)      # no exciter: no transducer lag
        m[L.M_EQP] = Eq[i]
        m[L.M_BSVC] = self.bsvc(t) if self.bsvc is not None else 0.0
        m[L.M_SIGNAL] = omega[i]
        return m

    @classmethod
    def smib(cls, *, xdp: float = 0.3, xT: float = 0.2, xL: Sequence[float] = (0.93, 0.5),
             xd: float = 1.81, Tdop: float = 8.0, H: float = 3.5, D: float = 1.0,
             P: float = 0.9, Vt: float = 1.0, Vs: float = 1.0, f: float = 60.0,
             svc: Profile | None = None) -> "DesignNetwork":
        """The seed SMIB (appendix A, docs/theory.md §9.4/9.5): machine 1 on an infinite bus
        (node 2).

        Terminal voltage ``Vt`` and power ``P`` fix the operating point.  ``svc``: an SVC
        at the line-side bus, t -> (B_svc, dB_svc/dt), with B_svc(0) = 0 (chapter 4: the
        reduced network then follows x'_ds = X1 + X2 - X1 X2 B_svc, docs/theory.md §3.1).
        """
        X2 = 1.0 / sum(1.0 / x for x in xL)
        X1 = xdp + xT
        theta = np.arcsin(P * (xT + X2) / (Vt * Vs))
        V = Vt * np.exp(1j * theta)
        I = (V - Vs) / (1j * (xT + X2))
        E = V + 1j * xdp * I

        def network(B: float, dB: float) -> tuple[np.ndarray, np.ndarray]:
            x = X1 + X2 - X1 * X2 * B
            Y = np.array([[-1j * (1 - X2 * B) / x, 1j / x], [1j / x, -1j / x]])
            dY = np.array([[1j * X2 ** 2 / x ** 2, 1j * X1 * X2 / x ** 2],
                           [1j * X1 * X2 / x ** 2, 0.0]]) * dB
            return Y, dY

        varying = None if svc is None else (lambda t: network(*svc(t)))
        return cls(Y0=network(0.0, 0.0)[0], H=np.array([H, 1.0]), D=np.array([D, 0.0]),
                   Tdop=np.array([Tdop, 1.0]), xd=np.array([xd, 0.0]),
                   xdp=np.array([xdp, 0.0]), fixed=np.array([False, True]),
                   delta0=np.array([np.angle(E), 0.0]), Eq0=np.array([abs(E), Vs]),
                   numbers=np.array([1, 2]), w0=2 * np.pi * f, varying=varying,
                   bsvc=None if svc is None else (lambda t: svc(t)[0]))

    @classmethod
    def from_case(cls, case, op=None) -> "DesignNetwork":
        """The design model of a case: every machine behind x'_d (x_q = x'_d, r_a = 0).

        Loads become constant admittances at the solved voltage (generation at buses
        without a machine as a negative load), on the network the power flow solved (with
        any taps it moved, as ``dynamics.build``); infinite-bus machines (``ibus_con``) are
        fixed sources.  The network is reduced onto the internal nodes by
        :func:`synergrid.network.reduction.reduce_network`.
        """
        from synergrid.network import powerflow
        from synergrid.network.reduction import reduce_network
        from synergrid.network.taps import with_solved_taps
        from synergrid.network.topology import Topology

        op = powerflow(case) if op is None else op
        case = with_solved_taps(case, op)       # the taps the power flow moved (network.taps)
        mac = case.mac_con
        mpot = case.basmva / mac.mva
        bus = op.index.positions(mac.bus, case=case, table="mac_con")
        V = op.Vc[bus]
        Is = np.conj((op.P_mach + 1j * op.Q_mach) / V)
        xs = mac.xdp * mpot
        E = V + 1j * xs * Is
        share_p = np.zeros(op.V.size)
        share_q = np.zeros(op.V.size)
        np.add.at(share_p, bus, op.P_mach)
        np.add.at(share_q, bus, op.Q_mach)
        load = ((op.Pl - (op.Pg - share_p)) - 1j * (op.Ql - (op.Qg - share_q))) / op.V ** 2
        red = reduce_network(case, Topology(), load, bus.astype(np.int64), 1.0 / (1j * xs), op.V)
        fixed = case.ibus_con.astype(bool)
        return cls(Y0=red.Y * mpot[:, None], H=mac.H.copy(), D=mac.D.copy(),
                   Tdop=np.where(fixed, 1.0, mac.Tdop), xd=np.where(fixed, 0.0, mac.xd),
                   xdp=mac.xdp.copy(), fixed=fixed, delta0=np.angle(E), Eq0=np.abs(E),
                   numbers=np.rint(mac.number).astype(int), w0=case.basrad)


@dataclass
class DesignRun:
    """Trajectories of a design-model run: nodes (nt, N), controllers (nt, nc)."""

    t: np.ndarray
    delta: np.ndarray
    omega: np.ndarray
    Eq: np.ndarray
    Pe: np.ndarray
    Efd: np.ndarray
    phi: np.ndarray
    uf: np.ndarray
    z: np.ndarray


class DesignModel:
    """Controllers on a :class:`DesignNetwork`, integrated with RK4.

    ``controllers``: synergetic (or sliding-mode) controllers in output mode A, one per
    controlled machine (by machine number).  ``oracle=True`` hands each law the exact
    coupling d_i as its estimate (adaptation must be off).  ``disturbance``: machine
    number -> (c1, c2), the matched disturbance c1 x3 + c2 x3^2 added to dx3/dt with the
    controller's sign convention sigma.
    """

    def __init__(self, network: DesignNetwork,
                 controllers: Sequence[SynergeticExciterController], *, oracle: bool = False,
                 disturbance: dict[int, tuple[float, float]] | None = None):
        self.net = network
        index = {int(n): i for i, n in enumerate(network.numbers)}
        self.nodes = []
        self.p = []
        for c in controllers:
            if c.output != "A":
                raise SimulationError("the design model has no AVR: use output mode 'A'",
                                      device=c.describe())
            i = index.get(int(c.machine))
            if i is None or network.fixed[i]:
                raise SimulationError(f"there is no dynamic machine {c.machine}",
                                      device=c.describe())
            self.nodes.append(i)
            self.p.append(c.rows(network.local(i))[0])
        self.p = np.array(self.p).reshape(len(self.nodes), L.NP)
        self.kinds = [int(c.kind) for c in controllers]
        if oracle and np.any(self.p[:, [L.GAMMA1, L.GAMMA2]] != 0):
            raise SimulationError("oracle coupling and adaptation together: set gamma1 = "
                                  "gamma2 = 0")
        self.oracle = oracle
        self.dist = np.zeros((network.n, 2))
        for number, c12 in (disturbance or {}).items():
            self.dist[index[int(number)]] = c12
        self.sigma = np.ones(network.n)
        self.sigma[self.nodes] = self.p[:, L.SIGMA]

    @property
    def n_states(self) -> int:
        return 3 * self.net.n + L.NZ * len(self.nodes)

    def initial_state(self, ddelta: dict | None = None, omega: dict | None = None,
                      dEq: dict | None = None) -> np.ndarray:
        """The equilibrium with perturbations by machine number: delta += , omega = , E'_q += ."""
        net = self.net
        index = {int(n): i for i, n in enumerate(net.numbers)}
        x = np.concatenate([net.delta0, np.ones(net.n), net.Eq0,
                            np.zeros(L.NZ * len(self.nodes))])
        for number, v in (ddelta or {}).items():
            x[index[number]] += v
        for number, v in (omega or {}).items():
            x[net.n + index[number]] = v
        for number, v in (dEq or {}).items():
            x[2 * net.n + index[number]] += v
        return x

    def rates(self, t: float, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                      np.ndarray]:
        """(dx/dt, phi, u_f, E_fd) at (t, x)."""
        net = self.net
        n = net.n
        delta, omega, Eq = x[:n], x[n:2 * n], x[2 * n:3 * n]
        z = x[3 * n:].reshape(len(self.nodes), L.NZ)
        dz = np.zeros_like(z)
        Y, dY = net.admittance(t)
        Tm = net.frame(delta, Y)
        c = Tm @ Eq
        Id, Iq = c.real, c.imag
        Pe = Eq * Iq
        x2 = np.where(net.fixed, 0.0, omega - 1.0)
        Efd = net.Efd0.copy()
        phi = np.zeros(len(self.nodes))
        uf = np.zeros(len(self.nodes))
        slope = np.zeros(len(self.nodes))
        for k, i in enumerate(self.nodes):
            m = net.measurements(i, delta, omega, Eq, Y, t)
            if self.oracle:
                x1 = delta[i] - self.p[k, L.DELTA0]
                uf[k], phi[k] = L.field_law(self.p[k], m, x1, 0.0)
                slope[k] = L.field_law(self.p[k], m, x1, 1.0)[0] - uf[k]
            else:
                Efd[i], phi[k] = L.evaluate(self.kinds[k], self.p[k], m, z[k], dz[k])
                uf[k] = (Efd[i] - self.p[k, L.BIAS]) / self.p[k, L.KC]
        if self.oracle:
            uf = uf + slope * self._oracle_estimate(delta, Eq, Id, x2, Tm, Y, dY, uf, slope)
            for k, i in enumerate(self.nodes):
                Efd[i] = L.synergetic_output(self.p[k], uf[k])
        dEq = np.where(net.fixed, 0.0, (Efd - Eq - (net.xd - net.xdp) * Id) / net.Tdop)
        x3 = Pe - net.Pm0
        matched = self.sigma * (self.dist[:, 0] * x3 + self.dist[:, 1] * x3 ** 2)
        dEq += np.where(net.fixed, 0.0, matched / np.where(Iq == 0, 1.0, Iq))
        ddelta = net.w0 * x2
        domega = np.where(net.fixed, 0.0, (net.Pm0 - Pe - net.D * x2) / (2.0 * net.H))
        return np.concatenate([ddelta, domega, dEq, dz.ravel()]), phi, uf, Efd

    def _oracle_estimate(self, delta: np.ndarray, Eq: np.ndarray, Id: np.ndarray, x2: np.ndarray,
                         Tm: np.ndarray, Y: np.ndarray, dY: np.ndarray, uf0: np.ndarray,
                         slope: np.ndarray) -> np.ndarray:
        """d^_k = sigma_k d_k with the exact coupling d (docs/theory.md §1.3/1.4), solved with u_f.

        d_i = E'_qi sum_j (a_ij dE'_qj/dt + omega0 b_ij E'_qj x2j + (da_ij/dt)_net E'_qj),
        plus omega0 B_ii E'_qi^2 x2i for variant B; dE'_qj/dt is affine in u_fj, which is
        affine in d^_j (slope), so d^ solves a small linear system.
        """
        net = self.net
        nodes = np.asarray(self.nodes)
        a, b = Tm.imag, Tm.real
        dnet = net.frame(delta, dY).imag
        efd = net.Efd0.copy()
        gain = np.zeros(net.n)
        for k, i in enumerate(nodes):
            efd[i] = self.p[k, L.KC] * uf0[k] + self.p[k, L.BIAS]
            gain[i] = self.p[k, L.KC]
        dE0 = np.where(net.fixed, 0.0, (efd - Eq - (net.xd - net.xdp) * Id) / net.Tdop)
        rest = Eq * (a @ dE0 + net.w0 * (b @ (Eq * x2)) + dnet @ Eq)
        variant_b = self.p[:, L.VARIANT] == L.VARIANT_B
        bii = np.diag(Y).imag[nodes]
        r = rest[nodes] + np.where(variant_b, net.w0 * bii * Eq[nodes] ** 2 * x2[nodes], 0.0)
        A = (Eq[nodes, None] * a[np.ix_(nodes, nodes)] * (gain / net.Tdop)[None, nodes])
        sig = self.p[:, L.SIGMA]
        M = np.eye(nodes.size) - sig[:, None] * A * slope[None, :]
        return np.linalg.solve(M, sig * r)

    def simulate(self, x0: np.ndarray, t_end: float, dt: float = 1e-3) -> DesignRun:
        """RK4 with step ``dt`` from ``x0`` to ``t_end``; records every step."""
        nt = int(round(t_end / dt)) + 1
        n, nc = self.net.n, len(self.nodes)
        X = np.empty((nt, x0.size))
        phi = np.empty((nt, nc))
        uf = np.empty((nt, nc))
        efd = np.empty((nt, n))
        x = np.asarray(x0, dtype=float).copy()
        for k in range(nt):
            t = k * dt
            k1, phi[k], uf[k], efd[k] = self.rates(t, x)
            X[k] = x
            if k == nt - 1:
                break
            k2 = self.rates(t + dt / 2, x + dt / 2 * k1)[0]
            k3 = self.rates(t + dt / 2, x + dt / 2 * k2)[0]
            k4 = self.rates(t + dt, x + dt * k3)[0]
            x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        delta, omega, Eq = X[:, :n], X[:, n:2 * n], X[:, 2 * n:3 * n]
        Pe = np.empty((nt, n))
        for k in range(nt):
            Y = self.net.admittance(k * dt)[0]
            Pe[k] = Eq[k] * self.net.currents(delta[k], Eq[k], Y)[1]
        return DesignRun(t=np.arange(nt) * dt, delta=delta, omega=omega, Eq=Eq, Pe=Pe,
                         Efd=efd, phi=phi, uf=uf, z=X[:, 3 * n:].reshape(nt, nc, L.NZ))


__all__ = ["DesignNetwork", "DesignModel", "DesignRun"]
