"""``synergrid modes CASE [--controllers ...] [--csv OUT] [--plot OUT]``: small-signal modes.

Linearises the case at its operating point (every device and controller, the network
eliminated as the time-domain stage solves it; docs/analysis.md), prints the
electromechanical modes (frequency, damping, kind, dominant states), and optionally
writes every mode as CSV and draws the s-plane (5 % and 10 % damping lines) and a compass
plot of each inter-area mode's speed shape.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from synergrid.cli.caseargs import add_case_arguments, build_options, case_notes, load_case_from
from synergrid.errors import SynergridError

#: --controllers choices: the case as written; its PSS removed; the seed's synergetic
#: controllers (built-in smib, wscc9, kundur) without the PSS.
CONFIGURATIONS = ("case", "exciter", "pss", "synergetic")


def add_common(p: argparse.ArgumentParser) -> None:
    """The case options of every command (:mod:`synergrid.cli.caseargs`) and the control
    options shared with ``synergrid cct``."""
    add_case_arguments(p)
    p.add_argument("--controllers", choices=CONFIGURATIONS, default="case",
                   help="case: as written (default); exciter: without its PSS; pss: with it; "
                        "synergetic: the seed's synergetic controllers instead of the PSS "
                        "(built-in smib, wscc9, kundur)")
    p.add_argument("--model", choices=("classical", "one_axis", "two_axis", "subtransient"),
                   help="machine model of every machine that is not an infinite bus "
                        "(default: the case file's)")


def build_system(args: argparse.Namespace):
    """The System the options describe."""
    from synergrid.dynamics import build
    from synergrid.devices.machines import uniform_models

    case = load_case_from(args)
    for note in case_notes(case):
        print(note)
    controllers = ()
    if args.controllers in ("exciter", "synergetic"):
        case = case.copy()
        case.tables.pop("pss_con", None)
    if args.controllers == "synergetic":
        from synergrid.studies import smallsignal

        if case.name not in smallsignal.CASES:
            raise SynergridError(f"--controllers synergetic: the seed gives gains for "
                                 f"{', '.join(smallsignal.CASES)}, not for {case.name}")
        controllers = next(c.controllers for c in smallsignal.configurations(case.name)
                           if c.controllers)
    models = uniform_models(case, args.model) if args.model else None
    return build(case, models=models, controllers=controllers,
                 pst_compat=getattr(args, "pst_compat", False), **build_options(case, args))


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("modes", help="eigenvalues, damping and mode shapes of a case",
                       description="Linearise a case at its operating point and print its "
                                   "electromechanical modes.")
    add_common(p)
    p.add_argument("--csv", metavar="OUT", help="write every mode (eigenvalue, frequency, "
                   "damping, kind, dominant states; all of them, least damped first, "
                   "with or without --all) as CSV")
    p.add_argument("--plot", metavar="OUT.png", help="s-plane figure (.png or .svg); the "
                   "compass plot goes beside it as OUT_compass.png")
    p.add_argument("--all", action="store_true", help="print every mode, not only the "
                   "electromechanical ones")
    p.add_argument("--pst-compat", action="store_true", help="PST's model formulation (as "
                   "PST's svm_mgen linearises it; docs/models.md)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import time

    from synergrid.analysis.modal import modes

    if args.plot and Path(args.plot).suffix.lower() not in (".png", ".svg"):
        raise SynergridError(f"--plot {args.plot}: the file must end in .png or .svg")
    started = time.perf_counter()
    system = build_system(args)
    result = modes(system)
    wall = time.perf_counter() - started
    shown = result.sorted("damping") if args.all else result.electromechanical()
    print(f"{system.case.name}: {len(result)} states, {len(result.electromechanical())} "
          f"electromechanical modes (operating-point residual {result.model.residual:.1e}); "
          f"{wall:.2f} s")
    print(f"{'#':>3} {'real (1/s)':>11} {'imag (rad/s)':>12} {'f (Hz)':>8} {'damping':>8}  "
          f"{'kind':<10} dominant states")
    for k in range(len(shown)):
        lam = shown.eigenvalues[k]
        dom = ", ".join(f"{s} {p:.2f}" for s, p in shown.dominant_states(k, n=3))
        print(f"{k + 1:>3} {lam.real:>11.4f} {lam.imag:>12.4f} {shown.frequency[k]:>8.4f} "
              f"{100 * shown.damping[k]:>7.2f}%  {shown.kind[k]:<10} {dom}")
    if args.csv:
        import pandas as pd  # noqa: F401  (to_pandas needs it)

        from synergrid.studies.smallsignal import write_modes_csv

        write_modes_csv(result, Path(args.csv), label=args.controllers, every=True)
        print(f"modes written to {args.csv}")
    if args.plot:
        from synergrid.studies.figures import save_figure
        from synergrid.studies.smallsignal import compass_figure, splane_figure

        plot = Path(args.plot)
        save_figure(splane_figure({args.controllers: result}, f"{system.case.name}: "
                                  "eigenvalues"), plot)
        compass = plot.with_name(f"{plot.stem}_compass{plot.suffix}")
        labels = dict(zip(system.case.mac_con.number.astype(int).tolist(),
                          system.case.machine_labels()))
        save_figure(compass_figure({args.controllers: result}, f"{system.case.name}: speed "
                                   "mode shapes", labels), compass)
        print(f"figures written to {plot} and {compass}")
    return 0
