"""``synergrid reproduce`` against a baseline tree, study by study, in one run (issue 18).

Issue 18 asks that ``synergrid reproduce --all`` (full settings) run at least 4x faster
than before the stiff-stable method was made the studies' integrator, with the same
verdicts.  For every study of ``--studies`` (default ``c5-oc1``; ``all`` for every study
of the inventory) this runs ``synergrid reproduce STUDY`` in this tree and in the
``--baseline`` tree, each in a fresh interpreter of its own with its own numba cache, the
two trees alternated, one study at a time, and prints a table, one row per study:

- the CPU time (user + system of the child: what a shared machine stretches least) and
  the wall time of each tree, and the ratio baseline / this tree;
- the verdicts: every claim's verdict and every entry of its readings matrix (``under``)
  of both trees, read from each study's result.json, the number that differ, and each
  difference;
- the integrators this tree's runs took (result.json's ``integrator``).

Then the whole run: the measured studies' CPU total against the baseline's, and, with
``--estimate-from DIR`` (the output folder of an earlier full ``reproduce --all`` of the
baseline, whose result.json files hold each study's ``seconds``), an estimate of the
``--all`` ratio: each measured study's share of that run divided by its measured ratio,
every study not measured counted as unchanged (ratio 1), and those studies named.  The
target verdict (>= 4x) is printed for a measured ``all`` and for the estimate, marked as
such.

``--record FILE`` appends each study's measurement (a JSON line) as soon as it is taken,
and ``--from-record FILE`` prints the table from such a file without running anything, so
that the studies can be measured one at a time, in several sittings, and summed.  ``--args``
passes options to this tree's runs only (``--args "--method rk4"``: this tree with
another integrator).  A study is run once untimed first in each tree (``--no-warmup``
skips it), so that no compilation is timed.  ``--baseline`` is a git ref (unpacked by
``git archive``) or the path of a checkout.

Usage: ``python benchmarks/bench_reproduce.py [--studies c5-oc1,c5-oc2-I | all]
[--baseline 69f8d19] [--no-warmup] [--estimate-from DIR] [--record FILE]
[--from-record FILE] [--args "..."]``.  A full comparison (``--studies all``) takes about
an hour of CPU per tree; run it on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import Skip, print_table, verdict  # noqa: E402

#: Target of issue 18: reproduce --all (full) against the baseline.
TARGET = 4.0
HERE = Path(__file__).resolve().parents[1]


def baseline_tree(ref: str, into: Path) -> Path:
    """The tree of ``ref``: a path as it is, else the git ref unpacked into ``into``."""
    if Path(ref).is_dir():
        return Path(ref).resolve()
    archive = into / "tree.tar"
    done = subprocess.run(["git", "-C", str(HERE), "archive", "-o", str(archive), ref],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise Skip(f"no git ref {ref!r} here: {done.stderr.strip()}")
    with tarfile.open(archive) as tar:
        tar.extractall(into / "tree", filter="data")
    return into / "tree"


def reproduce(tree: Path, study: str, out: Path, extra: list[str] = ()) -> tuple[float, float]:
    """(wall s, CPU s) of ``synergrid reproduce study`` run from ``tree`` into ``out``."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    started = time.perf_counter()
    subprocess.run([sys.executable, "-m", "synergrid.cli", "reproduce", study, "--out",
                    str(out), "--no-progress", *extra], cwd=tree, env=env, check=True,
                   stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - started
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)


def verdicts(folder: Path) -> dict[str, str]:
    """Every claim's verdict and every entry of its readings matrix (by id and readings)
    of the study written to ``folder`` (its result.json)."""
    found = {}
    for path in sorted(folder.rglob("result.json")):
        for c in json.loads(path.read_text()).get("claims", []):
            found[c["id"]] = c["verdict"]
            for entry in c.get("under") or []:
                found[f"{c['id']} | {entry['readings']}"] = entry["verdict"]
    return found


def integrators(folder: Path) -> str:
    """The integrators the study's runs took, as its result.json records them."""
    texts = [u.get("text", "") for path in sorted(folder.rglob("result.json"))
             for u in json.loads(path.read_text()).get("integrator", {}).get("ran", [])]
    return "; ".join(dict.fromkeys(texts)) or "not recorded"


def studies(arg: str, tree: Path) -> list[str]:
    """The study names of ``--studies`` (``all``: the inventory of this tree)."""
    if arg != "all":
        return [s for s in arg.split(",") if s]
    done = subprocess.run([sys.executable, "-c", "from synergrid.studies.reproduce import "
                           "registry; print(' '.join(registry.names()))"], cwd=tree,
                          env={**os.environ, "PYTHONPATH": str(tree)}, capture_output=True,
                          text=True, check=True)
    return done.stdout.split()


def measure(study: str, trees: dict[str, Path], tmp: Path, warmup: bool,
            extra: list[str]) -> dict:
    """One study in both trees: times, verdicts compared, this tree's integrators."""
    times, found = {}, {}
    for label, tree in trees.items():
        out = tmp / label.replace(" ", "_").replace("/", "_") / study
        args = extra if label == "this tree" else []
        if warmup:
            reproduce(tree, study, out, args)
        times[label] = reproduce(tree, study, out, args)
        found[label] = verdicts(out)
    new, old = found["this tree"], found["baseline"]
    diff = [f"{k}: {old.get(k)} -> {new.get(k)}" for k in sorted(set(new) | set(old))
            if new.get(k) != old.get(k)]
    return {"study": study, "wall": [times["baseline"][0], times["this tree"][0]],
            "cpu": [times["baseline"][1], times["this tree"][1]], "entries": len(old),
            "differ": diff, "integrators": integrators(tmp / "this_tree" / study),
            "load": os.getloadavg()[0], "args": " ".join(extra),
            "when": time.strftime("%Y-%m-%d %H:%M")}


def recorded_seconds(folder: Path) -> dict[str, float]:
    """Each study's ``seconds`` in the result.json files of an earlier run's folder."""
    out = {}
    for path in sorted(Path(folder).glob("*/result.json")):
        data = json.loads(path.read_text())
        if data.get("status") == "ok" and data.get("seconds"):
            out[data["study"]] = float(data["seconds"])
    return out


def rows_of(measured: list[dict], names: list[str], baseline: str,
            estimate_from: Path | None, everything: bool) -> list[tuple[str, str]]:
    """The printed table: a row per study, the measured total, the estimate, verdicts."""
    rows = []
    for m in measured:
        (c_old, c_new), (w_old, w_new) = m["cpu"], m["wall"]
        rows.append((m["study"], f"CPU {c_old:.1f} s -> {c_new:.1f} s ({c_old / c_new:.2f}x); "
                                 f"wall {w_old:.1f} s -> {w_new:.1f} s; {len(m['differ'])} of "
                                 f"{m['entries']} verdicts differ; load {m['load']:.1f}; "
                                 f"{m['integrators']}"
                                 + (f" [{m['args']}]" if m["args"] else "")))
    c_old = sum(m["cpu"][0] for m in measured)
    c_new = sum(m["cpu"][1] for m in measured)
    ratio = c_old / c_new if c_new else float("nan")
    complete = everything and {m["study"] for m in measured} >= set(names)
    rows.append(("measured total" + (" (reproduce --all)" if complete else ""),
                 f"{len(measured)} studies: CPU {c_old:.1f} s -> {c_new:.1f} s: {ratio:.2f}x"
                 + (f"; target >= {TARGET:g}x: {verdict(ratio, TARGET, 'higher')}"
                    if complete else "")))
    if estimate_from is not None:
        share = recorded_seconds(estimate_from)
        by = {m["study"]: m["cpu"][0] / m["cpu"][1] for m in measured}
        unmeasured = [s for s in share if s not in by]
        old = sum(share.values())
        new = sum(t / by.get(s, 1.0) for s, t in share.items())
        est = old / new
        rows.append((f"estimate of --all from {estimate_from}",
                     f"{old:.0f} s there -> {new:.0f} s: {est:.2f}x (measured: "
                     f"{', '.join(s for s in share if s in by) or 'none'}; counted unchanged: "
                     f"{', '.join(unmeasured) or 'none'}); target >= {TARGET:g}x: "
                     f"{verdict(est, TARGET, 'higher')} (estimate)"))
    changed = [d for m in measured for d in m["differ"]]
    rows.append(("verdicts", f"{len(changed)} of {sum(m['entries'] for m in measured)} "
                             "differ" + ("" if changed else " (the same verdicts)")))
    rows += [("  differs", d) for d in changed]
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--studies", help="comma list of study names, or all (default "
                                          "c5-oc1; with --from-record: every recorded one)")
    parser.add_argument("--baseline", default="69f8d19",
                        help="git ref or checkout path of the baseline (before the switch)")
    parser.add_argument("--no-warmup", action="store_true",
                        help="time the first run of each study (caches already warm)")
    parser.add_argument("--estimate-from", type=Path, metavar="DIR",
                        help="an earlier full reproduce --all output of the baseline: "
                             "estimate the --all ratio from its per-study seconds")
    parser.add_argument("--record", type=Path, metavar="FILE",
                        help="append each study's measurement to FILE (JSON lines)")
    parser.add_argument("--from-record", type=Path, metavar="FILE",
                        help="print the table of FILE's measurements; run nothing")
    parser.add_argument("--args", default="", help="options of this tree's runs only")
    args = parser.parse_args(argv)
    names = studies(args.studies or "c5-oc1", HERE)
    if args.from_record:
        lines = [json.loads(x) for x in args.from_record.read_text().splitlines() if x]
        latest = {m["study"]: m for m in lines}            # the last measurement of each
        measured = list(latest.values()) if args.studies is None else \
            [latest[s] for s in names if s in latest]
        print_table(f"reproduce, this tree against the baseline ({args.from_record})",
                    rows_of(measured, names, args.baseline, args.estimate_from,
                            args.studies == "all"))
        return 0
    with tempfile.TemporaryDirectory(prefix="bench-reproduce-") as tmp:
        tmp = Path(tmp)
        trees = {"this tree": HERE, "baseline": baseline_tree(args.baseline, tmp)}
        measured = []
        for study in names:
            m = measure(study, trees, tmp, not args.no_warmup, args.args.split())
            measured.append(m)
            if args.record:
                with open(args.record, "a") as f:
                    f.write(json.dumps(m) + "\n")
        print_table(f"reproduce, this tree against {args.baseline} (load "
                    f"{os.getloadavg()[0]:.1f})",
                    rows_of(measured, names, args.baseline, args.estimate_from,
                            args.studies == "all"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
