"""Off-screen figures for the studies (matplotlib's object API; pyplot is never touched)."""

from __future__ import annotations

from pathlib import Path

from synergrid.errors import SynergridError
from synergrid.plots import FORMATS


def new_figure(rows: int, title: str, cols: int = 1, width: float = 9.0, height: float = 2.6):
    """A constrained-layout Figure with ``rows`` x ``cols`` axes sharing the time axis."""
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise SynergridError("figures need matplotlib: pip install 'synergrid[plot]'") from None
    fig = Figure(figsize=(width, height * rows + 0.6), layout="constrained")
    fig.subplots(rows, cols, sharex=True, squeeze=False)
    fig.suptitle(title, fontsize="medium")
    return fig


def save_figure(fig, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` (.png or .svg, by suffix), creating the folder."""
    path = Path(path)
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise SynergridError(f"cannot save a figure as {path.name}: the file must end in "
                             f"{' or '.join(FORMATS)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format=fmt, dpi=110)
    return path
