"""Dynamic models for a case that has none (a MATPOWER file), from each unit's own data.

MATPOWER cases carry no dynamic data.  A *rule* gives every in-service generator a model
from what the file says about it (its fuel ``mpc.genfuel``, its MVA base ``MBASE``); the
rule is named, documented in docs/models.md ("Typical dynamic data"), printed in the
summary of every run that uses it (:func:`describe`), and any generator can be given its
own model by a PSS/E DYR file (``dyr=``): a DYR record for ``(bus, ID)`` replaces the
rule's model of that unit, where the ID of a MATPOWER generator is its position among the
in-service generators of its bus ("1", "2", ... in file order).

The rule ``gencls-fuel`` (the only one so far, :data:`RULES`):

- a synchronous unit (every fuel except wind and solar) is a classical machine (GENCLS)
  on its own MVA base (``MBASE``, raised to the unit's Pmax where the file gives less:
  MATPOWER's default base, the system base, is no rating; :func:`unit_base`), with
  the inertia constant H of its fuel's machine type taken at the middle of the typical
  ranges of Kundur, *Power System Stability and Control* (1994), Table 3.2: steam and
  gas units (2-pole, 3600 r/min: 2.5-6.0 s) H = 4.25 s,
  nuclear units (4-pole, 1800 r/min: 4.0-10.0 s) H = 7.0 s, hydro units (2.0-4.0 s)
  H = 3.0 s; the transient reactance X'd at the middle of Kundur's Table 4.2 ranges
  (thermal 0.15-0.4 pu: 0.275; hydro 0.2-0.5 pu: 0.35), zero armature resistance and
  no damping (D = 0);
- a wind or solar unit (converter-connected, no synchronous inertia) gets no machine: its
  power-flow output enters the simulation as a negative constant-admittance load, as
  any generation without a machine model does (docs/models.md, eq. N-1).

Several units at one bus share its generation in proportion to their own Pg (Qg for the
reactive power), as the DYR reader's machines do (:mod:`synergrid.case.psse.dyr`).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from synergrid.case.model import Case
from synergrid.errors import CaseDataError, CaseFormatError


@dataclass(frozen=True)
class FuelModel:
    """The typical data of one kind of unit (machine base)."""

    H: float     #: inertia constant (s)
    xdp: float   #: transient reactance X'd (pu)
    kind: str    #: what the value stands for (for the summary)


#: Inverter-connected fuels: no machine.
CONVERTER_FUELS = frozenset({"wind", "solar"})
_STEAM = FuelModel(4.25, 0.275, "2-pole steam/gas unit")
_FUELS = {"nuclear": FuelModel(7.0, 0.275, "4-pole nuclear unit"),
          "hydro": FuelModel(3.0, 0.35, "hydro unit")}

#: Named rules and their one-line statements (printed in run summaries).
RULES = {
    "gencls-fuel": ("GENCLS per synchronous unit on max(MBASE, Pmax): H 4.25 s steam/gas "
                    "(coal, ng, dfo, other), 7.0 s nuclear, 3.0 s hydro; X'd 0.275 pu "
                    "(0.35 hydro); D 0; wind and solar no machine (negative load); values: "
                    "middle of "
                    "Kundur 1994 Tables 3.2 and 4.2 (docs/models.md)"),
}
DEFAULT_RULE = "gencls-fuel"


def fuel_model(fuel: str | None) -> FuelModel | None:
    """The rule's model of a unit of ``fuel`` (None: no machine)."""
    name = (fuel or "").strip().lower()
    if name in CONVERTER_FUELS:
        return None
    return _FUELS.get(name, _STEAM)


def unit_base(gen_row: np.ndarray, basmva: float) -> float:
    """The MVA base of a unit: ``MBASE`` (the system base when 0, MATPOWER's default),
    raised to the unit's own size where the file gives less (its Pmax, or its |Pg + jQg|
    when Pmax is absent or infinite): MATPOWER's default base is no rating."""
    mbase = gen_row[6] if gen_row[6] > 0 else basmva
    pmax = gen_row[8] if gen_row.size > 8 and np.isfinite(gen_row[8]) else 0.0
    return float(max(mbase, pmax, math.hypot(gen_row[1], gen_row[2])))


def typical_dyr(case: Case, rule: str = DEFAULT_RULE) -> tuple[str, list[tuple[int, str]]]:
    """The rule's models as DYR text (one GENCLS record per synchronous unit) and the
    ``(bus, ID)`` of every in-service unit, in file order."""
    _check_rule(rule)
    mp = _matpower(case)
    lines, units = [], []
    for row, bus, unit_id in _units(case):
        units.append((bus, unit_id))
        model = fuel_model(mp.genfuel(row))
        if model is not None:
            lines.append(f"{bus} 'GENCLS' '{unit_id}' {model.H!r} 0.0 /")
    return "\n".join(lines) + "\n", units


def with_typical_dynamics(case: Case, rule: str = DEFAULT_RULE, dyr: str | None = None,
                          dyr_text: str | None = None, unsupported: str = "error") -> Case:
    """A copy of the MATPOWER ``case`` with machines by ``rule``, a DYR file's records
    (``dyr`` path or ``dyr_text``) replacing the rule's model of the units they name
    (``unsupported``: what to do with a DYR model the engine does not run, as
    :func:`synergrid.case.psse.read_psse`)."""
    from synergrid.case.psse.dyr import attach_dyr
    from synergrid.case.psse.network import Generator, PsseNetwork

    text, units = typical_dyr(case, rule)
    mp = _matpower(case)
    out = case.copy()
    generators = {}
    for row, bus, unit_id in _units(case):
        fuel = fuel_model(mp.genfuel(row)) or _STEAM
        mbase = unit_base(mp.gen[row], case.basmva)
        generators[(bus, unit_id)] = Generator(bus=bus, id=unit_id, line=mp.gen_lines[row],
                                               mbase=float(mbase), zr=0.0, zx=fuel.xdp,
                                               pg=float(mp.gen[row, 1]), qg=float(mp.gen[row, 2]))
    file = dyr or "<dyr>"
    if dyr is not None:
        from synergrid.case.pst import read_text

        dyr_text = read_text(dyr)
    overridden = 0
    if dyr_text is not None:
        text, overridden = _override(text, dyr_text, file, set(units), unsupported)
    out.psse = PsseNetwork(raw_file=case.source or case.name, version=0, generators=generators)
    with warnings.catch_warnings():
        # the units without a machine are the rule's converter units: documented, not news
        warnings.filterwarnings("ignore", message=".*no machine model for generator")
        attach_dyr(out, text, file, unsupported)
    data = out.psse.dyr
    out.psse = None           # the network keeps its MATPOWER identity (no PSS/E circuits)
    if data.pending:
        first = data.pending[0]
        raise CaseFormatError(f"{first.model} is not run by the engine yet", file, first.line)
    out.matpower.dynamics = (rule, overridden, file)
    return out


def describe(case: Case) -> str | None:
    """The summary line of the rule a case's machines come from (None: no rule)."""
    mp = getattr(case, "matpower", None)
    rule_data = getattr(mp, "dynamics", None)
    if rule_data is None:
        return None
    rule, overridden, file = rule_data
    return (f"dynamic models: rule {rule}: {RULES[rule]}; {len(case.mac_con)} machines"
            + (f", {overridden} unit(s) modelled by {file} instead" if overridden else ""))


def _override(rule_text: str, dyr_text: str, file: str, units: set,
              unsupported: str = "error") -> tuple[str, int]:
    """The rule's records with those of the units the DYR text names replaced by its own."""
    from synergrid.case.psse.dyr import parse_dyr

    data = parse_dyr(dyr_text, file, unsupported)
    named = set()
    for rec in data.records:
        if (rec.bus, rec.id) not in units:
            raise CaseDataError(f"{rec.model} names generator {rec.id!r} at bus {rec.bus}, "
                                "which is not an in-service generator of the case (IDs are "
                                "1, 2, ... per bus in file order)", table=rec.model, file=file,
                                line=rec.line)
        named.add((rec.bus, rec.id))
    kept = [ln for ln in rule_text.splitlines()
            if (int(ln.split()[0]), ln.split()[2].strip("'")) not in named]
    return "\n".join(kept) + "\n" + dyr_text, len(named)


def _units(case: Case):
    """(row of mpc.gen, bus, ID) of every in-service generator at a kept bus."""
    mp = _matpower(case)
    kept = set(case.bus.number.astype(int).tolist())
    count: dict[int, int] = {}
    for row in range(mp.gen.shape[0]):
        bus = int(mp.gen[row, 0])
        if mp.gen[row, 7] <= 0 or bus not in kept:
            continue
        count[bus] = count.get(bus, 0) + 1
        yield row, bus, str(count[bus])


def _matpower(case: Case):
    if getattr(case, "matpower", None) is None:
        raise CaseFormatError("typical dynamic data need a case read from a MATPOWER file "
                              "(mpc.gen, mpc.genfuel)", case.source or case.name)
    return case.matpower


def _check_rule(rule: str) -> None:
    if rule not in RULES:
        raise CaseFormatError(f"unknown dynamic-data rule {rule!r}; rules: {', '.join(RULES)}")
