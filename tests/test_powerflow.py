"""Newton-Raphson power flow: closed forms, balance, limits, Jacobian, errors, PST parity."""

from pathlib import Path

import numpy as np
import pytest

from synergrid.case import Case, pad_table, read_pst
from synergrid.errors import CaseDataError, PowerFlowError
from synergrid.network import TABLE_COLUMNS, Jacobian, injections, powerflow, ybus

HERE = Path(__file__).parent
REF = HERE / "data" / "pst_ref"


def make_case(bus_rows, line_rows, mac_rows=None, name="hand"):
    tables = {"bus": pad_table("bus", np.array(bus_rows, dtype=float)),
              "line": pad_table("line", np.array(line_rows, dtype=float))}
    if mac_rows is not None:
        tables["mac_con"] = pad_table("mac_con", np.array(mac_rows, dtype=float))
    return Case(name, tables=tables)


def two_bus(P, Q, x=0.2, V2=1.0):
    return make_case([[1, 1.0, 0, 0, 0, 0, 0, 0, 0, 1], [2, V2, 0, 0, 0, P, Q, 0, 0, 3]],
                     [[1, 2, 0.0, x, 0.0]])


@pytest.mark.parametrize("P,Q", [(0.5, 0.2), (1.5, 0.5), (1.0, -0.3)])
def test_two_bus_against_the_closed_form(P, Q):
    x = 0.2
    op = powerflow(two_bus(P, Q, x))
    # |V2|^4 + (2Qx - 1)|V2|^2 + x^2 (P^2 + Q^2) = 0, upper root; sin(-theta2) = P x / |V2|.
    a = 1 - 2 * Q * x
    V2 = np.sqrt((a + np.sqrt(a * a - 4 * x * x * (P * P + Q * Q))) / 2)
    assert op.V[1] == pytest.approx(V2, abs=1e-10)
    assert op.theta[1] == pytest.approx(-np.arcsin(P * x / V2), abs=1e-10)
    assert op.Pg[0] == pytest.approx(P, abs=1e-9)            # lossless line
    assert op.losses.real == pytest.approx(0.0, abs=1e-9)
    assert op.Qg[0] - Q == pytest.approx(op.losses.imag, abs=1e-9)


def meshed_case(changes=None):
    bus = np.array([
        [1, 1.04, 3.0, 0, 0, 0, 0, 0, 0, 1, 0, 0],
        [2, 1.02, 0, 1.2, 0, 0.1, 0.05, 0, 0, 2, 2.0, -1.0],
        [3, 1.0, 0, 0.3, 0.1, 1.5, 0.6, 0.02, 0.15, 3, 0, 0],
        [4, 1.0, 0, 0, 0, 0.9, 1.2, 0, 0, 3, 0, 0],
        [5, 1.04, 0, 0.7, 0, 0, 0, 0, 0, 2, 1.5, -0.5],
    ])
    for (row, col), v in (changes or {}).items():
        bus[row, col] = v
    line = [[1, 3, 0.01, 0.085, 0.176, 0, 0], [2, 3, 0.0, 0.0625, 0.0, 1.025, 0],
            [3, 4, 0.032, 0.161, 0.306, 0, 0], [4, 5, 0.0085, 0.072, 0.149, 0.98, -3.0],
            [1, 4, 0.017, 0.092, 0.158, 0, 0], [5, 3, 0.039, 0.17, 0.358, 0, 0]]
    mac = [[1, 1, 100, 0, 0, 0, 0.1, 0, 0, 0, 0, 0, 0, 0, 0, 5, 0, 0, 0, 0, 0, 1, 1],
           [2, 5, 100, 0, 0, 0, 0.1, 0, 0, 0, 0, 0, 0, 0, 0, 5, 0, 0, 0, 0, 0, 0.6, 0.7],
           [3, 5, 100, 0, 0, 0, 0.1, 0, 0, 0, 0, 0, 0, 0, 0, 5, 0, 0, 0, 0, 0, 0.4, 0.3]]
    return make_case(bus, line, mac, name="meshed")


def bus_balance(op):
    """Generation - load - shunt - flows into the branches at every bus (complex, pu)."""
    line = op.case.line
    out = np.zeros(op.V.size, dtype=complex)
    np.add.at(out, [op.bus_index(n) for n in line.from_bus], op.P_from + 1j * op.Q_from)
    np.add.at(out, [op.bus_index(n) for n in line.to_bus], op.P_to + 1j * op.Q_to)
    shunt = op.V ** 2 * (op.G - 1j * op.B)
    return (op.Pg - op.Pl + 1j * (op.Qg - op.Ql)) - out - shunt


def test_power_balance_at_every_bus_from_branch_flows():
    case = meshed_case()
    op = powerflow(case)
    assert np.abs(bus_balance(op)).max() < 1e-8
    assert op.losses.real == pytest.approx(np.sum(op.Pg - op.Pl) - np.sum(op.G * op.V ** 2),
                                           abs=1e-8)
    assert op.max_mismatch < 1e-8
    # scheduled quantities are held
    assert op.V[[0, 1, 4]] == pytest.approx(case.bus.V[[0, 1, 4]], abs=1e-15)
    assert np.rad2deg(op.theta[0]) == pytest.approx(3.0, abs=1e-12)   # swing angle as given
    assert op.Pg[[1, 2, 4]] == pytest.approx(case.bus.Pg[[1, 2, 4]], abs=1e-9)
    assert op.Qg[2] == 0.1   # generation at a PQ bus counts and is kept
    np.testing.assert_array_equal(op.bus_type, [1, 2, 3, 3, 2])


def test_machine_outputs_split_the_bus_generation():
    op = powerflow(meshed_case())
    np.testing.assert_allclose(op.P_mach, [op.Pg[0], 0.6 * op.Pg[4], 0.4 * op.Pg[4]], rtol=1e-15)
    np.testing.assert_allclose(op.Q_mach, [op.Qg[0], 0.7 * op.Qg[4], 0.3 * op.Qg[4]], rtol=1e-15)


def test_flat_start_and_data_start_reach_the_same_point():
    a = powerflow(meshed_case())
    b = powerflow(meshed_case(), flat_start=True)
    np.testing.assert_allclose(a.V, b.V, atol=1e-9)
    np.testing.assert_allclose(a.theta, b.theta, atol=1e-9)


def test_a_solved_bus_matrix_needs_no_iteration():
    op = powerflow(meshed_case())
    bus = op.to_bus_matrix()
    np.testing.assert_allclose(bus[:, 1], op.V)
    np.testing.assert_allclose(bus[:, 2], np.rad2deg(op.theta))
    np.testing.assert_array_equal(bus[:, 10], [9999, 2, 9999, 9999, 1.5])   # PST: 0 = none
    np.testing.assert_array_equal(bus[:, 11], [-9999, -1, -9999, -9999, -0.5])
    again = powerflow(op.case.with_table("bus", bus))
    assert again.iterations == 0
    np.testing.assert_array_equal(again.V, op.V)


@pytest.mark.parametrize("drop_diagonal", [False, True])
def test_jacobian_matches_finite_differences(drop_diagonal):
    Y = ybus(meshed_case())
    if drop_diagonal:               # a Y given without some diagonal entries
        Y = Y.tolil()
        Y[2, 2] = 0
        Y = Y.tocsr()
        assert Y[2, 2] == 0 and Y.nnz < ybus(meshed_case()).nnz
    pvpq, pq = np.array([1, 2, 3, 4]), np.array([2, 3])
    rng = np.random.default_rng(1)
    V = rng.uniform(0.9, 1.1, 5)
    theta = rng.uniform(-0.3, 0.3, 5)

    def f(x):
        th, v = theta.copy(), V.copy()
        th[pvpq], v[pq] = x[:4], x[4:]
        S = injections(Y, v, th)
        return np.r_[S.real[pvpq], S.imag[pq]]

    x0 = np.r_[theta[pvpq], V[pq]]
    h = 1e-6
    fd = np.column_stack([(f(x0 + h * e) - f(x0 - h * e)) / (2 * h) for e in np.eye(6)])
    J = Jacobian(Y, pvpq, pq)(V, theta).toarray()
    np.testing.assert_allclose(J, fd, atol=1e-7)


def test_pv_bus_switches_to_pq_at_its_reactive_limit():
    free = powerflow(meshed_case(), enforce_q_limits=False)
    qmax = 0.5 * free.Qg[4]
    assert qmax > 0
    op = powerflow(meshed_case({(4, 10): qmax}))
    assert op.bus_type[4] == 3 and op.Qg[4] == qmax
    assert op.V[4] < 1.04            # less reactive support: voltage below its set point
    assert free.bus_type[4] == 2 and free.V[4] == 1.04
    low = powerflow(meshed_case({(4, 11): 2 * free.Qg[4], (4, 10): 3 * free.Qg[4]}))
    assert low.bus_type[4] == 3 and low.Qg[4] == 2 * free.Qg[4] and low.V[4] > 1.04


def test_zero_limits_mean_unlimited_and_equal_limits_pin_q():
    free = powerflow(meshed_case(), enforce_q_limits=False)
    zero = powerflow(meshed_case({(4, 10): 0.0, (4, 11): 0.0}))
    assert zero.bus_type[4] == 2 and zero.Qg[4] == pytest.approx(free.Qg[4], abs=1e-9)
    pinned = powerflow(meshed_case({(4, 10): 0.05, (4, 11): 0.05}))
    assert pinned.bus_type[4] == 3 and pinned.Qg[4] == 0.05


def test_a_limit_hit_only_on_the_way_is_released():
    # Bus 2 (PV, 0.5 pu over x = 0.2) needs Q = (1 - cos theta*)/x with sin theta* = 0.1,
    # inside |Q| <= 0.05; from a -30 degree guess the first Newton step overshoots to an
    # angle whose Q exceeds 0.05, so the bus is switched to PQ on the way and must return.
    x, qmax, theta0 = 0.2, 0.05, np.deg2rad(-30.0)
    theta1 = theta0 - (np.sin(theta0) / x - 0.5) / (np.cos(theta0) / x)
    assert (1 - np.cos(theta1)) / x > qmax
    case = make_case([[1, 1, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0],
                      [2, 1, -30, 0.5, 0, 0, 0, 0, 0, 2, qmax, -qmax]], [[1, 2, 0, x, 0]])
    op = powerflow(case)
    assert op.bus_type[1] == 2 and op.V[1] == 1.0
    assert op.Qg[1] == pytest.approx((1 - np.cos(np.arcsin(0.1))) / x, abs=1e-9)


def test_every_swing_bus_is_held():
    case = meshed_case({(4, 9): 1, (4, 2): -2.0})
    op = powerflow(case)
    assert op.V[4] == 1.04 and np.rad2deg(op.theta[4]) == pytest.approx(-2.0, abs=1e-12)
    assert op.bus_type[4] == 1 and op.Pg[4] != pytest.approx(0.7, abs=1e-3)


def test_islands_with_their_own_swing_solve_independently():
    both = make_case([[1, 1, 0, 0, 0, 0, 0, 0, 0, 1], [2, 1, 0, 0, 0, 0.5, 0.2, 0, 0, 3],
                      [3, 1.02, 10, 0, 0, 0, 0, 0, 0, 1], [4, 1, 0, 0, 0, 1.0, 0.1, 0, 0, 3]],
                     [[1, 2, 0.0, 0.2, 0.0], [3, 4, 0.01, 0.1, 0.02]])
    op = powerflow(both)
    first = powerflow(two_bus(0.5, 0.2))
    np.testing.assert_allclose(op.V[:2], first.V, atol=1e-10)
    np.testing.assert_allclose(op.theta[:2], first.theta, atol=1e-10)
    assert np.rad2deg(op.theta[2]) == pytest.approx(10.0)


def test_load_beyond_maximum_transfer_does_not_converge():
    with pytest.raises(PowerFlowError) as err:
        powerflow(two_bus(10.0, 2.0))      # maximum transfer over x = 0.2 is 2.5 pu
    msg = str(err.value)
    assert "did not converge in 30 iterations" in msg
    assert "largest mismatch" in msg and "at bus 2" in msg
    assert err.value.bus == 2 and err.value.mismatch > 1e-3
    assert f"{err.value.mismatch:.3g} pu" in msg


def test_singular_jacobian_is_reported():
    with pytest.raises(PowerFlowError, match="Jacobian is singular at iteration 1"):
        powerflow(two_bus(0.5, 0.2, V2=0.0))


def test_the_case_is_validated_first():
    # validate's own tests cover each check; here: the power flow runs it.
    with pytest.raises(CaseDataError, match="not connected to any swing bus"):
        powerflow(make_case([[1, 1, 0, 0, 0, 0, 0, 0, 0, 1], [2, 1, 0, 0, 0, 1, 0, 0, 0, 3],
                             [3, 1, 0, 0, 0, 1, 0, 0, 0, 3], [4, 1, 0, 0, 0, 1, 0, 0, 0, 3]],
                            [[1, 2, 0, 0.1, 0], [3, 4, 0, 0.1, 0]]))


# --- parity with PST 3.0's loadflow (reference CSVs computed by PST under Octave) -----------

#: reference stem -> (data file under tests/data/pst/ (synergrid's re-written copies of
#: ../shared/refs/pst-data/), Newton iterations PST reported in pst-ref/<stem>.md)
PST_CASES = {
    "twoarea_tra_smpexc": ("pstess_data/d2atra.m", 4),
    "50m": ("pst3_archive/data50m.m", 5),
    "3m9b_tra_dc1": ("pstess_data/data3m9b.m", 2),
    "smib_st3": ("pst3_archive/datasmib.m", 4),
    "smib_svc": ("pst3_archive/datasmib_svc.m", 4),
    "twoarea_pss4": ("pstess_data/d2asbegp.m", 3),
    "3m9b_v3_classical_indmotor": ("pst3_archive/data3m9b.m", 4),
}


def read_reference(stem: str) -> np.ndarray:
    return np.genfromtxt(REF / f"{stem}_loadflow.csv", delimiter=",", names=True)


@pytest.mark.parametrize("stem", sorted(PST_CASES))
def test_matches_pst_loadflow(stem, data_dir):
    relpath, pst_iterations = PST_CASES[stem]
    ref = read_reference(stem)
    op = powerflow(read_pst(data_dir / "pst" / f"{relpath}.gz"))
    got = op.table()
    np.testing.assert_array_equal(got["bus"], ref["bus"])
    np.testing.assert_array_equal(got["bus_type"], ref["bus_type"])
    assert np.abs(got["V_pu"] - ref["V_pu"]).max() < 1e-6
    assert np.abs(got["angle_deg"] - ref["angle_deg"]).max() < 1e-4
    for col in ("Pgen_pu", "Qgen_pu", "Pload_pu", "Qload_pu", "G_shunt_pu", "B_shunt_pu"):
        assert np.abs(got[col] - ref[col]).max() < 1e-6, col
    assert op.iterations == pst_iterations


@pytest.mark.parametrize("path", sorted((HERE / "data" / "pst").glob("*/*.m.gz")),
                         ids=lambda p: f"{p.parent.name}/{p.name}")
def test_every_pst_data_file_balances_at_every_bus(path):
    op = powerflow(read_pst(path))
    assert np.abs(bus_balance(op)).max() < 1e-8
    assert op.losses.real > -1e-10      # branches with r >= 0 and ideal transformers


def test_csv_has_the_reference_layout(tmp_path):
    op = powerflow(meshed_case())
    path = tmp_path / "lf.csv"
    op.to_csv(path)
    header = path.read_text().splitlines()[0]
    assert header == (REF / "smib_st3_loadflow.csv").read_text().splitlines()[0]
    assert tuple(header.split(",")) == TABLE_COLUMNS
    back = np.genfromtxt(path, delimiter=",", names=True)
    np.testing.assert_allclose(back["V_pu"], op.V, rtol=1e-9)
    np.testing.assert_array_equal(back["bus_type"], op.bus_type)
