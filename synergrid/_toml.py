"""TOML in and out: the standard library's ``tomllib`` (Python >= 3.11) or its backport
``tomli`` for reading, ``tomli-w`` for writing.

One home for the version switch, so that every module of the package imports on
Python 3.10, where ``tomllib`` does not exist.
"""

from __future__ import annotations

try:
    import tomllib as _reader
except ModuleNotFoundError:  # Python 3.10: the same parser, published as tomli
    import tomli as _reader

import tomli_w

#: Raised by :func:`loads` on text that is not TOML (a ``ValueError``).
TOMLDecodeError = _reader.TOMLDecodeError
#: TOML text → nested dicts and lists.
loads = _reader.loads
#: Nested dicts and lists (str, int, float, bool values) → TOML text.
dumps = tomli_w.dumps

__all__ = ["TOMLDecodeError", "loads", "dumps"]
