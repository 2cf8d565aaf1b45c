"""Splitting PSS/E text records into fields, keeping the file and line of each.

PSS/E RAW and DYR files share one lexical form: fields are separated by commas or
blanks, text fields sit in single (or double) quotes and may contain blanks, commas and
slashes, two commas with nothing between them leave a field at its default, and a slash
outside quotes ends the data of the line (RAW) or of the record (DYR); what follows it
is a comment.  Numbers may use a Fortran ``D`` exponent.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from synergrid.errors import CaseFormatError

_TOKEN = re.compile(r"""'[^']*'|"[^"]*"|,|/|\s+|[^,\s'"/]+""")


@dataclass(frozen=True)
class Field:
    """One field of a record: its text (``None`` when left empty) and its source line."""

    text: str | None
    line: int
    quoted: bool = False


def split_fields(text: str, line: int, file: str) -> tuple[list[Field], bool]:
    """The fields of one line and whether a ``/`` (end of data) was met on it."""
    fields: list[Field] = []
    pending: Field | None = None
    pos = 0
    while pos < len(text):
        match = _TOKEN.match(text, pos)
        if match is None:     # an opening quote with no closing quote
            raise CaseFormatError(f"unterminated quoted text starting {text[pos:pos + 20]!r}",
                                  file, line)
        tok = match.group()
        pos = match.end()
        if tok == "/":
            if pending is not None:
                fields.append(pending)
            return fields, True
        if tok == ",":
            fields.append(pending if pending is not None else Field(None, line))
            pending = None
        elif tok.isspace():
            continue
        else:
            if pending is not None:           # blank-separated fields
                fields.append(pending)
            quoted = tok[0] in "'\""
            pending = Field(tok[1:-1] if quoted else tok, line, quoted)
    if pending is not None:
        fields.append(pending)
    return fields, False


def number(f: Field, file: str, what: str) -> float:
    """The value of a numeric field; a text field or a malformed number is a CaseFormatError."""
    if f.text is None:
        raise CaseFormatError(f"{what} is empty", file, f.line)
    try:
        value = float(f.text.replace("D", "E").replace("d", "e"))
    except ValueError:
        raise CaseFormatError(f"{what} = {f.text!r} is not a number", file, f.line) from None
    if not math.isfinite(value):
        raise CaseFormatError(f"{what} = {f.text!r} is not a finite number", file, f.line)
    return value


def integer(f: Field, file: str, what: str) -> int:
    """The value of a whole-number field (bus numbers, codes, status flags)."""
    value = number(f, file, what)
    if value != int(value):
        raise CaseFormatError(f"{what} = {f.text!r} is not a whole number", file, f.line)
    return int(value)
