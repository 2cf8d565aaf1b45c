"""The kernel protocol (docs/architecture.md, "The kernel protocol"): the structures the
system level passes between modules are read by name, never by position.

Two checks over the source (ast): no integer-literal subscript (``W[5]``, ``S[-1]``) and no
positional unpacking (``a, b = S``) of a protocol name in the engine and the tests; and
every field of every protocol structure is documented in its class docstring.  A third
one builds the structures of a small case and checks that their fields are what the
docstrings and the kernels say they are.
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import importlib
import inspect
from enum import IntEnum
from pathlib import Path

import numpy as np
import pytest
from numba import njit

from synergrid import cases
from synergrid.devices import machines
from synergrid.dynamics import build
from synergrid.engine.integrator import element as compiled_element
from synergrid.network.topology import Topology

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "synergrid"
#: Where positional access to a protocol structure is refused.
SCOPE = [PACKAGE / "simulate", PACKAGE / "engine", PACKAGE / "devices",
         PACKAGE / "network" / "reduction.py", PACKAGE / "analysis", ROOT / "tests"]
#: Names a protocol structure goes by, bare (``S[0]``) or as an attribute
#: (``system.offsets[3]``, ``self._W[5]``).
NAMES = {"S", "P", "A", "W", "CW", "C", "net", "O", "offsets", "static", "element", "work",
         "outputs", "stage", "works"}
#: As attributes only these (``lm.C[0]`` is a matrix row, not a structure); a leading
#: underscore is ignored, so ``self._S`` counts as ``S``.
ATTRIBUTES = {"offsets", "outputs", "S", "P", "A", "W", "CW", "net", "O"}
#: The modules that define protocol structures.
OWNERS = ["synergrid.engine.protocol", "synergrid.network.reduction",
          "synergrid.analysis.modal"]


def _files() -> list[Path]:
    out = []
    for where in SCOPE:
        out += [where] if where.is_file() else sorted(where.rglob("*.py"))
    return out


def _protocol_name(node: ast.AST) -> str | None:
    """The protocol name ``node`` refers to, or None."""
    if isinstance(node, ast.Name) and node.id in NAMES:
        return node.id
    if isinstance(node, ast.Attribute) and node.attr.lstrip("_") in ATTRIBUTES:
        return node.attr
    return None


def _integer_literal(node: ast.AST) -> bool:
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
        node = node.operand
    return isinstance(node, ast.Constant) and type(node.value) is int


def positional_uses(source: str, filename: str) -> list[str]:
    """``file:line: what`` for each integer-literal subscript or positional unpacking of a
    protocol name in ``source``."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, ast.Subscript) and _integer_literal(node.slice):
            name = _protocol_name(node.value)
            if name is not None:
                found.append(f"{filename}:{node.lineno}: {ast.unparse(node)}")
        elif isinstance(node, ast.Assign):
            if any(isinstance(t, ast.Tuple) for t in node.targets) and \
                    _protocol_name(node.value) is not None:
                found.append(f"{filename}:{node.lineno}: {ast.unparse(node)} (unpacked "
                             "positionally)")
    return sorted(found, key=lambda text: int(text.split(":")[1]))


def test_the_check_finds_positional_uses():
    """The checker itself: each kind of positional access is caught, names are not."""
    bad = ("W[13][5][:] = lines\nE = W[0]\nx = system.offsets[3]\nctl = self._A[-1]\n"
           "models, exc_mac = S\n")
    assert len(positional_uses(bad, "bad.py")) == 5
    assert positional_uses(bad, "bad.py")[0].startswith("bad.py:1: ")
    good = ("W.ctl.lines[:] = lines\nE = W.E\nx = system.offsets.svc\nrow = lm.C[0]\n"
            "ctl = self._A.ctl\nfor b in range(3):\n    w = works[b]\n")
    assert positional_uses(good, "good.py") == []


def test_no_positional_access_to_protocol_structures():
    found = []
    for path in _files():
        found += positional_uses(path.read_text(), str(path.relative_to(ROOT)))
    assert not found, "read protocol structures by name:\n" + "\n".join(found)


#: The most positional arguments a function of the engine may take: more travel as the
#: named structures of :mod:`synergrid.engine.protocol` (``StepControl``, ...).
MAX_POSITIONAL = 12


def long_signatures(source: str, filename: str, limit: int = MAX_POSITIONAL) -> list[str]:
    """``file:line: name takes n positional arguments`` for each function of ``source``
    with more than ``limit`` (``self`` and ``cls`` not counted)."""
    found = []
    for node in ast.walk(ast.parse(source, filename)):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
            names = [a.arg for a in node.args.posonlyargs + node.args.args]
            n = len([a for a in names if a not in ("self", "cls")])
            if n > limit:
                found.append(f"{filename}:{node.lineno}: {getattr(node, 'name', 'lambda')} "
                             f"takes {n} positional arguments")
    return found


def test_the_signature_check_counts_positional_arguments():
    many = ", ".join(f"a{k}" for k in range(13))
    source = (f"def f({many}):\n    pass\n"
              f"def g(self, {', '.join(f'a{k}' for k in range(12))}, *, b=1):\n    pass\n")
    assert long_signatures(source, "x.py") == ["x.py:1: f takes 13 positional arguments"]


def test_no_engine_function_takes_more_than_twelve_positional_arguments():
    found = []
    for path in sorted((PACKAGE / "engine").rglob("*.py")):
        found += long_signatures(path.read_text(), str(path.relative_to(ROOT)))
    assert not found, "pass a named structure instead:\n" + "\n".join(found)


def _structures() -> list[type]:
    """Every NamedTuple class and IntEnum defined in the protocol's modules."""
    out = []
    for name in OWNERS:
        module = importlib.import_module(name)
        for _, obj in inspect.getmembers(module, inspect.isclass):
            if obj.__module__ != name:
                continue
            if (issubclass(obj, tuple) and hasattr(obj, "_fields")) or issubclass(obj, IntEnum):
                out.append(obj)
    return out


def test_the_structures_are_found():
    names = {cls.__name__ for cls in _structures()}
    assert {"Static", "Element", "BatchParams", "Work", "Offsets", "Stage", "Network",
            "ControllerStatic", "ControllerWork", "Outputs", "Method", "StatusCode"} <= names


@pytest.mark.parametrize("cls", _structures(), ids=lambda c: c.__name__)
def test_every_field_is_documented(cls):
    """A structure's docstring names each of its fields as ``name``; an enum says what
    its members code."""
    doc = inspect.getdoc(cls) or ""
    if issubclass(cls, IntEnum):
        assert cls.__doc__ and doc.strip(), f"{cls.__name__} has no docstring"
        return
    missing = [f for f in cls._fields if f"``{f}``" not in doc]
    assert not missing, f"{cls.__module__}.{cls.__name__}: undocumented fields {missing}"


@njit(_nrt=False)       # as the step loop calls it: no reference counting
def _element_scalars(A, b):
    P = compiled_element(A, b)
    return P.exc[1, 3], P.lo[-1], P.mac[0, 2], P.brk[0]


def test_the_structures_carry_what_they_name():
    """Built structures agree with the System they come from, field by field."""
    from synergrid.engine.integrator import element
    from synergrid.engine.protocol import OUT_SIGNALS, Out, Outputs

    system = build(cases.load("kundur"), params={"exc_con.KA": np.array([100.0, 200.0])})
    S, A, W = system.static(), system.batch_arrays(), system.work_arrays()
    assert S.offsets.exc == system.models.size * machines.NS
    assert S.offsets.ctl == system.n_states
    assert S.offsets == system.offsets and S.pst_compat is False
    for b in range(2):
        P = system.element(b)
        assert np.array_equal(P.exc, system.exc_p[b]) and np.array_equal(P.lo, system.lo[b])
        assert P.SP is system.retained_loads.SP
        # element runs without reference counting inside the step loop, so its views
        # cannot be handed back to Python: its Python form is checked here, and its
        # compiled form (the overload that writes the registry's fields out) by the
        # scalars it reads.
        compiled = element(A, b)
        assert type(compiled) is type(P) and compiled._fields == P._fields
        assert all(np.array_equal(u, v) for u, v in zip(compiled, P))
        assert _element_scalars(A, b) == (P.exc[1, 3], P.lo[-1], P.mac[0, 2], P.brk[0])
    assert W.Vr.shape == (system.retained.size,) and W.E.size == system.source_bus.size
    assert W.ctl.lines.shape == (0,)
    net = system.network(Topology()).arrays()
    assert net.Y.shape == (system.source_bus.size,) * 2 and net.R.shape[0] == len(system.case.bus)
    O = Outputs.empty(system, 3)
    assert O.machine.shape == (3, 2, system.models.size, len(OUT_SIGNALS))
    assert O.V.dtype == complex and np.isnan(O.pss).all()
    assert [m.name for m in Out] == [name.upper() for name in OUT_SIGNALS]


_CACHED_CALL = """
import numpy as np
from synergrid import cases
from synergrid.dynamics import build
from synergrid.engine.integrator import _pst_final_efd as kernel
from synergrid.engine.protocol import N_OUT
system = build(cases.load("kundur"))
out = np.full((2, 1, system.models.size, N_OUT), -1.0)
out[0] = 7.0                                  # the previous row, copied where E_fd is no state
kernel(system.static(), system.exc_p[0], system.x0[0], 1, 0, out)   # reads Static by name
assert np.all(out[1, 0, system.exc_mac, 2] != -1.0)
print(sum(kernel.stats.cache_hits.values()), sum(kernel.stats.cache_misses.values()))
"""


def test_a_kernel_taking_named_tuples_is_cached_on_disk(tmp_path):
    """``cache=True`` still caches with named-tuple arguments: a second interpreter loads
    ``integrator._pst_final_efd`` (a Static in) from disk instead of compiling."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["NUMBA_CACHE_DIR"] = str(tmp_path)

    def run() -> tuple[int, int]:
        out = subprocess.run([sys.executable, "-c", _CACHED_CALL], env=env, text=True,
                             capture_output=True, check=True, timeout=600)
        hits, misses = out.stdout.split()
        return int(hits), int(misses)

    assert run() == (0, 1)
    assert run() == (1, 0)
