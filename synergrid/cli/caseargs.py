"""The case options every command that takes a case shares (one definition, one reader).

:func:`add_case_arguments` registers the positional ``CASE_OR_FILE`` and the options that
say how to read it and how to model it in the time domain:

- ``--dyr FILE.dyr`` and ``--unsupported error|drop|classical``: the dynamic data of a
  PSS/E RAW file (:func:`synergrid.case.psse.read_psse`), or of chosen generators of a
  MATPOWER case;
- ``--rule NAME``: the typical-data rule that gives a MATPOWER case (which carries no
  dynamic data) its machines (:mod:`synergrid.case.typical`, default ``gencls-fuel``); a
  DYR record overrides the rule for the generator it names;
- ``--loads case|impedance``: the loads as the case gives them (``load_con``: a PSS/E
  file's constant-power and -current parts, with PSS/E's low-voltage characteristic), or
  every load constant impedance (ANDES's default);
- ``--torque power|speed|shaft``: the swing equation's convention (default: the file
  format's, ``build(torque=None)``);
- ``--taps/--no-taps``: step the taps of lines with a tap range by PST's ``lftap`` rule
  in the power flow, or keep them (``Case.taps``; default: the program the case comes from,
  :func:`synergrid.network.taps.default_taps`: on for PST files, off for PSS/E files);
- ``--no-q-limits``: do not switch PV buses to PQ at their reactive limits (ANDES runs
  without them).

:func:`load_case_from` reads the case the options name (a MATPOWER case with the rule's
machines), :func:`case_notes` gives the lines a run's summary prints about it (the rule,
what the MATPOWER conversion changed), :func:`powerflow_options` gives
the keyword arguments of :func:`synergrid.network.powerflow` and :func:`build_options`
those of :func:`synergrid.dynamics.build` (the operating point solved without reactive
limits when --no-q-limits is given).
"""

from __future__ import annotations

import argparse

#: --loads choices -> the tables build() leaves out.
LOADS = {"case": (), "impedance": ("load_con",)}
#: Names of the options :func:`add_case_arguments` registers (argparse dests).
CASE_OPTIONS = ("case", "dyr", "unsupported", "rule", "loads", "torque", "taps",
                "no_q_limits")


def add_case_arguments(p: argparse.ArgumentParser, *, optional_case: bool = False,
                       case_help: str | None = None) -> None:
    """The positional case and the shared case options (module docstring)."""
    p.add_argument("case", metavar="CASE_OR_FILE", nargs="?" if optional_case else None,
                   help=case_help or "built-in case name or path to a PST/MATPOWER .m or "
                                     "PSS/E .raw file")
    from synergrid.case.typical import DEFAULT_RULE, RULES

    p.add_argument("--dyr", metavar="FILE.dyr", help="PSS/E dynamic data for a .raw case, or "
                   "for chosen generators of a MATPOWER case (overriding --rule)")
    p.add_argument("--unsupported", choices=("error", "drop", "classical"), default="error",
                   help="DYR models the engine does not run: refuse (default), leave out with "
                        "a note, or also replace unsupported machines by GENCLS")
    p.add_argument("--rule", choices=tuple(RULES), default=DEFAULT_RULE,
                   help="dynamic models of a MATPOWER case (it has no dynamic data): the "
                        f"named typical-data rule (default {DEFAULT_RULE}; docs/models.md), "
                        "printed in the summary")
    p.add_argument("--loads", choices=tuple(LOADS), default="case",
                   help="time-domain loads: as the case gives them (load_con: a PSS/E file's "
                        "constant-power and -current parts, with PSS/E's low-voltage "
                        "characteristic), or every load constant impedance (ANDES's default)")
    p.add_argument("--torque", choices=("power", "speed", "shaft"), default=None,
                   help="swing-equation torque convention: power treated as torque (PST), "
                        "T = P/omega (PSS/E) or T_m = P_m/omega with the stator at rated "
                        "speed (PowerFactory); default: the file format's")
    p.add_argument("--taps", action=argparse.BooleanOptionalAction, default=None,
                   help="power flow: step the taps of lines with a tap range by PST's lftap "
                        "rule and list every change (--taps) or keep every tap as given "
                        "(--no-taps); default: on for PST files (as PST), off for PSS/E files")
    p.add_argument("--no-q-limits", action="store_true",
                   help="power flow: do not switch PV buses to PQ at their reactive limits")


def options_of(args: argparse.Namespace) -> dict:
    """The shared case options of ``args`` as plain data (what ``tune`` checkpoints)."""
    return {name: getattr(args, name, None) for name in CASE_OPTIONS}


def load_case_from(args: argparse.Namespace | dict):
    """The Case the options name (validated), with ``Case.taps`` set by --taps/--no-taps.

    A MATPOWER case gets its machines from the --rule (:func:`with_typical_dynamics`),
    the --dyr file's records replacing the rule's model of the units they name."""
    from synergrid.case import load_case
    from synergrid.case.typical import DEFAULT_RULE, with_typical_dynamics
    from synergrid.errors import SynergridError

    o = args if isinstance(args, dict) else options_of(args)
    source, dyr = o["case"], o.get("dyr")
    unsupported = o.get("unsupported") or "error"
    raw = str(source).lower().endswith(".raw")
    case = load_case(source, dyr=dyr if raw else None, unsupported=unsupported)
    if case.matpower is not None and len(case.mac_con) == 0:
        case = with_typical_dynamics(case, rule=o.get("rule") or DEFAULT_RULE, dyr=dyr,
                                     unsupported=unsupported)
    elif dyr is not None and not raw:
        raise SynergridError(f"a DYR file goes with a PSS/E .raw case or a MATPOWER case, "
                             f"not {source}")
    if o.get("taps") is not None:
        case.taps = bool(o["taps"])
    return case


def case_notes(case) -> list[str]:
    """The ``note:`` lines a run's summary gives about ``case``: the typical-data rule its
    machines come from, and what the MATPOWER conversion changed."""
    from synergrid.case.typical import describe

    rule = describe(case)
    notes = [rule] if rule else []
    notes += case.matpower.notes() if case.matpower is not None else []
    return [f"note: {n}" for n in notes]


def powerflow_options(args: argparse.Namespace | dict) -> dict:
    """Keyword arguments of :func:`synergrid.network.powerflow` the options ask for (only
    those given, so that the power flow's defaults hold otherwise; the taps travel on the
    case, :func:`load_case_from`)."""
    o = args if isinstance(args, dict) else options_of(args)
    return {"enforce_q_limits": False} if o.get("no_q_limits") else {}


def build_options(case, args: argparse.Namespace | dict) -> dict:
    """Keyword arguments of :func:`synergrid.dynamics.build` for ``case``: the loads, the
    torque convention and, when a power-flow option is given, the operating point."""
    from synergrid.engine.build import svc_operating_point

    o = args if isinstance(args, dict) else options_of(args)
    out = {"ignore": LOADS[o.get("loads") or "case"], "torque": o.get("torque")}
    pf = powerflow_options(o)
    if pf:
        out["op"] = svc_operating_point(case, **pf)
    return out
