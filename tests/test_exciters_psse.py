"""PSS/E's IEEEX1, EXDC2, ESDC2A, EXST1 and ESST3A as the engine runs them.

Each model is put on kundur's four GENROU machines by a DYR record.  (a) The case stays
flat.  (b) The exciter alone (terminal voltage stepped, the machine's field current and
the compound source's phasors held at their operating values) follows its PSS/E block
diagram written out here and solved by scipy's solve_ivp, with the saturation curve
fitted here by a root finder: a small step where no limit is hit, and a large one that
hits a limit, where the non-windup states of the DC and ST3A types leave their limit as
soon as the error turns and EXST1's windup regulator holds E_fd at its limit until its
state has come back.  (c) Each record maps to its ``exc_con`` row column by column, keeps
its DYR line, and bad data name that line.  (d) ANDES's runs of its ieee14 case with its
ESST3A and EXST1 exciters and of its NPCC case with its IEEEX1 exciters (stored by
benchmarks/andes_reference.py) agree with ours.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import fsolve

from synergrid.case import load_case
from synergrid.case.psse import MODELS as DYR_MODELS
from synergrid.case.psse import parse_dyr
from synergrid.case.tables import exciter_layout
from synergrid.devices import exciters
from synergrid.devices.exciters import dc
from synergrid.dynamics import build
from synergrid.engine.build import initial_stage
from synergrid.engine.protocol import ID, IQ, VD, VQ, VT
from synergrid.errors import CaseDataError, CaseFormatError, SimulationError
from synergrid.simulate import simulate
from synergrid.simulate.scenario import Scenario
from test_machines_psse import andes_deviation, npcc_deviation
from test_psse_controls import run_block

DATA = Path(__file__).resolve().parent / "data" / "psse"
#: One record per model (values of the kind PSS/E's model library and IEEE 421.5 give as
#: typical: saturation on for the DC types, a self-excited K_E = 0 for ESDC2A).
RECORDS = {
    "IEEEX1": "0.02 50.0 0.06 2.0 1.0 4.0 -4.0 -0.05 0.5 0.08 1.0 0 2.5 0.1 3.5 0.4",
    "EXDC2": "0.02 20.0 0.02 1.0 1.0 5.2 -4.16 1.0 0.83 0.0754 1.246 0 2.5 0.08 3.5 0.3",
    "ESDC2A": "0.02 300.0 0.01 2.0 1.0 4.95 -4.9 0.0 1.33 0.0675 0.6 0 3.05 0.279 2.29 0.117",
    "EXST1": "0.02 0.5 -0.5 1.0 10.0 200.0 0.02 5.0 -5.0 0.05 0.02 1.0",
    "ESST3A": "0.02 0.2 -0.2 8.0 1.0 5.0 200.0 0.1 5.0 -5.0 1.0 6.15 0.0 6.9 0.2 0.081 5.8 "
              "20.0 0.4 1.0 0.0",
}
MODELS = tuple(RECORDS)
#: The DYR line of the first added record (after kundur_genrou.dyr's own lines).
FIRST_LINE = len((DATA / "kundur_genrou.dyr").read_text().splitlines()) + 1


def dyr_text(model: str, record: str | None = None) -> str:
    text = (DATA / "kundur_genrou.dyr").read_text()
    return text + "".join(f"{b} '{model}' 1 {record or RECORDS[model]} /\n" for b in (1, 2, 3, 4))


def kundur_with(model: str, tmp_path: Path, record: str | None = None):
    path = tmp_path / f"kundur_{model.lower()}.dyr"
    path.write_text(dyr_text(model, record))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_case(DATA / "kundur.raw", dyr=path)


@pytest.fixture(scope="module", params=MODELS)
def system(request, tmp_path_factory):
    return build(kundur_with(request.param, tmp_path_factory.mktemp("dyr")))


def test_case_with_each_model_stays_flat(system):
    """(a) 5 s without a disturbance: every output within 1e-9 of its initial value."""
    r = simulate(system, Scenario(t_end=5.0, dt=0.01), method="rk4")
    for sig in (r.delta, r.omega, r.Vt, r.Efd, r.Pe):
        assert np.abs(sig - sig[0]).max() < 1e-9


def test_states_have_unique_names_that_the_modal_labels_read(system):
    from synergrid.analysis.modal import state_labels

    names = system.state_names()
    assert len(set(names)) == len(names) == system.n_states
    labels = state_labels(system)
    assert len(set(labels)) == len(labels)
    assert all(label.startswith(("gen ", "exc ", "pss ", "tg ")) for label in labels)


# ---------------------------------------------------------------------------------------
# (b) The block diagrams, written out from PSS/E's model library.

def quadratic_fit(E1, S1, E2, S2):
    """(A, B) of S_E(E) E = B (E - A)^2 through the two points, by a root finder."""
    A, B = fsolve(lambda v: [v[1] * (E1 - v[0]) ** 2 - S1 * E1,
                             v[1] * (E2 - v[0]) ** 2 - S2 * E2], [0.5 * min(E1, E2), 1.0],
                  xtol=1e-13)
    return A, B


def lag_limited(y, target, T, lo, hi, windup):
    """A lag (target - y)/T limited to [lo, hi]: windup clips its output only, non-windup
    holds the state itself at the limit (no outward rate)."""
    v = min(max(y, lo), hi)
    if windup:
        return v, (target - y) / T
    rate = (target - v) / T
    return v, 0.0 if (v >= hi and rate > 0) or (v <= lo and rate < 0) else rate


def fex(i_n):
    """The rectifier regulation curve of IEEE 421.5 (FEX)."""
    if i_n <= 0.433:
        return 1 - 0.577 * i_n
    if i_n < 0.75:
        return np.sqrt(0.75 - i_n ** 2)
    return max(1.732 * (1 - i_n), 0.0)


DC = ("IEEEX1", "EXDC2", "ESDC2A")
#: Whether each model's limited regulator state winds up (PSS/E's diagrams).
WINDUP = {"IEEEX1": False, "EXDC2": False, "ESDC2A": False, "EXST1": True, "ESST3A": False}


class Diagram:
    """One exciter's block diagram as an ODE y' = f(t, y), y = (V_TR, lead-lag lag z,
    regulator, fourth state, feedback lag); ``windup`` says how its limited states act
    (the model's own way by default)."""

    def __init__(self, model: str, r: dict, vt0: float, efd0: float, ve: float,
                 windup: bool | None = None):
        self.model, self.r, self.efd0 = model, r, efd0
        self.windup = WINDUP[model] if windup is None else windup
        self.bus_fed = model in ("EXDC2", "ESDC2A")
        self.vrmax, self.vrmin = r["VRMAX"], r["VRMIN"]
        if model in DC:
            self.A, self.B = quadratic_fit(r["E1"], r["SE(E1)"], r["E2"], r["SE(E2)"])
            # PSS/E's rules for VRMAX = 0 and KE = 0 (PAG vol. 2 as OpenIPSL states them)
            if self.vrmax == 0:
                se2_e2 = r["SE(E2)"] * r["E2"]
                self.vrmax = se2_e2 if r["KE"] <= 0 else r["SE(E2)"] + r["KE"]
                self.vrmin = -self.vrmax
            self.KE = r["KE"] if r["KE"] != 0 else \
                self.vrmax / (10 * efd0) - self.vx(efd0) / efd0
            vr0 = self.KE * efd0 + self.vx(efd0)
            u0 = vr0 / r["KA"]
            self.y0 = [vt0, u0, vr0, efd0, efd0]
        elif model == "EXST1":
            u0 = efd0 / r["KA"]
            self.y0 = [vt0, u0, efd0, 0.0, efd0]
        else:
            self.vb = min(ve * fex(r["KC"] * efd0 / ve), r["VBMAX"])
            vm0 = efd0 / self.vb
            vr0 = vm0 / r["KM"] + min(r["KG"] * efd0, r["VGMAX"])
            u0 = vr0 / r["KA"]
            self.y0 = [vt0, u0, vr0, vm0, 0.0]
        self.vref = vt0 + u0

    def vx(self, e):
        return self.B * (e - self.A) ** 2 if e > self.A else 0.0

    def leadlag(self, u, z):
        r = self.r
        return r["TC"] / r["TB"] * u + (1 - r["TC"] / r["TB"]) * z, (u - z) / r["TB"]

    def limits(self, vt):
        r = self.r
        if self.model == "EXST1":
            return vt * r["VRMIN"], vt * r["VRMAX"] - r["KC"] * self.efd0
        m = vt if self.bus_fed else 1.0
        return self.vrmin * m, self.vrmax * m

    def efd(self, y, vt):
        r = self.r
        if self.model == "EXST1":
            return min(max(y[2], self.limits(vt)[0]), self.limits(vt)[1])
        if self.model == "ESST3A":
            return self.vb * min(max(y[3], r["VMMIN"]), r["VMMAX"])
        return y[3]

    def rhs(self, t, y, vt_of):
        r, vt = self.r, vt_of(t)
        lo, hi = self.limits(vt)
        d = np.zeros(5)
        d[0] = (vt - y[0]) / r["TR"]
        e = self.efd(y, vt)
        if self.model in DC:
            d[4] = (e - y[4]) / r["TF1"]
            vll, d[1] = self.leadlag(self.vref - y[0] - r["KF"] / r["TF1"] * (e - y[4]), y[1])
            vr, d[2] = lag_limited(y[2], r["KA"] * vll, r["TA"], lo, hi, self.windup)
            d[3] = (vr - self.KE * e - self.vx(e)) / r["TE"]
        elif self.model == "EXST1":
            d[4] = (e - y[4]) / r["TF"]
            u = self.vref - y[0] - r["KF"] / r["TF"] * (e - y[4])
            vll, d[1] = self.leadlag(min(max(u, r["VIMIN"]), r["VIMAX"]), y[1])
            _, d[2] = lag_limited(y[2], r["KA"] * vll, r["TA"], lo, hi, self.windup)
        else:
            u = min(max(self.vref - y[0], r["VIMIN"]), r["VIMAX"])
            vll, d[1] = self.leadlag(u, y[1])
            vr, d[2] = lag_limited(y[2], r["KA"] * vll, r["TA"], r["VRMIN"], r["VRMAX"],
                                   self.windup)
            vg = min(r["KG"] * e, r["VGMAX"])
            _, d[3] = lag_limited(y[3], r["KM"] * (vr - vg), r["TM"], r["VMMIN"], r["VMMAX"],
                                  self.windup)
        return d

    def solve(self, vt_of, t):
        sol = solve_ivp(self.rhs, (t[0], t[-1]), self.y0, args=(vt_of,), t_eval=t,
                        rtol=1e-10, atol=1e-12, max_step=1e-3)
        return np.array([self.efd(sol.y[:, k], vt_of(tk)) for k, tk in enumerate(t)])


def exciter_alone(system):
    """Machine 1's exciter: its DYR record, the diagram, and the engine's E_fd as a
    function of the terminal voltage with the field current and the compound source's
    phasors held at the operating point."""
    case = system.case
    rec = next(r for r in case.psse.dyr.records if r.model in MODELS)
    p = system.exc_p[0, 0].copy()
    o = system.offsets.exc
    sl = slice(o, o + exciters.NS)
    x0, lo, hi = system.x0[0, sl], system.lo[0, sl], system.hi[0, sl]
    sig = initial_stage(system)[1][0, 0]
    vd, vq, idg, iqg, vt0 = sig[VD], sig[VQ], sig[ID], sig[IQ], sig[VT]
    efd0 = system.vex0[0, 0]
    kp = rec.values.get("KP", 0.0) * np.exp(1j * np.deg2rad(rec.values.get("THETAP", 0.0)))
    ve = abs(kp * complex(vd, vq) + 1j * (rec.values.get("KI", 0.0) + kp *
                                          rec.values.get("XL", 0.0)) * complex(idg, iqg))
    diagram = Diagram(rec.model, rec.values, vt0, efd0, ve)
    other = Diagram(rec.model, rec.values, vt0, efd0, ve, windup=not diagram.windup)

    def f(x, dx, vt):
        return exciters.evaluate(p, x, dx, 0, vt, 0.0, 0.0, vd, vq, idg, iqg, efd0)[0]
    return diagram, other, p, x0, lo, hi, f


def test_initial_reference_is_the_diagrams_steady_state(system):
    diagram, _, p, *_ = exciter_alone(system)
    assert p[exciters.VREF] == pytest.approx(diagram.vref, abs=1e-9)


@pytest.fixture(scope="module")
def alone(system):
    """:func:`exciter_alone` of this module's system (tests/test_exciter_ieeet1.py has its
    own, and collects the test below with it)."""
    return exciter_alone(system)


def test_small_step_follows_the_block_diagram(alone):
    """(b) A 10 mV drop of V_t, no limit reached: the engine's E_fd equals the diagram's."""
    diagram, _, p, x0, lo, hi, f = alone
    vt0 = diagram.y0[0]

    def vt_of(t):
        return vt0 - 0.01

    t, efd = run_block(f, x0, lo, hi, vt_of, 1.0)
    ref = diagram.solve(vt_of, t)
    change = np.abs(ref - ref[0]).max()
    assert change > 1e-3
    assert np.abs(efd - ref).max() < 1e-5 * change


def test_limit_is_hit_as_the_model_defines(system):
    """(b) A 0.3 pu drop of V_t for 0.3 s, then back: the regulator reaches its limit
    (EXST1: E_fd its ceiling V_t V_Rmax - K_C I_fd).  The engine follows the model's own
    diagram (non-windup for the DC types and ESST3A, windup for EXST1) and not the same
    diagram with the other kind of limit, which differs after the error turns back."""
    diagram, other, p, x0, lo, hi, f = exciter_alone(system)
    vt0 = diagram.y0[0]

    def vt_of(t):
        return vt0 - 0.3 if t < 0.3 else vt0

    t, efd = run_block(f, x0, lo, hi, vt_of, 0.8)
    ref, alt = diagram.solve(vt_of, t), other.solve(vt_of, t)
    own, wrong = np.abs(efd - ref).max(), np.abs(efd - alt).max()
    assert own < 2e-3 * np.abs(ref - ref[0]).max()
    assert wrong > 10 * own, "the other kind of limit would give another trajectory"
    if diagram.model == "EXST1":
        r = diagram.r
        ceiling = (vt0 - 0.3) * r["VRMAX"] - r["KC"] * diagram.efd0
        assert efd[t < 0.3].max() <= ceiling + 1e-9
        assert np.isclose(efd[(t > 0.25) & (t < 0.3)], ceiling).all()


#: DC records with PSS/E's "computed" entries VRMAX = 0 and KE = 0.  The ESDC2A is
#: wecc_full.dyr's at bus 10 (all 8 ESDC2A records of that file have VRMAX = KE = 0).
ZERO_RECORDS = {
    "IEEEX1": "0.02 50.0 0.06 2.0 1.0 0.0 0.0 0.0 0.5 0.08 1.0 0 2.5 0.1 3.5 0.4",
    "EXDC2": "0.02 20.0 0.02 1.0 1.0 0.0 -4.16 0.0 0.83 0.0754 1.246 0 2.5 0.08 3.5 0.3",
    "ESDC2A": "0.02 50.0 0.05 0.02 0.0 0.0 -3.0 0.0 0.512 0.07 1.3 0 3.9825 0.5 5.31 1.049",
}


@pytest.mark.parametrize("model", DC)
def test_vrmax_and_ke_of_zero_follow_psse(model, tmp_path):
    """PSS/E (Program Application Guide vol. 2, as OpenIPSL's PSS/E-verified DC exciters
    state it): VRMAX = 0 is VRMAX = S_E(E2) E2 for KE <= 0 (else S_E(E2) + KE) with
    VRMIN = -VRMAX; then KE = 0 is KE = VRMAX/(10 E_fd0) - S_E(E_fd0), so that V_R starts
    at VRMAX/10.  Before issue 20 the DC types kept VRMAX = 0 and read KE = 0 as
    -S_E(E_fd0): V_R was pinned to [VRMIN, 0] at 0, and E_fd could not rise (no field
    forcing; wecc's ESDC2A stayed at its initial E_fd through a bolted fault)."""
    system = build(kundur_with(model, tmp_path, ZERO_RECORDS[model]))
    diagram, _, p, x0, lo, hi, f = exciter_alone(system)
    r = diagram.r
    vrmax = r["SE(E2)"] * r["E2"] if r["KE"] <= 0 else r["SE(E2)"] + r["KE"]
    assert (p[exciters.VRMAX], p[exciters.VRMIN]) == pytest.approx((vrmax, -vrmax), rel=1e-12)
    vr0 = x0[exciters.VR]
    if r["KE"] == 0:
        assert vr0 == pytest.approx(vrmax / 10, rel=1e-9)
    else:
        assert p[dc.KE] == r["KE"]
    vt0, efd0 = diagram.y0[0], diagram.efd0

    def vt_of(t):
        return vt0 - 0.3 if t < 0.3 else vt0

    t, efd = run_block(f, x0, lo, hi, vt_of, 0.8)
    ref = diagram.solve(vt_of, t)
    assert np.abs(efd - ref).max() < 2e-3 * np.abs(ref - ref[0]).max()
    assert efd.max() > efd0 + 0.1                      # the field is forced


def test_vrmax_of_zero_with_a_given_ke_is_se2_plus_ke(tmp_path):
    """The K_E > 0 branch of the rule, VRMAX = S_E(E2) + K_E (1.3 here; OpenIPSL's
    reading, docs/models.md notes its units): the operating point needs V_R = 1.9, so
    the record is refused, naming its line."""
    record = "0.02 20.0 0.02 1.0 1.0 0.0 -4.16 1.0 0.83 0.0754 1.246 0 2.5 0.08 3.5 0.3"
    with pytest.raises(SimulationError, match=r"outside its limits \[-1\.3, 1\.3\]") as info:
        build(kundur_with("EXDC2", tmp_path, record))
    assert f"kundur_exdc2.dyr:{FIRST_LINE}" in str(info.value)


# ---------------------------------------------------------------------------------------
# (c) DYR round trip.

@pytest.mark.parametrize("model", MODELS)
def test_record_maps_to_its_exc_con_row(model, tmp_path):
    case = kundur_with(model, tmp_path)
    rec = next(r for r in case.psse.dyr.records if r.model == model)
    layout = exciter_layout(model)
    row = case.exc_con.array[0]
    assert row[0] == layout.code and row[1] == 1
    common = dict(zip(("TR", "KA", "TA", "TB", "TC", "VRMAX", "VRMIN"), row[2:9]))
    assert all(common[n] == rec[n] for n in common)
    rename = {"SE1": "SE(E1)", "SE2": "SE(E2)", "TF": "TF1"}
    for col in layout.columns:
        name = col.name if col.name in rec.values else rename[col.name]
        assert row[layout.column(col.name)] == rec[name], col.name
    assert case.line_of("exc_con", 0) == rec.line
    assert not case.psse.dyr.pending


@pytest.mark.parametrize("model", MODELS)
def test_bad_records_name_their_line(model, tmp_path):
    values = RECORDS[model].split()
    short = " ".join(values[:-1])
    with pytest.raises(CaseFormatError, match=f"{model} at bus 1 has {len(values) - 1} "
                       "parameters") as info:
        parse_dyr(dyr_text(model, short), "x.dyr")
    assert info.value.line == FIRST_LINE
    names = [p.name for p in DYR_MODELS[model].params]
    swapped = list(values)
    i, j = names.index("VRMAX"), names.index("VRMIN")
    swapped[i], swapped[j] = values[j], values[i]
    with pytest.raises(CaseDataError, match="VRMAX = .* is below VRMIN") as info:
        parse_dyr(dyr_text(model, " ".join(swapped)), "x.dyr")
    assert info.value.line == FIRST_LINE


def test_operating_point_outside_a_limit_names_the_dyr_line(tmp_path):
    """V_Mmax below the V_M the operating point needs: refused, naming the record."""
    values = RECORDS["ESST3A"].split()
    values[19] = "0.05"                                    # VMMAX
    case = kundur_with("ESST3A", tmp_path, " ".join(values))
    with pytest.raises(SimulationError, match=r"inner loop output V_M .* outside its limits") \
            as info:
        build(case)
    assert f"kundur_esst3a.dyr:{case.line_of('exc_con', 0)}" in str(info.value)
    values = RECORDS["ESST3A"].split()
    values[18] = "0.0"                                     # TM
    with pytest.raises(SimulationError, match=r"TM .* must be > 0"):
        build(kundur_with("ESST3A", tmp_path, " ".join(values)))


def test_saturation_points_without_a_quadratic_are_refused(tmp_path):
    values = RECORDS["IEEEX1"].split()
    values[12:16] = ["3.0", "0.2", "3.0", "0.2"]          # E1 = E2, S_E(E1) = S_E(E2)
    case = kundur_with("IEEEX1", tmp_path, " ".join(values))
    with pytest.raises(SimulationError, match="IEEEX1: the saturation points .* fit no "
                       "quadratic") as info:
        build(case)
    assert f"kundur_ieeex1.dyr:{FIRST_LINE}" in str(info.value)


def test_static_exciters_need_a_field_winding(tmp_path):
    case = kundur_with("EXST1", tmp_path)
    with pytest.raises(SimulationError, match="EXST1 exciter needs a machine with a field"):
        build(case, models={1: "classical"})


# ---------------------------------------------------------------------------------------
# (d) ANDES's trajectories (tests/data/andes/README.md).

def test_ieee14_with_esst3a_and_exst1_equals_andes():
    """ieee14 with its GENROU, ESST3A, EXST1 and TGOV1 records, the GENROU run's fault,
    20 s at 5 ms against ANDES's implicit trapezoidal rule.  The two programs' models agree
    there (ANDES's EXST1 limits lack the V_t factor and its rate feedback takes the
    unlimited V_A; with V_Rmax = 9999 and K_C = 0 neither limit is reached).  Target
    0.5 deg / 1e-4 pu; measured 0.012 deg / 6.0e-6 pu."""
    case, angle, speed, swing = andes_deviation("ieee14", "exciters")
    assert sorted(case.exc_con.type) == [8, 9, 9, 9, 9]
    assert angle < 0.05 and speed < 2e-5
    assert swing > 5.0


def test_npcc_with_ieeex1_equals_andes():
    """npcc with its 24 IEEEX1 exciters (quadratic saturation), the npcc fault, 20 s at
    5 ms.  Their regulators reach V_Rmax during the fault: ANDES's IEEEX1 means to scale
    the limits by V_t, but its run matches PSS/E's constant limits (ours: 0.15 deg; the
    V_t-scaled EXDC2 limits on the same records give 0.32 deg).  Target 0.5 deg /
    1e-4 pu; measured 0.148 deg / 2.3e-5 pu."""
    case, angle, speed, swing = npcc_deviation("npcc_exciters")
    assert len(case.exc_con) == 24 and set(case.exc_con.type) == {5}
    assert angle < 0.3 and speed < 5e-5
    assert swing > 5.0
