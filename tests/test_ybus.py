"""Y-bus and per-branch admittances against hand computation and physical identities."""

import numpy as np
import pytest

from synergrid.case import Case, pad_table
from synergrid.errors import CaseDataError
from synergrid.network import BusIndex, branch_admittances, ybus


def make_case(bus_rows, line_rows, name="hand"):
    return Case(name, tables={"bus": pad_table("bus", np.array(bus_rows, dtype=float)),
                              "line": pad_table("line", np.array(line_rows, dtype=float))})


def test_two_bus_line_is_the_pi_model():
    r, x, b = 0.02, 0.2, 0.3
    case = make_case([[7, 1, 0, 0, 0, 0, 0, 0.01, 0.5, 1], [3, 1, 0, 0, 0, 0, 0, 0, 0, 3]],
                     [[7, 3, r, x, b]])
    y = 1 / complex(r, x)
    expected = np.array([[y + 0.5j * b + (0.01 + 0.5j), -y], [-y, y + 0.5j * b]])
    Y = ybus(case)
    assert Y.shape == (2, 2)
    np.testing.assert_allclose(Y.toarray(), expected, rtol=0, atol=1e-14)


def test_transformer_tap_and_phase_shift_match_an_ideal_transformer_model():
    """Currents from first principles: V_f = N V_x across an ideal transformer with N =
    t exp(-j phi) (PST y_sparse), the pi section between x and the to bus, and power
    conservation V_f conj(I_f) = V_x conj(I_x)."""
    r, x, b, t, phi = 0.01, 0.12, 0.08, 1.05, 12.0
    case = make_case([[1, 1, 0, 0, 0, 0, 0, 0, 0, 1], [2, 1, 0, 0, 0, 0, 0, 0, 0, 3]],
                     [[1, 2, r, x, b, t, phi]])
    rng = np.random.default_rng(4)
    Vf, Vt = (rng.uniform(0.9, 1.1, 2) * np.exp(1j * rng.uniform(-0.5, 0.5, 2)))
    N = t * np.exp(-1j * np.deg2rad(phi))
    Vx = Vf / N
    y = 1 / complex(r, x)
    Ix = y * (Vx - Vt) + 0.5j * b * Vx          # leaving node x into the branch
    It = y * (Vt - Vx) + 0.5j * b * Vt          # leaving the to bus into the branch
    If = Ix * np.conj(Vx / Vf)                   # lossless ideal transformer
    I = ybus(case) @ np.array([Vf, Vt])
    np.testing.assert_allclose(I, [If, It], rtol=1e-12)


def test_positive_phase_shift_pushes_power_from_the_from_bus():
    base = [[1, 1, 0, 0, 0, 0, 0, 0, 0, 1], [2, 1, 0, 0, 0, 0, 0, 0, 0, 3]]
    V = np.array([1.0, 1.0])
    flows = []
    for phi in (0.0, 5.0):
        Y = ybus(make_case(base, [[1, 2, 0, 0.1, 0, 1, phi]]))
        flows.append((V * np.conj(Y @ V)).real[0])
    assert flows[0] == pytest.approx(0.0, abs=1e-14)
    assert flows[1] == pytest.approx(np.sin(np.deg2rad(5.0)) / 0.1, rel=1e-12)


def test_zero_tap_means_nominal_ratio():
    bus = [[1, 1, 0, 0, 0, 0, 0, 0, 0, 1], [2, 1, 0, 0, 0, 0, 0, 0, 0, 3]]
    a = ybus(make_case(bus, [[1, 2, 0.01, 0.1, 0.02, 0.0]])).toarray()
    b = ybus(make_case(bus, [[1, 2, 0.01, 0.1, 0.02, 1.0]])).toarray()
    np.testing.assert_array_equal(a, b)


def meshed_case():
    bus = [[10, 1.0, 0, 0, 0, 0, 0, 0, 0, 1], [20, 1.0, 0, 0, 0, 0, 0, 0.02, -0.1, 3],
           [30, 1.0, 0, 0, 0, 0, 0, 0, 0.3, 3], [40, 1.0, 0, 0, 0, 0, 0, 0, 0, 2]]
    line = [[10, 20, 0.01, 0.1, 0.04, 0, 0], [20, 30, 0.02, 0.15, 0.05, 0.97, 0],
            [30, 40, 0.0, 0.05, 0.0, 1.03, -4.0], [10, 40, 0.03, 0.2, 0.06, 0, 0],
            [10, 40, 0.03, 0.2, 0.06, 0, 0]]
    return make_case(bus, line)


def test_y_is_the_sum_of_branch_stamps_and_shunts():
    case = meshed_case()
    br = branch_admittances(case)
    idx = BusIndex.of(case)
    f, t = idx.positions(case.line.from_bus), idx.positions(case.line.to_bus)
    dense = np.diag(case.bus.G + 1j * case.bus.B).astype(complex)
    for k in range(len(case.line)):
        dense[f[k], f[k]] += br.yff[k]
        dense[f[k], t[k]] += br.yft[k]
        dense[t[k], f[k]] += br.ytf[k]
        dense[t[k], t[k]] += br.ytt[k]
    np.testing.assert_allclose(ybus(case).toarray(), dense, rtol=0, atol=1e-13)


def test_without_phase_shift_y_is_symmetric_and_rows_sum_to_shunts():
    case = meshed_case().with_table("line", meshed_case().line.array[[0, 1, 3, 4]])
    Y = ybus(case).toarray()
    np.testing.assert_allclose(Y, Y.T, atol=1e-14)
    # Flat voltages with unit taps: only charging and bus shunts draw current.
    unit = case.with_table("line", np.c_[case.line.array[:, :5], np.ones(4)])
    charging = np.zeros(4, dtype=complex)
    idx = BusIndex.of(unit)
    np.add.at(charging, idx.positions(unit.line.from_bus), 0.5j * unit.line.b)
    np.add.at(charging, idx.positions(unit.line.to_bus), 0.5j * unit.line.b)
    np.testing.assert_allclose(ybus(unit) @ np.ones(4),
                               charging + unit.bus.G + 1j * unit.bus.B, atol=1e-13)


def test_lines_out_and_extra_shunts():
    case = meshed_case()
    br = branch_admittances(case)
    full = ybus(case).toarray()
    less = ybus(case, lines_out=[1]).toarray()
    diff = full - less
    # bus rows of 20 and 30 are positions 1 and 2
    np.testing.assert_allclose(diff[np.ix_([1, 2], [1, 2])],
                               [[br.yff[1], br.yft[1]], [br.ytf[1], br.ytt[1]]], atol=1e-13)
    diff[np.ix_([1, 2], [1, 2])] = 0
    assert np.abs(diff).max() < 1e-13
    extra = np.array([0.1 - 0.2j, 0, 0, 0.5j])
    np.testing.assert_allclose(ybus(case, extra_shunts=extra).toarray() - full, np.diag(extra),
                               atol=1e-14)
    with pytest.raises(CaseDataError, match="line row 5 cannot be left out"):
        ybus(case, lines_out=[5])
    with pytest.raises(CaseDataError, match="3 entries for 4 buses"):
        ybus(case, extra_shunts=np.zeros(3))


def test_bus_index_maps_numbers_and_names_unknown_buses():
    case = meshed_case()
    idx = BusIndex.of(case)
    assert idx.position(30) == 2 and 40 in idx and 50 not in idx and len(idx) == 4
    np.testing.assert_array_equal(idx.positions([40, 10, 10]), [3, 0, 0])
    bad = case.with_table("line", np.r_[case.line.array, [[20, 99, 0, 0.1, 0, 0, 0, 0, 0, 0]]])
    with pytest.raises(CaseDataError, match="line row 6: bus 99 does not exist"):
        ybus(bad)
    with pytest.raises(CaseDataError, match="bus number 7 appears more than once"):
        BusIndex([7, 8, 7])
