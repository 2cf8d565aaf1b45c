"""synergrid: power-system transient stability and decentralized synergetic excitation control.

The layers, in the order data flows through them:

- :mod:`synergrid.case`     -- the Case data model, PST/PAT and MATPOWER readers, PST writer;
- :mod:`synergrid.cases`    -- built-in cases (the dissertation's systems);
- :mod:`synergrid.network`  -- Y-bus and Newton-Raphson power flow;
- :mod:`synergrid.dynamics` -- device models assembled into a System;
- :mod:`synergrid.simulate` -- scenarios, the batched fixed-step integrator, Result.
"""

__version__ = "0.1.0"

from synergrid import _jitcache

_jitcache.configure()
