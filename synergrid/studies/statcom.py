"""Beyond the dissertation: a STATCOM against an SVC of the same rating at the two-area
mid-point (bus 101).

The two-area system of the chapter-4 SVC study (``kundur_svc``: Kundur's system, the
1.60 pu capacitor at bus 101 kept) with, at bus 101, either PST's SVC (``svc_con``) or
the STATCOM (``statcom_con``, the WECC generic SVSMO3 core, docs/models.md eqs. S-3...S-6)
of the same rating: 100 MVA, capacitive and inductive, on the 100 MVA system base (the
capacitive rating of the case's own SVC).  In the load flow bus 101 holds 1.00 pu, as
the chapter-4 SVC does.  Both regulators have the same steady-state slope, 1 % (the SVC's
K_R = 100, the STATCOM's droop X_c = 0.01 pu), and comparable speed (the SVC's lag
T_R = 0.02 s; the STATCOM's current lag T_o = 0.02 s behind a PI of K_p = 5, K_i = 500
and a 10 ms measurement lag); no constant is tuned to the study.  The disturbance is the
chapter-4 one (a fault at bus 3 on line 3-101 at 0.1 s, the line out at 0.19 s and
reclosed at 0.24 s).  A fourth run adds the chapter-4 SVC damping controller, with its
gains and tie-line input unchanged (``svc_coordination.TAS_SVC_DAMPING``), to the STATCOM.

Claim (the textbook one, docs/theory.md §3.5): with both devices at their capacitive
limit during the fault, the STATCOM holds the bus voltage higher than the SVC, because
its current does not fall with the voltage (Q = I_max |V| against B_max |V|^2).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from synergrid.studies import describe as D
from synergrid.studies.reproduce.result import StudyResult, claim

#: The rating of both devices (pu on the 100 MVA system base).
RATING = 1.0
#: The STATCOM's statcom_con row after number and bus: mva, I_max, X_c, K_p, K_i, T_c,
#: T_b, T_o, X_t, E_max (no converter voltage limit).
STATCOM = (100.0, RATING, 0.01, 5.0, 500.0, 0.0, 0.01, 0.02, 0.0, 0.0)
#: The SVC's svc_con row after number and bus: mva, B_max, B_min, K_R, T_R, T_C, T_B.
SVC = (100.0, RATING, -RATING, 100.0, 0.02, 0.0, 0.0)
BUS = 101
#: The fault-on interval over which the voltages are compared (s): after the first
#: 10 ms, while both devices sit at their limit, until the line opens at 0.19 s.
FAULT_WINDOW = (0.11, 0.185)


def two_area_case(device: str):
    """``kundur_svc``'s system with bus 101 held at 1.00 pu in the load flow and, there,
    ``device``: "statcom", "svc" (of the same rating) or "none"."""
    from synergrid import cases

    case = cases.load("kundur_svc").copy()
    for name in ("shc_con", "svcm_ctrl"):
        case.tables.pop(name, None)
    bus = case.bus.array.copy()
    row = int(np.flatnonzero(np.rint(case.bus.number) == BUS)[0])
    if device != "none":
        bus[row, 1], bus[row, 9], bus[row, 10], bus[row, 11] = 1.0, 2, 99.0, -99.0
    case = case.with_table("bus", bus)
    if device == "statcom":
        return case.with_table("statcom_con", [[1, BUS, *STATCOM]])
    if device == "svc":
        return case.with_table("svc_con", [[1, BUS, *SVC]])
    if device != "none":
        raise ValueError(f"device {device!r}: statcom, svc or none")
    return case


def scenario(quick: bool = False):
    """The chapter-4 two-area disturbance (``examples/scenarios/kundur_svc.toml``), cut
    at the objectives' horizon (4 s quick)."""
    from synergrid.studies.two_area import scenario as tas

    sc = tas("kundur_svc")
    return sc.until(4.0) if quick else sc


def damping_controller():
    """The chapter-4 SVC damping controller at bus 101, gains and input unchanged."""
    from synergrid.control import SVCDampingController, TieLinePower
    from synergrid.studies.svc_coordination import TAS_SVC_DAMPING

    return SVCDampingController(svc_bus=BUS, signal=TieLinePower(3, 101, 2), **TAS_SVC_DAMPING)


RUNS = {"none": ("capacitor only", "none", False),
        "svc": ("SVC", "svc", False),
        "statcom": ("STATCOM", "statcom", False),
        "statcom+pod": ("STATCOM + damping controller", "statcom", True)}


def simulate_runs(quick: bool = False, progress: bool = False) -> dict:
    """Every run of :data:`RUNS`: {key: Result}, rk4 at 2 ms."""
    from tqdm.auto import tqdm

    from synergrid.dynamics import build
    from synergrid.simulate import simulate

    sc = scenario(quick)
    out = {}
    for key, (_, device, pod) in tqdm(RUNS.items(), disable=not progress, leave=False,
                                      desc="statcom"):
        system = build(two_area_case(device), controllers=(damping_controller(),) if pod else ())
        out[key] = simulate(system, sc, method="rk4", dt=0.002)
    return out


def bus_voltage(result, bus: int = BUS) -> np.ndarray:
    return result.V[:, 0, list(result.bus_numbers).index(bus)]


def reactive_power(result, key: str) -> np.ndarray:
    """The device's reactive injection (pu, system base): I_q |V| or B |V|^2."""
    v = bus_voltage(result)
    if key.startswith("statcom"):
        return result.extra["I_statcom"][:, 0, 0] * v
    if key == "svc":
        return result.extra["B_svc"][:, 0, 0] * v ** 2
    return np.zeros_like(v)


def window_mean(result, values: np.ndarray) -> float:
    k = (result.t >= FAULT_WINDOW[0]) & (result.t <= FAULT_WINDOW[1])
    return float(values[k].mean())


def describe(quick: bool = False) -> D.Description:
    """The system (the STATCOM's case), the scenario and the four runs."""
    return D.Description(
        D.system([two_area_case("statcom")]), D.scenario(scenario(quick), "rk4"),
        "; ".join(D.configuration(label, two_area_case(device),
                                  (damping_controller(),) if pod else ())
                  for label, device, pod in RUNS.values()))


def run(*, out_dir: Path, quick: bool = False, progress: bool = True) -> StudyResult:
    """The four runs, their figure and table, and the claim."""
    from synergrid._io import write_csv
    from synergrid.studies.comparison import Traces, figure

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    runs = simulate_runs(quick, progress)
    result = StudyResult("statcom-two-area", **describe(quick)._asdict())
    traces = Traces()
    panels = [(f"|V| bus {BUS} (pu)", [(RUNS[k][0], r.t, bus_voltage(r)) for k, r in runs.items()]),
              ("Q injected (pu)", [(RUNS[k][0], r.t, reactive_power(r, k))
                                   for k, r in runs.items() if k != "none"]),
              ("delta 1 - delta 3 (deg)",
               [(RUNS[k][0], r.t, np.degrees(r.delta[:, 0, 0] - r.delta[:, 0, 2]))
                for k, r in runs.items()])]
    result.figures += figure(out, "statcom_two_area", "Two-area system: STATCOM vs SVC at bus 101",
                             panels, traces)
    rows = []
    for key, r in runs.items():
        v = bus_voltage(r)
        rows.append([RUNS[key][0], str(r.status[0]), window_mean(r, v),
                     window_mean(r, reactive_power(r, key))])
    result.tables.append(write_csv(out / "statcom_two_area.csv", rows,
                                   ["run", "status", "mean |V101| in fault (pu)",
                                    "mean Q in fault (pu)"]))
    v_stat, v_svc = rows[2][2], rows[1][2]
    result.claims.append(claim(
        "statcom-holds-voltage", "A STATCOM holds the faulted two-area mid-point voltage "
        "better than an SVC of the same rating (its current does not fall with |V|)",
        None, f"mean |V_101| {v_stat:.4f} pu (STATCOM) against {v_svc:.4f} pu (SVC), "
              f"{v_stat - v_svc:+.4f} pu, over {FAULT_WINDOW[0]}-{FAULT_WINDOW[1]} s",
        "new result" if v_stat > v_svc else "differs",
        "both at their capacitive limit: Q = I_max |V| against B_max |V|^2 "
        f"(injected {rows[2][3]:.3f} against {rows[1][3]:.3f} pu)",
        "the devices' rating, slope and speed as chosen here (no data source)"))
    return result
