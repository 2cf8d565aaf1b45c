"""Every citation of docs/theory.md in the package and the tests resolves inside the repository.

A docstring cites ``docs/theory.md §2.3`` (a heading), ``docs/theory.md §10 M6`` (a decision
of §10) or ``docs/theory.md eq (4.4)`` (an equation number written in theory.md); none may
cite the design notes, which a user of the package does not have.
"""

from __future__ import annotations

import re
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
THEORY = REPO / "docs" / "theory.md"
CITE = re.compile(r"docs/theory\.md\s+(?:§(?P<sec>S|\d+(?:\.\d+)?)(?:\s+(?P<item>[MRPNC]\d+))?"
                  r"|eq \((?P<eq>\d+\.\d+)\))")


def sources() -> list[Path]:
    return [p for root in ("synergrid", "tests") for p in (REPO / root).rglob("*")
            if p.suffix in (".py", ".m") and p.is_file()]


def headings() -> dict[str, str]:
    """Section number -> the text under that heading, up to the next heading of any level."""
    out: dict[str, str] = {}
    current = None
    for line in THEORY.read_text(encoding="utf-8").splitlines():
        m = re.match(r"#{2,4}\s+(S|\d+(?:\.\d+)?)\.?\s", line)
        if m:
            current = m.group(1)
            out[current] = ""
        elif current is not None:
            out[current] += line + "\n"
    return out


def citations() -> list[tuple[str, re.Match]]:
    found = []
    for path in sources():
        text = path.read_text(encoding="utf-8")
        found += [(f"{path.relative_to(REPO)}:{text.count(chr(10), 0, m.start()) + 1}", m)
                  for m in CITE.finditer(text)]
    return found


def test_the_sections_are_those_of_the_design_notes():
    have = headings()
    expected = ["0.1", "0.2", "0.3"] + [f"1.{k}" for k in range(1, 6)] + \
        [f"2.{k}" for k in range(1, 7)] + [f"3.{k}" for k in range(1, 5)] + \
        [f"4.{k}" for k in range(1, 4)] + ["5.1", "5.2", "6", "7", "8"] + \
        [f"9.{k}" for k in range(1, 6)] + ["10", "11.1", "11.2", "11.3", "S"]
    assert [s for s in expected if s not in have] == []


def test_every_citation_resolves():
    have = headings()
    theory = THEORY.read_text(encoding="utf-8")
    bad = []
    cites = citations()
    assert len(cites) > 80  # the package cites theory.md throughout
    for where, m in cites:
        sec, item, eq = m.group("sec"), m.group("item"), m.group("eq")
        if eq is not None:
            ok = f"({eq})" in theory or f"eq {eq}" in theory
        elif sec not in have and not any(h.startswith(sec + ".") for h in have):
            ok = False
        else:
            ok = item is None or re.search(rf"\b{item}\b", have.get(sec, "")) is not None
        if not ok:
            bad.append(f"{where}: {m.group(0)}")
    assert bad == []


def test_no_citation_of_files_users_do_not_have():
    stale = [str(p.relative_to(REPO)) for p in sources()
             if "math.md" in p.read_text(encoding="utf-8") and p.name != Path(__file__).name]
    assert stale == []
