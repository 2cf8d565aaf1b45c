"""``synergrid reproduce``: run the dissertation's case studies and write the report.

``synergrid reproduce c3-smib c3-9bus`` runs two studies, ``--all`` every study of the
inventory (``--list`` prints it), ``--quick`` the coarser settings that keep every
verdict, ``--resume`` keeps the studies an earlier (interrupted) run completed, and
``--retune`` re-tunes each study's tuned gains with the PSO before its comparison (the
dissertation's budget, 20 particles x 50 iterations; with ``--quick`` 6 x 5), writing
them beside the seed's in ``retuned_gains.csv`` and result.json.  ``--method`` (with
``--rtol`` for radau, ``--dt`` for a step other than each run's own) integrates every run
that takes a study's default integrator with another one; result.json's ``integrator``
records it and every integrator the runs took, and the descriptions name them.  Each
study writes ``<out>/<study>/`` (figures, CSV tables and traces, result.json); the report
(``report.md``, ``report.html``) is then rebuilt from every result.json in ``<out>``.  A
study whose module is not installed, or that fails, is reported in one line and marked
"not run"; the exit status is then 1.
"""

from __future__ import annotations

import argparse
import sys
import time

from synergrid.tuning.objective import METHODS


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("reproduce", help="run the dissertation's case studies and write "
                                         "the report of claims, our numbers and verdicts")
    p.add_argument("studies", nargs="*", metavar="STUDY", help="study names (see --list)")
    p.add_argument("--all", action="store_true", help="every study of the inventory")
    p.add_argument("--quick", action="store_true",
                   help="coarser settings that keep every verdict")
    p.add_argument("--out", default="out/reproduce", help="output folder (default: "
                                                          "out/reproduce)")
    p.add_argument("--resume", action="store_true",
                   help="keep the studies that already ran to the end at these settings")
    p.add_argument("--retune", action="store_true",
                   help="re-run the PSO for the study's tuned gains (synergetic, PSS, SVC "
                        "damping) on its own scenario and J, then compare with them; "
                        "checkpointed, continued by --resume")
    p.add_argument("--method", choices=METHODS,
                   help="integrate every run that takes a study's default integrator "
                        "(the comparisons' objective, the chapter-5 runs, the CCT searches) "
                        "with this one: pst, rk4, heun, or radau (error-controlled; --dt is "
                        "then the spacing of the recorded rows); default: each study's own")
    p.add_argument("--rtol", type=float, metavar="R",
                   help="radau's relative tolerance (default 1e-6; --method radau only)")
    p.add_argument("--dt", type=float, metavar="DT",
                   help="the step of --method (radau: the spacing of the rows); default: "
                        "each run's own for that method")
    p.add_argument("--list", action="store_true", help="print the inventory and exit")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from synergrid.errors import SynergridError
    from synergrid.studies.reproduce import STUDIES, get, reproduce, write_report
    from synergrid.tuning.objective import check_integrator

    if args.list:
        for s in STUDIES:
            print(f"{s.name:<20} chapter {s.chapter:<7} {s.figures:<28} {s.title}")
        return 0
    if args.all and args.studies:
        raise SynergridError("give study names or --all, not both")
    if not args.all and not args.studies:
        raise SynergridError("name the studies to run (see --list) or give --all")
    if args.method is None and (args.rtol is not None or args.dt is not None):
        raise SynergridError("--rtol and --dt go with --method")
    check_integrator(args.method, args.rtol, args.dt)
    chosen = [s.name for s in STUDIES] if args.all else [get(n).name for n in args.studies]
    failed = 0
    for name in chosen:
        started = time.perf_counter()
        try:
            r = reproduce(name, out_dir=args.out, quick=args.quick,
                          progress=not args.no_progress, resume=args.resume,
                          retune=args.retune, method=args.method, rtol=args.rtol,
                          dt=args.dt)
        except SynergridError as exc:                 # StudyUnavailable included
            where = "" if str(exc).startswith(f"study {name} ") else f"{name}: "
            print(f"synergrid reproduce: {where}{exc}", file=sys.stderr)
            failed += 1
            continue
        verdicts = ", ".join(f"{c['id']}: {c['verdict']}" for c in r.claims)
        gains = {"retuned": " [retuned gains]", "ignored": " [--retune ignored: nothing "
                 "tuned]"}.get(r.retuned.get("status"), "")
        ran = "; ".join(u["text"] for u in r.integrator.get("ran", []))
        print(f"{name} ({time.perf_counter() - started:.1f} s){gains}"
              f"{f' [{ran}]' if ran else ''}: {verdicts}")
    md, html = write_report(args.out)
    print(f"report: {md} and {html}")
    return 1 if failed else 0
