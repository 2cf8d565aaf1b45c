"""Every exciter, stabiliser and governor, and PSS/E's machines, is declared once, as a
ModelSpec in its module (synergrid.devices.spec), and what the case layer reads is derived
from it: the exc_con layouts, the DYR record declarations and their conversion, and
docs/models.md's model and parameter tables (which this test checks, or rewrites with
SYNERGRID_WRITE_DOCS=1)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest

from synergrid.case import tables
from synergrid.case.psse import MODELS
from synergrid.devices import catalog, exciters, governors, pss
from synergrid.devices.exciters.base import layout
from synergrid.devices.spec import ModelSpec, Param

DOC = Path(__file__).resolve().parents[1] / "docs" / "models.md"


def _blocks(text: str) -> dict[str, str]:
    return {m.group(1): m.group(2) for m in re.finditer(
        r"<!-- generated: (\w+) -->\n(.*?)<!-- end: \1 -->", text, re.S)}


def test_docs_parameter_tables_are_the_declarations():
    text = DOC.read_text()
    if os.environ.get("SYNERGRID_WRITE_DOCS"):
        for kind in catalog.DOC_KINDS:
            text = re.sub(rf"(<!-- generated: {kind} -->\n).*?(<!-- end: {kind} -->)",
                          lambda m, k=kind: m.group(1) + catalog.markdown(k) + m.group(2),
                          text, flags=re.S)
        DOC.write_text(text)
    blocks = _blocks(text)
    assert set(blocks) == set(catalog.DOC_KINDS)
    for kind, block in blocks.items():
        assert block == catalog.markdown(kind), f"docs/models.md's {kind} table is stale"


@pytest.mark.parametrize("kind, types", [("exciter", exciters.MODULES),
                                         ("pss", pss.TYPES), ("governor", governors.TYPES)])
def test_every_type_the_engine_runs_has_one_declaration_with_its_kernel(kind, types):
    specs = catalog.specs(kind)
    codes = [s.code for s in specs]
    assert len(set(codes)) == len(codes), "two declarations of one type code"
    run = {s.code: s for s in specs if s.kernel is not None}
    assert set(run) == set(types)
    for code, spec in run.items():
        module = types[code]
        assert spec.kernel is module.evaluate, spec.name
        assert spec.table == catalog.KINDS[kind]
        names = module.STATE_NAMES if kind != "exciter" else exciters.STATE_NAMES[code]
        assert tuple(spec.states) == tuple(names), spec.name


def test_exciter_layouts_are_derived_from_the_declarations():
    assert set(tables.EXCITER_TYPES) == set(exciters.SPECS)
    for code, spec in exciters.SPECS.items():
        lay = tables.EXCITER_TYPES[code]
        assert lay == layout(spec) and lay.code == code and lay.name == spec.name
        own = [p for p in spec.params if p.stored not in (None, *exciters.COMMON_COLUMNS)]
        assert [c.name for c in lay.columns] == [p.stored for p in own]
        assert [(c.unit, c.positive, c.nonnegative) for c in lay.columns] == \
            [(p.unit, p.positive, p.nonnegative) for p in own]


def test_dyr_declarations_are_derived_from_the_specs():
    with_dyr = [s for s in catalog.specs() if s.dyr is not None]
    assert {s.dyr for s in with_dyr} == set(MODELS)
    for spec in with_dyr:
        model = MODELS[spec.dyr]
        assert [p.name for p in model.params] == list(spec.dyr_record)
        assert model.ordered == spec.dyr_ordered and model.kind == spec.kind
        for p in model.params:
            declared = spec.dyr_param(p.name)
            assert (p.unit, p.meaning, p.check) == (declared.unit, declared.meaning,
                                                    declared.check)


def test_every_stored_parameter_names_a_column_of_its_table():
    for spec in catalog.specs():
        table = catalog.TABLES[spec.table]
        for p in spec.params:
            if p.stored is not None:
                k = catalog.column_index(spec, p.stored)
                assert 2 <= k < table.width, (spec.name, p.name)
        stored = [p.stored for p in spec.params if p.stored is not None]
        assert len(set(stored)) == len(stored), f"{spec.name}: two parameters, one column"


def test_a_declaration_refuses_what_it_cannot_mean():
    with pytest.raises(ValueError, match="declared twice"):
        ModelSpec("X", "exciter", "exc_con", 99, "", (Param("A", "-", ""),) * 2)
    with pytest.raises(ValueError, match="not declared"):
        ModelSpec("X", "exciter", "exc_con", 99, "", (Param("A", "-", ""),), dyr="X",
                  dyr_record=("A", "B"))
    taken = exciters.SPECS[0]
    clash = ModelSpec("X", "exciter", "exc_con", taken.code, "", ())
    with pytest.raises(ValueError, match="smpexc's"):
        catalog.register(clash)


def test_the_parameter_slots_are_derived_from_the_declarations():
    """An exciter's parameter row mirrors its own exc_con columns (own column k in slot
    HEAD + k, from its declaration) and keeps the slots it derives past them; each slot
    constant a module names after a column is that column's slot (names, not positions)."""
    import types

    from synergrid.devices.exciters.base import DERIVED, HEAD, column_slots, own_columns

    for code, mod in exciters.MODULES.items():
        assert isinstance(mod, types.ModuleType)          # the built-in types
        spec = exciters.SPECS[code]
        slots = column_slots(spec.params)
        assert mod.SLOTS == slots == {c: HEAD + k
                                      for k, c in enumerate(own_columns(spec.params))}
        assert max(slots.values(), default=HEAD - 1) < DERIVED
        named = {n: getattr(mod, n) for n in slots if isinstance(getattr(mod, n, None), int)}
        assert named == {n: slots[n] for n in named}, spec.name
        derived = [v for n, v in vars(mod).items() if n.isupper() and isinstance(v, int)
                   and DERIVED <= v < mod.NP]
        assert len(derived) == len(set(derived)), spec.name
        assert all(v < mod.NP for v in slots.values()) and mod.NP <= exciters.NP


def test_every_machine_model_has_one_declaration():
    """PST's four machine models and PSS/E's two: one declaration each, with the engine's
    kernel; the columns they read are mac_con's, and the time constants the build checks
    are those the declarations say must be > 0."""
    from synergrid.devices import machines
    from synergrid.devices.machine_columns import MAC_CON, MODEL_NAMES

    specs = catalog.specs("machine")
    assert sorted(s.code for s in specs) == sorted(MODEL_NAMES)
    for spec in specs:
        assert spec.kernel is not None and spec.table == "mac_con"
        assert all(p.stored in MAC_CON.names for p in spec.params if p.stored is not None)
    pst = {s.name: s for s in specs if s.pst}
    assert all(s.kernel is machines.rates for s in pst.values())
    assert {n: s.pst for n, s in pst.items()} == {"classical": "mac_em", "two_axis": "mac_tra",
                                                  "subtransient": "mac_sub"}
    assert [p.name for p in pst["subtransient"].params if p.positive] == ["mva", "xdp", "Tdop",
                                                                        "Tdopp", "H"]


def _pst_archive(name: str):
    from synergrid.case import read_pst

    return read_pst(Path(__file__).resolve().parent / "data" / "pst" / "pst3_archive" / name)


def test_svc_induction_and_machine_slots_are_derived_from_the_declarations():
    """The SVCs', induction machines' and synchronous machines' parameter slots are named
    after their declarations (svc.SPECS, induction.SPEC, mac_con's columns): each module's
    slot map runs 0..NP-1, and a build puts each declared parameter a kernel reads into
    the slot of its name (on the system base where the model converts it)."""
    from synergrid import cases
    from synergrid.devices import induction, machine_columns, machines, svc
    from synergrid.dynamics import build

    for mod in (svc, induction, machine_columns):
        assert list(mod.SLOTS.values()) == list(range(mod.NP)), mod.__name__
    declared = {p.name for s in svc.SPECS for p in s.params}
    assert {n for n in svc.SLOTS if n in declared} == {"Bmax", "Bmin", "Kr", "Tr", "Tb", "Xc",
                                                       "Kp", "Ki"}

    pst = _pst_archive("datasmib_svc.m.gz")            # PST's svc (svc_con)
    p = build(pst).svc_p[0, 0]
    t = pst.svc_con
    for name in ("Kr", "Tr", "Tb"):
        assert p[svc.SLOTS[name]] == t[name][0], name
    for name in ("Bmax", "Bmin"):
        assert p[svc.SLOTS[name]] == t[name][0] * t.mva[0] / pst.basmva, name
    assert p[svc.SLOTS["type"]] == svc.PST
    tcr = cases.load("kundur_svc")                     # the TCR (shc_con + svcm_ctrl)
    p = build(tcr).svc_p[0, 0]
    assert p[svc.SLOTS["Xc"]] == tcr.shc_con.Xc[0]
    for name in ("Kp", "Ki"):
        assert p[svc.SLOTS[name]] == tcr.table("svcm_ctrl")[name][0], name
    assert p[svc.SLOTS["Xl"]] == tcr.shc_con.Xc[0] * tcr.shc_con.XlXc[0]

    motors = _pst_archive("data3m9b.m.gz")             # ind_con + mld_con
    system = build(motors)
    p = system.ind_p[0]
    for name in ("rs", "H"):
        assert list(p[:, induction.SLOTS[name]]) == list(motors.ind_con[name]), name
    mld = motors.mld_con
    for name in ("i1", "i2"):
        assert list(p[:, induction.SLOTS[name]]) == list(mld[name]), name
    scale = p[:, induction.F1] / mld.f1                # f1, f2 scaled alike (T_L = T_e)
    assert p[:, induction.F2] == pytest.approx(scale * mld.f2, rel=1e-12)
    assert list(p[:, induction.SLOTS["mpot"]]) == list(motors.basmva / motors.ind_con.mva)

    mac = motors.mac_con
    pm = build(motors, pst_compat=False).mac_p[0]
    read = [n for n in machine_columns.SLOTS if n in machine_columns.MAC_CON.names]
    for name in read:
        want = motors.basmva / mac.mva if name == "mva" else mac[name]
        if name in ("xqp", "xqpp", "Tqop", "Tqopp"):     # PST's defaults for zeros
            continue
        assert list(pm[:, machine_columns.SLOTS[name]]) == list(want), name
    assert machines.MPOT == machine_columns.SLOTS["mva"]
