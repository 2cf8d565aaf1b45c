"""What the reproduction studies share: configurations, scored runs, claims with verdicts,
figures and CSV files.

A study compares :class:`Configuration`\\ s (a label, the controllers attached, whether the
case's own ``pss_con`` stays on) on one case and scenario.  :func:`run_configuration`
simulates one through :class:`synergrid.tuning.objective.SimulationObjective`, so that
the integrator, the step and the objective J are exactly those the tuning uses (one
documented default for tuning and comparison; docs/tuning.md), and scores it with that
objective.  A study returns a :class:`ComparisonResult` (the studies' one
:class:`~synergrid.studies.reproduce.result.StudyResult` with its runs): its ``claims``
(the dissertation's claim, our number and a verdict computed from the run, made by
:func:`~synergrid.studies.reproduce.result.claim`), the ``figures`` (PNG and SVG, titled
with the dissertation's figure numbers), the ``tables`` (CSV by
:func:`synergrid._io.write_csv`, among them every plotted trace) and the description of
what it ran (:func:`describe`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from synergrid._io import write_csv
from synergrid.devices.machines import uniform_models
from synergrid.studies import describe as D
from synergrid.studies.describe import Description
from synergrid.studies.figures import save_both
from synergrid.studies.reproduce.result import RATIO_TOLERANCE, VERDICTS, StudyResult, claim
from synergrid.tuning.objective import chosen

#: Points per plotted line, about (the fine-step runs have far more).
PLOT_POINTS = 2000
#: Largest speed deviation (pu) before the first event for a run to count as at rest there.
REST_TOL = 1e-5
#: The machine models every study reports on: one-axis, as docs/theory.md §10 (M6)
#: prescribes, and two-axis, the case files' data (the seed's "transient model").
PLANTS = {"one-axis": "one_axis", "two-axis": "two_axis"}


@dataclass(frozen=True)
class Configuration:
    """One controller set-up of a comparison.

    ``controllers`` are :mod:`synergrid.control` configurations attached to the run;
    ``pss`` keeps the case's ``pss_con`` rows (otherwise they are removed); ``case``
    replaces the study's case for this configuration (another network or operating point).
    """

    label: str
    controllers: tuple = ()
    pss: bool = False
    case: object = None


@dataclass
class Run:
    """A simulated configuration: its Result and J (one value per batch element)."""

    configuration: Configuration
    result: object
    J: np.ndarray
    #: largest |omega - 1| (pu) before the scenario's first event, over the batch
    drift: float = 0.0

    @property
    def label(self) -> str:
        return self.configuration.label

    @property
    def ok(self) -> bool:
        """Whether every batch element reached the end of the scenario."""
        return all(s.ok for s in self.result.status)

    def describe(self) -> str:
        """J, or how the run ended, for the claims' text."""
        status = self.result.status[0]
        return f"J = {self.J[0]:.4g}" if status.ok else f"lost at {status.t:.2f} s"


@dataclass
class ComparisonResult(StudyResult):
    """A comparison study's :class:`~synergrid.studies.reproduce.result.StudyResult` with
    its scored runs by key (``runs``; kept in memory, not in ``result.json``)."""

    runs: dict = field(default_factory=dict)


def describe(cases, scenarios, configurations: Mapping[str, Configuration],
             case, models=tuple(PLANTS.values())) -> Description:
    """The :class:`~synergrid.studies.describe.Description` of a comparison: the
    ``cases`` and ``scenarios`` it runs on both plants (``models``), at the integrator and
    step every comparison runs (:func:`run_configuration`: those of the tuning objective,
    :data:`~synergrid.tuning.objective.METHOD` at :data:`~synergrid.tuning.objective.DT`
    whatever step the scenario file requests, or the one ``reproduce --method`` imposes:
    :func:`~synergrid.tuning.objective.chosen`), and each of the ``configurations`` on
    ``case`` (its own case where it names one)."""
    run = chosen()
    return Description(
        D.system(cases, models),
        D.scenarios([sc.with_dt(run.dt) for sc in scenarios], run.method, run.rtol),
        D.configurations((c.label, configuration_case(case, c), c.controllers)
                         for c in configurations.values()))


def configuration_case(case, configuration: Configuration):
    """The case a configuration runs on: its own or the study's, without ``pss_con``
    unless the configuration keeps the case's PSS."""
    base = configuration.case if configuration.case is not None else case
    if not configuration.pss and base.has("pss_con"):
        base = base.copy()
        del base.tables["pss_con"]
    return base


def ordering_verdict(values: Mapping[str, float], order: Sequence[str],
                     reported: Mapping[str, float] | None = None) -> tuple[str, str]:
    """Verdict of "J is smallest for order[0], then order[1], ...".

    ``values``: our J per label (a lost run scores the objectives' penalty, so it sorts
    last); ``reported``: the dissertation's numbers where it gives them.  "reproduced"
    when the order holds and every reported number agrees within the report's ratio
    tolerance (:data:`~synergrid.studies.reproduce.result.RATIO_TOLERANCE`); "reproduced in
    order only" when the order holds and a number does not; "differs" otherwise.
    Returns the verdict and the reason, both from the numbers.
    """
    ours = [float(values[k]) for k in order]
    holds = all(a < b for a, b in zip(ours, ours[1:]))
    ranked = " < ".join(sorted(order, key=lambda k: values[k]))
    if not holds:
        return "differs", f"our order is {ranked}"
    off = [k for k, v in (reported or {}).items()
           if not 1.0 / RATIO_TOLERANCE <= values[k] / v <= RATIO_TOLERANCE]
    if off:
        ratios = ", ".join(f"{k} {values[k] / reported[k]:.2f}x" for k in off)
        return "reproduced in order only", (f"the order holds ({ranked}); our J against the "
                                            f"dissertation's: {ratios}")
    return "reproduced", f"the order holds ({ranked})"


def one_axis(case, model: str = "one_axis") -> dict[int, str]:
    """``build(models=...)``: every machine that is not classical or an infinite bus as
    ``model``."""
    return uniform_models(case, model)


def objective_for(case, scenario, configuration: Configuration, *, models=None,
                  space=None, options: Mapping | None = None):
    """The :class:`~synergrid.tuning.objective.SimulationObjective` of a configuration.

    ``space`` names the parameters a batch varies (None: the configuration's own values;
    the objective then needs a space only formally, the first exciter gain).  ``options``
    are the cost's keywords that say *what* is measured (``svc_bus``, ``machines``), never
    its weights, reference or step.
    """
    from synergrid.control.controllers import with_case_limits
    from synergrid.tuning.objective import ParameterSpace, SimulationObjective

    base = configuration_case(case, configuration)
    controllers = with_case_limits(configuration.controllers,
                                   configuration.case if configuration.case is not None
                                   else case)
    if space is None:
        ka = float(base.exc_con.KA[0])
        space = ParameterSpace({"exc_con.KA[1]": (0.5 * ka, 1.5 * ka)})
    return SimulationObjective(base, scenario, space, "ise", options,
                               controllers=controllers, models=models)


def run_configuration(case, scenario, configuration: Configuration, *, models=None,
                      space=None, X=None, options: Mapping | None = None) -> Run:
    """Simulate and score one configuration (batched over the rows of ``X`` in ``space``)."""
    from synergrid.analysis import objectives

    objective = objective_for(case, scenario, configuration, models=models, space=space,
                              options=options)
    result = objective.simulate(X)
    J = getattr(objectives, objective.cost)(result, **objective.options)
    first = min((e.t for e in objective.scenario.events), default=result.t[-1])
    before = result.t < first
    drift = float(np.nanmax(np.abs(result.omega[before] - 1.0))) if before.any() else 0.0
    return Run(configuration, result, np.asarray(J, dtype=float), drift)


def angle_readings(runs) -> str:
    """J of each run under both angle readings of docs/theory.md §7 (M9), each machine's
    own pre-fault angle and the angle relative to the first machine, for a claim's reason:
    the verdicts of the multimachine studies can turn on this reading."""
    from synergrid.analysis.objectives import ise

    def one(reference) -> str:
        return ", ".join(
            f"{r.label} {ise(r.result, reference=reference, t_final=None)[0]:.4g}"
            for r in runs)

    first = int(runs[0].result.machine_numbers[0])
    return (f"; J with own angles: {one(None)}; relative to machine {first}: "
            f"{one(first)}")


def rest_note(runs) -> str:
    """A note for a claim's reason naming the runs that were not at rest before the
    disturbance (the step has not converged for them, or the operating point is unstable);
    empty when all were."""
    moving = [f"{r.label} (|Δω| {r.drift:.2g} pu)" for r in runs if r.drift > REST_TOL]
    return (f"; not at rest before the disturbance: {', '.join(moving)}" if moving else "")


# ---------------------------------------------------------------------- figures
@dataclass
class Traces:
    """Every line drawn by :func:`figure`, for the traces CSV."""

    rows: list = field(default_factory=list)

    def add(self, figure: str, panel: str, label: str, t: np.ndarray, y: np.ndarray) -> None:
        self.rows.append((figure, panel, label, np.asarray(t), np.asarray(y)))

    def write(self, path: Path) -> Path:
        """Long format: figure, panel, trace, t, value (the runs have different time grids)."""
        return write_csv(path, ([fig, panel, label, float(a), float(b)]
                                for fig, panel, label, t, y in self.rows
                                for a, b in zip(t, y)),
                         ["figure", "panel", "trace", "t_s", "value"])


def decimate(t: np.ndarray) -> slice:
    """At most about :data:`PLOT_POINTS` points per line."""
    return slice(None, None, max(1, t.size // PLOT_POINTS))


#: Font size (pt) of the panels' y labels in :func:`figure`.
YLABEL_SIZE = 9.0


def fitted_label(text: str, height_in: float, size: float = YLABEL_SIZE) -> str:
    """``text`` broken at spaces into lines no longer than about 80 % of a panel
    ``height_in`` inches tall (a character is taken as 0.6 em wide), so that the vertical
    label of a panel stays beside its own axes instead of running into its neighbours'."""
    import textwrap

    chars = max(8, int(0.8 * 72.0 * height_in / (0.6 * size)))
    return "\n".join(textwrap.wrap(text, chars)) if len(text) > chars else text


def figure(out_dir: Path, stem: str, title: str,
           panels: Sequence[tuple[str, Sequence[tuple[str, np.ndarray, np.ndarray]]]],
           traces: Traces, xlabel: str = "time (s)") -> list[Path]:
    """Draw ``panels`` (ylabel, [(label, x, y), ...]) one above the other
    (:func:`panel_figure`); write ``stem``.png and ``stem``.svg; record every line in
    ``traces``."""
    return save_both(panel_figure(title, panels, traces, xlabel), Path(out_dir) / stem)


def panel_figure(title: str,
                 panels: Sequence[tuple[str, Sequence[tuple[str, np.ndarray, np.ndarray]]]],
                 traces: Traces, xlabel: str = "time (s)"):
    """The Figure of :func:`figure`: one panel per entry of ``panels``, each y label
    broken to fit beside its own panel (:func:`fitted_label`); every line recorded in
    ``traces``."""
    from synergrid.studies.figures import new_figure

    height = 2.4
    fig = new_figure(len(panels), title, height=height)
    for ax, (ylabel, lines) in zip(fig.axes, panels):
        for label, x, y in lines:
            k = decimate(np.asarray(x))
            ax.plot(x[k], y[k], linewidth=1.0, label=label)
            traces.add(title, ylabel, label, x[k], y[k])
        ax.set_ylabel(fitted_label(ylabel, height), fontsize=YLABEL_SIZE)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.axes[-1].set_xlabel(xlabel)
    return fig


# ---------------------------------------------------------------------- tables
def j_table(runs: Mapping[str, Run]) -> list[dict]:
    """Rows key, configuration, status, J of scored runs (first batch element)."""
    return [{"run": key, "configuration": run.label, "status": str(run.result.status[0]),
             "J": float(run.J[0])} for key, run in runs.items()]


def relative_angle(result, i: int, j: int, b: int = 0) -> np.ndarray:
    """delta_i - delta_j in degrees."""
    return np.degrees(result.delta[:, b, result.machine_index(i)]
                      - result.delta[:, b, result.machine_index(j)])


def control_signal(result, site: int, b: int = 0) -> np.ndarray:
    """The output of the controller attached at ``site`` (machine or SVC bus number)."""
    sites = list(result.extra_numbers["control"])
    return result.extra["control"][:, b, sites.index(site)]


__all__ = ["Configuration", "Run", "ComparisonResult", "Traces", "claim", "describe",
           "configuration_case", "ordering_verdict", "one_axis", "objective_for",
           "run_configuration", "figure", "write_csv", "j_table", "relative_angle",
           "control_signal", "rest_note", "angle_readings", "VERDICTS", "PLANTS"]
