"""The parameter row of one turbine-governor: the ``tg_con`` columns by name, then P_ref.

Slot ``k < TG_CON.width`` holds ``tg_con`` column ``k`` (declared once, with its unit, in
:data:`TG_CON` below), so that every type's kernel reads its parameters by
the table's names; :data:`PREF` is set by the backward initialisation.
"""

from __future__ import annotations

from synergrid.devices.spec import Column, TableSpec


def _c(name, unit, meaning, default=0.0, **flags) -> Column:
    return Column(name, unit, meaning, default, **flags)


#: The ``tg_con`` matrix (the case layer's ``SPECS`` reads it here); each type's
#: parameters name the columns they are stored in (its module's ``SPEC``).
TG_CON = TableSpec(
    "tg_con",
    "turbine-governors (machine base); columns 13-30 are read by the PSS/E types 3 (IEEEG1), "
    "4 (HYGOV) and 5 (IEESGO)",
    (
        _c("type", "-", "1 PST simple thermal; 2 TGOV1, 3 IEEEG1, 4 HYGOV, 5 IEESGO (PSS/E)", 1.0,
           integer=True, positive=True),
        _c("machine", "-", "machine number", integer=True, positive=True),
        _c("wf", "pu", "speed set point", 1.0),
        _c("R_inv", "pu", "steady-state gain 1/R (IEEEG1: K; HYGOV: 1/R; IEESGO: K_1)",
           nonnegative=True),
        _c("Tmax", "pu", "maximum power order (TGOV1: V_max; IEEEG1, IEESGO: P_max; "
           "HYGOV: G_max)"),
        _c("Ts", "s", "servo time constant, PST divides by it (TGOV1: T_1; IEEEG1, IEESGO: "
           "T_3; HYGOV: T_g)", positive=True),
        _c("Tc", "s", "governor time constant (PST divides by it)", positive=True),
        _c("T3", "s", "transient gain time constant", nonnegative=True),
        _c("T4", "s", "HP section time constant: the zero of (1 + s T4)/(1 + s T5); "
           "negative for a hydro unit's non-minimum-phase response"),
        _c("T5", "s", "reheater time constant (PST divides by it)", positive=True),
        _c("Vmin", "pu", "types 2-5: valve (gate) lower limit (TGOV1: V_min; IEEEG1, IEESGO: "
           "P_min; HYGOV: G_min)"),
        _c("Dt", "pu", "types 2 and 4: turbine damping on the speed deviation (HYGOV: D_turb)"),
        _c("Uo", "pu/s", "types 3-4: valve opening rate limit (IEEEG1: U_o; HYGOV: V_ELM)"),
        _c("Uc", "pu/s", "types 3-4: valve closing rate limit, <= 0 (IEEEG1: U_c; "
           "HYGOV: -V_ELM)"),
        _c("T1", "s", "IEEEG1, IEESGO: governor lag time constant T_1", nonnegative=True),
        _c("T2", "s", "IEEEG1, IEESGO: governor lead time constant T_2", nonnegative=True),
        *(_c(f"Tt{k}", "s", f"IEEEG1 (IEESGO, stages 1-3): time constant T_{k + 3} "
             f"of turbine stage {k}",
             nonnegative=True) for k in range(1, 5)),
        *(_c(f"Kt{k}", "-", f"IEEEG1: fraction K_{2 * k - 1} of the power after turbine "
             f"stage {k} (IEESGO: Kt1 = K_2, Kt2 = K_3)") for k in range(1, 5)),
        _c("r", "pu", "HYGOV: temporary droop", nonnegative=True),
        _c("Tr", "s", "HYGOV: governor (reset) time constant T_r", nonnegative=True),
        _c("Tf", "s", "HYGOV: filter time constant T_f", nonnegative=True),
        _c("Tw", "s", "HYGOV: water time constant T_w", nonnegative=True),
        _c("At", "pu", "HYGOV: turbine gain A_t"),
        _c("qNL", "pu", "HYGOV: no-load flow q_NL", nonnegative=True),
    ),
    min_columns=10,
)

_C = TG_CON.names

(TYPE, MACHINE, WF, RINV, TMAX, TS, TC, T3, T4, T5, VMIN, DT, UO, UC, T1, T2) = (
    _C[n] for n in ("type", "machine", "wf", "R_inv", "Tmax", "Ts", "Tc", "T3", "T4", "T5",
                    "Vmin", "Dt", "Uo", "Uc", "T1", "T2"))
TT1, KT1 = _C["Tt1"], _C["Kt1"]          #: IEEEG1 stages: Tt1..Tt4 and Kt1..Kt4 follow
TEMP_DROOP, TR, TF, TW, AT, QNL = (_C[n] for n in ("r", "Tr", "Tf", "Tw", "At", "qNL"))

PREF = TG_CON.width
NP = TG_CON.width + 1

#: ``params`` keys ``tg_con.<name>`` that may vary over the batch: every numeric column
#: but the type and the machine.
BATCH_COLUMNS = {c.name: k for k, c in enumerate(TG_CON.columns)
                 if c.name not in ("type", "machine")}
