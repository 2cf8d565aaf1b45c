"""N-1 screening (synergrid.analysis.screen): contingency tables, serial vs a Dask
LocalCluster of two workers (bit for bit), checkpoint and resume, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from synergrid.analysis.screen import all_lines, read_contingencies, screen
from synergrid.case import read_matpower, validate
from synergrid.case.typical import with_typical_dynamics
from synergrid.errors import CaseFormatError, SimulationError


@pytest.fixture(scope="module")
def case39(data_dir):
    return with_typical_dynamics(validate(read_matpower(data_dir / "matpower" / "case39.m")))


CONTAB = """function chgtab = contab_39
define_constants;
%\tlabel\tprob\ttable\trow\tcol\tchgtype\tnewval
chgtab = [
\t1\t0\tCT_TBRCH\t3\tBR_STATUS\tCT_REP\t0;
\t2\t0\tCT_TBRCH\t7\tBR_STATUS\tCT_REP\t0;
\t3\t0\tCT_TBRCH\t12\tBR_STATUS\tCT_REP\t0;
];
"""


def test_a_contingency_table_names_branches_by_mpc_branch_row(case39, tmp_path):
    path = tmp_path / "contab_39.m"
    path.write_text(CONTAB)
    cons = read_contingencies(path, case39)
    assert [c.row for c in cons] == [2, 6, 11] and [c.label for c in cons] == ["1", "2", "3"]
    assert cons[0].source == f"{path}:5"
    assert len(all_lines(case39)) == len(case39.line)


@pytest.mark.parametrize("old, new, line, words", [
    ("\t2\t0\tCT_TBRCH\t7\t", "\t2\t0\tCT_TBRCH\t99\t", 6,
     ["row 2", "branch 99 does not exist", "46 branches"]),
    ("CT_TBRCH\t12", "CT_TBUS\t12", 7, ["row 3", "only branch outages"]),
    ("\t3\tBR_STATUS\tCT_REP\t0;", "\t3\tBR_STATUS\tCT_REP;", 6,
     ["ragged", "the row at line 5 has 6"]),
])
def test_bad_contingency_rows_name_file_and_line(case39, tmp_path, old, new, line, words):
    path = tmp_path / "contab_bad.m"
    text = CONTAB.replace(old, new)
    assert text != CONTAB
    path.write_text(text)
    with pytest.raises(CaseFormatError) as info:
        read_contingencies(path, case39)
    assert (info.value.file, info.value.line) == (str(path), line), str(info.value)
    for w in words:
        assert w in str(info.value)


def test_an_empty_table_is_an_error(case39, tmp_path):
    path = tmp_path / "contab_empty.m"
    path.write_text("function chgtab = contab_empty\nchgtab = [];\n")
    with pytest.raises(CaseFormatError, match="empty"):
        read_contingencies(path, case39)


def test_serial_and_two_dask_workers_agree_bit_for_bit(case39, tmp_path):
    pytest.importorskip("distributed")
    from synergrid.tuning.executors import DaskExecutor

    kwargs = dict(contingencies="all-lines", fault_at="both-ends", limit=6, chunk=4,
                  horizon=2.0, t_clear=0.3)
    serial = screen(case39, **kwargs, checkpoint=tmp_path / "serial.json")
    with DaskExecutor(workers=2) as ex:
        dask = screen(case39, **kwargs, executor=ex)
    def strip(rows):
        return [{k: v for k, v in r.items() if k != "t_lost"} for r in rows]

    assert len(serial.rows) == 12 and strip(serial.rows) == strip(dask.rows)
    t_serial = np.array([r["t_lost"] for r in serial.rows])
    t_dask = np.array([r["t_lost"] for r in dask.rows])
    assert np.array_equal(t_serial, t_dask, equal_nan=True)
    assert {r["status"] for r in serial.rows} == {"stable", "lost synchronism"}
    # resume: a finished checkpoint runs nothing and gives the same table
    again = screen(case39, **kwargs, checkpoint=tmp_path / "serial.json")
    assert np.array_equal(np.array([r["t_lost"] for r in again.rows]), t_serial, equal_nan=True)
    with pytest.raises(Exception, match="another screening"):
        screen(case39, **dict(kwargs, t_clear=0.2), checkpoint=tmp_path / "serial.json")


def test_cct_orders_the_weakest_first(case39, tmp_path):
    result = screen(case39, "all-lines", limit=2, cct=True, horizon=2.0, cct_tol=0.02)
    ccts = [r["cct"] for r in result.rows]
    assert all(0 < c < 1 for c in ccts)
    assert [r["cct"] for r in result.weakest()] == sorted(ccts)
    from synergrid.analysis.screen import plot_weakest

    pytest.importorskip("matplotlib")
    plot_weakest(result, tmp_path / "weak.png")
    assert (tmp_path / "weak.png").stat().st_size > 1000


def _singular_when_out(monkeypatch, row: int) -> str:
    """Make every network with line ``row`` out fail as a singular one would (the message
    reduce_network gives), as a fault injection; returns the message."""
    from synergrid.engine import build as engine_build

    real = engine_build.reduce_network
    why = f"the network with line row {row} out is singular (injected)"

    def reduce(case, topology, *args, **kwargs):
        if row in topology.lines_out:
            raise SimulationError(why)
        return real(case, topology, *args, **kwargs)

    monkeypatch.setattr(engine_build, "reduce_network", reduce)
    return why


def test_an_element_whose_network_fails_is_a_row_with_its_reason(case39, data_dir, monkeypatch,
                                                                  tmp_path, capsys):
    """A network that cannot be built fails its own elements only: they are 'network
    failed' rows with the reason (at the time that network would come in), every other
    element is as in a run without the failure, and the CLI exits with status 1."""
    from synergrid.cli import main

    kwargs = dict(contingencies="all-lines", fault_at="both-ends", limit=4, chunk=3,
                  horizon=2.0, t_clear=0.3)
    clean = screen(case39, **kwargs)
    why = _singular_when_out(monkeypatch, 1)
    hurt = screen(case39, **kwargs, checkpoint=tmp_path / "hurt.json")
    assert len(hurt.rows) == len(clean.rows) == 8
    bad = [k for k, r in enumerate(hurt.rows) if r["branch_row"] == 2]
    assert bad == [2, 3] and hurt.failed == [hurt.rows[k] for k in bad]
    for k in bad:
        assert hurt.rows[k]["status"] == "network failed" and hurt.rows[k]["reason"] == why
        assert hurt.rows[k]["t_lost"] == 0.3
    def key(rows):
        return [{**r, "t_lost": repr(r["t_lost"])} for k, r in enumerate(rows) if k not in bad]

    assert key(hurt.rows) == key(clean.rows)
    assert {r["status"] for r in clean.rows} == {"stable", "lost synchronism"}
    assert "2 could not be screened (network failed)" in hurt.summary()
    assert all(r["status"] != "network failed" for r in hurt.weakest())
    # the checkpoint keeps the reasons: a resume gives the same table
    assert screen(case39, **kwargs, checkpoint=tmp_path / "hurt.json").failed == hurt.failed
    out = tmp_path / "s"
    code = main(["screen", str(data_dir / "matpower" / "case39.m"), "--contingencies",
                 "all-lines", "--limit", "4", "--fault-at", "both-ends", "--horizon", "2",
                 "--t-clear", "0.3", "--out", str(out)])
    printed = capsys.readouterr().out
    assert code == 1 and printed.count(f"network failed: {why}") == 2, printed
    import csv

    with open(out.with_suffix(".csv")) as fh:
        rows = list(csv.DictReader(fh))
    assert [r["reason"] for r in rows if r["status"] == "network failed"] == [why, why]



def test_tasks_never_part_a_branch_s_elements(case39):
    """Both ends of a branch share its post-contingency network: an odd chunk never puts
    them in two tasks; every element is in one task, in order; a task holds at most chunk
    elements unless one branch alone has more; the run records each task's cost."""
    from synergrid.analysis.screen import cut_tasks, elements

    todo = elements(case39, all_lines(case39), "both-ends")
    for chunk in (1, 3, 4, 7):
        tasks = cut_tasks(todo, chunk)
        assert [e for t in tasks for e in t] == todo
        assert all(len(t) <= max(chunk, 2) for t in tasks)
        rows = [{e[1] for e in t} for t in tasks]
        assert all(not (a & b) for a, b in zip(rows, rows[1:]))
    assert [len(t) for t in cut_tasks(todo, 3)][:3] == [2, 2, 2]
    result = screen(case39, "all-lines", limit=3, fault_at="both-ends", chunk=3,
                    horizon=0.5, t_clear=0.1)
    assert [t["elements"] for t in result.timings] == [2, 2, 2]
    assert all(t["cpu"] > 0 and t["wall"] > 0 for t in result.timings)
    assert set(result.phases) == {"build", "tasks"}


# --- the checkpoint journal: resume after an interruption, bytes written ------------------

_RESUME = dict(contingencies="all-lines", limit=3, chunk=1, horizon=1.0, t_clear=0.25)


def _exact(rows):
    return [{**r, "t_lost": repr(r["t_lost"])} for r in rows]


@pytest.fixture(scope="module")
def clean_run(case39):
    return screen(case39, **_RESUME)


def _interrupt_after(monkeypatch, n: int) -> None:
    """Stop the screening (as a kill would) when task ``n`` starts."""
    from synergrid.analysis import screen as mod

    real, started = mod._timed_task, []

    def task(spec, elements):
        if len(started) == n:
            raise KeyboardInterrupt
        started.append(1)
        return real(spec, elements)

    monkeypatch.setattr(mod, "_timed_task", task)


def _journal_lines(path) -> list[dict]:
    import json

    return [json.loads(line) for line in path.read_text().splitlines()]


@pytest.mark.parametrize("stop", [0, 1, 2])
def test_a_screening_interrupted_after_any_task_resumes_to_the_same_table(
        case39, clean_run, tmp_path, monkeypatch, stop):
    """Killed when task ``stop`` starts: the journal holds the settings and the ``stop``
    tasks before it; a rerun runs only the others and gives the clean run's table bit for
    bit; the finished journal holds every task once, in task order."""
    path = tmp_path / "cp.json"
    with monkeypatch.context() as m:
        _interrupt_after(m, stop)
        with pytest.raises(KeyboardInterrupt):
            screen(case39, **_RESUME, checkpoint=path)
    lines = _journal_lines(path)
    assert "settings" in lines[0] and [r["task"] for r in lines[1:]] == list(range(stop))
    resumed = screen(case39, **_RESUME, checkpoint=path)
    assert _exact(resumed.rows) == _exact(clean_run.rows)
    assert sorted(t["task"] for t in resumed.timings) == list(range(stop, 3))
    assert [r["task"] for r in _journal_lines(path)[1:]] == [0, 1, 2]


def test_a_torn_last_line_is_run_again_and_a_damaged_one_is_an_error(case39, clean_run,
                                                                      tmp_path, monkeypatch):
    """A kill while a task is appended leaves part of its line: the resume drops it, runs
    that task again and gives the clean table; a damaged line before the last is a
    one-line error naming the file and line; the single-object checkpoint of old is read."""
    import json

    path = tmp_path / "cp.json"
    with monkeypatch.context() as m:
        _interrupt_after(m, 2)
        with pytest.raises(KeyboardInterrupt):
            screen(case39, **_RESUME, checkpoint=path)
    whole = path.read_text()
    lines = whole.splitlines()
    torn = json.dumps({"task": 2, "rows": [[0.0, 0.5]]})
    for tail in (torn[:17], torn, torn[:17] + "\n", "\0\0\0\0"):
        path.write_text(whole + tail)
        resumed = screen(case39, **_RESUME, checkpoint=path)
        assert _exact(resumed.rows) == _exact(clean_run.rows)
        assert [t["task"] for t in resumed.timings] == [2]
        path.write_text(whole)
    path.write_text("\n".join([lines[0], lines[1][:20], lines[2]]) + "\n")
    with pytest.raises(SimulationError) as info:
        screen(case39, **_RESUME, checkpoint=path)
    assert str(info.value).startswith(f"{path}:2: ") and "\n" not in str(info.value)
    old = {"settings": json.loads(lines[0])["settings"],
           "done": {str(r["task"]): r["rows"] for r in map(json.loads, lines[1:])}}
    path.write_text(json.dumps(old))
    resumed = screen(case39, **_RESUME, checkpoint=path)
    assert _exact(resumed.rows) == _exact(clean_run.rows)
    assert [t["task"] for t in resumed.timings] == [2]


def test_a_checkpoint_that_cannot_be_written_is_a_one_line_error(case39, tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    path = blocker / "cp.json"                 # a folder that is a file
    with pytest.raises(SimulationError) as info:
        screen(case39, **_RESUME, checkpoint=path)
    assert str(info.value).startswith(f"{path}: cannot write the checkpoint: ")
    assert "\n" not in str(info.value)


def _bytes_written() -> int:
    """What this process has passed to write() so far (Linux's /proc/self/io ``wchar``)."""
    with open("/proc/self/io") as fh:
        return int(next(ln for ln in fh if ln.startswith("wchar:")).split()[1])


def test_checkpoint_bytes_grow_linearly_with_the_tasks(tmp_path):
    """n tasks of 32 rows appended to the journal and compacted at the end: the bytes
    written (counted by the kernel, /proc/self/io) stay within 2.1x the final file for
    n = 10, 100 and 1,000 (rewriting the whole file after each task writes about n/2
    times it)."""
    import os

    from synergrid.analysis.screen import Journal

    if not os.path.exists("/proc/self/io"):
        pytest.skip("needs Linux's /proc/self/io")
    rows = [[0.0, 0.123456789012345, float("nan"), float("nan"), ""]] * 31 + \
        [[1.0, 1.2345678901234567, float("nan"), float("nan"),
          "a rotor angle left the reference"]]
    for n in (10, 100, 1000):
        path = tmp_path / f"j{n}.json"
        journal = Journal(path, {"case": "x", "tasks": n})
        before = _bytes_written()
        done = journal.load()
        for k in range(n):
            done[str(k)] = rows
            journal.append(k, rows)
        journal.rewrite(done)
        written = _bytes_written() - before
        size = path.stat().st_size
        assert written <= 2.1 * size, (n, written, size)
        assert abs(written - journal.written) <= 0.01 * written
        again = Journal(path, {"case": "x", "tasks": n}).load()
        assert json_equal(again, done)


def json_equal(a, b) -> bool:
    import json

    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


# --- a threaded Dask cluster ------------------------------------------------------------

def test_each_thread_builds_its_own_system(case39):
    """Threads of one worker process never share a system (a task adds its networks to
    its system's cache and drops them when it ends): two threads get two, one thread the
    same one each time."""
    import threading

    from synergrid.analysis import screen as mod
    from synergrid.dynamics import build

    base = build(case39)
    spec = {"token": "t", "case": case39, "op": base.op, "ignore": [], "torque": None}
    got = {}

    def work(name):
        got[name] = (mod._system(spec), mod._system(spec))

    threads = [threading.Thread(target=work, args=(n,)) for n in ("a", "b")]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert got["a"][0] is got["a"][1] and got["b"][0] is got["b"][1]
    assert got["a"][0] is not got["b"][0]


def test_a_threaded_dask_cluster_gives_the_serial_table(case39, clean_run):
    """A LocalCluster of two threaded workers (processes=False: both in this process)
    screens to the serial table bit for bit, and leaves this process's environment
    (SYNERGRID_THREADS) as it was."""
    pytest.importorskip("distributed")
    import os

    from synergrid.engine.threads import ENV
    from synergrid.tuning.executors import DaskExecutor

    before = os.environ.get(ENV)
    with DaskExecutor(workers=2, processes=False) as ex:
        threaded = screen(case39, **_RESUME, executor=ex)
    assert _exact(threaded.rows) == _exact(clean_run.rows)
    assert len({t["worker"] for t in threaded.timings}) == 1     # one process
    assert os.environ.get(ENV) == before
