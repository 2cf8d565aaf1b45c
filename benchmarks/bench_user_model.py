"""What a user-registered exciter costs: compile and cache (docs/architecture.md, "A user
model library").

Each run is a fresh interpreter (``python -c``) that builds smib and simulates 3 s of a
fault at 5 ms (RK4), timed from the start of the simulate call (imports excluded), with
the exciter either built in (PST's smpexc, exc_con type 0) or the user model LAGD of
tests/test_user_model.py registered with ``synergrid.devices.register`` (type 100; with
K_D = 0 the same equations).  Each kind runs three times in a row: the first compiles
what the cache lacks, the next two find the engine in numba's cache.  A user kernel is
a first-class function of a fixed signature, so the engine's cached code serves it; only
the user's own cfunc compiles in every process.  Printed: each run's seconds and the
warm user/built-in ratio (target: at most 1.5, i.e. the per-process cfunc compile and
the indirect call are small beside the run; a miss means the engine is not cached).
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SNIPPET = """
import sys, time
sys.path.insert(0, {tests!r})
from synergrid import devices
import test_user_model as m
if {user}:
    devices.register(m.SPEC)
case = m.smib_with(m.CODE if {user} else 0)
t0 = time.perf_counter()
m.fault_run(case)
print(time.perf_counter() - t0)
"""


def run(user: bool) -> float:
    code = SNIPPET.format(tests=str(ROOT / "tests"), user=user)
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def main() -> None:
    t0 = time.perf_counter()
    times = {kind: [run(kind == "user") for _ in range(3)] for kind in ("built-in", "user")}
    for kind, ts in times.items():
        print(f"{kind:9s} " + "  ".join(f"{t:7.2f} s" for t in ts))
    warm = min(times["user"][1:]) / min(times["built-in"][1:])
    print(f"warm user / built-in: {warm:.2f} (target <= 1.5: {'met' if warm <= 1.5 else 'missed'})")
    print(f"first user run (compiles the engine for the user signature once): "
          f"{times['user'][0]:.2f} s; total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
