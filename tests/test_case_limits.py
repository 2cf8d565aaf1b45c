"""Pathological case files: deep nesting and huge lines end in one clear error, quickly.

Every recursion of the reader is exercised: the parser's descent through parentheses,
brackets, call arguments, unary signs and ``if`` blocks (bounded by ``MAX_NESTING``), the
evaluator's walk of long operator chains and transposes (``MAX_DEPTH``), and the line
length checked before tokenising (``MAX_LINE_CHARS``).  Each error must be a
CaseFormatError naming the file, the line and the limit; the CLI must exit 2 with one line.
"""

from __future__ import annotations

import subprocess
import sys
import time
from functools import cache

import pytest

from synergrid.case import parse_pst, read_pst
from synergrid.case.mlang import MAX_DEPTH, MAX_LINE_CHARS, MAX_NESTING, evaluate
from synergrid.cli import main
from synergrid.errors import CaseFormatError

N = 100_000  #: the nesting depth of the hostile files


def _wrapped(opening: str, closing: str, depth: int, inner: str = "1") -> str:
    """``depth`` levels of ``opening``/``closing`` around ``inner``, 500 per line (continued)."""
    per = 500
    opens = "...\n".join(opening * min(per, depth - k) for k in range(0, depth, per))
    closes = "...\n".join(closing * min(per, depth - k) for k in range(0, depth, per))
    return f"bus = {opens}{inner}{closes};\n"


@cache
def hostile_files() -> dict[str, tuple[str, int, str]]:
    """name: (text, line of the error, words naming the limit in the message).

    A chain is refused where the evaluator, walking down from the last operator, passes
    the limit: on the chain's last line.
    """
    nest = f"limit {MAX_NESTING}"
    return {
        "parentheses": (_wrapped("(", ")", N), 1 + MAX_NESTING // 500, nest),
        "brackets": (_wrapped("[", "]", N), 1 + MAX_NESTING // 500, nest),
        "call arguments": (_wrapped("abs(", ")", N), 1 + MAX_NESTING // 500, nest),
        "unary minus": ("bus = " + "...\n".join(["- " * 250] * (N // 250)) + "1;\n",
                        1 + (MAX_NESTING - 1) // 250, nest),
        "if blocks": ("x = 1;\n" + "if x\n" * N + "y = 2;\n" + "end\n" * N,
                      1 + MAX_NESTING, nest),
        "operator chain": ("bus = 1" + "...\n".join(["+1" * 2000] * (N // 2000)) + ";\n",
                           N // 2000,
                           f"limit {MAX_DEPTH}"),
        "transposes": ("a = 1;\nbus = a" + "...\n".join(["'" * 2000] * (N // 2000)) + ";\n",
                       1 + N // 2000,
                       f"limit {MAX_DEPTH}"),
        "4 MB single line": ("bus = [" + " ".join(["1.5"] * 1_000_000) + "];", 1,
                             f"limit {MAX_LINE_CHARS} characters"),
        "100k parentheses on one line": ("bus = " + "(" * N + "1" + ")" * N + ";\n", 1,
                                         f"limit {MAX_LINE_CHARS} characters"),
    }


@pytest.mark.parametrize("name", list(hostile_files()))
def test_hostile_file_ends_in_a_clear_error_naming_file_line_and_limit(name):
    text, line, limit = hostile_files()[name]
    start = time.perf_counter()
    with pytest.raises(CaseFormatError) as info:
        evaluate(text, "hostile.m")
    elapsed = time.perf_counter() - start
    err = info.value
    assert err.file == "hostile.m" and err.line == line, str(err)
    assert limit in str(err) and "\n" not in str(err)
    assert elapsed < 20, f"{name}: {elapsed:.1f} s to refuse"


def test_nesting_at_the_limit_is_still_read():
    """The limits refuse only what no case needs: nesting just below them evaluates."""
    # parse_expr and parse_unary each take one level; "bus = (((...)))" uses depth + 1.
    depth = MAX_NESTING - 1
    script = evaluate("bus = " + "(" * depth + "2" + ")" * depth + ";\n", "ok.m")
    assert script.values["bus"][0, 0] == 2.0
    script = evaluate("bus = " + "-" * (MAX_NESTING - 1) + "2;\n", "ok.m")
    assert script.values["bus"][0, 0] == (-1) ** (MAX_NESTING - 1) * 2.0
    chain = MAX_DEPTH - 2
    script = evaluate("bus = 1" + "+1" * chain + ";\n", "ok.m")
    assert script.values["bus"][0, 0] == chain + 1
    with pytest.raises(CaseFormatError, match=f"limit {MAX_NESTING}"):
        evaluate("bus = " + "(" * MAX_NESTING + "2" + ")" * MAX_NESTING + ";\n", "deep.m")


def test_long_line_limit_counts_characters_of_one_line():
    ok = "bus = [" + " ".join(["1"] * ((MAX_LINE_CHARS - 10) // 2)) + "];\n"
    assert len(ok) < MAX_LINE_CHARS
    assert evaluate(ok + ok, "ok.m").values["bus"].shape[1] == (MAX_LINE_CHARS - 10) // 2
    with pytest.raises(CaseFormatError) as info:
        evaluate("x = 1;\n" + ok[:-1] + " " * 20 + "\n", "long.m")
    assert info.value.line == 2


def test_the_pst_reader_reports_the_file_path(tmp_path):
    text, line, limit = hostile_files()["parentheses"]
    path = tmp_path / "deep.m"
    path.write_text(text)
    with pytest.raises(CaseFormatError) as info:
        read_pst(path)
    assert str(path) in str(info.value) and info.value.line == line
    with pytest.raises(CaseFormatError, match=limit):
        parse_pst(text, source="deep.m")


@pytest.mark.parametrize("command", ["powerflow", "simulate"])
@pytest.mark.parametrize("name", ["parentheses", "4 MB single line"])
def test_cli_exits_2_with_one_line(tmp_path, capsys, command, name):
    text, line, limit = hostile_files()[name]
    path = tmp_path / "hostile.m"
    path.write_text(text)
    assert main([command, str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and f"{path}:{line}:" in err and limit in err


def test_cli_process_prints_no_traceback(tmp_path):
    """The installed entry point, in its own process (its own stack depth), says one line."""
    text, line, _ = hostile_files()["parentheses"]
    path = tmp_path / "hostile.m"
    path.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "synergrid.cli", "powerflow", str(path)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr and proc.stderr.strip().count("\n") == 0
    assert f"{path}:{line}:" in proc.stderr
