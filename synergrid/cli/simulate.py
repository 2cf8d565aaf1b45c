"""``synergrid simulate CASE_OR_FILE [--scenario FILE] ...``: run a transient simulation.

The scenario is, in order of precedence: the ``--scenario`` TOML file; the ``sw_con``
matrix of a PST case file; a flat run (no disturbance) of ``--t-end`` seconds.  The run
prints a short summary; ``--csv`` writes the trajectories in the column layout of PST's
reference files and ``--plot`` draws them.  The exit status is 0 when the run completed,
3 (:data:`EXIT_LOST_SYNCHRONISM`) when it lost synchronism and 4 (:data:`EXIT_DIVERGED`)
when it diverged (the trajectories up to that time are still written); 2 is bad input.
The case options are those of every command (:mod:`synergrid.cli.caseargs`).
``--gains FILE`` (what ``synergrid tune`` writes) runs the tuned configuration: its
controllers with the tuned gains (:func:`synergrid.tuning.devices.controllers_from_gains`)
and its machine model.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from synergrid.cli.caseargs import add_case_arguments, build_options, case_notes, load_case_from
from synergrid.errors import SynergridError

#: Exit status of a run in which a batch element lost synchronism (a rotor angle left the
#: reference by more than the limit), and of one in which an element diverged (non-finite
#: states, or a network solution that failed); 2 is bad input (synergrid.cli).
EXIT_LOST_SYNCHRONISM = 3
EXIT_DIVERGED = 4
#: End time of a flat run when neither a scenario nor --t-end gives one (s).
DEFAULT_T_END = 10.0
#: Machine models --model can name.
MODELS = ("classical", "one_axis", "two_axis", "subtransient")


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate", help="run a transient simulation of a case",
        description="Simulate a case under a scenario (a TOML file, the PST file's own sw_con, "
                    "or a flat run) and print a summary.")
    add_case_arguments(p)
    p.add_argument("--scenario", metavar="FILE",
                   help="scenario TOML file, or a shipped scenario's name such as kundur "
                        "(docs/scenarios.md); default: the file's sw_con, "
                        "else a flat run")
    p.add_argument("--t-end", type=float, metavar="T",
                   help=f"end time in s (cuts or extends the scenario; flat run default "
                        f"{DEFAULT_T_END:g})")
    p.add_argument("--dt", type=float, metavar="DT",
                   help="time step in s, everywhere (replaces the scenario's step schedule)")
    p.add_argument("--method", choices=("pst", "rk4", "heun", "radau"), default="pst",
                   help="integrator: PST's Euler predictor / trapezoidal corrector (default), "
                        "classical Runge-Kutta 4, Heun, or radau (Radau IIA of order 5 with "
                        "error control: steps of its own, --dt is then the spacing of the "
                        "recorded rows)")
    p.add_argument("--rtol", type=float, metavar="R",
                   help="radau's relative tolerance (default 1e-6; the absolute one is "
                        "1e-2 R)")
    p.add_argument("--pst-compat", action="store_true",
                   help="reproduce PST's modelling quirks (e.g. the unlimited field voltage "
                        "of smpexc with TA = TB = 0)")
    p.add_argument("--gains", metavar="FILE",
                   help="gains file written by 'synergrid tune' (gains.toml/.json): attach its "
                        "controllers with the tuned gains")
    p.add_argument("--model", choices=MODELS,
                   help="model of every machine that is not classical (default: the gains "
                        "file's, else the case file's)")
    p.add_argument("--csv", metavar="OUT", help="write the trajectories as CSV "
                   "(t, delta_<n>, omega_<n>, Efd_<n>, vex_<n>, Vt_<n>, Pe_<n>, Qe_<n>)")
    p.add_argument("--plot", metavar="OUT.png", help="draw angles, speeds, voltages and power "
                   "(.png or .svg)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.plot:
        _check_plot_target(args.plot)
    if args.rtol is not None and args.method != "radau":
        raise SynergridError(f"--rtol is an option of --method radau, not of {args.method}")
    case = load_case_from(args)
    for note in case_notes(case):
        print(note)
    scenario = choose_scenario(case, args)      # checks --t-end, --dt and --rtol

    from synergrid.dynamics import build
    from synergrid.simulate import simulate

    controllers, params, model, bare = tuned_configuration(case, args.gains) if args.gains \
        else ((), None, None, False)
    if bare and case.has("pss_con"):
        case = case.copy()
        del case.tables["pss_con"]
    model = args.model or model
    print(scenario.describe())
    try:
        system = build(case, pst_compat=bool(args.pst_compat), params=params,
                       controllers=controllers, models=machine_models(case, model),
                       **build_options(case, args))
    except SynergridError as exc:
        if not args.gains:
            raise
        raise SynergridError(f"with the gains of {_name_file(args.gains, exc)}") from None
    tolerances = {} if args.rtol is None else {"rtol": args.rtol, "atol": 1e-2 * args.rtol}
    result = simulate(system, scenario, method=args.method, **tolerances)
    if controllers:
        print(f"controllers from {args.gains}: "
              + ", ".join(c.describe() for c in controllers))
    compat = ", PST-compatible models" if args.pst_compat else ""
    print(f"{case.name}, method {args.method}{compat}")
    print(result.summary())
    status = exit_status(result, system)
    if args.csv:
        result.to_csv(args.csv)
        print(f"trajectories written to {args.csv}")
    if args.plot:
        from synergrid.plots import plot_result

        try:
            plot_result(result, args.plot, title=scenario.name or case.name,
                        labels=case.machine_labels())
        except OSError as exc:
            raise SynergridError(f"cannot write {args.plot}: {exc.strerror or exc}") from None
        print(f"figure written to {args.plot}")
    return status


def exit_status(result, system) -> int:
    """The exit status of a run (module docstring): 0 when every batch element completed,
    EXIT_LOST_SYNCHRONISM or EXIT_DIVERGED (the worse one) otherwise, with one line on
    stderr per stopped element saying what may help."""
    code = 0
    for b, status in enumerate(result.status):
        if status.ok:
            continue
        if status.kind == "lost_synchronism":
            code = max(code, EXIT_LOST_SYNCHRONISM)
            print(f"synergrid simulate: [{b}] {status} (exit status "
                  f"{EXIT_LOST_SYNCHRONISM})", file=sys.stderr)
            continue
        code = EXIT_DIVERGED
        rl = system.retained_loads
        if "network solution" in status.detail and (rl.SP != 0).any() | (rl.SI != 0).any():
            hint = "--loads impedance (every load constant impedance) may help"
        else:
            hint = "a smaller --dt or --method rk4 may help"
        print(f"synergrid simulate: [{b}] {status}; {hint} (exit status {EXIT_DIVERGED})",
              file=sys.stderr)
    return code


def tuned_configuration(case, path: str):
    """(controllers, params, model, bare) of a gains file written by ``synergrid tune``;
    ``bare``: run the case without its ``pss_con`` (its rows are among the controllers, or
    the tuning ran without them)."""
    from synergrid.control import LeadLagPSS
    from synergrid.tuning.devices import controllers_from_gains
    from synergrid.tuning.objective import _read_mapping, load_gains

    meta = _read_mapping(path).get("tuning", {})
    params = load_gains(path, case)
    try:
        controllers, rest = controllers_from_gains(
            {k: float(v[0]) if v.ndim == 1 else v for k, v in params.items()}, meta, case)
    except SynergridError as exc:
        raise SynergridError(_name_file(path, exc)) from None
    rest = {k: params[k] for k in rest}
    bare = bool(meta.get("without_pss")) or any(isinstance(c, LeadLagPSS) for c in controllers)
    return controllers, rest or None, meta.get("model") or None, bare


def _name_file(path: str, exc: Exception) -> str:
    """``exc``'s message, led by ``path`` unless it names it already."""
    text = str(exc)
    return text if str(path) in text else f"{path}: {text}"


def machine_models(case, model: str | None) -> dict[int, str] | None:
    """``build(models=...)``: every machine that is not classical as ``model`` (None: the
    case file's models)."""
    from synergrid.devices.machines import uniform_models

    return None if model is None else uniform_models(case, model)


def check_times(args: argparse.Namespace) -> None:
    """--t-end, --dt and --rtol, when given, must be > 0 (an error naming the option)."""
    for name in ("t_end", "dt", "rtol"):
        value = getattr(args, name, None)
        if value is not None and not value > 0:
            raise SynergridError(f"--{name.replace('_', '-')} must be > 0, got {value:g}")


def choose_scenario(case, args: argparse.Namespace):
    """The Scenario the options ask for (see the module docstring), checked against ``case``."""
    from synergrid.simulate.scenario import (
        Scenario,
        load_scenario,
        scenario_from_sw_con,
    )

    check_times(args)
    if args.scenario:
        scenario = load_scenario(args.scenario)
    elif Path(args.case).is_file() and case.has("sw_con"):
        scenario = scenario_from_sw_con(case)
    else:
        scenario = Scenario(t_end=args.t_end or DEFAULT_T_END, dt=args.dt or 0.01,
                            name=f"{case.name}: flat run, no disturbance")
    if args.t_end is not None:
        scenario = scenario.until(args.t_end)
    if args.dt is not None:
        scenario = scenario.with_dt(args.dt)
    return scenario.validate(case)


def _check_plot_target(path: str) -> None:
    from synergrid.plots import FORMATS

    if Path(path).suffix.lower() not in FORMATS:
        raise SynergridError(f"--plot {path}: the file must end in {' or '.join(FORMATS)}")
