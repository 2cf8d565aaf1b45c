"""Rebuild tests/data/pst/ from the PST data files in ../shared/refs/pst-data/.

Every data file is read with synergrid's PST reader and written back with synergrid's
own writer (gzip-compressed), so the tests can run without ../shared and without
redistributing the original files; SUMMARY.md (the row counts made in Octave) is
copied as given.  Run from anywhere: ``python tests/data/pst/regenerate.py``.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE.parents[3] / "shared" / "refs" / "pst-data"


def main() -> int:
    from synergrid.case import read_pst, write_pst

    if not SOURCE.is_dir():
        print(f"{SOURCE} not found", file=sys.stderr)
        return 1
    for original in sorted(SOURCE.glob("*/*.m")):
        target = HERE / original.parent.name / (original.name + ".gz")
        target.parent.mkdir(exist_ok=True)
        write_pst(read_pst(original), target)
        print(target.relative_to(HERE))
    shutil.copyfile(SOURCE / "SUMMARY.md", HERE / "SUMMARY.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
