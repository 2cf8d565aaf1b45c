"""Where numba keeps synergrid's compiled machine code.

numba's ``cache=True`` decides whether a cached compilation is still valid from the
timestamp of the file that defines the jitted function only.  synergrid's compiled step
calls jitted functions of other modules (machine, exciter, controller blocks), so after
an edit of one of those a stale compilation could run silently.  Keying the cache folder
by a digest of the whole package source makes every edit start from a fresh cache,
while an unchanged installation keeps reusing its compilations across processes.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent


def source_digest(root: Path = PACKAGE) -> str:
    """A short digest of every ``.py`` file under ``root`` (names and contents)."""
    h = hashlib.sha1()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def cache_root() -> Path:
    """The user's cache folder (``$XDG_CACHE_HOME`` or ``~/.cache``) for synergrid."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "synergrid"


def configure() -> None:
    """Point numba's cache at a folder keyed by the source digest.

    A ``NUMBA_CACHE_DIR`` the user set is respected.  Works whether or not numba has
    been imported already (its ``config.CACHE_DIR`` is read when a function is cached).
    """
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    folder = str(cache_root() / f"numba-{source_digest()}")
    os.environ["NUMBA_CACHE_DIR"] = folder
    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.CACHE_DIR = folder
