"""The result of a simulation: named trajectories (time x batch x device), units, status.

:class:`Result` holds the machine and bus signals of a run of B parameter sets, one
:class:`Status` per batch element (completed, lost synchronism at t, diverged at t), and
writes them in the column layout of PST's reference trajectories (``to_csv``) or as a
pandas DataFrame (``to_pandas``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np

from synergrid._io import atomic_file
from synergrid.errors import SimulationError

#: Status kinds, in order of severity.
STATUS_KINDS = ("completed", "lost_synchronism", "diverged")

#: Machine signals, in the column order of PST's reference CSV files.
MACHINE_SIGNALS = ("delta", "omega", "Efd", "vex", "Vt", "Pe", "Qe")

#: Bus signals.
BUS_SIGNALS = ("V", "theta")

#: Columns of :attr:`Result.integrals`, per machine, each the integral from t = 0 of
#: (docs/theory.md eq (13.11)): the squared deviations of J (eq 3.70/3.76) of the angle
#: (own, rad), the speed (from 1 pu) and the terminal voltage, then the time-weighted and
#: the plain absolute deviations of P_e (system base), speed and V_T of ITAE (eq 5.4).
INTEGRALS = ("ddelta2", "domega2", "dVt2", "t_dPe", "t_domega", "t_dVt", "dPe", "domega",
             "dVt")

#: Units of the standard signals.
DEFAULT_UNITS: dict[str, str] = {
    "t": "s",
    "delta": "rad (synchronous frame)",
    "omega": "pu",
    "Efd": "pu (machine base)",
    "vex": "pu (machine base)",
    "Vt": "pu",
    "Pe": "pu (system base)",
    "Qe": "pu (system base)",
    "V": "pu",
    "theta": "rad",
}


@dataclass
class Status:
    """How the run of one batch element ended: ``kind`` at time ``t`` (s), with ``detail``."""

    kind: str
    t: float | None = None
    detail: str = ""

    def __post_init__(self) -> None:
        if self.kind not in STATUS_KINDS:
            raise SimulationError(f"unknown status {self.kind!r}; one of {', '.join(STATUS_KINDS)}")

    @property
    def ok(self) -> bool:
        """Whether the element ran to the end."""
        return self.kind == "completed"

    def __str__(self) -> str:
        text = self.kind.replace("_", " ")
        if self.t is not None:
            text += f" at t = {self.t:.4g} s"
        return text + (f" ({self.detail})" if self.detail else "")


@dataclass
class Result:
    """Trajectories of B parameter sets of one case.

    Machine signals are arrays of shape (nt, B, nmac) in ``mac_con`` order: ``delta``
    (rotor angle, rad, synchronous frame), ``omega`` (speed, pu), ``Efd`` (exciter output)
    and ``vex`` (field voltage applied to the machine), both pu on the machine base and NaN
    for machines without an exciter, ``Vt`` (terminal voltage magnitude, pu), ``Pe``/``Qe``
    (electrical output, pu on the system base).  Bus signals ``V`` (magnitude, pu) and
    ``theta`` (angle, rad) have shape (nt, B, nbus) in bus-table order.  After a batch
    element stops (see ``status``) its values are NaN.

    ``extra`` holds further named signals (nt, B, k), e.g. ``"Pm"`` or ``"pss_out"``;
    ``extra_numbers[name]`` gives the device numbers along their last axis (machine
    numbers by default when k = nmac, else 1..k), used for column names.  ``params`` are
    the per-element parameter overrides of the run.  ``stats`` (error-controlled
    methods only, else empty) counts per element (B,) the ``steps`` taken, the steps
    ``rejected``, the ``jacobians`` evaluated and the stage ``evaluations`` made.
    ``integrals`` (method radau only, else None): (nt, B, nmac, len(:data:`INTEGRALS`))
    the objectives' integrals from t = 0 to each row, integrated by the method itself
    (docs/theory.md eq (13.11)), which the objectives read instead of the rows.
    """

    t: np.ndarray
    machine_numbers: np.ndarray
    bus_numbers: np.ndarray
    delta: np.ndarray
    omega: np.ndarray
    Efd: np.ndarray
    vex: np.ndarray
    Vt: np.ndarray
    Pe: np.ndarray
    Qe: np.ndarray
    V: np.ndarray
    theta: np.ndarray
    status: list[Status]
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    params: dict | None = None
    extra_numbers: dict[str, np.ndarray] = field(default_factory=dict)
    stats: dict[str, np.ndarray] = field(default_factory=dict)
    integrals: np.ndarray | None = None

    def __post_init__(self) -> None:
        self.t = np.asarray(self.t, dtype=float)
        self.machine_numbers = np.asarray(self.machine_numbers, dtype=int)
        self.bus_numbers = np.asarray(self.bus_numbers, dtype=int)
        if self.t.ndim != 1:
            raise SimulationError(f"Result.t must be one-dimensional, got shape {self.t.shape}")
        nt, nmac, nbus = self.t.size, self.machine_numbers.size, self.bus_numbers.size
        nb = None
        for name in MACHINE_SIGNALS + BUS_SIGNALS:
            arr = np.asarray(getattr(self, name), dtype=float)
            width = nmac if name in MACHINE_SIGNALS else nbus
            if arr.ndim != 3 or arr.shape[0] != nt or arr.shape[2] != width or \
                    (nb is not None and arr.shape[1] != nb):
                raise SimulationError(f"Result.{name} must have shape (nt={nt}, B, {width}), "
                                      f"got {arr.shape}")
            nb = arr.shape[1]
            setattr(self, name, arr)
        self.status = list(self.status)
        if len(self.status) != nb:
            raise SimulationError(f"Result needs one status per batch element ({nb}), "
                                  f"got {len(self.status)}")
        for name, arr in list(self.extra.items()):
            arr = np.asarray(arr)
            if arr.ndim != 3 or arr.shape[:2] != (nt, nb):
                raise SimulationError(f"Result.extra[{name!r}] must have shape "
                                      f"(nt={nt}, B={nb}, k), got {arr.shape}")
            self.extra[name] = arr
            numbers = self.extra_numbers.get(name)
            if numbers is None:
                numbers = self.machine_numbers if arr.shape[2] == nmac else \
                    np.arange(1, arr.shape[2] + 1)
            numbers = np.asarray(numbers, dtype=int)
            if numbers.shape != (arr.shape[2],):
                raise SimulationError(f"Result.extra_numbers[{name!r}] must list {arr.shape[2]} "
                                      f"device numbers, got {numbers.shape}")
            self.extra_numbers[name] = numbers
        self.units = {**DEFAULT_UNITS, **self.units}

    # ------------------------------------------------------------------ shape
    @property
    def batch_size(self) -> int:
        """Number of parameter sets B."""
        return self.delta.shape[1]

    @property
    def exciter_mask(self) -> np.ndarray:
        """(nmac,) bool: machines that have an exciter (an ``Efd`` that is not all NaN)."""
        return ~np.all(np.isnan(self.Efd), axis=(0, 1))

    def machine_index(self, number: int) -> int:
        """0-based position of machine ``number``."""
        hits = np.flatnonzero(self.machine_numbers == number)
        if hits.size == 0:
            raise SimulationError(f"no machine {number} in the result (machines: "
                                  f"{', '.join(map(str, self.machine_numbers))})")
        return int(hits[0])

    # ------------------------------------------------------------------ derived signals
    def relative_angles(self, ref_machine_number: int | None = None) -> np.ndarray:
        """Rotor angles relative to a reference machine, (nt, B, nmac) in rad.

        The reference is machine number 1 if there is one, else the first machine.
        """
        if ref_machine_number is None:
            ref = self.machine_index(1) if 1 in self.machine_numbers else 0
        else:
            ref = self.machine_index(ref_machine_number)
        return self.delta - self.delta[:, :, ref:ref + 1]

    def angle_spread(self) -> np.ndarray:
        """(nt, B): largest minus smallest rotor angle at each time, in rad (NaN once stopped)."""
        return self.delta.max(axis=2) - self.delta.min(axis=2)

    def select(self, batch: int | Sequence[int] | slice) -> "Result":
        """The result of some batch elements (an int keeps a batch axis of length 1)."""
        idx = np.arange(self.batch_size)[batch]
        idx = np.atleast_1d(idx)
        params = None
        if self.params is not None:
            B = self.batch_size
            params = {k: (np.asarray(v)[idx] if np.ndim(v) and np.shape(v)[0] == B else v)
                      for k, v in self.params.items()}
        return Result(
            t=self.t, machine_numbers=self.machine_numbers, bus_numbers=self.bus_numbers,
            **{name: getattr(self, name)[:, idx] for name in MACHINE_SIGNALS + BUS_SIGNALS},
            status=[self.status[i] for i in idx],
            extra={k: v[:, idx] for k, v in self.extra.items()},
            units=dict(self.units), params=params,
            extra_numbers={k: v.copy() for k, v in self.extra_numbers.items()},
            stats={k: np.asarray(v)[idx] for k, v in self.stats.items()},
            integrals=None if self.integrals is None else self.integrals[:, idx],
        )

    # ------------------------------------------------------------------ export
    def columns(self, batch: int = 0, buses: bool = False,
                extras: bool = False) -> list[tuple[str, np.ndarray]]:
        """``(name, values over t)`` in PST's CSV order: delta, omega, Efd, vex (machines with
        an exciter only), Vt, Pe, Qe per machine number; then (with ``extras``) the
        ``extra`` signals as ``<name>_<device number>``, as PST's newer reference files append
        ``Pm_<n>``; then (with ``buses``) ``V_<bus>`` and ``theta_<bus>``."""
        b = self._batch(batch)
        exc = self.exciter_mask
        cols: list[tuple[str, np.ndarray]] = []
        for name in MACHINE_SIGNALS:
            arr = getattr(self, name)[:, b]
            for k, n in enumerate(self.machine_numbers):
                if name in ("Efd", "vex") and not exc[k]:
                    continue
                cols.append((f"{name}_{n}", arr[:, k]))
        if extras:
            for name, arr in self.extra.items():
                cols.extend((f"{name}_{n}", arr[:, b, k])
                            for k, n in enumerate(self.extra_numbers[name]))
        if buses:
            for name in BUS_SIGNALS:
                arr = getattr(self, name)[:, b]
                cols.extend((f"{name}_{n}", arr[:, k]) for k, n in enumerate(self.bus_numbers))
        return cols

    def csv_header(self, batch: int = 0, buses: bool = False, extras: bool = False) -> str:
        """The CSV header line ``to_csv`` writes (without newline)."""
        return ",".join(["t"] + [name for name, _ in self.columns(batch, buses, extras)])

    def to_csv(self, path: str | Path, batch: int = 0, buses: bool = False, extras: bool = False,
               float_format: str = "%.10g") -> None:
        """Write batch element ``batch`` as CSV with the column names of PST's references
        (``t, delta_<n>, omega_<n>, Efd_<n>, vex_<n>, Vt_<n>, Pe_<n>, Qe_<n>``; options as in
        :meth:`columns`), numbers with 10 significant digits as PST's files have them;
        written atomically (:func:`synergrid._io.atomic_file`)."""
        cols = self.columns(batch, buses, extras)
        data = np.column_stack([self.t] + [v for _, v in cols])
        try:
            with atomic_file(path) as fh:
                np.savetxt(fh, data, delimiter=",", fmt=float_format, comments="",
                           header=self.csv_header(batch, buses, extras))
        except OSError as exc:
            raise SimulationError(f"cannot write {path}: {exc.strerror or exc}") from None

    def to_pandas(self, batch: int = 0, buses: bool = False, extras: bool = False):
        """Batch element ``batch`` as a pandas DataFrame indexed by ``t`` (the CSV columns)."""
        try:
            import pandas as pd
        except ImportError:
            raise SimulationError("Result.to_pandas needs pandas: "
                                  "pip install 'synergrid[pandas]'") from None
        cols = self.columns(batch, buses, extras)
        frame = pd.DataFrame({name: values for name, values in cols},
                             index=pd.Index(self.t, name="t"))
        frame.attrs["units"] = dict(self.units)
        frame.attrs["status"] = str(self.status[self._batch(batch)])
        return frame

    # ------------------------------------------------------------------ text
    def summary(self, max_machines: int = 12) -> str:
        """A few lines per batch element: status, largest angle spread, final speeds (of an
        element that stopped: its speeds at the last step before it stopped, so named)."""
        lines = [f"{self.t.size} time points, t = {self.t[0]:g} to {self.t[-1]:g} s, "
                 f"{self.machine_numbers.size} machines, batch of {self.batch_size}"]
        spread = self.angle_spread()
        for b in range(self.batch_size):
            finite = spread[:, b][np.isfinite(spread[:, b])]
            peak = f"{np.degrees(finite.max()):.2f} deg" if finite.size else "n/a"
            lines.append(f"[{b}] {self.status[b]}; largest angle spread {peak}")
            k = self._last_finite_row(self.omega[:, b])
            last = self.omega[k, b] if k is not None else np.full(self.omega.shape[2], np.nan)
            shown = [f"{n}: {w:.6f}" for n, w in zip(self.machine_numbers[:max_machines], last)]
            more = (f" ... ({self.machine_numbers.size - max_machines} more)"
                    if self.machine_numbers.size > max_machines else "")
            what = "final speeds (pu)" if self.status[b].ok or k is None else \
                f"speeds at t = {self.t[k]:.4g} s, the last step before it stopped (pu)"
            lines.append(f"    {what} {', '.join(shown)}{more}")
            if self.stats:
                lines.append("    integrator: " + ", ".join(
                    f"{np.asarray(v)[b]} {name}" for name, v in self.stats.items()))
        return "\n".join(lines)

    def _last_finite_row(self, arr: np.ndarray) -> int | None:
        ok = np.flatnonzero(np.all(np.isfinite(arr), axis=1))
        return int(ok[-1]) if ok.size else None

    def _batch(self, batch: int) -> int:
        if not -self.batch_size <= batch < self.batch_size:
            raise SimulationError(f"batch element {batch} out of range "
                                  f"(batch of {self.batch_size})")
        return batch % self.batch_size

    def __repr__(self) -> str:
        kinds = [s.kind for s in self.status]
        return (f"<Result {self.t.size} points x {self.batch_size} batch x "
                f"{self.machine_numbers.size} machines, {self.bus_numbers.size} buses; "
                f"{', '.join(f'{kinds.count(k)} {k}' for k in STATUS_KINDS if k in kinds)}>")
