"""Chapter-3 two-area studies (c3-tas-I, c3-tas-II) and the claim machinery they share."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from synergrid.errors import SynergridError
from synergrid.network import powerflow
from synergrid.studies import two_area as tas
from synergrid.studies import comparison as C


def test_ordering_verdict_follows_the_numbers():
    assert C.ordering_verdict({"a": 1.0, "b": 2.0}, ["a", "b"])[0] == "reproduced"
    assert C.ordering_verdict({"a": 3.0, "b": 2.0}, ["a", "b"]) == ("differs",
                                                                    "our order is b < a")
    # the SMIB numbers of docs/theory.md §9.3 against J 0.352 / 0.413 / 2.188 (docs/control.md)
    verdict, reason = C.ordering_verdict(
        {"syn": 0.352, "pss": 0.413, "exc": 2.188}, ["syn", "pss", "exc"],
        {"syn": 0.116, "pss": 0.1865, "exc": 2.276})
    assert verdict == "reproduced in order only"
    off = reason.split(": ", 1)[1]
    assert "syn 3.03x" in off and "pss 2.21x" in off and "exc" not in off
    assert C.ordering_verdict({"syn": 0.12, "pss": 0.19}, ["syn", "pss"],
                              {"syn": 0.116, "pss": 0.1865})[0] == "reproduced"


def test_a_claim_needs_a_known_verdict():
    c = C.claim("x", "text", "d", "o", "new result", "r", ["M9"])
    assert set(c) == {"id", "claim", "dissertation", "ours", "verdict", "reason", "readings"}
    with pytest.raises(SynergridError, match="not one of"):
        C.claim("x", "text", "d", "o", "close enough", "r", [])


def test_configurations_are_the_seed_gains():
    """Chapter-3 two-area gains of docs/theory.md §9.2, typed here from the table."""
    syn = tas.configurations()["syn"].controllers
    got = {c.machine: (c.alpha, c.gamma1, c.gamma2, c.K, c.kc, c.variant, c.output)
           for c in syn}
    assert got == {2: (19.21, 18.5, 65.045, 0.775, 3.172, "A", "B"),
                   3: (20.1, 112.076, 0.5, 0.943, 1.75, "A", "B")}
    g0 = tas.configurations()["syn_g0"].controllers
    assert all(c.gamma1 == 0 and c.gamma2 == 0 for c in g0)
    assert tas.configurations()["pss"].pss and not tas.configurations()["syn"].pss


def test_oc2_has_one_13_101_circuit_carrying_the_tie_flow():
    """OC2 removes one of the two 13-101 circuits; the remaining one carries about what the
    two carried together (the area exchange is fixed by the generation schedule)."""
    from synergrid import cases

    oc1, oc2 = cases.load("kundur"), tas.oc2_case()
    assert len(oc2.line) == len(oc1.line) - 1

    def flows(case):
        """Active power from 101 towards 13 on each 13-101 circuit (power flow)."""
        op = powerflow(case)
        return [op.P_from[r] if int(case.line.from_bus[r]) == 101 else op.P_to[r]
                for r in range(len(case.line))
                if {int(case.line.from_bus[r]), int(case.line.to_bus[r])} == {13, 101}]

    one, two = flows(oc2), flows(oc1)
    assert len(one) == 1 and len(two) == 2
    assert one[0] == pytest.approx(sum(two), rel=0.05)


def test_scenarios_are_cut_at_the_objectives_horizon():
    from synergrid.analysis.objectives import T_FINAL

    for name in ("kundur", *tas.CASE_II_CANDIDATES):
        assert tas.scenario(name).t_end == T_FINAL


def test_unknown_study_is_a_clear_error(tmp_path):
    with pytest.raises(SynergridError, match="c3-tas-I, c3-tas-II"):
        tas.run("c3-tas-III", out_dir=tmp_path)


@pytest.mark.slow
@pytest.mark.parametrize("study", tas.STUDIES)
def test_study_writes_its_figures_tables_and_claims(study, tmp_path):
    res = tas.run(study, out_dir=tmp_path, progress=False)
    assert [c["id"] for c in res.claims] == [f"{study}.{p}" for p in C.PLANTS]
    assert all(c["verdict"] in C.VERDICTS and c["readings"] for c in res.claims)
    assert all(p.exists() and p.stat().st_size > 1000 for p in res.figures)
    assert {p.suffix for p in res.figures} == {".png", ".svg"}
    numbers = ("3.19", "3.20", "3.21", "3.22", "3.23") if study == "c3-tas-I" \
        else ("3.25", "3.26", "3.27")
    assert {p.stem for p in res.figures} == {f"fig{n.replace('.', '_')}" for n in numbers}
    traces = list(csv.DictReader((tmp_path / "traces.csv").open()))
    assert {row["figure"].split(":")[0] for row in traces} == {f"Fig {n}" for n in numbers}
    assert len(res.to_pandas()) == len(res.claims)


def test_rest_note_names_the_runs_moving_before_the_disturbance():
    still = C.Run(C.Configuration("still"), None, np.zeros(1), drift=1e-9)
    moving = C.Run(C.Configuration("moving"), None, np.zeros(1), drift=2e-3)
    assert C.rest_note([still]) == ""
    assert C.rest_note([still, moving]) == ("; not at rest before the disturbance: moving "
                                            "(|Δω| 0.002 pu)")


def test_run_configuration_measures_the_drift_before_the_first_event():
    """A flat start of the two-area PSS case is at rest; the drift is measured before the
    fault only (the fault moves every machine)."""
    from synergrid import cases

    case = cases.load("kundur")
    sc = tas.scenario("kundur").until(0.3)
    run = C.run_configuration(case, sc, tas.configurations()["pss"], models=C.one_axis(case))
    assert run.drift < 1e-9
    assert np.nanmax(np.abs(run.result.omega - 1)) > 1e-4


def test_clearing_readings_hold_the_sequences_their_labels_name():
    """Each OC2 clearing reading (synergrid.studies.readings) is a scenario file whose
    events are the ones its label names: the fault at bus 3 at 0.1 s, the near end opened
    at the labelled time where there is one, the line removed at 0.26 s (scenario II) or
    0.23 s and reclosed at 0.26 s (scenario I); the default of each list is the seed's
    bolted reading and the near-end times are marked as ours."""
    import re

    from synergrid.simulate import load_scenario
    from synergrid.studies import readings as RD
    from synergrid.studies.demo import scenario_path

    assert tas.CASE_II_CANDIDATES[:2] == tas.CASE_II_DEFAULTS
    assert [c.ours for c in RD.OC2_II] == [False, True, True, True]
    for reading in (*RD.OC2_I, *RD.OC2_II):
        events = [(e.kind, round(e.t, 6), getattr(e, "end", None))
                  for e in load_scenario(scenario_path(reading.file)).events]
        assert events[0] == ("fault", 0.1, None)
        near = re.search(r"near end (0\.\d+) s", reading.label)
        if near:
            assert events[1] == ("open_line", float(near.group(1)), "near")
            assert reading.ours and "(ours)" in reading.text
        removed = 0.23 if reading in RD.OC2_I else 0.26
        assert ("trip_line", removed, None) in events
        assert (("reclose_line", 0.26, None) in events) == (reading in RD.OC2_I)
