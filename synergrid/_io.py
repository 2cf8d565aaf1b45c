"""Files written atomically: a reader (or a run resumed after a kill) never sees half a file.

Every result, checkpoint and scenario file synergrid writes goes through
:func:`write_atomic`: the text goes to a temporary file in the target's folder, which is
then renamed over the target (``os.replace`` is atomic on one file system); the temporary
file is removed if anything fails.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def write_atomic(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` (its folder created if needed) atomically; returns the path.

    OSError propagates, for the caller to turn into its own clear message.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="", encoding="utf-8") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
