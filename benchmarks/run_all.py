"""Run every ``benchmarks/bench_*.py`` in one process and print their tables (``make bench``).

Each benchmark module exposes ``main()``.  A benchmark whose peer package is missing
(ANDES, TOPS, PYPOWER, ...) or that raises ``common.Skip`` gets one ``skipped:`` line
with the reason; a benchmark that fails for another reason is reported and makes the
exit status 1, after the others have run.

Usage: ``python benchmarks/run_all.py [NAME ...]`` where NAME selects modules by
substring (``engine`` runs ``bench_engine.py``).
"""

from __future__ import annotations

import importlib.util
import sys
import time
import traceback
from pathlib import Path
from types import ModuleType

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from common import Skip  # noqa: E402


def load(path: Path) -> ModuleType:
    """Import a benchmark script as a module under its file stem."""
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module
    spec.loader.exec_module(module)
    return module


def run_one(path: Path) -> str:
    """Run one benchmark's ``main()``; return "ok", "skipped" or "failed"."""
    argv = sys.argv
    sys.argv = [str(path)]
    try:
        status = load(path).main()
    except Skip as exc:
        print(f"skipped: {path.name}: {exc}")
        return "skipped"
    except ModuleNotFoundError as exc:
        if (exc.name or "").split(".")[0] == "synergrid":
            traceback.print_exc()
            print(f"failed: {path.name}: synergrid has no module {exc.name!r}")
            return "failed"
        print(f"skipped: {path.name}: needs {exc.name!r}, which is not installed "
              f"(pip install -e '.[bench]')")
        return "skipped"
    except Exception:  # a broken benchmark must not hide the others' results
        traceback.print_exc()
        print(f"failed: {path.name}")
        return "failed"
    finally:
        sys.argv = argv
    return "ok" if status in (None, 0) else "failed"


def main(argv: list[str] | None = None) -> int:
    names = sys.argv[1:] if argv is None else argv
    paths = sorted(HERE.glob("bench_*.py"))
    if names:
        paths = [p for p in paths if any(n in p.stem for n in names)]
    outcome: dict[str, str] = {}
    for path in paths:
        banner = f"=== {path.name} "
        print(banner + "=" * max(3, 78 - len(banner)), flush=True)
        t0 = time.perf_counter()
        outcome[path.name] = run_one(path)
        print(f"({path.name}: {outcome[path.name]}, {time.perf_counter() - t0:.1f} s)\n",
              flush=True)
    print("summary: " + ", ".join(f"{k} {v}" for k, v in outcome.items()))
    return 1 if "failed" in outcome.values() else 0


if __name__ == "__main__":
    raise SystemExit(main())
