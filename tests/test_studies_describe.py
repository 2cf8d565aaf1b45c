"""Every registered study describes its system, scenario and controllers (the report's
three lines), derived from the objects it runs: checked on each study's inputs through
its registered ``describe`` function (no study is run here; tests/test_reproduce.py
checks that a run's result.json carries the same description)."""

from __future__ import annotations

import re

import pytest

from synergrid import cases
from synergrid.simulate import Event, Scenario
from synergrid.studies import describe as D
from synergrid.studies.reproduce import STUDIES


@pytest.fixture(scope="module")
def descriptions():
    return {s.name: s.description() for s in STUDIES}


@pytest.mark.parametrize("study", [s.name for s in STUDIES])
def test_every_study_describes_system_scenario_and_controllers(descriptions, study):
    d = descriptions[study]
    assert all(isinstance(text, str) and text.strip() for text in d), d
    if study == "toy":
        return
    # a built-in case, by its name, with its sizes
    assert re.search(rf"\b({'|'.join(cases.names())}) \(\d+ buses, \d+ branches, \d+ machines",
                     d.system), d.system
    # the events of the study's scenario, or the fault of its clearing-time search
    assert re.search(r"t = \d|critical clearing time of the fault", d.scenario), d.scenario


def test_the_controllers_are_those_the_study_configures():
    """c3-50m: every controller of its configurations by its key and gains, the exciter-only
    configuration as such (fifty_machine.configurations is what the study runs)."""
    from synergrid.studies import fifty_machine

    text = fifty_machine.describe().controllers
    for label, config in fifty_machine.configurations().items():
        assert config.label in text
        for c in config.controllers:
            assert c.describe() in text and f"K {c.K:.4g}" in text
    assert "exciter only: the exciters alone" in text


def test_a_case_is_described_from_its_tables():
    """The 9-bus case of appendix B: 9 buses, 9 branches, 3 generators and the induction
    machine at bus 8; the SMIB+SVC case: the infinite bus and the SVC at bus 2."""
    assert D.case(cases.load("wscc9")) == ("wscc9 (9 buses, 9 branches, 3 machines, "
                                           "induction machines at bus 8)")
    assert D.case(cases.load("smib_svc")) == ("smib_svc (3 buses, 3 branches, 2 machines "
                                              "(1 of them an infinite bus), an SVC at bus 2)")


def test_a_scenario_is_one_line_of_its_events():
    sc = Scenario(t_end=2.0, dt=0.01, name="test", events=(
        Event(0.1, "fault", bus=14), Event(0.2, "clear_fault", bus=14)))
    text = D.scenario(sc, "rk4")
    assert "\n" not in text and text.startswith("test: 0 to 2 s (t = 0.1 s: ")
    assert "t = 0.2 s: " in text and text.endswith("rk4 at 0.01 s")
    assert D.scenarios([sc, sc]) == D.scenario(sc)             # each scenario once


def test_a_configuration_keeping_the_case_pss_names_its_machines():
    kundur = cases.load("kundur")
    bare = kundur.copy()
    del bare.tables["pss_con"]
    assert D.configuration("PSS", kundur) == "PSS: the case's PSS (pss_con) on machine 2, 3"
    assert D.configuration("none", bare) == "none: the exciters alone"
