"""Reproduce the dissertation: one call per study, one report for all.

>>> from synergrid.studies.reproduce import reproduce, write_report
>>> r = reproduce("c3-smib", quick=True)           # out/reproduce/c3-smib/result.json
>>> r.claims[0]["verdict"]
>>> write_report("out/reproduce")                   # report.md and report.html

Each study (:mod:`.registry`) writes its figures (PNG and SVG), the CSV of every plotted
trace and its tables into ``<out>/<study>/`` and returns its claims; :func:`reproduce`
writes them, with the study's description, to ``result.json`` (atomically).  The report
(:mod:`.report`) is made from those files alone.
"""

from __future__ import annotations

import time
from pathlib import Path

from synergrid._io import write_csv
from synergrid.errors import SynergridError
from synergrid.studies.reproduce.registry import STUDIES, Study, StudyUnavailable, get, names
from synergrid.studies.reproduce.report import write_report
from synergrid.studies.reproduce.result import (NOT_RUN, VERDICTS, StudyResult, normalise,
                                                read_result, write_result)
from synergrid.studies.reproduce.retune import ignored
from synergrid.studies.reproduce.retune import retune as retune_gains
from synergrid.tuning.objective import integrator

#: Where ``synergrid reproduce`` writes by default.
OUT_DIR = Path("out/reproduce")


def reproduce(name: str, *, out_dir: str | Path = OUT_DIR, quick: bool = False,
              progress: bool = True, resume: bool = False, retune: bool = False,
              budget: tuple[int, int] | None = None, method: str | None = None,
              rtol: float | None = None, dt: float | None = None) -> StudyResult:
    """Run study ``name`` and write ``<out_dir>/<name>/result.json``.

    ``quick`` uses the study's coarser settings (each keeps every verdict).  ``method``
    (None: the study's own, :attr:`Study.method <.registry.Study>`) integrates every run
    that takes the study's default integrator with this one instead
    (:func:`synergrid.tuning.objective.integrator`), with radau's ``rtol`` and at ``dt``
    (None: each run's own step for that method; radau: the spacing of the rows); a
    search that keeps a cheaper integrator of its own (the chapter-5 ceiling's PSO) keeps
    it.  result.json's ``integrator`` records what was asked for and every integrator
    the runs took; the study's description names them.  ``retune``
    re-tunes the study's tuned gains with the PSO on its own scenario and J
    (:mod:`.retune`; a quick budget with ``quick``, or ``budget`` = (particles,
    iterations)) and runs the comparison with them; ``retuned_gains.csv`` and result.json's
    ``retuned`` hold them beside the seed's.  A study without tuned gains ignores it and
    says so in ``retuned``.  ``resume`` returns the study's existing result instead, if it
    ran to the end at the same settings (so an interrupted ``--all`` run goes on where it
    stopped), and continues an interrupted retune from its checkpoints.  A study whose
    module is not installed raises :class:`StudyUnavailable` (a study that fails raises
    its :class:`~synergrid.errors.SynergridError`); its result.json then says "not run"
    with the reason, so the report never shows a verdict for it.
    """
    study = get(name)
    requested = None if method is None else {"method": method, "rtol": rtol, "dt": dt}
    folder = Path(out_dir) / study.name
    done = folder / "result.json"
    if resume and done.is_file():
        previous = read_result(done)
        if previous.status == "ok" and previous.quick == quick and \
                (previous.retuned.get("status") == "retuned") == retune and \
                previous.integrator.get("requested") == requested:
            return previous
    folder.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    try:
        with integrator(method or study.method, rtol, dt) as used:
            out, retuned = _run(study, folder, quick=quick, progress=progress, resume=resume,
                                retune=retune, budget=budget)
    except SynergridError as exc:
        write_result(StudyResult(study=study.name, title=study.title, chapter=study.chapter,
                                 status=NOT_RUN, quick=quick, error=str(exc),
                                 integrator={"requested": requested}), folder)
        raise
    result = normalise(study.name, study.title, study.chapter, out, quick=quick,
                       seconds=time.perf_counter() - started)
    result.integrator = {"requested": requested,
                         "ran": [{**u.as_dict(), "text": u.describe()} for u in used]}
    result.retuned = retuned
    if retuned.get("status") == "retuned":
        result.controllers += (" -- the tuned gains retuned by the PSO (retuned_gains.csv), "
                               "not the seed's")
    if retuned.get("table"):
        result.tables.append(str(folder / retuned["table"]))
    result.figures = [_relative(p, folder) for p in result.figures]
    result.tables = [_relative(p, folder) for p in result.tables]
    write_result(result, folder)
    return result


def _run(study: Study, folder: Path, *, quick: bool, progress: bool, resume: bool,
         retune: bool, budget) -> tuple:
    """The study's own output and what ``--retune`` did (:func:`reproduce`)."""
    retuned: dict = {}
    declaration = study.declaration() if retune else None
    gains = None
    if retune and declaration is None:
        retuned = ignored(f"--retune ignored: {study.no_retune}")
    elif retune:
        tuned = retune_gains(declaration, folder, quick=quick, resume=resume,
                             progress=progress, budget=budget)
        gains = tuned.gains
        retuned = {**tuned.summary(), "note": declaration.note,
                   "table": write_csv(folder / "retuned_gains.csv", tuned.rows).name}
    return study.load()(out_dir=folder, quick=quick, progress=progress, gains=gains), retuned


def _relative(path: str, folder: Path) -> str:
    """A file of the study as a path relative to its folder (the report links it so)."""
    p = Path(path)
    if not p.is_file():
        raise SynergridError(f"the study says it wrote {p}, but there is no such file")
    try:
        return str(p.resolve().relative_to(folder.resolve()))
    except ValueError:
        raise SynergridError(f"the study wrote {p} outside its folder {folder}") from None


__all__ = ["reproduce", "write_report", "names", "get", "STUDIES", "Study", "StudyResult",
           "StudyUnavailable", "read_result", "VERDICTS", "NOT_RUN", "OUT_DIR"]
