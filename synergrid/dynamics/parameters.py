"""Filling a device type's batched parameter array from its PST table and the overrides."""

from __future__ import annotations

import numpy as np


def fill_columns(p: np.ndarray, table, columns: dict[str, int], overrides: dict) -> None:
    """Copy each named column of ``table`` into slot ``columns[name]`` of ``p`` (B, n, NP).

    ``overrides[name]``, when given, replaces the column: shape (B,) or (B, n), one value
    per batch element (and device), as passed to ``build(params={"table.name": ...})``.
    """
    for name, slot in columns.items():
        value = overrides.get(name)
        p[..., slot] = table[name] if value is None else value
