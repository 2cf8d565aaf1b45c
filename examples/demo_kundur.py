"""The demo as an API example: excitation controllers on the two-area system.

Run from the repository root:  python examples/demo_kundur.py [out_dir]

It does what ``synergrid demo`` (and ``make demo``) does, step by step, for one
configuration, then calls the study function that runs all of them.
"""

import sys

from synergrid import cases
from synergrid.analysis.objectives import ise
from synergrid.control import SynergeticExciterController
from synergrid.dynamics import build
from synergrid.simulate import load_scenario, simulate
from synergrid.studies.demo import (ANGLE_REFERENCE, CHAPTER3_GAINS, SYNERGETIC_DT, run_demo,
                                    scenario_path)

# 1. The case without its conventional PSS, and the chapter-3 synergetic controllers on
#    generators 2 and 3 (docs/theory.md §9.2): variant A, output mode B (the defaults).
case = cases.load("kundur")
case.tables.pop("pss_con")
controllers = [SynergeticExciterController(machine=m, **gains)
               for m, gains in CHAPTER3_GAINS.items()]

# 2. Every machine one-axis (docs/theory.md §10 M6); the controllers are blocks of the System.
system = build(case, controllers=controllers, models={n: "one_axis" for n in (1, 2, 3, 4)})

# 3. The fault of examples/scenarios/kundur.toml, with a step small enough for the stiff
#    mode-B loop (docs/control.md).  Gains can be batched: params={"syn2.alpha": [...]}.
scenario = load_scenario(scenario_path("kundur")).with_dt(SYNERGETIC_DT)
result = simulate(system, scenario, method="rk4")
# J of eq 3.76 with each machine's angle measured from its own pre-fault value
# (ANGLE_REFERENCE = None; docs/control.md says why).
J = ise(result, reference=ANGLE_REFERENCE)[0]
print("synergetic controllers:", result.status[0], "  J (3.76) =", J)

# 4. All four configurations, with figures and the J table.
report = run_demo(sys.argv[1] if len(sys.argv) > 1 else "out/demo")
print(report.text())
print("files:", ", ".join(map(str, report.files)))
