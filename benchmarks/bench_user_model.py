"""What a user-registered exciter costs: compile and cache (docs/architecture.md, "A user
model library").

Each run is a fresh interpreter (``python -c``) that builds smib and simulates 3 s of a
fault at 5 ms (RK4), timed after the imports (registering, compiling the user's cfunc,
building, loading the cached engine and the run), with
the exciter either built in (PST's smpexc, exc_con type 0) or the user model LAGD of
tests/test_user_model.py registered with ``synergrid.devices.register`` (type 100; with
K_D = 0 the same equations).  Each kind runs three times in a row: the first compiles
what the cache lacks, the next two find the engine in numba's cache.  A user kernel is
a first-class function of a fixed signature, so the engine's cached code serves it, and
the user's cfunc is cached by its own file.  Printed: each process's seconds to register
and to build, load and run, and the warm ratio of the latter (a fresh compile of the
engine would take tens of seconds; the first use of LLVM, about a second, falls in the
registration for the user model and in the run for the built-in one).  No target: the
issue asks for the cost to be measured and documented (docs/architecture.md).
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
t0 = time.perf_counter()
if {user}:
    devices.register(m.SPEC)
t1 = time.perf_counter()
case = m.smib_with(m.CODE if {user} else 0)
m.fault_run(case)
print(t1 - t0, time.perf_counter() - t1)
"""


def run(user: bool) -> tuple[float, float]:
    """(seconds to register, seconds to build, load and run) in a fresh interpreter."""
    code = SNIPPET.format(tests=str(ROOT / "tests"), user=user)
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    register, rest = out.stdout.strip().splitlines()[-1].split()
    return float(register), float(rest)


def main() -> None:
    t0 = time.perf_counter()
    times = {kind: [run(kind == "user") for _ in range(3)] for kind in ("built-in", "user")}
    print("seconds per fresh process: register (the user's cfunc) + build, load, run")
    for kind, ts in times.items():
        print(f"{kind:9s} " + "  ".join(f"{a:5.2f} + {b:5.2f}" for a, b in ts))
    built, user = (min(b for _, b in times[k][1:]) for k in ("built-in", "user"))
    print(f"warm build, load and run, user / built-in: {user / built:.2f} (about 1 when the "
          "engine's compiled code for the user signature comes from the cache; a fresh "
          "compile would take tens of seconds)")
    print(f"the user's own per-process cost, its cfunc: "
          f"{min(a for a, _ in times['user'][1:]):.2f} s; total {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
