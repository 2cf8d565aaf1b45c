"""The catalogue of built-in cases: the dissertation's test systems as PST data files.

Each case is a PST ``.m`` file in ``synergrid/cases/data/`` (readable by PST itself)
whose comments say where every block of numbers comes from; ``docs/cases.md``
describes them.  :func:`load` reads a file with the tokenising PST reader (never
executing it) and validates it, so a built-in case is checked exactly like a user's.
The data files are package data of :mod:`synergrid.cases` (whose functions are these);
the catalogue lives in the case layer so that :func:`synergrid.case.load_case` can name
built-in cases without importing upward.

>>> from synergrid import cases
>>> cases.names()
['smib', 'smib_svc', 'wscc9', 'kundur', 'kundur_svc', 'ieee50']
>>> case = cases.load("wscc9")
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from synergrid.case.model import Case
from synergrid.case.pst import read_pst
from synergrid.case.validate import validate
from synergrid.errors import SynergridError

#: The package whose ``data/`` folder holds the files.
DATA_PACKAGE = "synergrid.cases"

#: One-line description of each built-in case, in the order of the dissertation.
_DESCRIPTIONS: dict[str, str] = {
    "smib": "single machine to an infinite bus over two lines (appendix A, chapter 3)",
    "smib_svc": "smib with Table 4.1 machine data and an SVC at bus 2 (chapter 4)",
    "wscc9": "WSCC 3-machine 9-bus with an induction machine at bus 8 (appendix B)",
    "kundur": "Kundur two-area, four 900 MVA machines, 1.6 pu shunt at bus 101 (appendix C)",
    "kundur_svc": "kundur with the appendix-A SVC at bus 101 (chapter 4)",
    "ieee50": "50-machine 145-bus: PST data50m network, appendix-D machines (chapter 3)",
}


def names() -> list[str]:
    """Names of the built-in cases, in the order the dissertation introduces them."""
    return list(_DESCRIPTIONS)


def _check(name: str) -> None:
    if name not in _DESCRIPTIONS:
        raise SynergridError(
            f"no built-in case {name!r}; the built-in cases are {', '.join(_DESCRIPTIONS)}")


def path(name: str) -> Path:
    """The PST data file of built-in case ``name``."""
    _check(name)
    return Path(str(resources.files(DATA_PACKAGE).joinpath("data", f"{name}.m")))


def load(name: str) -> Case:
    """Read, validate and return built-in case ``name`` (a fresh copy on every call)."""
    case = read_pst(path(name))
    validate(case)
    case.name = name
    return case


def info(name: str) -> dict[str, str | int]:
    """A one-line description and the device counts of built-in case ``name``."""
    counts = load(name).summary()
    return {"name": name, "description": _DESCRIPTIONS[name], **counts}


__all__ = ["names", "load", "info", "path"]
