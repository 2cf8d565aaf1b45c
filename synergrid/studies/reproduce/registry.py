"""The inventory of studies: every case study of the dissertation, and the ones beyond it.

Each :class:`Study` has a name (``c3-smib``), a title, its chapter, the dissertation's
figures and tables it redraws, the claims it checks, and the module and call that run it.
The module is imported only when the study runs, so a study whose module another part of
the project provides (chapter 5, the small-signal tables, ...) is registered here even
where that module is not installed; running it then fails with one line
(:class:`StudyUnavailable`) and the report marks it "not run".
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Callable

from synergrid.errors import SynergridError


class StudyUnavailable(SynergridError):
    """The module a study needs is not installed (not merged yet, or left out)."""


@dataclass(frozen=True)
class Study:
    """One entry of the inventory.

    ``module`` and ``function`` name the callable; ``args`` are its leading positional
    arguments (``run("c3-tas-I", out_dir=..., quick=..., progress=...)``).  ``retuning``
    names the module's function ``retuning(*args)`` that declares what the study tunes
    (a :class:`~synergrid.studies.reproduce.retune.Retuning`; ``--retune``), or is None
    for a study with no tuned gains; a study that has one takes ``gains=`` (the tuned
    gains by configuration key) in its call.  ``no_retune`` says why a study without a
    declaration ignores ``--retune``.  ``describe`` names the module's function
    ``describe(*args)`` that returns the study's
    :class:`~synergrid.studies.describe.Description` (system, scenario, controllers) from
    its inputs, without running it: the one the study's result carries.  ``method``
    is the integrator the study's runs take when ``reproduce`` is given none
    (:func:`synergrid.tuning.objective.integrator`; None: its modules' own, the
    objectives' :data:`~synergrid.tuning.objective.METHOD` and the chapter-5 studies'),
    chosen per study where it meets the accuracy target with the same verdicts
    (docs/theory.md §13.6, "Defaults").
    """

    name: str
    title: str
    chapter: str
    figures: str
    claims: str
    module: str
    function: str = "run"
    args: tuple = ()
    retuning: str | None = None
    no_retune: str = "it compares no tuned gains"
    describe: str = "describe"
    method: str | None = None

    def load(self) -> Callable:
        """The study's ``run(*, out_dir, quick, progress, gains=None)``."""
        fn = getattr(self._module(), self.function, None)
        if fn is None:
            raise StudyUnavailable(f"study {self.name} needs {self.module}.{self.function}, "
                                   "not installed")

        def run(*, out_dir, quick, progress, gains=None):
            extra = {} if gains is None else {"gains": gains}
            return fn(*self.args, out_dir=out_dir, quick=quick, progress=progress, **extra)

        return run

    def declaration(self):
        """What the study tunes (its :class:`~synergrid.studies.reproduce.retune.Retuning`),
        or None when it has no tuned gains."""
        if self.retuning is None:
            return None
        return getattr(self._module(), self.retuning)(*self.args)

    def description(self):
        """The study's :class:`~synergrid.studies.describe.Description`, from its inputs
        (at the seed's gains, the full settings and its default integrator)."""
        from synergrid.tuning.objective import integrator

        with integrator(self.method):
            return getattr(self._module(), self.describe)(*self.args)

    def _module(self):
        try:
            return importlib.import_module(self.module)
        except ModuleNotFoundError as exc:
            if exc.name and (self.module == exc.name or self.module.startswith(exc.name + ".")):
                raise StudyUnavailable(f"study {self.name} needs {self.module}, "
                                       "not installed") from None
            raise


_OURS = "synergrid.studies.smib_wscc9"
#: Why the chapter-5 studies ignore --retune.
_SS = ("its modal and CCT tables are of the seed's gains; retuning them is not built")
_C5 = ("the Q-learning supervisor acts around the seed's fixed chapter-5 gains; retuning "
       "them is not built")

#: Every study, in report order.
STUDIES: tuple[Study, ...] = (
    Study("toy", "Toy examples 2 and 3: synergetic against sliding-mode control", "3",
          "Figs 3.1-3.7",
          "K and lambda set the settling of example 2; sliding mode chatters, synergetic "
          "control does not (example 3)", _OURS, "run_toy", describe="describe_toy"),
    Study("c3-smib", "SMIB: synergetic vs PSS vs exciter only", "3", "Figs 3.9-3.11",
          "J (3.70) synergetic 0.116 < PSS 0.1865 < exciter only 2.276", _OURS, "run_smib",
          retuning="retuning_smib", describe="describe_smib"),
    Study("c3-9bus", "WSCC 9-bus with an induction machine: synergetic vs PSO-tuned PSS", "3",
          "Figs 3.13-3.17, Table 3.2",
          "J_i (3.76) synergetic 0.009253, 0.004278, 0.01111 against PSS 0.3238, 0.3231, 0.3269",
          _OURS, "run_wscc9", retuning="retuning_wscc9", describe="describe_wscc9"),
    Study("c3-tas-I", "Two-area system, case I", "3", "Figs 3.19-3.23",
          "the synergetic controllers damp the inter-area swing better than the PSS",
          "synergrid.studies.two_area", args=("c3-tas-I",), retuning="retuning"),
    Study("c3-tas-II", "Two-area system, case II", "3", "Figs 3.24-3.27",
          "the PSS loses stability, the synergetic controllers do not",
          "synergrid.studies.two_area", args=("c3-tas-II",), retuning="retuning"),
    Study("c3-50m", "50-machine system: synergetic vs PSO-tuned PSS vs exciter only", "3",
          "Figs 3.29-3.32, Tables 3.3-3.4",
          "the synergetic controllers on generators 1, 2, 5, 6 damp best",
          "synergrid.studies.fifty_machine", retuning="retuning"),
    Study("c4-smib-fault", "SMIB+SVC: SVC damping, synergetic, PSS, coordinated", "4",
          "Figs 4.4-4.5, Table 4.2", "the coordinated synergetic + SVC design is best",
          "synergrid.studies.svc_coordination", args=("c4-smib-fault",), retuning="retuning"),
    Study("c4-smib-pgen", "SMIB+SVC: the coordinated controller from low to high generation",
          "4", "Figs 4.6-4.8", "the coordinated controller is stable and damped at every level",
          "synergrid.studies.svc_coordination", args=("c4-smib-pgen",), retuning="retuning"),
    Study("c4-tas-svc", "Two-area system with the SVC at bus 101", "4", "Figs 4.10-4.14",
          "coordinated synergetic + SVC beats synergetic without the SVC and the PSS",
          "synergrid.studies.svc_coordination", args=("c4-tas-svc",), retuning="retuning"),
    Study("c5-oc1", "Q-learning supervisor, operating condition 1", "5", "chapter 5 figures",
          "RL-synergetic outperforms fixed synergetic and the PSS",
          "synergrid.studies.rl_supervisor", args=("oc1",), no_retune=_C5),
    Study("c5-oc2-I", "Q-learning supervisor, operating condition 2, scenario I", "5",
          "chapter 5 figures", "RL-synergetic outperforms fixed synergetic and the PSS",
          "synergrid.studies.rl_supervisor", args=("oc2-I",), no_retune=_C5),
    Study("c5-oc2-II", "Q-learning supervisor, operating condition 2, scenario II", "5",
          "Figs 5.12-5.13", "the fixed PSS is unstable; RL-synergetic outperforms fixed "
          "synergetic", "synergrid.studies.rl_supervisor", args=("oc2-II",), no_retune=_C5),
    Study("smallsignal-smib", "Beyond: modes and critical clearing times, SMIB", "beyond",
          "modal and CCT tables", "new result", "synergrid.studies.smallsignal",
          args=("smib",), no_retune=_SS),
    Study("smallsignal-wscc9", "Beyond: modes and critical clearing times, WSCC 9-bus",
          "beyond", "modal and CCT tables", "new result", "synergrid.studies.smallsignal",
          args=("wscc9",), no_retune=_SS),
    Study("smallsignal-kundur", "Beyond: modes and critical clearing times, two-area",
          "beyond", "modal and CCT tables", "new result", "synergrid.studies.smallsignal",
          args=("kundur",), no_retune=_SS),
    Study("robust", "Beyond: the robust adaptive synergetic controller on every system",
          "beyond", "J ratios, failure trajectories, summary.csv",
          "new result: the issue-17 targets (survival, J, CCT, damping)",
          "synergrid.studies.robust",
          no_retune="its constants are tuned once over all systems (synergrid.studies."
                    "robust.tune), never per study"),
    Study("robust-tuning", "Beyond: the two-area synergetic gains tuned on three scenarios at "
          "once", "beyond", "J tables", "new result", "synergrid.studies.beyond",
          args=("robust-tuning",),
          no_retune="it runs its own PSO on every run (robust against single-scenario "
                    "tuning)"),
    Study("sensitivity", "Beyond: J over a grid of alpha and K around the tuned gains",
          "beyond", "heat map", "new result", "synergrid.studies.beyond",
          args=("sensitivity",),
          no_retune="its grid maps J around the seed's gains; retuning would move the "
                    "grid, not the result"),
)


def names() -> list[str]:
    """The study names, in report order."""
    return [s.name for s in STUDIES]


def get(name: str) -> Study:
    """The study called ``name``; a clear error naming the known ones otherwise."""
    for s in STUDIES:
        if s.name == name:
            return s
    raise SynergridError(f"there is no study {name!r}; the studies are {', '.join(names())}")
