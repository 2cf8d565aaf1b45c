"""Small-signal modes and critical clearing times of the dissertation's systems (new results).

For SMIB (chapter 3's, with appendix A's SVC at bus 2, as the demo runs it), WSCC 9-bus
and the two-area system, each with the exciter only, the case's PSS, and the adaptive
synergetic controllers at the seed's gains (docs/theory.md §9.2), this study computes

- the electromechanical modes of the linearised closed loop (synergrid.analysis.modal:
  the controller's adaptation states included), and
- the critical clearing time of the case's main fault (synergrid.analysis.cct), the
  fault of the dissertation's scenario at the same place, cleared by tripping the line.

The dissertation reports neither, so every claim is a "new result".  Machines are the
one-axis model, as in the demo (synergrid.studies.demo).  The integration step of each
CCT search is set from the linearisation, not tuned (:func:`synergrid.analysis.cct.
automatic_step`: RK4 is stable on the negative real axis up to h |lambda| = 2.785, and
the step is the smaller of 0.01 s and 2/|lambda|_max).

:func:`run` writes per case a modes table, a CCT table, an s-plane figure and a compass
figure of the inter-area (else least-damped) mode's speed shape per configuration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from synergrid._io import write_csv
from synergrid.analysis.cct import MAX_DT, parse_fault
from synergrid.devices.machines import uniform_models
from synergrid.errors import SynergridError
from synergrid.studies import describe as D
from synergrid.studies.smib_wscc9 import WSCC9_GAINS
from synergrid.studies.figures import save_both
from synergrid.studies.reproduce.result import StudyResult

#: The main fault of each case (the dissertation's scenario, docs/scenarios.md), cleared
#: by tripping the faulted line.
MAIN_FAULT = {"smib": "2-3@2", "wscc9": "6-9@6", "kundur": "3-101@3"}
#: The fault duration the dissertation's own scenario applies (s), for context.
SCENARIO_DURATION = {"smib": 0.07, "wscc9": 0.02, "kundur": 0.09}
CASES = tuple(MAIN_FAULT)
#: CCT search settings: full and quick (report drafts, tests).
FULL = {"tol": 1e-3, "horizon": 5.0, "t_max": 1.0}
QUICK = {"tol": 1e-2, "horizon": 5.0, "t_max": 0.6}
#: The integrator of the CCT searches (at analysis.cct.automatic_step's step).
CCT_METHOD = "rk4"
#: Damping lines of the s-plane figure.
DAMPING_LINES = (0.05, 0.10)


@dataclass
class Configuration:
    """One control configuration of a case: its label, controllers, whether the case's PSS
    is in, and (after :func:`run`) its modal result and CCT."""

    label: str
    controllers: tuple
    with_pss: bool
    modal: object = None
    cct: object = None
    dt: float = float("nan")
    saturation: dict = field(default_factory=dict)


@dataclass
class SmallSignalResult(StudyResult):
    """The studies' result (claims, figures, tables, description) with every analysed
    configuration by case (``configurations``; in memory, not in ``result.json``)."""

    configurations: dict[str, list[Configuration]] = field(default_factory=dict)


def configurations(case: str) -> list[Configuration]:
    """Exciter only, PSS and synergetic for ``case`` (the demo's for smib and kundur)."""
    from synergrid.control import SynergeticExciterController
    from synergrid.studies import demo

    if case == "kundur":
        runs = demo.kundur_configurations()[:3]
    elif case == "smib":
        runs = demo.smib_configurations()
    elif case == "wscc9":
        syn = tuple(SynergeticExciterController(machine=m, variant="A", output="B", **g)
                    for m, g in WSCC9_GAINS.items())
        return [Configuration("exciter only", (), False), Configuration("PSS", (), True),
                Configuration("synergetic", syn, False)]
    else:
        raise SynergridError(f"smallsignal: unknown case {case!r}; one of {', '.join(CASES)}")
    return [Configuration(r.label, r.controllers, r.with_pss) for r in runs]


def load(case: str):
    """The case as the study runs it (smib: with appendix A's SVC, as the demo)."""
    from synergrid import cases
    from synergrid.studies.demo import smib_case

    return smib_case() if case == "smib" else cases.load(case)


def describe(case: str, quick: bool = False) -> D.Description:
    """What the study analyses for ``case`` (or "all"): the case, its operating point and
    main fault, and the configurations."""
    names = _names(case)
    settings = QUICK if quick else FULL
    faults = "; ".join(
        f"{name}: the linearisation at the operating point, and the critical clearing time "
        f"of the fault {parse_fault(MAIN_FAULT[name]).describe()} (line tripped), searched "
        f"to {1e3 * settings['tol']:g} ms up to {settings['t_max']:g} s, each run "
        f"{settings['horizon']:g} s, {_step_text()}" for name in names)
    return D.Description(
        D.system([load(n) for n in names], ("one_axis",)), faults,
        "; ".join(D.configurations((c.label, _case_run(n, c), c.controllers)
                                   for c in configurations(n)) for n in names))


def cct_integrator():
    """The integrator of the CCT searches: :data:`CCT_METHOD` at the automatic step
    (dt None), or the one ``reproduce --method`` imposes
    (:func:`synergrid.tuning.objective.chosen`; radau with rows :data:`MAX_DT` apart)."""
    from synergrid.tuning.objective import chosen

    return chosen(CCT_METHOD, None, rows=MAX_DT)


def _step_text() -> str:
    run = cct_integrator()
    if run.method != "radau" and run.dt is None:
        return (f"{run.method} at the step analysis.cct.automatic_step takes from the fastest "
                f"mode of the configuration (at most {MAX_DT:g} s; dt_s of its CCT claim)")
    return run.describe()


def _names(case: str) -> tuple:
    names = CASES if case == "all" else (case,)
    for name in names:
        if name not in CASES:
            raise SynergridError(f"smallsignal: unknown case {name!r}; one of "
                                 f"{', '.join(CASES)} or all")
    return names


def _case_run(name: str, cfg: Configuration):
    """The case a configuration runs on: without ``pss_con`` unless it keeps the PSS."""
    case = load(name)
    if not cfg.with_pss:
        case = case.copy()
        case.tables.pop("pss_con", None)
    return case


def run(case: str, *, out_dir: Path, quick: bool = False,
        progress: bool = True) -> SmallSignalResult:
    """Modes and CCT of ``case`` ("smib", "wscc9", "kundur" or "all") per configuration;
    tables and figures into ``out_dir``."""
    from tqdm import tqdm

    names = _names(case)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result = SmallSignalResult(f"smallsignal {case}", **describe(case, quick)._asdict())
    settings = QUICK if quick else FULL
    for name in names:
        runs = configurations(name)
        for cfg in tqdm(runs, desc=f"smallsignal {name}", disable=not progress, leave=False):
            analyse(name, cfg, settings)
        result.configurations[name] = runs
        result.tables += [_modes_table(name, runs, out / f"{name}_modes.csv"),
                          _cct_table(name, runs, out / f"{name}_cct.csv")]
        result.figures += save_both(splane_figure({c.label: c.modal for c in runs},
                                                  f"{name}: eigenvalues"), out / f"{name}_splane")
        result.figures += save_both(compass_figure({c.label: c.modal for c in runs},
                                                   f"{name}: speed mode shapes"),
                                    out / f"{name}_compass")
        result.claims += _claims(name, runs, settings)
    return result


def analyse(name: str, cfg: Configuration, settings: dict) -> None:
    """Linearise and search the CCT of one configuration (in place)."""
    from synergrid.analysis.cct import critical_clearing_time
    from synergrid.analysis.modal import modes
    from synergrid.dynamics import build

    case = _case_run(name, cfg)
    models = uniform_models(case, "one_axis")
    system = build(case, models=models, controllers=cfg.controllers)
    cfg.modal = modes(system)
    run = cct_integrator()
    cfg.cct = critical_clearing_time(system, [MAIN_FAULT[name]], progress=False,
                                     method=run.method, dt=run.dt, rtol=run.rtol, **settings)
    cfg.dt = cfg.cct.dt
    cfg.saturation = field_saturation(system, cfg.cct, cfg.dt)


def field_saturation(system, cct, dt: float) -> dict[int, float]:
    """Per machine with an exciter: the share of the first second after clearing at the
    first unstable candidate (else at t_stable) that its field voltage sits at the
    exciter's lower limit V_R,min -- the mechanism that shortens a CCT when a controller
    drives the field negative after the fault."""
    from synergrid.devices import exciters
    from synergrid.simulate import simulate
    from synergrid.simulate.scenario import Scenario

    f = cct.faults[0]
    t_clear = f.t_unstable if math.isfinite(f.t_unstable) else f.t_stable
    sc = Scenario(t_end=min(cct.horizon, t_clear + 1.0), dt=dt, events=f.fault.events(t_clear))
    r = simulate(system, sc, method=cct.method, rtol=cct.rtol, progress=False)
    after = r.t >= t_clear
    out = {}
    for k, i in enumerate(system.exc_mac):
        efd = r.Efd[after, 0, i]
        low = system.exc_p[0, k, exciters.VRMIN]
        out[int(system.machine_numbers[i])] = float(np.mean(efd <= low + 1e-6)) \
            if np.isfinite(efd).any() else float("nan")
    return out


def _least_damped(modal):
    em = modal.electromechanical()
    return em if len(em) else modal.subset(modal.eigenvalues.imag > 0).sorted("damping")


def _claims(name: str, runs: list[Configuration], settings: dict) -> list[dict]:
    claims = []
    for cfg in runs:
        em = _least_damped(cfg.modal)
        key = f"{name}-{cfg.label.split(' (')[0].replace(' ', '-').replace(',', '')}"
        lam = em.eigenvalues[0]
        claims.append({
            "id": f"{key}-mode", "claim": f"{name}, {cfg.label}: least-damped "
            "electromechanical mode of the linearised closed loop",
            "dissertation": None,
            "ours": f"{em.frequency[0]:.3f} Hz, damping {100 * em.damping[0]:.2f} % "
                    f"({em.kind[0]})",
            "verdict": "new result",
            "reason": "the dissertation reports no eigen-analysis; " +
                      ("unstable: a positive real part" if lam.real > 0 else
                       "stable at the operating point"),
            "readings": {"eigenvalue_real": float(lam.real), "eigenvalue_imag": float(lam.imag),
                         "frequency_Hz": float(em.frequency[0]), "damping": float(em.damping[0]),
                         "kind": em.kind[0], "dominant": em.dominant_states(0)}})
        f = cfg.cct.faults[0]
        survives = f.t_stable >= SCENARIO_DURATION[name]
        low = {m: v for m, v in cfg.saturation.items() if v >= 0.5}
        why = "" if not low else (
            "; at the first unstable clearing time the field voltage of machine(s) "
            + ", ".join(f"{m} ({100 * v:.0f} %)" for m, v in low.items())
            + " sits at the exciter's lower limit for that share of the first second after "
            "clearing: the control drives that field to its negative ceiling")
        claims.append({
            "id": f"{key}-cct", "claim": f"{name}, {cfg.label}: critical clearing time of the "
            f"fault {MAIN_FAULT[name]} (line tripped)",
            "dissertation": None,
            "ours": (f"{1e3 * f.cct:.1f} ms" if math.isfinite(f.t_unstable)
                     else f">= {1e3 * f.t_stable:.0f} ms"),
            "verdict": "new result",
            "reason": (f"bracket [{1e3 * f.t_stable:.1f}, {1e3 * f.t_unstable:.1f}] ms, "
                       f"{cfg.cct.criterion}; the dissertation's scenario clears after "
                       f"{1e3 * SCENARIO_DURATION[name]:.0f} ms, which "
                       + ("is within" if survives else "exceeds") + " this CCT" + why),
            "readings": {"t_stable_s": f.t_stable, "t_unstable_s": f.t_unstable,
                         "tol_s": settings["tol"], "horizon_s": settings["horizon"],
                         "share_at_lower_field_limit": cfg.saturation,
                         "dt_s": cfg.dt, "method": cfg.cct.method,
                         "monotone": f.monotone}})
    return claims


# --------------------------------------------------------------------------- tables

def modes_rows(modal, label: str = "", every: bool = False) -> list[list]:
    """The electromechanical modes (``every``: all modes, least damped first) as table
    rows (see :data:`MODES_HEADER`)."""
    em = modal.sorted("damping") if every else modal.electromechanical()
    return [[label, float(em.eigenvalues[k].real), float(em.eigenvalues[k].imag),
             float(em.frequency[k]), float(em.damping[k]), em.kind[k],
             "; ".join(f"{s} {p:.2f}" for s, p in em.dominant_states(k))]
            for k in range(len(em))]


MODES_HEADER = ["configuration", "real_1_per_s", "imag_rad_per_s", "frequency_Hz",
                "damping_ratio", "kind", "dominant_states"]


def write_modes_csv(modal, path: Path, label: str = "", every: bool = False) -> Path:
    return write_csv(path, modes_rows(modal, label, every), MODES_HEADER)


def _modes_table(name: str, runs: list[Configuration], path: Path) -> Path:
    return write_csv(path, [r for c in runs for r in modes_rows(c.modal, c.label)],
                     MODES_HEADER)


def _cct_table(name: str, runs: list[Configuration], path: Path) -> Path:
    rows = []
    for c in runs:
        for f in c.cct.faults:
            rows.append([c.label, f.fault.describe(), f.t_stable, f.t_unstable,
                         c.cct.criterion, c.cct.horizon, c.dt, c.cct.method, c.cct.runs,
                         f.monotone])
    return write_csv(path, rows, ["configuration", "fault", "t_stable_s", "t_unstable_s",
                                  "criterion", "horizon_s", "dt_s", "method", "batched_runs",
                                  "monotone"])


def splane_figure(results: dict, title: str, max_real: float | None = None):
    """Eigenvalues near the imaginary axis (one marker per configuration) with the 5 % and
    10 % damping lines.  ``max_real``: how far left to show (default: three times the
    furthest-left electromechanical mode, at least 5 1/s)."""
    from synergrid.studies.figures import new_figure

    fig = new_figure(1, title, height=4.5, width=7.5)
    ax = fig.axes[0]
    markers = "ox+^sv"
    ems = [m.electromechanical() for m in results.values()]
    left = max_real or max(5.0, 3 * max((-e.eigenvalues.real.min() for e in ems if len(e)),
                                        default=1.0))
    top = 1.2 * max((e.eigenvalues.imag.max() for e in ems if len(e)), default=10.0)
    for (label, m), mk in zip(results.items(), markers):
        lam = m.eigenvalues
        show = (lam.real >= -left) & (lam.imag >= 0)
        ax.plot(lam.real[show], lam.imag[show], mk, label=label, markersize=6, fillstyle="none")
    w = np.linspace(0, top, 2)
    for z in DAMPING_LINES:
        ax.plot(-z * w / math.sqrt(1 - z * z), w, "k--" if z == 0.05 else "k:", linewidth=0.8,
                label=f"damping {100 * z:.0f} %")
    ax.axvline(0.0, color="k", linewidth=0.6)
    ax.set_xlim(-left, max(0.5, 0.1 * left))
    ax.set_ylim(0, top)
    ax.set_xlabel("real part (1/s)")
    ax.set_ylabel("imaginary part (rad/s)")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    return fig


def compass_figure(results: dict, title: str, labels: dict | None = None):
    """Speed mode shape of each configuration's inter-area modes (else its least-damped
    electromechanical mode): one arrow per machine, magnitude relative to the largest,
    named by ``labels`` (machine number -> text; default the number)."""
    from synergrid.studies.figures import new_figure

    panels = []
    for label, m in results.items():
        em = _least_damped(m)
        inter = [k for k in range(len(em)) if em.kind[k] == "inter-area"] or [0]
        panels += [(label, em, k) for k in inter if len(em)]
    fig = new_figure(1, title, cols=max(1, len(panels)), height=3.6,
                     width=3.4 * max(1, len(panels)))
    for ax in list(fig.axes):
        ax.remove()
    for j, (label, em, k) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), j + 1, projection="polar")
        for n, s in zip(em.machine_numbers, em.shape[:, k]):
            if abs(s) < 1e-3:
                continue
            ax.annotate("", xy=(np.angle(s), abs(s)), xytext=(0, 0),
                        arrowprops={"arrowstyle": "->", "linewidth": 1.2})
            ax.text(np.angle(s), abs(s) * 1.08, (labels or {}).get(int(n), str(n)),
                    fontsize="small")
        ax.set_ylim(0, 1.15)
        ax.set_title(f"{label}\n{em.frequency[k]:.3f} Hz, {100 * em.damping[k]:.1f} %, "
                     f"{em.kind[k]}", fontsize="small")
    return fig
