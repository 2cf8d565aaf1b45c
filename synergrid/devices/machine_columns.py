"""The layout every synchronous-machine model shares: model codes, states, parameter columns.

Kept apart from the models so that each model module (:mod:`~synergrid.devices.machines`
for PST's four, :mod:`~synergrid.devices.genrou` and :mod:`~synergrid.devices.gensal`
for PSS/E's) reads the same names without importing the others.
"""

from __future__ import annotations

from synergrid.devices.spec import Column, Param, TableSpec, slot_map


def _c(name, unit, meaning, default=0.0, **flags) -> Column:
    return Column(name, unit, meaning, default, **flags)


#: The ``mac_con`` matrix (the case layer's ``SPECS`` reads it here), PST's layout for
#: every machine model; a PSS/E model's declaration names the columns its parameters
#: take (its module's ``SPEC``).
MAC_CON = TableSpec(
    "mac_con",
    "synchronous machines (machine base)",
    (
        _c("number", "-", "machine number", integer=True, positive=True),
        _c("bus", "-", "bus number", integer=True, positive=True),
        _c("mva", "MVA", "machine base", 100.0, positive=True),
        _c("xl", "pu", "leakage reactance", nonnegative=True),
        _c("ra", "pu", "armature resistance", nonnegative=True),
        _c("xd", "pu", "d-axis synchronous reactance (0: classical model)", nonnegative=True),
        _c("xdp", "pu", "d-axis transient reactance", positive=True),
        _c("xdpp", "pu", "d-axis subtransient reactance (0: no subtransient)", nonnegative=True),
        _c("Tdop", "s", "d-axis open-circuit transient time constant", nonnegative=True),
        _c("Tdopp", "s", "d-axis open-circuit subtransient time constant", nonnegative=True),
        _c("xq", "pu", "q-axis synchronous reactance", nonnegative=True),
        _c("xqp", "pu", "q-axis transient reactance", nonnegative=True),
        _c("xqpp", "pu", "q-axis subtransient reactance", nonnegative=True),
        _c("Tqop", "s", "q-axis open-circuit transient time constant", nonnegative=True),
        _c("Tqopp", "s", "q-axis open-circuit subtransient time constant", nonnegative=True),
        _c("H", "s", "inertia constant", positive=True),
        _c("D", "pu", "damping coefficient d_o", nonnegative=True),
        _c("D1", "pu", "damping coefficient d_1", nonnegative=True),
        _c("bus2", "-", "bus number (repeated)", integer=True, nonnegative=True),
        _c("S10", "pu", "saturation factor S(1.0)", nonnegative=True),
        _c("S12", "pu", "saturation factor S(1.2)", nonnegative=True),
        _c("p_frac", "-", "fraction of the bus active generation", 1.0, nonnegative=True),
        _c("q_frac", "-", "fraction of the bus reactive generation", 1.0, nonnegative=True),
    ),
    min_columns=16,
)

#: Model codes: PST's four (docs/models.md, "Machines") and PSS/E's GENROU and GENSAL.
CLASSICAL, ONE_AXIS, TWO_AXIS, SUBTRANSIENT, GENROU, GENSAL = 0, 1, 2, 3, 4, 5
#: Model names accepted by ``build(models=...)``.
MODEL_CODES = {"classical": CLASSICAL, "one_axis": ONE_AXIS, "two_axis": TWO_AXIS,
               "subtransient": SUBTRANSIENT, "genrou": GENROU, "gensal": GENSAL}
MODEL_NAMES = {v: k for k, v in MODEL_CODES.items()}

#: States per machine, and their offsets (GENSAL keeps its psi''_q in PSIKQ).
NS = 6
DELTA, OMEGA, EQP, EDP, PSIKD, PSIKQ = range(NS)
STATE_NAMES = ("delta", "omega", "eqp", "edp", "psikd", "psikq")

#: Parameter slots of the (B, nmac, NP) machine array, by name: the ``mac_con`` columns
#: the kernels read (``mva`` holds S_sys/S_mac, the others the column, PST's defaults
#: applied), then those the build derives: x_net and x_qs (the stator's source reactances,
#: eq. M-1), PST's saturation quadratic (SAT_A..SAT_C, eq. M-6) and its mode, P_m0,
#: omega0, the infinite-bus flag, the torque convention and PSS/E's saturation
#: B (psi - A)^2 / psi (PSAT_A, PSAT_B).
SLOTS = slot_map(MAC_CON.columns,
                 ("mva", "ra", "xl", "xd", "xdp", "xdpp", "xq", "xqp", "xqpp", "Tdop",
                  "Tdopp", "Tqop", "Tqopp", "H", "D", "D1"),
                 ("xnet", "xqs", "sat_a", "sat_b", "sat_c", "sat_mode", "pm0", "wb", "inf",
                  "torque", "psat_a", "psat_b"))
(MPOT, RA, XL, XD, XDP, XDPP, XQ, XQP, XQPP, TDOP, TDOPP, TQOP, TQOPP, H, D, D1,
 XNET, XQS, SAT_A, SAT_B, SAT_C, SAT_MODE, PM0, WB, INF, TORQUE, PSAT_A, PSAT_B) = \
    SLOTS.values()
NP = len(SLOTS)

#: Torque conventions (column ``TORQUE``; docs/models.md, "Torque convention"):
#: ``"power"`` treats the mechanical and air-gap powers as torques (PST); ``"speed"``
#: divides them by the per-unit speed, T = P / omega, with the speed in the stator voltage
#: of GENROU/GENSAL (PSS/E); ``"shaft"`` divides only the mechanical power by the speed,
#: the stator voltage taken at rated speed so that the air-gap power is the electrical
#: torque (PowerFactory's RMS machine, as its k2a trace shows; TOPS).
TORQUE_POWER, TORQUE_SPEED, TORQUE_SHAFT = 0.0, 1.0, 2.0
TORQUE_CODES = {"power": TORQUE_POWER, "speed": TORQUE_SPEED, "shaft": TORQUE_SHAFT}


def column_param(name: str, **flags) -> Param:
    """The parameter a model reads from ``mac_con`` column ``name``: the column's unit,
    meaning, default and range (``flags`` tighten it), no DYR name."""
    c = MAC_CON.columns[MAC_CON.names[name]]
    return Param(name, c.unit, c.meaning, c.default, c.positive or flags.get("positive", False),
                 c.nonnegative, c.integer, dyr=None)


def _t(name: str, column: str, meaning: str) -> Param:
    return Param(name, "s", meaning, positive=True, column=column)


def _x(name: str, column: str, meaning: str) -> Param:
    return Param(name, "pu", meaning, nonnegative=True, column=column)


#: PSS/E's machine parameters, by DYR name, each with the ``mac_con`` column it takes
#: (GENROU's and GENSAL's declarations pick theirs in record order).
PSSE_PARAMS = {p.name: p for p in (
    _t("T'do", "Tdop", "d-axis open-circuit transient time constant"),
    _t("T''do", "Tdopp", "d-axis open-circuit subtransient time constant"),
    _t("T'qo", "Tqop", "q-axis open-circuit transient time constant"),
    _t("T''qo", "Tqopp", "q-axis open-circuit subtransient time constant"),
    Param("H", "MW s/MVA", "inertia constant", positive=True),
    Param("D", "pu", "speed damping (torque per speed deviation)", nonnegative=True),
    _x("Xd", "xd", "d-axis synchronous reactance"),
    _x("Xq", "xq", "q-axis synchronous reactance"),
    _x("X'd", "xdp", "d-axis transient reactance"),
    _x("X'q", "xqp", "q-axis transient reactance"),
    _x("X''d", "xdpp", "subtransient reactance (X''q = X''d: column xqpp too)"),
    _x("Xl", "xl", "leakage reactance"),
    Param("S(1.0)", "pu", "saturation at 1.0 pu flux", nonnegative=True, column="S10"),
    Param("S(1.2)", "pu", "saturation at 1.2 pu flux", nonnegative=True, column="S12"))}


def subtransient_q(r) -> dict[str, float]:
    """PSS/E's X''q = X''d (GENROU, GENSAL)."""
    return {"xqpp": r["X''d"]}
