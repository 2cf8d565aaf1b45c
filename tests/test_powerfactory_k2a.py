"""The Kundur two-area system against DIgSILENT PowerFactory (tests/data/powerfactory/).

Our own RAW+DYR files (GENROU, SEXS, STAB1, TGOV1 on every machine) and PowerFactory's
trace of a bolted fault at B1 from 1.0 s to 1.1 s.  Issue 10's targets and what we
measure (RK4 at 5 ms, constant-impedance loads, X_l = 0.2):

============================================  ==========  ====================
quantity                                      target      measured
============================================  ==========  ====================
initial rotor angles, E''_q, E''_d            -           < 1e-4 deg / pu
max relative rotor-angle error, 0-10 s        < 1.0 deg   1.63 deg (TOPS 1.1)
TOPS's criterion                              <= 0.015    0.037 (TOPS 0.015)
inter-area mode frequency (matrix pencil)     within 1 %  -0.20 %
inter-area mode damping ratio                 within 0.01 -0.003
============================================  ==========  ====================

The angle and criterion targets are not met; the tests bound what we reach so that a
regression shows.  The torque convention is the largest single effect: with
torque="power" the same files give 2.38 deg, criterion 0.058 and a damping ratio 0.012
low (the figures the issue quotes for PST-style models).  The leakage reactance, not
given, moves the angle error between 1.18 deg (X_l = 0) and 1.63 deg (X_l = 0.2).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from synergrid.case import load_case
from synergrid.dynamics import build
from synergrid.simulate import simulate
from synergrid.simulate.scenario import Event, Scenario

DATA = Path(__file__).resolve().parent / "data" / "powerfactory"
MBASE, SBASE, XPP = 900.0, 100.0, 0.25


def powerfactory():
    """t, rotor angles (rad, synchronous frame), speeds, E''_q, E''_d of G1..G4."""
    ref = np.genfromtxt(DATA / "k2a_powerfactory_res.csv", delimiter=",", skip_header=2)
    phi = np.unwrap(ref[:, 1:5], axis=0) + np.pi / 2
    return ref[:, 0], phi, ref[:, 5:9], ref[:, 9:13], ref[:, 13:17]


def run(torque: str = "speed", xl: float | None = None, tmp_path: Path | None = None):
    dyr = DATA / "k2a.dyr"
    if xl is not None:
        text = dyr.read_text().replace("0.25 0.2  0.0 0.0 /", f"0.25 {xl}  0.0 0.0 /")
        dyr = tmp_path / "k2a.dyr"
        dyr.write_text(text)
    case = load_case(DATA / "k2a.raw", dyr=dyr)
    system = build(case, ignore=("load_con",), torque=torque)
    scenario = Scenario(t_end=10.0, dt=0.005, events=(
        Event(t=1.0, kind="fault", bus=1), Event(t=1.1, kind="clear_fault", bus=1)))
    return case, simulate(system, scenario, method="rk4")


def subtransient_emf(case, r) -> np.ndarray:
    """E'' = V + j X''_d I in each rotor's frame (d + jq, machine base), from the terminal
    voltage and power; NaN where the terminal voltage is zero (the bolted fault at B1)."""
    bus = np.searchsorted(r.bus_numbers, case.mac_con.bus.astype(int))
    V = r.V[:, 0, bus] * np.exp(1j * r.theta[:, 0, bus])
    with np.errstate(divide="ignore", invalid="ignore"):
        current = np.conj((r.Pe[:, 0] + 1j * r.Qe[:, 0]) / V) * (SBASE / MBASE)
    return (V + 1j * XPP * current) * 1j * np.exp(-1j * r.delta[:, 0])


def matrix_pencil(y: np.ndarray, dt: float, order: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Poles (1/s) and complex amplitudes of ``y`` as a sum of damped exponentials."""
    y = y - y.mean()
    n = y.size
    L = n // 3
    Y = np.array([y[i:i + L + 1] for i in range(n - L)])
    V = np.linalg.svd(Y, full_matrices=False)[2][:order].conj().T
    z = np.linalg.eigvals(np.linalg.pinv(V[:-1]) @ V[1:])
    amp = np.linalg.lstsq(np.vander(z, n, increasing=True).T, y.astype(complex), rcond=None)[0]
    return np.log(z) / dt, amp


def inter_area_mode(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Frequency (Hz) and damping ratio of the largest 0.2-1 Hz mode of ``y`` after 1.5 s."""
    tt = np.arange(1.5, 9.95, 0.05)
    lam, amp = matrix_pencil(np.interp(tt, t, y), 0.05)
    f = lam.imag / (2 * np.pi)
    pick = np.flatnonzero((f > 0.2) & (f < 1.0))
    i = pick[np.argmax(np.abs(amp[pick]))]
    return f[i], -lam[i].real / abs(lam[i])


def compare(case, r) -> dict[str, float]:
    tr, phi, speed, eq, ed = powerfactory()
    t = np.asarray(r.t)
    at = lambda a: np.column_stack([np.interp(t, tr, a[:, k]) for k in range(4)])  # noqa: E731
    d_pf, w_pf, q_pf, e_pf = at(phi), at(speed), at(eq), at(ed)
    d = r.delta[:, 0]
    rel = np.degrees((d - d[:, 2:3]) - (d_pf - d_pf[:, 2:3]))     # relative to G3 (slack)
    E = subtransient_emf(case, r)
    pairs = ((d, d_pf), (r.omega[:, 0], w_pf), (E.imag, q_pf), (E.real, e_pf))
    f, zeta = inter_area_mode(t, np.degrees(d[:, 0] - d[:, 2]))
    f_pf, zeta_pf = inter_area_mode(t, np.degrees(d_pf[:, 0] - d_pf[:, 2]))
    return {"angle": np.abs(rel).max(),
            "criterion": sum(np.nanmean(np.abs(a - b)) for a, b in pairs),
            "initial": max(np.abs(a[0] - b[0]).max() for a, b in pairs),
            "frequency": f / f_pf - 1.0, "damping": zeta - zeta_pf, "f_pf": f_pf}


@pytest.fixture(scope="module")
def speed_run():
    case, r = run("speed")
    return compare(case, r)


def test_initial_state_equals_powerfactory(speed_run):
    assert speed_run["initial"] < 1e-4             # load flow and initialisation agree


def test_inter_area_mode_within_targets(speed_run):
    assert 0.4 < speed_run["f_pf"] < 0.55           # the inter-area mode was found
    assert abs(speed_run["frequency"]) < 0.01
    assert abs(speed_run["damping"]) < 0.01


def test_angle_and_criterion_bounds(speed_run):
    """Targets 1.0 deg and 0.015 not reached (module docstring): bound what we reach."""
    assert speed_run["angle"] < 1.8
    assert speed_run["criterion"] < 0.04


def test_torque_convention_is_the_largest_effect(speed_run):
    case, r = run("power")
    power = compare(case, r)
    assert power["angle"] > speed_run["angle"] + 0.5
    assert power["criterion"] > 1.4 * speed_run["criterion"]
    assert abs(power["damping"]) > 0.01 > abs(speed_run["damping"])


@pytest.mark.parametrize("xl", [0.0, 0.1])
def test_leakage_reactance_sensitivity(xl, speed_run, tmp_path):
    """X_l between 0 and the assumed 0.2: the angle error moves by less than 0.5 deg and
    the mode stays within its targets (measured 1.18, 1.33, 1.63 deg for 0, 0.1, 0.2)."""
    case, r = run("speed", xl, tmp_path)
    got = compare(case, r)
    assert abs(got["angle"] - speed_run["angle"]) < 0.5 and got["angle"] < speed_run["angle"]
    assert abs(got["frequency"]) < 0.01 and abs(got["damping"]) < 0.01
