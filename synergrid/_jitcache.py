"""Where numba keeps synergrid's compiled machine code.

numba's ``cache=True`` decides whether a cached compilation is still valid from the
timestamp of the file that defines the jitted function only.  synergrid's compiled step
calls jitted functions of other modules (machine, exciter, controller blocks) and freezes
module-level constants it reads, so after an edit of one of those a stale compilation
could run silently.  Keying the cache folder by a digest of the source that compiled
code can depend on makes every such edit start from a fresh cache, while an unchanged
installation keeps reusing its compilations across processes.

The top layers (command line, studies, tuning, analysis, learning, environments, plots)
sit above every compiled kernel: the one-way import rule means no kernel can read their
code, so their files are left out of the digest unless they use numba themselves, and
editing a study or a CLI command does not throw the compiled engine away.
"""

from __future__ import annotations

import hashlib
import os
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent


#: Layers above every compiled kernel (sub-packages or modules of the package root).
HOST_ONLY = frozenset({"cli", "studies", "tuning", "analysis", "learning", "envs", "plots.py"})


def _kernel_relevant(path: Path, root: Path) -> bool:
    if path.relative_to(root).parts[0] not in HOST_ONLY:
        return True
    return b"numba" in path.read_bytes()


def source_digest(root: Path = PACKAGE) -> str:
    """A short digest of the ``.py`` files under ``root`` that compiled code can depend on.

    Every file below the top layers counts (names and contents); a file of a top layer
    (:data:`HOST_ONLY`) counts only if it uses numba itself.
    """
    h = hashlib.sha1()
    for path in sorted(p for p in root.rglob("*.py") if _kernel_relevant(p, root)):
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
