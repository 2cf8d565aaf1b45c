"""What a study ran, in words: the System, Scenario and Controllers lines of the report.

Every text is derived from the objects the study runs, never typed again: a case from
its own tables (name, buses, branches, machines, infinite buses, induction machines,
SVCs), a scenario from :meth:`synergrid.simulate.Scenario.describe` (its events), a
controller from its ``describe()`` and its gains.  Each study module has a function
(``describe``, or ``describe_<study>``, named in the registry) that returns the
:class:`Description` of a study from its inputs alone, without running it, which the
study's result carries and a test checks for every registered study.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Iterable, NamedTuple, Sequence

#: The machine models of the plants the studies report (the labels they use).
MODEL_NAMES = {"one_axis": "one-axis", "two_axis": "two-axis",
               None: "the case file's (two-axis)"}


class Description(NamedTuple):
    """The report's three lines of a study (the keyword arguments of its result)."""

    system: str
    scenario: str
    controllers: str


def case(c) -> str:
    """A case in words: its name and sizes, and the devices a study turns on."""
    parts = [f"{len(c.bus)} buses", f"{len(c.line)} branches"]
    infinite = int(c.ibus_con.astype(bool).sum())
    parts.append(f"{len(c.mac_con)} machines"
                 + (f" ({infinite} of them an infinite bus)" if infinite else ""))
    if c.has("ind_con"):
        parts.append(f"induction machines at bus {_numbers(c.ind_con.bus)}")
    if c.has("shc_con"):
        parts.append(f"an SVC at bus {_numbers(c.shc_con.bus)}")
    return f"{c.name} ({', '.join(parts)})"


def system(cases: Iterable, models: Sequence = ()) -> str:
    """The cases a study runs (each once) and the machine models of its plants."""
    texts = list(dict.fromkeys(case(c) for c in cases))
    plants = ", ".join(MODEL_NAMES.get(m, str(m)) for m in models)
    return "; ".join(texts) + (f"; machine models: {plants}" if plants else "")


def scenario(sc, method: str | None = None, rtol: float | None = None) -> str:
    """A scenario on one line: its name, horizon and events, and the integrator at its
    step (:meth:`synergrid.tuning.objective.Integrator.describe`; method radau: its
    tolerance ``rtol``, None for its default, and the spacing of the rows, since it takes
    steps of its own)."""
    from synergrid.tuning.objective import Integrator

    head, *events = sc.describe().splitlines()
    step = Integrator(method, sc.dt, rtol).describe() if method else f"step {sc.dt:g} s"
    return f"{head} ({'; '.join(e.strip() for e in events)}), {step}"


def scenarios(scs: Iterable, method: str | None = None, rtol: float | None = None) -> str:
    """Several scenarios, each once, separated by " / "."""
    return " / ".join(dict.fromkeys(scenario(sc, method, rtol) for sc in scs))


def controller(c) -> str:
    """A controller: its ``describe()``, its gains (every finite tunable value) and the
    choices (variant, output mode, ...) it makes away from its class's defaults."""
    values = []
    for f in dataclasses.fields(c):
        v = getattr(c, f.name)
        if f.name in c.tunable and isinstance(v, (int, float)) and math.isfinite(v):
            values.append(f"{f.name} {v:.4g}")
        elif isinstance(v, str) and f.name != "name" and v != f.default:
            values.append(f"{f.name} {v}")
    return f"{c.describe()} ({', '.join(values)})" if values else c.describe()


def configuration(label: str, case_run, controllers: Sequence = ()) -> str:
    """One configuration: its label, the PSS rows of the case it runs on (``pss_con``,
    when it keeps them) and its attached controllers."""
    parts = []
    if case_run is not None and case_run.has("pss_con"):
        parts.append(f"the case's PSS (pss_con) on machine {_numbers(case_run.pss_con.machine)}")
    parts += [controller(c) for c in controllers]
    return f"{label}: {', '.join(parts) or 'the exciters alone'}"


def configurations(setups: Iterable[tuple]) -> str:
    """(label, case run, controllers) of every configuration, separated by "; "."""
    return "; ".join(configuration(*s) for s in setups)


def _numbers(values) -> str:
    return ", ".join(str(int(round(float(v)))) for v in values)


__all__ = ["Description", "case", "system", "scenario", "scenarios", "controller",
           "configuration", "configurations", "MODEL_NAMES"]
