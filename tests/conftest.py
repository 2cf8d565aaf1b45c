"""Shared fixtures: where the test data live, and the optional ../shared reference tree."""

from __future__ import annotations

from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
#: The reference tree beside the repository (absent on a plain clone).
SHARED = TESTS.parent.parent / "shared"


@pytest.fixture(scope="session")
def data_dir() -> Path:
    """tests/data: reference data copied into the repository."""
    return TESTS / "data"


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """<repo>/../shared; tests that need it are skipped when it is absent."""
    if not SHARED.is_dir():
        pytest.skip(f"{SHARED} is not present")
    return SHARED
