"""The device models: machines, exciters, PSS, governors, SVCs, induction machines and
non-conforming loads, the blocks they are built from (:mod:`~synergrid.devices.blocks`),
the compiled controller laws (:mod:`~synergrid.devices.control_laws`) and the registry of
device types (:mod:`~synergrid.devices.registry`) from which the engine
(:mod:`synergrid.engine`) lays out parameters and states.  Equations: ``docs/models.md``.

A model declared outside the package joins through :func:`register` (the user model
library, docs/architecture.md).
"""


def register(spec):
    """Register a model declared outside the package (a
    :class:`~synergrid.devices.spec.ModelSpec`), without editing synergrid: the DYR
    reader then reads its records, the case layer its table columns, and the build and
    the stage run it.  An exciter (kind "exciter", table ``exc_con``, a type code from
    ``exciters.USER_FIRST`` = 100 on) gives

    - ``params``: the common columns (``exciters.base.common``: T_R, K_A, ... ; K_A must
      not be 0) and its own, stored in columns 10 on in their order (read into parameter
      slots ``exciters.HEAD`` on);
    - ``states``: at most 5 names, the first ``"V_TR"`` (the transducer, which the engine
      integrates for every exciter);
    - ``initialise(case, p, x, rows, efd0, vt0)``: backwards from the field voltage
      ``efd0`` and terminal voltage ``vt0`` (each (B, nexc)) of exciter ``rows``: sets the
      states ``x`` (B, nexc, 5) from slot 1 on and ``p[..., exciters.VREF]``;
    - ``kernel(p, x, dx, o, vtr, vt, vs) -> E_fd`` (``exciters.USER_SIGNATURE``), a plain
      function numba compiles as a cfunc: writes the rates of its slots from ``o + 1`` on;
    - optionally ``parameters(case, p, rows, overrides)`` (derived slots, checks) and
      ``limits(p, lo, hi)`` (its non-windup states' fixed bounds).

    A stabiliser (kind "pss", table ``pss_con``, a type code from ``pss.USER_FIRST`` =
    100 on) gives ``params`` stored in ``pss_con``'s named columns (its parameter row is
    that row, :mod:`synergrid.devices.pss.columns`), at most ``pss.NS`` ``states``,
    ``initialise(row, pe0, vt0)`` -> its states (B, ns) at rest (row (B, NP), the
    electrical power and terminal voltage (B,)), and ``kernel(p, x, dx, o, w, pe, vt) ->
    V_s`` (``pss.USER_SIGNATURE``: speed, electrical power on the machine base, terminal
    voltage), which writes the rates of its slots from ``o`` on.

    A governor (kind "governor", table ``tg_con``, a type code from
    ``governors.USER_FIRST`` = 100 on) gives ``params`` stored in ``tg_con``'s named
    columns (its parameter row is that row, then P_ref: :mod:`synergrid.devices.governors.
    columns`), at most ``governors.NS`` ``states``, ``initialise(p, pm0)`` -> its states
    (B, ns) holding the mechanical power ``pm0`` (B,) at rated speed, setting
    ``p[..., governors.PREF]`` (p: its rows, (B, NP)), ``kernel(p, x, dx, o, w) -> P_m``
    (``governors.USER_SIGNATURE``: the rotor speed; P_m on the machine base), which
    writes the rates of its slots from ``o`` on, and optionally ``limits(p, lo, hi)``
    (its non-windup states' bounds, lo and hi (B, governors.NS)).  Returns ``spec``."""
    from synergrid.devices import catalog

    return catalog.register(spec)
