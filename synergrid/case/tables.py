"""Column declarations of the PST/PAT data matrices.

Each PST matrix (``bus``, ``line``, ``mac_con``, ...) is declared once: its columns in
PST order with a short name, unit, meaning, default (used when a file gives fewer
columns) and the checks that apply (``positive``, ``nonnegative``, ``integer``).  The
network's matrices are declared here; the device tables are their device modules',
most derived from the models' ``ModelSpec`` s (``exc_con``'s types, ``svc_con``,
``shc_con``, ``svcm_ctrl``, ``ind_con``, ``mld_con``, ``statcom_con``).  The
reader pads short rows from these defaults, :mod:`synergrid.case.validate` derives its
range checks from them, and the PST writer generates its comment headers from them.

Bases: network quantities (``bus``, ``line``, ``load_con``, ``sw_con``) are per unit on
the system base ``basmva`` (100 MVA unless the file says otherwise); machine, exciter,
PSS, governor and induction-machine quantities are per unit on the device's own MVA
base (``mac_con`` column 3, ``ind_con`` column 3).  Angles in data files are degrees;
time constants are seconds.
"""

from __future__ import annotations

from synergrid.devices.exciters import EXC_CON, EXCITER_TYPES
from synergrid.devices.exciters.base import EXC_COMMON, ExciterLayout
from synergrid.devices.governors.columns import TG_CON
from synergrid.devices.induction import IND_CON, MLD_CON
from synergrid.devices.machine_columns import MAC_CON
from synergrid.devices.pss.columns import PSS_CON
from synergrid.devices.pss.psse import PSS_INPUT_CODES, PSS_INPUTS_RUN, input_refusal
from synergrid.devices.registry import device_tables
from synergrid.devices.spec import Column, TableSpec
from synergrid.devices.svc import SHC_CON, SVC_CON, SVCM_CTRL

__all__ = ["Column", "TableSpec", "ExciterLayout", "EXC_COMMON", "EXCITER_TYPES",
           "exciter_layout", "PSS_INPUT_CODES", "PSS_INPUTS_RUN", "input_refusal", "SPECS",
           "SCALARS", "BUS", "LINE", "MAC_CON", "EXC_CON", "PSS_CON", "TG_CON", "SVC_CON",
           "SHC_CON", "SVCM_CTRL", "IND_CON", "MLD_CON", "LOAD_CON", "IBUS_CON", "SW_CON"]


def _c(name, unit, meaning, default=0.0, **flags) -> Column:
    return Column(name, unit, meaning, default, **flags)


BUS = TableSpec(
    "bus",
    "buses: load-flow data and results (system base)",
    (
        _c("number", "-", "bus number", integer=True, positive=True),
        _c("V", "pu", "voltage magnitude (initial guess or set point)", 1.0),
        _c("angle", "deg", "voltage angle (initial guess)"),
        _c("Pg", "pu", "active generation"),
        _c("Qg", "pu", "reactive generation"),
        _c("Pl", "pu", "active load"),
        _c("Ql", "pu", "reactive load"),
        _c("G", "pu", "shunt conductance"),
        _c("B", "pu", "shunt susceptance (capacitive > 0)"),
        _c("type", "-", "1 swing, 2 generator (PV), 3 load (PQ)", 3.0, integer=True),
        _c("Qmax", "pu", "reactive generation upper limit", 9999.0),
        _c("Qmin", "pu", "reactive generation lower limit", -9999.0),
        _c("kV", "kV", "rated voltage"),
        _c("Vmax", "pu", "voltage upper limit", 1.5),
        _c("Vmin", "pu", "voltage lower limit", 0.5),
    ),
    min_columns=10,
)

LINE = TableSpec(
    "line",
    "lines and transformers (system base)",
    (
        _c("from_bus", "-", "from bus number", integer=True, positive=True),
        _c("to_bus", "-", "to bus number", integer=True, positive=True),
        _c("r", "pu", "series resistance", nonnegative=True),
        _c("x", "pu", "series reactance"),
        _c("b", "pu", "total line charging susceptance", nonnegative=True),
        _c("tap", "-", "off-nominal tap ratio at the from end (0 means 1)"),
        _c("phase", "deg", "phase-shift angle"),
        _c("tapmax", "-", "maximum tap ratio"),
        _c("tapmin", "-", "minimum tap ratio"),
        _c("tapstep", "-", "tap step size"),
    ),
    min_columns=5,
)

def exciter_layout(name: str) -> ExciterLayout:
    """The :class:`ExciterLayout` of the exciter type called ``name``."""
    for lay in EXCITER_TYPES.values():
        if lay.name == name:
            return lay
    raise KeyError(f"no exciter type {name!r}")


LOAD_CON = TableSpec(
    "load_con",
    "non-conforming loads: fractions of the bus load",
    (
        _c("bus", "-", "bus number", integer=True, positive=True),
        _c("p_const_P", "-", "fraction of active load as constant power", nonnegative=True),
        _c("q_const_P", "-", "fraction of reactive load as constant power", nonnegative=True),
        _c("p_const_I", "-", "fraction of active load as constant current", nonnegative=True),
        _c("q_const_I", "-", "fraction of reactive load as constant current", nonnegative=True),
    ),
    min_columns=5,
)

IBUS_CON = TableSpec(
    "ibus_con",
    "infinite-bus flags, one per machine (1: the machine is an infinite bus)",
    (_c("flag", "-", "1 if the machine is an infinite bus", integer=True, nonnegative=True),),
    min_columns=1,
    vector=True,
)

SW_CON = TableSpec(
    "sw_con",
    "switching sequence: rows are times with an action and a new time step",
    (
        _c("t", "s", "time of the row", nonnegative=True),
        _c("bus", "-", "fault bus (near end of the faulted line)", integer=True, nonnegative=True),
        _c("far_bus", "-", "far end of the faulted line", integer=True, nonnegative=True),
        _c("z0", "pu", "zero-sequence fault impedance"),
        _c("z2", "pu", "negative-sequence fault impedance"),
        _c("fault_type", "-", "0 three-phase, 1 LG, 2 LLG, 3 LL, 4 loss of line, "
           "5 loss of load, 6 no fault, 7 three-phase without loss of line",
           integer=True, nonnegative=True),
        _c("dt", "s", "time step requested from this row on", nonnegative=True),
    ),
    min_columns=7,
)

#: Every matrix synergrid understands, by its PST variable name, in file order.
SPECS: dict[str, TableSpec] = {
    s.name: s
    for s in (BUS, LINE, MAC_CON, EXC_CON, PSS_CON, TG_CON, SVC_CON, SHC_CON, SVCM_CTRL,
              IND_CON, MLD_CON, LOAD_CON, IBUS_CON, SW_CON)
}
#: The tables of the device types that declare their own (``DeviceType.table``, from the
#: model's ``ModelSpec``: a STATCOM's ``statcom_con``).
SPECS.update(device_tables())

#: Scalar settings a PST file may assign, with their defaults.
SCALARS: dict[str, float] = {"basmva": 100.0, "sys_freq": 60.0}
