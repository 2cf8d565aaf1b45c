"""Speed of synergrid against TOPS ("Tiny open power system simulator"), each on its own
two-area Kundur case.

TOPS ships the Kundur system as ``tops.ps_models.k2a`` (sixth-order machines with SEXS
exciters, TGOV1 governors and STAB1 stabilisers on all four machines, 900 MVA base);
synergrid's ``kundur`` is the dissertation's appendix C (two-axis machines, simple
exciters, governors, two PSS).  The models differ, so this is the same *kind* of work,
not identical work: 20 s, fixed step, a three-phase fault at the area-1 load bus from
0.1 s to 0.15 s cleared by tripping one circuit of the tie line towards area 2
(TOPS: bus B7, line L7-8-1; synergrid: bus 3, line 3-101), both with a second-order
predictor-corrector (TOPS ``ModifiedEulerDAE``, synergrid ``method="pst"``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_engine import (T_CLEAR, T_FAULT, final_status, time_synergrid,  # noqa: E402
                          two_area_scenario)
from common import Skip, print_table, require, seconds, timed  # noqa: E402

#: Fault admittance TOPS adds to the faulted bus's diagonal (pu on its 900 MVA base).
Y_FAULT = 1e4


def tops_run(dt: float, t_end: float) -> tuple[float, float, np.ndarray]:
    """Initialise and run TOPS's k2a with the fault; return (init s, run s, angles rad)."""
    dynamic = require("tops.dynamic", extra="bench")
    solvers = require("tops.solvers", extra="bench")
    k2a = require("tops.ps_models.k2a", extra="bench")

    def init() -> Any:
        ps = dynamic.PowerSystemModel(model=k2a.load())
        ps.init_dyn_sim()
        return ps

    t_init, ps = timed(init)
    names = list(ps.buses["name"])
    if "B7" not in names:
        raise Skip("this TOPS version's k2a case has no bus B7")
    fault = int(np.flatnonzero(np.asarray(names) == "B7")[0])
    n_steps = int(round(t_end / dt))

    def run() -> np.ndarray:
        sol = solvers.ModifiedEulerDAE(ps.state_derivatives, ps.solve_algebraic, 0.0,
                                       ps.x0.copy(), t_end, max_step=dt)
        tripped = False
        angles = np.empty((n_steps, len(ps.gen["GEN"].par)))
        for k in range(n_steps):
            t = k * dt
            on = T_FAULT - 1e-9 <= t < T_CLEAR - 1e-9
            ps.y_bus_red_mod[fault, fault] = Y_FAULT if on else 0.0
            if not tripped and t >= T_CLEAR - 1e-9:
                ps.lines["Line"].event(ps, "L7-8-1", "disconnect")
                tripped = True
            sol.step()
            angles[k] = ps.gen["GEN"].angle(sol.x, sol.v)
        return angles

    t_run, angles = timed(run)
    return t_init, t_run, angles


def main(argv: list[str] | None = None) -> int:
    """Time TOPS's k2a run and synergrid's kundur run with the matching fault."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dt", type=float, default=0.01, help="fixed time step in s (default 0.01)")
    p.add_argument("--t-end", type=float, default=20.0, help="simulated time in s (default 20)")
    p.add_argument("--repeat", type=int, default=3, help="synergrid timings: best of N")
    args = p.parse_args(argv)

    from synergrid import cases

    t_init, t_tops, angles = tops_run(args.dt, args.t_end)
    swing = np.degrees(angles - angles[:, :1])
    sg = time_synergrid(cases.load("kundur"), two_area_scenario(args.t_end, args.dt),
                        method="pst", repeat=args.repeat)
    rel = np.degrees(sg.result.relative_angles()[:, 0, :])
    print_table(f"Kundur two-area, each program's own case: {args.t_end:g} s, fixed step "
                f"{args.dt:g} s, fault {T_FAULT:g}-{T_CLEAR:g} s, one tie circuit tripped", [
                    ("TOPS model build + init", seconds(t_init)),
                    ("TOPS run (ModifiedEulerDAE)", seconds(t_tops)),
                    ("TOPS largest relative-angle swing",
                     f"{np.max(np.abs(swing)):.1f} deg"),
                    ("synergrid power flow + build", seconds(sg.build)),
                    ("synergrid first simulate (incl. JIT)", seconds(sg.first)),
                    (f"synergrid simulate (best of {args.repeat})", seconds(sg.run)),
                    ("synergrid largest relative-angle swing",
                     f"{np.max(np.abs(rel)):.1f} deg"),
                    ("synergrid outcome", final_status(sg.result)),
                    ("speed ratio TOPS / synergrid", f"{t_tops / sg.run:.1f}x"),
                ])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
