"""What a reproduction study returns and how it is written: claims with verdicts, figures
(PNG and SVG), tables (CSV) and ``result.json``.

A study's ``run(*, out_dir, quick, progress)`` returns a :class:`StudyResult` (or any
object with ``claims``, a list of dicts, ``figures`` and ``tables``, lists of paths, and
``system``, ``scenario``, ``controllers``); :func:`normalise` checks it and makes the
:class:`StudyResult` written to ``result.json``.  A claim dict has the fields of
:data:`CLAIM_FIELDS`:

- ``id``: short and unique within the study;
- ``claim``: what the dissertation says, in words;
- ``dissertation``: its number(s) (a float, a list or a dict; None where it gives none);
- ``ours``: our number(s), same shape;
- ``verdict``: one of :data:`VERDICTS`;
- ``reason``: why the verdict, and what explains a difference;
- ``readings``: the open points (M-, R-, N-points of docs/theory.md §10) and the
  assumptions the numbers depend on.

A study may also hand back ``shown``: tables the report prints in its section (each a dict
of ``title``, ``columns`` and ``rows``, checked by :func:`shown_table`), for a table whose
every row the reader needs (the robust study's summary.csv); the rest of its tables are
listed by file name.

A claim may also have ``under``: the same claim judged under other combinations of
readings (:func:`under`), a list of ``{"readings", "verdict", "ours"}`` dicts.  The
claim's own verdict is that of the default readings; the report's readings matrix lists,
per claim, the combinations under which it holds and those under which it does not.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from synergrid._io import write_atomic, write_csv
from synergrid.errors import SynergridError

#: The verdicts a claim can have.
VERDICTS = ("reproduced", "reproduced in order only", "differs", "new result")
#: The verdict of a study that could not run (its module is missing, or it failed).
NOT_RUN = "not run"
#: The fields of a claim.
CLAIM_FIELDS = ("id", "claim", "dissertation", "ours", "verdict", "reason", "readings")
#: A ratio ours/dissertation within [1/x, x] counts as "reproduced" for a number.
RATIO_TOLERANCE = 1.25


@dataclass
class StudyResult:
    """One study's outcome: what every study returns and what ``result.json`` holds.

    ``study`` names it (the registry's name once :func:`normalise` has checked it);
    ``title`` and ``chapter`` come from the registry.  ``status`` is "ok" or
    :data:`NOT_RUN` (then ``error`` says why and there are no claims).  ``claims`` are
    dicts of :data:`CLAIM_FIELDS` (:func:`claim`), ``figures`` and ``tables`` the files
    written.  ``system``, ``scenario`` and ``controllers`` describe the study for the
    report, derived from the objects it ran (:mod:`synergrid.studies.describe`);
    ``seconds`` is its wall time; ``retuned`` what ``--retune`` did; ``shown`` the tables
    the report prints in full (:func:`shown_table`); ``integrator`` the integrator
    ``--method`` asked for (``requested``: method, rtol, dt; None for the studies' own)
    and every one its runs took (``ran``, each once:
    :meth:`synergrid.tuning.objective.Integrator.as_dict` with its ``text``).

    A study with more to hand back (its runs, a table of them) subclasses this type;
    ``result.json`` holds the fields of this class only (:data:`SAVED`).
    """

    study: str
    title: str = ""
    chapter: str = ""
    status: str = "ok"
    claims: list[dict] = field(default_factory=list)
    figures: list = field(default_factory=list)
    tables: list = field(default_factory=list)
    system: str = ""
    scenario: str = ""
    controllers: str = ""
    quick: bool = False
    seconds: float = 0.0
    error: str = ""
    retuned: dict = field(default_factory=dict)
    shown: list = field(default_factory=list)
    integrator: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The fields of ``result.json`` (:data:`SAVED`) as plain JSON values."""
        return {k: _plain(getattr(self, k)) for k in SAVED}

    @classmethod
    def from_dict(cls, data: Mapping) -> "StudyResult":
        return cls(**{k: data[k] for k in SAVED if k in data})

    def to_pandas(self):
        """The claims as a DataFrame, one row per claim."""
        import pandas as pd

        return pd.DataFrame(self.claims, columns=list(CLAIM_FIELDS))


#: The fields of :class:`StudyResult` that ``result.json`` holds (a subclass's own
#: fields, its runs, stay in memory).
SAVED = tuple(f.name for f in fields(StudyResult))


def claim(id: str, claim: str, dissertation, ours, verdict: str, reason: str,
          readings: Sequence[str] | str, under: Sequence[dict] = ()) -> dict:
    """A claim dict, checked; ``under`` its verdicts under other readings (:func:`under`)."""
    if verdict not in VERDICTS:
        raise SynergridError(f"claim {id}: verdict {verdict!r} is not one of {VERDICTS}")
    readings = [readings] if isinstance(readings, str) else list(readings)
    out = {"id": id, "claim": claim, "dissertation": _plain(dissertation), "ours": _plain(ours),
           "verdict": verdict, "reason": reason, "readings": readings}
    if under:
        out["under"] = list(under)
    return out


def under(readings: str, verdict: str, ours: str) -> dict:
    """One entry of a claim's ``under``: the claim's ``verdict`` and our numbers
    (``ours``, text) under the combination of readings ``readings`` (text)."""
    if verdict not in VERDICTS:
        raise SynergridError(f"under {readings}: verdict {verdict!r} is not one of {VERDICTS}")
    return {"readings": str(readings), "verdict": verdict, "ours": str(ours)}


def shown_table(title: str, columns: Sequence[str], rows: Sequence[Sequence]) -> dict:
    """A table the report prints in the study's section (a study's ``shown``): its
    ``title``, ``columns`` and ``rows`` (each as long as ``columns``)."""
    columns = [str(c) for c in columns]
    rows = [list(r) for r in rows]
    bad = [r for r in rows if len(r) != len(columns)]
    if bad:
        raise SynergridError(f"table {title!r}: a row of {len(bad[0])} cells for "
                             f"{len(columns)} columns: {bad[0]}")
    return {"title": str(title), "columns": columns, "rows": _plain(rows)}


def holds(verdict: str) -> bool:
    """Whether a verdict counts as the claim holding in the readings matrix (reproduced,
    in value or in order)."""
    return verdict in VERDICTS[:2]


def value_verdict(dissertation: Sequence[float], ours: Sequence[float]) -> str:
    """The verdict of numbers against the dissertation's: "reproduced" if every ratio is
    within :data:`RATIO_TOLERANCE` and their order (ascending) is the same; "reproduced in
    order only" if only the order is; else "differs".  A non-finite value differs."""
    d = np.asarray(dissertation, dtype=float)
    o = np.asarray(ours, dtype=float)
    if not np.all(np.isfinite(o)):
        return "differs"
    if d.size > 1 and not np.array_equal(np.argsort(d, kind="stable"),
                                         np.argsort(o, kind="stable")):
        return "differs"
    ratio = o / d
    if np.all((ratio <= RATIO_TOLERANCE) & (ratio >= 1.0 / RATIO_TOLERANCE)):
        return "reproduced"
    return "reproduced in order only" if d.size > 1 else "differs"


def where_it_holds(c: Mapping) -> str:
    """For a claim that does not hold under the default readings: the readings under which
    it does (each combination of its ``under`` that holds, named by what it changes from
    the default, the first entry), or that it holds under none of those run; "" for a
    claim that holds, or one judged under nothing else."""
    judged = list(c.get("under", ()))
    if holds(c["verdict"]) or c["verdict"] == VERDICTS[3] or len(judged) < 2:
        return ""
    default = judged[0]["readings"].split("; ")
    changed = ["; ".join(p for p in u["readings"].split("; ") if p not in default)
               for u in judged[1:] if holds(u["verdict"])]
    if not changed:
        return (f"it holds under none of the {len(judged)} combinations of readings run "
                "(readings matrix)")
    return "it holds when " + " / ".join(changed) + " (readings matrix)"


def normalise(study: str, title: str, chapter: str, out, *, quick: bool,
              seconds: float) -> StudyResult:
    """A study's returned object as a checked :class:`StudyResult`; the reason of a claim
    that does not hold gains where it does (:func:`where_it_holds`), and a claim that
    differs without any reason is refused."""
    try:
        claims = [dict(c) for c in out.claims]
        figures = [str(p) for p in out.figures]
        tables = [str(p) for p in out.tables]
    except (AttributeError, TypeError):
        raise SynergridError(f"study {study}: run() must return an object with claims, "
                             "figures and tables") from None
    seen = set()
    for c in claims:
        missing = [f for f in CLAIM_FIELDS if f not in c]
        if missing:
            raise SynergridError(f"study {study}: claim {c.get('id', '?')} lacks "
                                 f"{', '.join(missing)}")
        if c["verdict"] not in VERDICTS:
            raise SynergridError(f"study {study}: claim {c['id']} has verdict "
                                 f"{c['verdict']!r}, not one of {VERDICTS}")
        for u in c.get("under", ()):
            if u.get("verdict") not in VERDICTS or "readings" not in u:
                raise SynergridError(f"study {study}: claim {c['id']} has an entry of "
                                     f"'under' without readings or a known verdict: {u}")
        if c["id"] in seen:
            raise SynergridError(f"study {study}: claim id {c['id']} appears twice")
        seen.add(c["id"])
        where = where_it_holds(c)
        if where and where not in c["reason"]:
            c["reason"] = f"{c['reason']}; {where}" if c["reason"] else where
        if c["verdict"] == "differs" and not str(c["reason"]).strip():
            raise SynergridError(f"study {study}: claim {c['id']} differs without a reason "
                                 "(name the reading or the mechanism measured)")
        c["dissertation"], c["ours"] = _plain(c["dissertation"]), _plain(c["ours"])
        c["readings"] = _plain(c.get("readings"))
    shown = [shown_table(t["title"], t["columns"], t["rows"])
             for t in getattr(out, "shown", ())]
    return StudyResult(study=study, title=title, chapter=chapter, claims=claims,
                       figures=figures, tables=tables, shown=shown,
                       system=str(getattr(out, "system", "")),
                       scenario=str(getattr(out, "scenario", "")),
                       controllers=str(getattr(out, "controllers", "")),
                       quick=quick, seconds=round(seconds, 1))


def write_result(result: StudyResult, directory: str | Path) -> Path:
    """``result.json`` of a study, written atomically."""
    return write_atomic(Path(directory) / "result.json",
                        json.dumps(result.to_dict(), indent=1, allow_nan=False,
                                   ensure_ascii=False) + "\n")


def read_result(path: str | Path) -> StudyResult:
    path = Path(path)
    try:
        return StudyResult.from_dict(json.loads(path.read_text()))
    except (OSError, ValueError, TypeError) as exc:
        raise SynergridError(f"{path}: not a study result ({exc})") from None


def write_traces(path: str | Path, t: np.ndarray, series: Mapping[str, np.ndarray]) -> Path:
    """Every plotted trace as one CSV: a time column and one column per trace (all on the
    same time points)."""
    names = list(series)
    rows = [{"t_s": float(t[k]), **{n: float(series[n][k]) for n in names}}
            for k in range(len(t))]
    return write_csv(path, rows, ["t_s"] + names)


def _plain(value):
    """JSON-able numbers: numpy scalars and arrays to floats and lists; NaN/inf to None."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value
