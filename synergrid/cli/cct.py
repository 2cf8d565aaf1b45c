"""``synergrid cct CASE --fault ... [--controllers ...] [--horizon] [--tol]``: critical
clearing times by batched bracketing (docs/analysis.md, "Critical clearing time").

Each ``--fault`` is ``FROM-TO[:CIRCUIT]@BUS`` (a fault on that line at BUS, cleared by
tripping the line), ``busN`` (a bus fault removed with nothing switched) or
``busN/FROM-TO[:CIRCUIT]`` (a bus fault cleared by tripping that line); all faults are
searched together, every iteration one batched simulation.
"""

from __future__ import annotations

import argparse
import math

from synergrid.errors import SynergridError


def add_parser(sub: argparse._SubParsersAction) -> None:
    from synergrid.cli.modes import add_common

    p = sub.add_parser("cct", help="critical clearing time of one or more faults",
                       description="Find the longest fault duration each fault allows "
                                   "(batched bracketing).")
    add_common(p)
    p.add_argument("--fault", action="append", required=True, metavar="FAULT",
                   help="FROM-TO[:CIRCUIT]@BUS, busN or busN/FROM-TO[:CIRCUIT]; repeat for "
                        "a contingency list")
    p.add_argument("--tol", type=float, default=1e-3, help="bracket width in s (default 1e-3)")
    p.add_argument("--horizon", type=float, default=5.0,
                   help="simulated time after the fault in s (default 5)")
    p.add_argument("--t-max", type=float, default=1.0,
                   help="longest clearing time tried in s (default 1)")
    p.add_argument("--dt", type=float, help="time step in s (default: 0.01, or less where "
                   "the linearisation has faster modes: 2/|lambda|max for rk4)")
    p.add_argument("--method", choices=("rk4", "heun"), default="rk4")
    p.add_argument("--candidates", type=int, default=16,
                   help="clearing times per fault per batched run (1 = serial bisection)")
    p.add_argument("--angle-limit", type=float, default=180.0,
                   help="rotor-angle distance from the centre of inertia (or the infinite "
                        "bus) that counts as loss of synchronism, degrees (default 180)")
    p.add_argument("--csv", metavar="OUT", help="write the table as CSV")
    p.add_argument("--checkpoint", metavar="FILE", help="save the brackets after every "
                   "batched run; rerun the same command to continue an interrupted search")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from synergrid.analysis.cct import critical_clearing_time
    from synergrid.cli.modes import build_system

    for name in ("tol", "horizon", "t_max", "dt", "angle_limit"):
        value = getattr(args, name)
        if value is not None and not value > 0:
            raise SynergridError(f"--{name.replace('_', '-')} must be > 0")
    system = build_system(args)
    r = critical_clearing_time(system, args.fault, tol=args.tol, t_max=args.t_max,
                               horizon=args.horizon, dt=args.dt, method=args.method,
                               candidates=args.candidates,
                               angle_limit=math.radians(args.angle_limit),
                               checkpoint=args.checkpoint)
    print(f"{r.case}: critical clearing times ({args.controllers}); criterion: {r.criterion}")
    print(f"{r.runs} batched runs of up to {r.candidates} clearing times per fault, "
          f"{r.method} dt = {r.dt:g} s, {r.seconds:.2f} s")
    print(f"{'fault':<22} {'CCT (ms)':>9} {'stable (ms)':>12} {'unstable (ms)':>14}")
    for f in r.faults:
        cct = f"{1e3 * f.cct:.1f}" if math.isfinite(f.t_unstable) else f">={1e3 * f.t_stable:.0f}"
        note = "" if f.monotone else "  (a longer clearing time was stable again)"
        print(f"{f.fault.describe():<22} {cct:>9} {1e3 * f.t_stable:>12.2f} "
              f"{1e3 * f.t_unstable:>14.2f}{note}")
    if args.csv:
        r.to_pandas().to_csv(args.csv, index=False)
        print(f"table written to {args.csv}")
    return 0
