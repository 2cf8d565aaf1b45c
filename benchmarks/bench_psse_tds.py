"""Time domain of ANDES's NPCC case (140 buses, 48 machines): synergrid against ANDES.

Both programs read npcc.raw with the machine and governor records of npcc_full.dyr that
both run with the same equations (21 GENCLS, 27 GENROU, the 27 TGOV1 on GENROU machines;
the IEEEX1 exciters, which the engine does not have yet, are left out, so field voltages
are constant), apply
the same event (a fault of x_f = 1e-4 pu at bus FAULT_BUS at 1 s, cleared at T_CLEAR by
tripping the first circuit of FAULT_LINE; cleared at 1.1 s the case loses synchronism
without its exciters) and integrate 20 s at the fixed step DT:
ANDES by its implicit trapezoidal rule, synergrid by RK4 (the compiled engine, warm;
loads constant impedance, ANDES's default, and torque="power", ANDES's convention).
Printed: wall times, their ratio beside the target (>= 100x), and the largest relative
rotor-angle and speed differences over the run.
"""

from __future__ import annotations

import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from common import best_of, print_table, require, seconds, verdict  # noqa: E402

from synergrid.case import load_case  # noqa: E402
from synergrid.dynamics import build  # noqa: E402
from synergrid.network.powerflow import powerflow  # noqa: E402
from synergrid.simulate import simulate  # noqa: E402
from synergrid.simulate.scenario import Event, Scenario  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "psse"
KEEP = ("'GENCLS'", "'GENROU'", "'TGOV1'")
FAULT_BUS, FAULT_LINE, T_CLEAR, DT, T_END, XF = 2, (2, 33), 1.05, 0.005, 20.0, 1e-4
TARGET = 100.0


def same_models_dyr(out: Path) -> None:
    """The records of npcc_full.dyr whose models both programs run, unchanged (a TGOV1 on
    a GENCLS machine is left out: the engine's classical machine takes no governor)."""
    records = [r.split() for r in (DATA / "npcc_full.dyr").read_text().split("/")]
    records = [r for r in records if len(r) > 2 and r[1] in KEEP]
    classical = {(r[0], r[2]) for r in records if r[1] == "'GENCLS'"}
    out.write_text("".join(" ".join(r) + " /\n" for r in records
                           if r[1] != "'TGOV1'" or (r[0], r[2]) not in classical))


def run_andes(andes, dyr: Path):
    ss = andes.load(str(DATA / "npcc.raw"), addfile=str(dyr), default_config=True,
                    no_output=True, setup=False)
    idx = next(i for i, b1, b2 in zip(ss.Line.idx.v, ss.Line.bus1.v, ss.Line.bus2.v)
               if {b1, b2} == set(FAULT_LINE))
    ss.add("Fault", {"bus": FAULT_BUS, "tf": 1.0, "tc": T_CLEAR, "xf": XF, "rf": 0.0})
    ss.add("Toggle", {"model": "Line", "dev": idx, "t": T_CLEAR})
    ss.setup()
    ss.PFlow.config.tol = 1e-12
    ss.PFlow.run()
    cfg = ss.TDS.config
    cfg.tf, cfg.tstep, cfg.fixt, cfg.shrinkt, cfg.no_tqdm = T_END, DT, 1, 0, 1
    return ss


def main() -> int:
    andes = require("andes")
    andes.config_logger(40)
    with tempfile.TemporaryDirectory() as tmp:
        dyr = Path(tmp) / "npcc_same.dyr"
        same_models_dyr(dyr)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            case = load_case(DATA / "npcc.raw", dyr=dyr)
        case.tables["line"][:, 2:4] += 1e-8           # ANDES's branch regularisation
        op = powerflow(case, enforce_q_limits=False, tol=1e-10)
        system = build(case, op, ignore=("load_con",), torque="power")
        scenario = Scenario(t_end=T_END, dt=DT, events=(
            Event(t=1.0, kind="fault", bus=FAULT_BUS, impedance=XF * 1j),
            Event(t=T_CLEAR, kind="clear_fault", bus=FAULT_BUS),
            Event(t=T_CLEAR, kind="trip_line", line=(*FAULT_LINE, 1))))
        simulate(system, scenario.until(0.05), method="rk4", progress=False)   # compile
        t_ours, r = best_of(lambda: simulate(system, scenario, method="rk4", progress=False), 3)
        ss = run_andes(andes, dyr)
        t_andes, _ = best_of(ss.TDS.run, 1)
    t = np.asarray(r.t)
    ts = np.asarray(ss.dae.ts.t)
    keep = np.r_[np.diff(ts) > 0, True]
    # ANDES's machines by (bus, n-th at that bus), both programs keeping the DYR order
    slots, seen = {}, {}
    for gen in (ss.GENCLS, ss.GENROU):
        for k, b in enumerate(gen.bus.v):
            n = seen[int(b)] = seen.get(int(b), -1) + 1
            slots[int(b), n] = (gen.delta.a[k], gen.omega.a[k])
    buses = case.mac_con.bus.astype(int)
    ours = [(int(b), int(np.sum(buses[:i] == b))) for i, b in enumerate(buses)]
    x = ss.dae.ts.x[keep]
    ang = np.column_stack([np.interp(t, ts[keep], x[:, slots[key][0]]) for key in ours])
    spd = np.column_stack([np.interp(t, ts[keep], x[:, slots[key][1]]) for key in ours])
    d = r.delta[:, 0]
    dang = np.degrees(np.abs((d - d[:, :1]) - (ang - ang[:, :1]))).max()
    dspd = np.abs(r.omega[:, 0] - spd).max()
    ratio = t_andes / t_ours
    rows = [("synergrid (RK4, compiled, warm)", seconds(t_ours)),
            ("ANDES (implicit trapezoidal)", seconds(t_andes)),
            ("ratio", f"{ratio:.0f}x (target >= {TARGET:.0f}x: "
                      f"{verdict(ratio, TARGET, 'higher')})"),
            ("max relative angle difference", f"{dang:.3f} deg (issue 10: <= 0.5 deg)"),
            ("max speed difference", f"{dspd:.1e} pu (issue 10: <= 1e-4 pu)")]
    print_table(f"NPCC time domain, {len(buses)} machines, {T_END:g} s at {DT * 1e3:g} ms, "
                f"synergrid vs ANDES {andes.__version__}", rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
