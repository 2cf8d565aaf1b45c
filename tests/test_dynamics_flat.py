"""Flat runs: 10 s with no event, every device on, must not move.

For every built-in case whose devices are modelled, and every case of the PST references
with a load flow (tests/data/pst_ref/*_loadflow.csv) whose devices are modelled:
max |omega - 1| < 1e-8 pu and max |delta - delta0| < 1e-6 rad.  The other cases must
fail with a clear error (the devices of issue 4).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from synergrid import cases
from synergrid.case import read_pst
from synergrid.dynamics import build
from synergrid.errors import SimulationError
from synergrid.simulate import Scenario, simulate

DATA = Path(__file__).resolve().parent / "data"
#: PST reference stem -> its data file (synergrid's re-written copy)
REFERENCES = {
    "twoarea_tra_smpexc": "pstess_data/d2atra.m.gz",
    "3m9b_tra_dc1": "pstess_data/data3m9b.m.gz",
    "50m": "pst3_archive/data50m.m.gz",
    "smib_st3": "pst3_archive/datasmib.m.gz",
    "smib_svc": "pst3_archive/datasmib_svc.m.gz",
    "twoarea_pss4": "pstess_data/d2asbegp.m.gz",
    "3m9b_v3_classical_indmotor": "pst3_archive/data3m9b.m.gz",
}
#: reference cases whose devices are not modelled yet, and the table that says so
UNSUPPORTED_REFERENCES = {"smib_st3": "ST3", "smib_svc": "svc_con", "twoarea_pss4": "load_con",
                          "3m9b_v3_classical_indmotor": "ind_con"}
BUILTIN_UNSUPPORTED = {"wscc9": "ind_con", "kundur_svc": "shc_con", "smib_svc": "shc_con"}

FLAT = Scenario(t_end=10.0, dt=0.01)


def assert_flat(r) -> None:
    assert r.status[0].ok
    assert np.max(np.abs(r.omega - 1)) < 1e-8
    assert np.max(np.abs(r.delta - r.delta[0])) < 1e-6
    assert np.max(np.abs(r.Vt - r.Vt[0])) < 1e-8


def test_every_reference_with_a_load_flow_is_listed():
    stems = {p.name.removesuffix("_loadflow.csv") for p in (DATA / "pst_ref").glob("*_loadflow.csv")}
    assert stems == set(REFERENCES)


def test_every_builtin_case_is_covered():
    assert set(cases.names()) == {"kundur", "smib", "ieee50"} | set(BUILTIN_UNSUPPORTED)


@pytest.mark.parametrize("name", ["kundur", "smib", "ieee50"])
@pytest.mark.parametrize("method", ["pst", "rk4"])
def test_builtin_cases_stay_flat(name, method):
    assert_flat(simulate(cases.load(name), FLAT, method=method))


@pytest.mark.parametrize("stem", sorted(set(REFERENCES) - set(UNSUPPORTED_REFERENCES)))
@pytest.mark.parametrize("pst_compat", [False, True])
def test_reference_cases_stay_flat(stem, pst_compat):
    case = read_pst(DATA / "pst" / REFERENCES[stem])
    assert_flat(simulate(build(case, pst_compat=pst_compat), FLAT, method="pst"))


@pytest.mark.parametrize("stem, what", sorted(UNSUPPORTED_REFERENCES.items()))
def test_unmodelled_reference_devices_raise(stem, what):
    with pytest.raises(SimulationError, match=f"{what}.*not supported|not supported.*{what}|"
                                              f"{what} row .* does not model"):
        build(read_pst(DATA / "pst" / REFERENCES[stem]))


@pytest.mark.parametrize("name", sorted(BUILTIN_UNSUPPORTED))
def test_unmodelled_builtin_devices_raise(name):
    with pytest.raises(SimulationError, match=f"{BUILTIN_UNSUPPORTED[name]} is not supported"):
        build(cases.load(name))


@pytest.mark.parametrize("model", ["classical", "one_axis", "two_axis"])
def test_every_machine_model_starts_in_equilibrium(model):
    case = cases.load("kundur")
    r = simulate(build(case, models={n: model for n in (1, 2, 3, 4)}), FLAT, method="rk4")
    assert_flat(r)


def test_the_infinite_bus_is_held():
    r = simulate(cases.load("smib"), FLAT)
    assert np.all(r.omega[:, 0, 1] == 1.0) and np.all(r.delta[:, 0, 1] == r.delta[0, 0, 1])
