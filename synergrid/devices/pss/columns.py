"""The parameter row of one PSS: the ``pss_con`` columns by name, then the slots the engine
derives when it builds the case.

Slot ``k < PSS_CON.width`` holds ``pss_con`` column ``k`` (declared once, with its unit,
in :data:`PSS_CON` below), so that every type's kernel reads its
parameters by the table's names.  The derived slots follow: the IEEEST filter's
denominator (its order and coefficients, docs/theory.md eq (12.1)) and the output
cut-off window of the PSS/E types (docs/theory.md eq (12.4)).
"""

from __future__ import annotations

from synergrid.devices.spec import Column, TableSpec


def _c(name, unit, meaning, default=0.0, **flags) -> Column:
    return Column(name, unit, meaning, default, **flags)


#: The ``pss_con`` matrix (the case layer's ``SPECS`` reads it here); each type's
#: parameters name the columns they are stored in (its module's ``SPEC``).
PSS_CON = TableSpec(
    "pss_con",
    "power system stabilisers; columns 11-26 are read by the PSS/E types 3 (IEEEST) and "
    "4 (ST2CUT)",
    (
        _c("type", "-", "1 speed input, 2 electrical-power input (PST); 3 IEEEST, 4 ST2CUT, "
           "5 STAB2A (PSS/E)", 1.0, integer=True, positive=True),
        _c("machine", "-", "machine number", integer=True, positive=True),
        _c("K", "pu", "gain (IEEEST: K_S; ST2CUT: K_1, the gain of the first input; "
           "STAB2A: K_2, the washouts' gain)"),
        _c("Tw", "s", "washout time constant (IEEEST: T_6; ST2CUT: T_4; STAB2A: T_2)",
           positive=True),
        _c("T1", "s", "first lead time constant (ST2CUT: T_5)", nonnegative=True),
        _c("T2", "s", "first lag time constant (ST2CUT: T_6)", nonnegative=True),
        _c("T3", "s", "second lead time constant (ST2CUT: T_7; STAB2A: the low-pass T_3)",
           nonnegative=True),
        _c("T4", "s", "second lag time constant (ST2CUT: T_8)", nonnegative=True),
        _c("Vmax", "pu", "output upper limit (L_SMAX)"),
        _c("Vmin", "pu", "output lower limit (L_SMIN)"),
        _c("Twn", "s", "types 3-4: numerator of the washout s T_wn/(1 + s T_w) (IEEEST: T_5; "
           "ST2CUT: T_3)", nonnegative=True),
        _c("T5", "s", "ST2CUT: third lead time constant T_9; STAB2A: the output lags' T_5",
           nonnegative=True),
        _c("T6", "s", "ST2CUT: third lag time constant T_10", nonnegative=True),
        _c("input", "-", "types 3-4: PSS/E input code ICS (1 speed deviation, 3 electrical "
           "power on the machine base)", integer=True, nonnegative=True),
        _c("input2", "-", "ST2CUT: input code ICS2 of the second input (0: none)",
           integer=True, nonnegative=True),
        _c("K2", "pu", "ST2CUT: gain of the second input"),
        _c("Tin1", "s", "ST2CUT: transducer lag T_1 of the first input", nonnegative=True),
        _c("Tin2", "s", "ST2CUT: transducer lag T_2 of the second input", nonnegative=True),
        *(_c(f"A{k}", "s" if k % 2 else "s^2", f"IEEEST: filter coefficient A_{k}")
          for k in range(1, 7)),
        _c("VCU", "pu", "types 3-4: terminal voltage above which the output is cut to 0 "
           "(0: no cut-off)"),
        _c("VCL", "pu", "types 3-4: terminal voltage below which the output is cut to 0 "
           "(0: no cut-off)"),
        _c("K3", "pu", "STAB2A: gain K_3 of the low-pass branch K_3/(1 + s T_3)"),
        _c("K4", "pu", "STAB2A: gain K_4 of the proportional branch"),
        _c("K5", "pu", "STAB2A: gain K_5 of each output lag K_5/(1 + s T_5)"),
    ),
    min_columns=10,
)

_C = PSS_CON.names

TYPE, MACHINE, K, TW, T1, T2, T3, T4, VMAX, VMIN = (
    _C[n] for n in ("type", "machine", "K", "Tw", "T1", "T2", "T3", "T4", "Vmax", "Vmin"))
TWN, T5, T6, INPUT, INPUT2, K2, TIN1, TIN2, VCU, VCL = (
    _C[n] for n in ("Twn", "T5", "T6", "input", "input2", "K2", "Tin1", "Tin2", "VCU", "VCL"))
A1, A2, A3, A4, A5, A6 = (_C[f"A{k}"] for k in range(1, 7))

#: Derived slots: filter order and denominator coefficients d_1..d_4, cut-off window.
FN, FD1, FD2, FD3, FD4, CUT_LO, CUT_HI = range(PSS_CON.width, PSS_CON.width + 7)
NP = PSS_CON.width + 7

#: ``params`` keys ``pss_con.<name>`` that may vary over the batch: every numeric column
#: but the type, the machine and the input codes.
BATCH_COLUMNS = {c.name: k for k, c in enumerate(PSS_CON.columns)
                 if c.name not in ("type", "machine", "input", "input2")}
