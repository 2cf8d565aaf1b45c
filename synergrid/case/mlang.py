"""A tokenizer and evaluator for the MATLAB subset that case data files are written in.

PST and MATPOWER case files are MATLAB scripts, but the data in them only ever need
number and matrix literals, arithmetic, a few pure functions (``zeros``, ``length``...),
indexed assignment and a plain ``if``.  This module parses exactly that subset into a
small syntax tree and evaluates it on numpy arrays; anything else (a function call
such as ``system('...')`` or ``eval``, a shell escape, a loop) is rejected as "not
data" with a :class:`~synergrid.errors.CaseFormatError` naming the file and line.
Nothing in a file is ever executed.

Two limits bound the work a file can demand, each reported with the file, the line and
the limit: :data:`MAX_LINE_CHARS` on the length of one line, checked before anything is
tokenised, and :data:`MAX_NESTING` / :data:`MAX_DEPTH` on how deeply brackets, signs,
``if`` blocks and chains of operators may nest.  The parser and the evaluator are
recursive descents that follow the grammar level by level; a depth limit keeps them that
readable and turns a hostile file into a clear error instead of a ``RecursionError``
(real case data nest two or three levels, so nothing legitimate is refused).

Values follow MATLAB: every value is a 2-D float array (a scalar is 1 x 1, ``true``
is 1.0), ``*`` is the matrix product unless one side is a scalar, indices are 1-based
and column-major.  Inside ``[ ]`` whitespace separates elements, so ``[1 -2]`` has two
elements and ``[1 - 2]`` one, and ``'`` after whitespace opens a string.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from synergrid.errors import CaseFormatError

# ---------------------------------------------------------------------------------------
# Tokens


@dataclass(frozen=True)
class Token:
    """One lexical token: ``kind`` is num, id, str, op, punctuation or nl/eof."""

    kind: str
    text: str
    line: int
    space: bool  #: whitespace (or a continuation) came right before it
    value: float = 0.0
    #: A block read by the fast path (:func:`_fast_block`): a numeric matrix with the line
    #: of each row (kind ``lit``) or a cell array of names with their lines (kind ``cell``).
    payload: object = field(default=None, compare=False, repr=False)


#: The end of every message that rejects code in a case file.
NOT_DATA = "not data (a case file is read, never run: only assignments of numbers and matrices)"

_NUMBER = re.compile(r"(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?")
_IDENT = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
_OPERATORS = ("==", "~=", "<=", ">=", "&&", "||", ".*", "./", ".^", ".'",
              "+", "-", "*", "/", "^", "<", ">", "&", "|", "~")
_PUNCT = "()[]{},;=:."  # a lone "." is no operator; the parser reports where it stands
_OPENERS = {"(": ")", "[": "]", "{": "}"}
_CLOSERS = {")": "(", "]": "[", "}": "{"}
_VALUE_END = ("num", "id", ")", "]", "'", "lit", "cell", "}")

#: Longest line a case file may have (characters).  Rows of PST and MATPOWER tables are
#: under 200 characters; the bound keeps a hostile one-line file from costing minutes of
#: tokenising before it is refused.
MAX_LINE_CHARS = 100_000
#: Deepest nesting of parentheses, brackets, call arguments, unary signs and ``if`` blocks
#: the parser follows (each level costs a dozen Python frames of the descent).
MAX_NESTING = 32
#: Deepest syntax tree the evaluator walks: nesting plus chains such as ``1+1+...+1`` or
#: repeated transposes (each level costs two Python frames).
MAX_DEPTH = 256


def _check_line_lengths(text: str, file: str | None) -> None:
    """Refuse a line longer than :data:`MAX_LINE_CHARS`, naming it, before tokenising."""
    if len(text) <= MAX_LINE_CHARS:
        return
    # A newline in every stretch of `half` characters keeps every line under 2 * half - 1
    # characters: a few hundred find() calls decide it for any real file.
    half = (MAX_LINE_CHARS + 1) // 2
    if all(text.find("\n", k, k + half) >= 0 for k in range(0, len(text) - half, half)):
        return
    chars = np.frombuffer(text.encode("utf-8", "surrogatepass"), dtype=np.uint8)
    ends = np.concatenate([[-1], np.flatnonzero(chars == 10), [chars.size]])
    if np.diff(ends).max() <= MAX_LINE_CHARS + 1:     # byte lengths bound character lengths
        return
    for number, line in enumerate(text.split("\n"), start=1):
        if len(line) > MAX_LINE_CHARS:
            raise CaseFormatError(f"a line of {len(line)} characters is longer than any case "
                                  f"data (limit {MAX_LINE_CHARS} characters)", file, number)


def tokenize(text: str, file: str | None, fields: bool = False,
             allow_inf: bool = False) -> list[Token]:
    """Split ``text`` into tokens, dropping comments and joining ``...`` continuations.

    ``fields=True`` (MATPOWER files) reads ``mpc.bus`` as one identifier.  Brackets
    are matched here so that an unbalanced one is reported at the line it opened.  A
    plain numeric matrix or a cell array of names assigned at the top level becomes one
    token read by :func:`_fast_block` (``allow_inf``: ``Inf`` may stand in it).
    """
    _check_line_lengths(text, file)
    toks: list[Token] = []
    stack: list[tuple[str, int]] = []  # open brackets with their lines
    i, n, line = 0, len(text), 1
    space = True

    def fail(msg: str, at: int | None = None) -> CaseFormatError:
        return CaseFormatError(msg, file, line if at is None else at)

    while i < n:
        c = text[i]
        if c in " \t\r\f\v":
            i += 1
            space = True
            continue
        if c == "%":
            i = text.find("\n", i)
            i = n if i < 0 else i
            continue
        if c == "\n":
            i += 1
            toks.append(Token("nl", "\n", line, space))
            line += 1
            space = True
            continue
        if text.startswith("...", i):
            while i < n and text[i] != "\n":
                i += 1
            i += 1
            line += 1
            space = True
            continue
        in_matrix = bool(stack) and stack[-1][0] in "[{"
        prev = toks[-1] if toks else None
        if c in "[{" and not stack and len(toks) >= 2 and prev.kind == "=" \
                and toks[-2].kind == "id":
            fast = _fast_block(text, i, line, space, allow_inf)
            if fast is not None:
                tok, i, line = fast
                toks.append(tok)
                space = False
                continue
        after_value = prev is not None and prev.kind in _VALUE_END and not (space and in_matrix)
        if c in "'\"" and not (c == "'" and after_value):
            j = i + 1
            chars = []
            while True:
                if j >= n or text[j] == "\n":
                    raise fail("unterminated string")
                if text[j] == c:
                    if j + 1 < n and text[j + 1] == c:
                        chars.append(c)
                        j += 2
                        continue
                    break
                chars.append(text[j])
                j += 1
            toks.append(Token("str", "".join(chars), line, space))
            i = j + 1
            space = False
            continue
        if c == "'":
            toks.append(Token("'", "'", line, space))
            i += 1
            space = False
            continue
        m = _NUMBER.match(text, i)
        if m:
            end = m.end()
            lexeme = m.group()
            if lexeme.endswith(".") and text.startswith("..", end) and \
                    not text.startswith("...", end):
                # "0..." is the number 0 followed by a continuation; "0...." is "0." and one.
                end -= 1
                lexeme = lexeme[:-1]
            elif lexeme.endswith(".") and end < n and text[end] in "*/^'":
                end -= 1  # "2.*x": the dot belongs to the elementwise operator
                lexeme = lexeme[:-1]
            if end < n and (text[end].isalpha() or text[end] == "_"):
                raise fail(f"malformed number {text[i:end + 1]!r}")
            number = float(lexeme)
            if math.isinf(number):
                raise fail(f"number {lexeme} is out of the floating-point range")
            toks.append(Token("num", lexeme, line, space, number))
            i = end
            space = False
            continue
        m = _IDENT.match(text, i)
        if m:
            end = m.end()
            while fields and end < n and text[end] == "." and _IDENT.match(text, end + 1):
                end = _IDENT.match(text, end + 1).end()
            toks.append(Token("id", text[i:end], line, space))
            i = end
            space = False
            continue
        if c == "!":
            raise fail(f"shell escape '!': {NOT_DATA}")
        op = next((o for o in _OPERATORS if text.startswith(o, i)), None)
        if op is not None:
            toks.append(Token("'" if op == ".'" else "op", op, line, space))
            i += len(op)
            space = False
            continue
        if c in _PUNCT:
            if c in _OPENERS:
                stack.append((c, line))
            elif c in _CLOSERS:
                want = _CLOSERS[c]
                if not stack:
                    raise fail(f"unbalanced {c!r}: nothing to close")
                if stack[-1][0] != want:
                    raise fail(f"unbalanced brackets: {c!r} closes {stack[-1][0]!r} "
                               f"opened at line {stack[-1][1]}")
                stack.pop()
            toks.append(Token(c, c, line, space))
            i += 1
            space = False
            continue
        raise fail(f"unexpected character {c!r}")
    if stack:
        kind, at = stack[-1]
        closer = _OPENERS[kind]
        raise CaseFormatError(f"unbalanced {kind!r}: opened here and never closed with "
                              f"{closer!r}", file, at)
    toks.append(Token("eof", "", line, True))
    return toks


_COMMENT = re.compile(r"%[^\n]*")
#: Characters a plain numeric block may hold once its comments are gone (numbers, ``Inf``,
#: blanks and row separators); anything else goes to the general reader.
_NUMERIC = b"0123456789.eE+- \t\n\r\f\v;Infi"
_TWO_ROWS = re.compile(r";[ \t\r\f\v]*[^\s;]")     # a row after a ";" on the same line
_NAME_LINE = re.compile(r"^[ \t\r\f\v;]*'((?:[^'\n]|'')*)'[ \t\r\f\v;]*$", re.MULTILINE)
#: The same for names without a doubled quote (four times faster: no alternation).
_PLAIN_NAME_LINE = re.compile(r"^[ \t\r\f\v;]*'([^'\n]*)'[ \t\r\f\v;]*$", re.MULTILINE)
#: An ``Inf`` literal (MATLAB also reads ``inf``).
_INF = re.compile(r"(?<![A-Za-z])[Ii]nf(?![A-Za-z])")
#: Anything but the blanks and ";" a block holds between its rows.
_DATUM = re.compile(rb"[^ \t\n\r\f\v;]")
_BLANK = np.zeros(256, dtype=bool)
_BLANK[[ord(c) for c in " \t\r\f\v\n;"]] = True


def _fast_block(text: str, i: int, line: int, space: bool,
                allow_inf: bool) -> tuple[Token, int, int] | None:
    """The matrix or cell array opening at ``text[i]`` as one token, if it is plain data.

    A plain block is a matrix of number literals (one row per line, ``;`` or a line end
    closing each row; comments allowed) or a cell array of quoted names.  Such a block is
    read by numpy's C parser (:func:`numpy.loadtxt`, exact decimal-to-binary rounding, as
    ``float``) and a regular expression, at tens of MB/s, instead of token by token; each
    test on the block is one pass of C code over it (no Python per row or per number).
    Returns ``(token, position after the block, line after the block)``, or ``None``
    when the block is anything else (an expression, two rows on a line, a ragged or
    malformed row ...), which the general tokenizer and parser then read and report.
    """
    opener = text[i]
    j = text.find("]" if opener == "[" else "}", i + 1)
    if j < 0:
        return None
    seg = text[i + 1:j]
    newlines = seg.count("\n")
    if opener == "{":
        return _fast_cell(seg, line, space, j, newlines)
    if "%" in seg:
        if "%" in text[text.rfind("\n", i, j) + 1:j]:
            return None                       # the "]" found may sit in a comment
        seg = _COMMENT.sub("", seg)
    try:
        raw = seg.encode("ascii")
    except UnicodeEncodeError:
        return None
    # anything but numbers, Inf, blanks and ";" ("[", quotes, names, operators ...) or a
    # row after a ";" on the same line: the general reader (so does a continuation "...",
    # which no number parses as)
    if raw.translate(None, _NUMERIC) or _TWO_ROWS.search(seg):
        return None
    if _DATUM.search(raw) is None:
        tok = Token("lit", "[...]", line, space, payload=(np.zeros((0, 0)), []))
        return tok, j + 1, line + newlines
    try:
        # ";" ends a row and only blanks follow it on its line (_TWO_ROWS): to loadtxt it
        # is the start of a comment
        value = np.loadtxt(seg.split("\n"), dtype=float, comments=";", ndmin=2)
    except ValueError:
        return None
    if not np.isfinite(value).all() and not (
            allow_inf and np.isinf(value).sum() == len(_INF.findall(seg))):
        return None                           # refused, or a literal out of range: reported
    rows = _row_lines(seg, newlines, value.shape[0])
    if rows is None:
        rows = _data_lines(raw)
        if rows.size != value.shape[0]:
            return None
    tok = Token("lit", "[...]", line, space, payload=(value, (rows + line).tolist()))
    return tok, j + 1, line + newlines


def _row_lines(seg: str, newlines: int, count: int) -> np.ndarray | None:
    """0-based line (within ``seg``) of each of ``count`` rows in the usual layout: ``[``
    and ``]`` on lines of their own and one row on every line between (told from the ends
    of ``seg`` alone, as each data line gives one row), else None (count line by line,
    :func:`_data_lines`)."""
    if newlines >= 1 and count == newlines - 1 and _blank(seg[:seg.find("\n")]) \
            and _blank(seg[seg.rfind("\n") + 1:]):
        return np.arange(1, count + 1)
    return None


def _blank(piece: str) -> bool:
    return not piece.strip(" \t\r\f\v;")


def _data_lines(raw: bytes) -> np.ndarray:
    """0-based numbers of the lines of ``raw`` that hold anything but blanks and ``;``."""
    chars = np.frombuffer(raw + b"\n", dtype=np.uint8)   # every line ends with its "\n"
    data = ~_BLANK[chars]
    starts = np.concatenate([[0], np.flatnonzero(chars[:-1] == 10) + 1])
    return np.flatnonzero(np.logical_or.reduceat(data, starts))


def _fast_cell(seg: str, line: int, space: bool, j: int,
               newlines: int) -> tuple[Token, int, int] | None:
    """A cell array of quoted names, one per line (see _fast_block)."""
    if "%" in seg:
        return None
    quoted = "''" in seg
    names = (_NAME_LINE if quoted else _PLAIN_NAME_LINE).findall(seg)
    rows = _row_lines(seg, newlines, len(names))
    if rows is None:
        rows = _data_lines(seg.encode("utf-8", "surrogatepass"))
        if len(names) != rows.size:
            return None                       # not one name per line: the general reader
    if quoted:
        names = [name.replace("''", "'") for name in names]
    lines = (rows + line).tolist()
    tok = Token("cell", "{...}", line, space, payload=(names, lines))
    return tok, j + 1, line + newlines


# ---------------------------------------------------------------------------------------
# Syntax tree


@dataclass
class Node:
    line: int


@dataclass
class Num(Node):
    value: float


@dataclass
class Str(Node):
    text: str


@dataclass
class Name(Node):
    name: str


@dataclass
class Colon(Node):
    """A bare ``:`` inside an index: every row or column."""


@dataclass
class End(Node):
    """``end`` inside an index: the size of the indexed dimension."""


@dataclass
class Unary(Node):
    op: str
    arg: Node


@dataclass
class Binary(Node):
    op: str
    left: Node
    right: Node


@dataclass
class Transpose(Node):
    arg: Node


@dataclass
class Range(Node):
    start: Node
    step: Node | None
    stop: Node


@dataclass
class Apply(Node):
    """``name(args)``: indexing a variable or calling a whitelisted function."""

    name: str
    args: list[Node]


@dataclass
class Matrix(Node):
    rows: list[tuple[int, list[Node]]]  #: (line where the row starts, elements)


@dataclass
class Literal(Node):
    """A plain numeric matrix read by the fast path, with the line of each row."""

    value: np.ndarray
    lines: list[int]


@dataclass
class Cell(Node):
    """A cell array: names only (``{'a'; 'b'}``), with the line of each element."""

    rows: list[tuple[int, list[Node]]]


@dataclass
class Names(Node):
    """A cell array of names read by the fast path."""

    names: list[str]
    lines: list[int]


@dataclass
class Unpack(Node):
    """``[A, B, ...] = idx_bus``: MATPOWER's column-index constants, by position."""

    targets: list[str]
    source: str


@dataclass
class Assign(Node):
    name: str
    index: list[Node] | None
    expr: Node


@dataclass
class If(Node):
    branches: list[tuple[Node, list[Node]]]
    orelse: list[Node]


_KEYWORDS = {"if", "elseif", "else", "end", "for", "while", "switch", "case", "otherwise",
             "function", "return", "try", "catch", "break", "continue", "global",
             "persistent", "parfor", "do", "until", "unwind_protect"}
_PRINTING = {"disp", "fprintf", "display"}
_BINARY_LEVELS: list[tuple[str, ...]] = [
    ("||",), ("&&",), ("|",), ("&",), ("==", "~=", "<", "<=", ">", ">="),
]


class Parser:
    """Recursive descent over the token list, building statements (no evaluation)."""

    def __init__(self, toks: list[Token], file: str | None, allow_function_header: bool):
        self.toks = toks
        self.pos = 0
        self.file = file
        self.matpower = allow_function_header
        self.allow_header = allow_function_header
        self.function_name: str | None = None
        self.function_output: str | None = None
        self.function_outputs: list[str] = []
        self.nesting = 0  #: open levels of the descent (bounded by MAX_NESTING)

    # -- helpers
    def enter(self) -> None:
        """One level deeper into the descent; refuses to go past :data:`MAX_NESTING`."""
        self.nesting += 1
        if self.nesting > MAX_NESTING:
            raise self.error(f"brackets, signs or if blocks nested more than {MAX_NESTING} "
                             f"levels deep (limit {MAX_NESTING}); case data do not nest so deep")

    @property
    def tok(self) -> Token:
        return self.toks[self.pos]

    def peek(self, k: int = 1) -> Token:
        return self.toks[min(self.pos + k, len(self.toks) - 1)]

    def advance(self) -> Token:
        t = self.toks[self.pos]
        self.pos += 1
        return t

    def error(self, msg: str, tok: Token | None = None) -> CaseFormatError:
        return CaseFormatError(msg, self.file, (tok or self.tok).line)

    def expect(self, kind: str) -> Token:
        if self.tok.kind != kind:
            raise self.error(f"expected {kind!r}, found {self._describe(self.tok)}")
        return self.advance()

    @staticmethod
    def _describe(t: Token) -> str:
        if t.kind == "eof":
            return "end of file"
        if t.kind == "nl":
            return "end of line"
        return f"{t.text!r}"

    # -- statements
    def parse_program(self) -> list[Node]:
        return self.parse_block(())

    def parse_block(self, stops: tuple[str, ...]) -> list[Node]:
        body: list[Node] = []
        while True:
            t = self.tok
            if t.kind in ("nl", ";", ","):
                self.advance()
                continue
            if t.kind == "eof" or (t.kind == "id" and t.text in stops):
                return body
            stmt = self.parse_statement()
            self.allow_header = False
            if stmt is not None:
                body.append(stmt)
            if self.tok.kind not in ("nl", ";", ",", "eof"):
                raise self.error(f"unexpected {self._describe(self.tok)} after a statement")

    def parse_statement(self) -> Node | None:
        t = self.tok
        if t.kind == "[" and self.matpower:
            return self.parse_unpack()
        if t.kind != "id":
            raise self.error(f"a statement must be an assignment, found {self._describe(t)}")
        if t.text == "if":
            return self.parse_if()
        if t.text == "function" and self.allow_header:
            # MATPOWER's "function mpc = caseX": a header naming the case, not run.
            self.advance()
            words = []
            while self.tok.kind not in ("nl", "eof"):
                words.append(self.advance().text)
            if len(words) >= 3 and words[1] == "=":
                self.function_output = words[0]
            elif words and words[0] == "[" and "=" in words:
                # MATPOWER version 1: function [baseMVA, bus, gen, branch, ...] = caseX
                self.function_outputs = [w for w in words[1:words.index("=")]
                                         if w not in ",]"]
            self.function_name = words[-1] if words else None
            return None
        if t.text in _KEYWORDS:
            raise self.error(f"'{t.text}' statement: {NOT_DATA}")
        name = self.advance().text
        index = None
        if self.tok.kind == "(":
            index = self.parse_args()
        if self.tok.kind == "=":
            self.advance()
            return Assign(t.line, name, index, self.parse_expr(False))
        if name in _PRINTING and index is not None:
            return None  # disp('...') prints in MATLAB and does nothing here
        if self.matpower and name == "define_constants" and index is None \
                and self.tok.kind in ("nl", ";", ",", "eof"):
            return Unpack(t.line, [], name)  # MATPOWER's script of index constants
        if index is not None:
            raise self.error(f"calls function '{name}': {NOT_DATA}", t)
        if self.tok.kind in ("nl", ";", ",", "eof"):
            raise self.error(f"statement '{name}' is not an assignment: {NOT_DATA}", t)
        raise self.error(f"command '{name}': {NOT_DATA}", t)

    def parse_unpack(self) -> Unpack:
        """``[A, B, ...] = idx_bus`` (MATPOWER's index functions only)."""
        line = self.advance().line
        targets: list[str] = []
        while self.tok.kind != "]":
            if self.tok.kind == ",":
                self.advance()
                continue
            targets.append(self.expect("id").text)
        self.advance()
        self.expect("=")
        source = self.expect("id")
        if source.text not in INDEX_FUNCTIONS:
            raise self.error(f"[...] = {source.text}: only MATPOWER's index functions "
                             f"({', '.join(INDEX_FUNCTIONS)}) give several values; {NOT_DATA}",
                             source)
        if len(targets) > len(INDEX_FUNCTIONS[source.text]):
            raise self.error(f"{source.text} gives {len(INDEX_FUNCTIONS[source.text])} values, "
                             f"not {len(targets)}", source)
        return Unpack(line, targets, source.text)

    def parse_if(self) -> If:
        self.enter()
        node = self._parse_if_body()
        self.nesting -= 1
        return node

    def _parse_if_body(self) -> If:
        line = self.advance().line
        branches = []
        cond = self.parse_expr(False)
        body = self.parse_block(("elseif", "else", "end"))
        branches.append((cond, body))
        orelse: list[Node] = []
        while True:
            t = self.tok
            if t.kind == "eof":
                raise CaseFormatError("'if' without a matching 'end'", self.file, line)
            self.advance()
            if t.text == "elseif":
                cond = self.parse_expr(False)
                branches.append((cond, self.parse_block(("elseif", "else", "end"))))
            elif t.text == "else":
                orelse = self.parse_block(("end",))
            else:
                return If(line, branches, orelse)

    # -- expressions; ``mat`` is True directly inside [ ] where whitespace separates
    def parse_expr(self, mat: bool) -> Node:
        self.enter()
        node = self.parse_binary(0, mat)
        self.nesting -= 1
        return node

    def parse_binary(self, level: int, mat: bool) -> Node:
        if level == len(_BINARY_LEVELS):
            return self.parse_range(mat)
        left = self.parse_binary(level + 1, mat)
        while self.tok.kind == "op" and self.tok.text in _BINARY_LEVELS[level]:
            op = self.advance()
            left = Binary(op.line, op.text, left, self.parse_binary(level + 1, mat))
        return left

    def parse_range(self, mat: bool) -> Node:
        start = self.parse_additive(mat)
        if self.tok.kind != ":":
            return start
        line = self.advance().line
        mid = self.parse_additive(mat)
        if self.tok.kind == ":":
            self.advance()
            return Range(line, start, mid, self.parse_additive(mat))
        return Range(line, start, None, mid)

    def _starts_element(self) -> bool:
        """Inside [ ], ``a -b`` starts a new element: sign after a space, none after it."""
        t = self.tok
        return t.space and not self.peek().space

    def parse_additive(self, mat: bool) -> Node:
        left = self.parse_term(mat)
        while self.tok.kind == "op" and self.tok.text in "+-":
            if mat and self._starts_element():
                break
            op = self.advance()
            left = Binary(op.line, op.text, left, self.parse_term(mat))
        return left

    def parse_term(self, mat: bool) -> Node:
        left = self.parse_unary(mat)
        while self.tok.kind == "op" and self.tok.text in ("*", "/", ".*", "./"):
            op = self.advance()
            left = Binary(op.line, op.text, left, self.parse_unary(mat))
        return left

    def parse_unary(self, mat: bool) -> Node:
        t = self.tok
        if t.kind == "op" and t.text in ("-", "+", "~"):
            self.advance()
            self.enter()
            node = Unary(t.line, t.text, self.parse_unary(mat))
            self.nesting -= 1
            return node
        return self.parse_power(mat)

    def parse_power(self, mat: bool) -> Node:
        base = self.parse_postfix(mat)
        while self.tok.kind == "op" and self.tok.text in ("^", ".^"):
            op = self.advance()
            # MATLAB binds a sign to the exponent: 2^-1 is 0.5.
            t = self.tok
            if t.kind == "op" and t.text in ("-", "+", "~"):
                self.advance()
                exponent: Node = Unary(t.line, t.text, self.parse_postfix(mat))
            else:
                exponent = self.parse_postfix(mat)
            base = Binary(op.line, op.text, base, exponent)
        return base

    def parse_postfix(self, mat: bool) -> Node:
        node = self.parse_primary(mat)
        while self.tok.kind == "'":
            node = Transpose(self.advance().line, node)
        return node

    def parse_args(self) -> list[Node]:
        self.expect("(")
        args: list[Node] = []
        if self.tok.kind == ")":
            self.advance()
            return args
        while True:
            if self.tok.kind == ":" and self.peek().kind in (",", ")"):
                args.append(Colon(self.advance().line))
            else:
                args.append(self.parse_expr(False))
            if self.tok.kind == ",":
                self.advance()
                continue
            self.expect(")")
            return args

    def parse_primary(self, mat: bool) -> Node:
        t = self.tok
        if t.kind == "num":
            self.advance()
            return Num(t.line, t.value)
        if t.kind == "str":
            self.advance()
            return Str(t.line, t.text)
        if t.kind == "(":
            self.advance()
            inner = self.parse_expr(False)
            self.expect(")")
            return inner
        if t.kind == "[":
            return self.parse_matrix()
        if t.kind == "{":
            return self.parse_matrix(cell=True)
        if t.kind == "lit":
            self.advance()
            return Literal(t.line, *t.payload)
        if t.kind == "cell":
            self.advance()
            return Names(t.line, *t.payload)
        if t.kind == "id":
            if t.text == "end":
                self.advance()
                return End(t.line)
            if t.text in _KEYWORDS:
                raise self.error(f"unexpected keyword '{t.text}'")
            self.advance()
            if self.tok.kind == "(" and not (mat and self.tok.space):
                return Apply(t.line, t.text, self.parse_args())
            return Name(t.line, t.text)
        raise self.error(f"expected a number or a name, found {self._describe(t)}")

    def parse_matrix(self, cell: bool = False) -> Matrix | Cell:
        start = self.advance()
        rows: list[tuple[int, list[Node]]] = []
        row: list[Node] = []
        row_line = start.line
        while True:
            t = self.tok
            if t.kind == ("}" if cell else "]"):
                self.advance()
                if row:
                    rows.append((row_line, row))
                return Cell(start.line, rows) if cell else Matrix(start.line, rows)
            if t.kind in (";", "nl"):
                self.advance()
                if row:
                    rows.append((row_line, row))
                row = []
                continue
            if t.kind == ",":
                if not row:
                    raise self.error("',' with no element before it")
                self.advance()
                continue
            if row and not t.space and self.toks[self.pos - 1].kind != ",":
                raise self.error(f"unexpected {self._describe(t)} in a matrix")
            if not row:
                row_line = t.line
            row.append(self.parse_expr(True))


# ---------------------------------------------------------------------------------------
# Evaluation

Array = np.ndarray


#: Largest matrix a case file may build (elements): far above any real case, and a bound
#: on the memory a hostile file can make the reader allocate.
MAX_ELEMENTS = 10_000_000


def _check_size(count: float) -> None:
    if count > MAX_ELEMENTS:
        raise ValueError(f"a matrix of {count:.3g} elements is larger than any case data "
                         f"(limit {MAX_ELEMENTS})")


def _scalar_int(a: Array, what: str) -> int:
    v = a.flat[0] if a.size == 1 else math.nan
    if not math.isfinite(v) or v != int(v) or v < 0:
        raise ValueError(f"{what} needs a non-negative whole number")
    return int(v)


def _dims(args: list[Array], fname: str) -> tuple[int, int]:
    if not args:
        return 1, 1
    if len(args) == 1 and args[0].size == 2:
        flat = args[0].ravel()
        return _scalar_int(flat[:1], fname), _scalar_int(flat[1:], fname)
    if len(args) == 1:
        k = _scalar_int(args[0], fname)
        _check_size(float(k) * k)
        return k, k
    if len(args) == 2:
        rows, cols = _scalar_int(args[0], fname), _scalar_int(args[1], fname)
        _check_size(float(rows) * cols)
        return rows, cols
    raise ValueError(f"{fname} takes at most two sizes")


def _size(args: list[Array]) -> Array:
    shape = np.array([args[0].shape], dtype=float)
    if len(args) == 1:
        return shape
    d = _scalar_int(args[1], "size")
    return np.array([[float(args[0].shape[d - 1]) if d in (1, 2) else 1.0]])


def _length(args: list[Array]) -> Array:
    a = args[0]
    return np.array([[0.0 if a.size == 0 else float(max(a.shape))]])


def _sqrt(args: list[Array]) -> Array:
    if np.any(args[0] < 0):
        raise ValueError("sqrt of a negative number (complex values are not case data)")
    return np.sqrt(args[0])


def _acos(args: list[Array]) -> Array:
    if np.any(np.abs(args[0]) > 1):
        raise ValueError("acos of a number outside [-1, 1] (complex values are not case data)")
    return np.arccos(args[0])


def _find(args: list[Array]) -> Array:
    """1-based positions of the nonzero elements, column-major, as MATLAB's ``find``."""
    a = args[0]
    k = np.flatnonzero(a.ravel(order="F") != 0).astype(float) + 1.0
    return k.reshape(1, -1) if a.shape[0] == 1 and a.shape[1] != 1 else k.reshape(-1, 1)


_FUNCTIONS: dict[str, tuple[int, int, Callable[[list[Array]], Array]]] = {
    # name: (least, most arguments, implementation)
    "zeros": (0, 2, lambda a: np.zeros(_dims(a, "zeros"))),
    "ones": (0, 2, lambda a: np.ones(_dims(a, "ones"))),
    "eye": (0, 2, lambda a: np.eye(*_dims(a, "eye"))),
    "length": (1, 1, _length),
    "size": (1, 2, _size),
    "abs": (1, 1, lambda a: np.abs(a[0])),
    "sqrt": (1, 1, _sqrt),
    "sin": (1, 1, lambda a: np.sin(a[0])),
    "cos": (1, 1, lambda a: np.cos(a[0])),
    "acos": (1, 1, _acos),
    "isinf": (1, 1, lambda a: np.isinf(a[0]).astype(float)),
    "find": (1, 1, _find),
}

#: MATPOWER's index functions: the names they return, in order, and their values
#: (MATPOWER's idx_bus.m, idx_gen.m, idx_brch.m, idx_cost.m, idx_ct.m).
INDEX_FUNCTIONS: dict[str, dict[str, int]] = {
    "idx_bus": {
        "PQ": 1, "PV": 2, "REF": 3, "NONE": 4, "BUS_I": 1, "BUS_TYPE": 2, "PD": 3, "QD": 4,
        "GS": 5, "BS": 6, "BUS_AREA": 7, "VM": 8, "VA": 9, "BASE_KV": 10, "ZONE": 11, "VMAX":
        12, "VMIN": 13, "LAM_P": 14, "LAM_Q": 15, "MU_VMAX": 16, "MU_VMIN": 17},
    "idx_gen": {
        "GEN_BUS": 1, "PG": 2, "QG": 3, "QMAX": 4, "QMIN": 5, "VG": 6, "MBASE": 7,
        "GEN_STATUS": 8, "PMAX": 9, "PMIN": 10, "MU_PMAX": 22, "MU_PMIN": 23, "MU_QMAX": 24,
        "MU_QMIN": 25, "PC1": 11, "PC2": 12, "QC1MIN": 13, "QC1MAX": 14, "QC2MIN": 15,
        "QC2MAX": 16, "RAMP_AGC": 17, "RAMP_10": 18, "RAMP_30": 19, "RAMP_Q": 20, "APF": 21},
    "idx_brch": {
        "F_BUS": 1, "T_BUS": 2, "BR_R": 3, "BR_X": 4, "BR_B": 5, "RATE_A": 6, "RATE_B": 7,
        "RATE_C": 8, "TAP": 9, "SHIFT": 10, "BR_STATUS": 11, "PF": 14, "QF": 15, "PT": 16,
        "QT": 17, "MU_SF": 18, "MU_ST": 19, "ANGMIN": 12, "ANGMAX": 13, "MU_ANGMIN": 20,
        "MU_ANGMAX": 21},
    "idx_cost": {
        "PW_LINEAR": 1, "POLYNOMIAL": 2, "MODEL": 1, "STARTUP": 2, "SHUTDOWN": 3, "NCOST": 4,
        "COST": 5},
    "idx_ct": {
        "CT_LABEL": 1, "CT_PROB": 2, "CT_TABLE": 3, "CT_TBUS": 1, "CT_TGEN": 2, "CT_TBRCH": 3,
        "CT_TAREABUS": 4, "CT_TAREAGEN": 5, "CT_TAREABRCH": 6, "CT_ROW": 4, "CT_COL": 5,
        "CT_CHGTYPE": 6, "CT_REP": 1, "CT_REL": 2, "CT_ADD": 3, "CT_NEWVAL": 7, "CT_TLOAD": 7,
        "CT_TAREALOAD": 8, "CT_LOAD_ALL_PQ": 1, "CT_LOAD_FIX_PQ": 2, "CT_LOAD_DIS_PQ": 3,
        "CT_LOAD_ALL_P": 4, "CT_LOAD_FIX_P": 5, "CT_LOAD_DIS_P": 6, "CT_TGENCOST": 9,
        "CT_TAREAGENCOST": 10, "CT_MODCOST_F": -1, "CT_MODCOST_X": -2},
}
_CONSTANTS = {"pi": math.pi, "true": 1.0, "false": 0.0}
_NON_FINITE = {"inf", "nan"}


@dataclass
class Script:
    """What a case file defines: its variables in order of first assignment.

    ``lines[name]`` gives, for each row of the final value, the 1-based line where
    that row started in the file (rows built by an expression get the statement line).
    """

    values: dict[str, Array] = field(default_factory=dict)
    lines: dict[str, list[int]] = field(default_factory=dict)
    strings: dict[str, str] = field(default_factory=dict)
    cells: dict[str, list[str]] = field(default_factory=dict)
    literal: set[str] = field(default_factory=set)
    #: the line of the last statement that assigned each name (an empty matrix has no rows)
    assigned: dict[str, int] = field(default_factory=dict)
    function_name: str | None = None
    function_output: str | None = None
    function_outputs: list[str] = field(default_factory=list)


class Evaluator:
    """Runs the statement tree on numpy arrays, keeping each row's source line."""

    def __init__(self, file: str | None, allow_strings: bool):
        self.file = file
        self.allow_strings = allow_strings
        self.allow_inf = allow_strings  #: MATPOWER files may give limits as Inf
        self.script = Script()
        self.end_stack: list[int] = []
        self.depth = 0  #: levels of the syntax tree being walked (bounded by MAX_DEPTH)

    def error(self, msg: str, node: Node) -> CaseFormatError:
        return CaseFormatError(msg, self.file, node.line)

    # -- statements
    def run(self, body: list[Node]) -> None:
        for stmt in body:
            if isinstance(stmt, Assign):
                self.assign(stmt)
            elif isinstance(stmt, Unpack):
                self.unpack(stmt)
            elif isinstance(stmt, If):
                for cond, branch in stmt.branches:
                    value = self.value(cond)
                    if value.size and bool(np.all(value != 0)):
                        self.run(branch)
                        break
                else:
                    self.run(stmt.orelse)

    def unpack(self, stmt: Unpack) -> None:
        """MATPOWER's named column indices (``idx_bus`` ...), or all of them
        (``define_constants``)."""
        if stmt.source == "define_constants":
            pairs = [(k, v) for names in INDEX_FUNCTIONS.values() for k, v in names.items()]
        else:
            pairs = list(zip(stmt.targets, INDEX_FUNCTIONS[stmt.source].values()))
        for name, number in pairs:
            self.script.values[name] = np.array([[float(number)]])
            self.script.lines[name] = [stmt.line]

    def assign(self, stmt: Assign) -> None:
        s = self.script
        s.assigned[stmt.name] = stmt.line
        if stmt.index is None and isinstance(stmt.expr, Str) and self.allow_strings:
            s.strings[stmt.name] = stmt.expr.text
            s.lines[stmt.name] = [stmt.line]
            return
        if isinstance(stmt.expr, (Cell, Names)):
            if stmt.index is not None or not self.allow_strings:
                raise self.error(f"'{stmt.name}': a cell array is case data only as the whole "
                                 "value of a MATPOWER field (mpc.bus_name = {...})", stmt)
            s.cells[stmt.name], s.lines[stmt.name] = self.names(stmt.expr)
            return
        if stmt.index is None:
            value, lines = self.value_and_lines(stmt.expr)
            if lines is None:
                lines = [stmt.line] * value.shape[0]
            if isinstance(stmt.expr, (Matrix, Literal)):
                s.literal.add(stmt.name)
        else:
            value = self.indexed_store(stmt)
            old = s.lines.get(stmt.name, [])
            lines = (old + [stmt.line] * value.shape[0])[: value.shape[0]]
        try:
            _check_size(value.size)
        except ValueError as exc:
            raise self.error(f"'{stmt.name}': {exc}", stmt) from None
        if not np.all(np.isfinite(value)) and not (self.allow_inf and not np.isnan(value).any()):
            raise self.error(f"'{stmt.name}' gets a non-finite value (a division by zero or "
                             "a complex power)", stmt)
        s.values[stmt.name] = value
        s.lines[stmt.name] = lines

    def indexed_store(self, stmt: Assign) -> Array:
        target = self.script.values.get(stmt.name, np.zeros((0, 0)))
        rhs = self.value(stmt.expr)
        idx = self.indices(stmt.index, target, stmt, store=True)
        out = target.copy()
        try:
            if len(idx) == 1:
                (k,) = idx
                need = int(k.max()) + 1 if k.size else 0
                if need > out.size:
                    out = self._grow_vector(out, need)
                flat = out.ravel(order="F").copy()
                flat[k] = self._fit(rhs, k.size)
                out = flat.reshape(out.shape, order="F")
            else:
                r, c = idx
                rows = max(out.shape[0], int(r.max()) + 1 if r.size else 0)
                cols = max(out.shape[1], int(c.max()) + 1 if c.size else 0)
                if (rows, cols) != out.shape:
                    _check_size(float(rows) * cols)
                    grown = np.zeros((rows, cols))
                    grown[: out.shape[0], : out.shape[1]] = out
                    out = grown
                vectors = 1 in (r.size, c.size) and 1 in rhs.shape
                if rhs.size == 1:
                    out[np.ix_(r, c)] = rhs.flat[0]
                elif rhs.shape == (r.size, c.size) or (vectors and rhs.size == r.size * c.size):
                    out[np.ix_(r, c)] = rhs.reshape(r.size, c.size)
                else:
                    raise ValueError(f"cannot assign a {rhs.shape[0]}x{rhs.shape[1]} value "
                                     f"to {r.size}x{c.size} elements")
        except ValueError as exc:
            raise self.error(f"{stmt.name}(...) = ...: {exc}", stmt) from None
        return out

    @staticmethod
    def _grow_vector(vec: Array, size: int) -> Array:
        """``vec`` lengthened with zeros, as ``v(k) = x`` beyond its end does in MATLAB."""
        if vec.size and min(vec.shape) > 1:
            raise ValueError("a single index cannot grow a matrix")
        _check_size(size)
        shape = (size, 1) if vec.size and vec.shape[1] == 1 and vec.shape[0] > 1 else (1, size)
        grown = np.zeros(shape)
        grown.reshape(-1)[: vec.size] = vec.reshape(-1)
        return grown

    @staticmethod
    def _fit(rhs: Array, count: int) -> Array:
        if rhs.size == 1:
            return np.full(count, rhs.flat[0])
        if rhs.size == count:
            return rhs.ravel(order="F")
        raise ValueError(f"cannot assign {rhs.size} values to {count} elements")

    def names(self, node: Cell | Names) -> tuple[list[str], list[int]]:
        """The names of a cell array (one row or one column) and the line of each."""
        if isinstance(node, Names):
            return node.names, node.lines
        names, lines = [], []
        for row_line, elements in node.rows:
            for el in elements:
                if not isinstance(el, Str):
                    raise self.error("a cell array in a case file holds names ('...') only",
                                     el)
                names.append(el.text)
                lines.append(el.line)
        if len(node.rows) > 1 and any(len(el) > 1 for _, el in node.rows):
            raise CaseFormatError("a cell array of names must be one row or one column",
                                  self.file, node.rows[0][0])
        return names, lines

    # -- expressions
    def value(self, node: Node) -> Array:
        return self.value_and_lines(node)[0]

    def value_and_lines(self, node: Node) -> tuple[Array, list[int] | None]:
        if isinstance(node, Matrix):
            return self.matrix(node)
        if isinstance(node, Literal):
            return node.value, node.lines
        with np.errstate(all="ignore"):
            return self.eval(node), None

    def deeper(self, node: Node) -> None:
        """One level deeper into the tree; refuses to go past :data:`MAX_DEPTH`."""
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.error(f"expression nested more than {MAX_DEPTH} levels deep (limit "
                             f"{MAX_DEPTH}: brackets plus chained operators); case data do not "
                             "nest so deep", node)

    def eval(self, node: Node) -> Array:
        self.deeper(node)
        try:
            return self._eval(node)
        finally:
            self.depth -= 1

    def _eval(self, node: Node) -> Array:
        if isinstance(node, Num):
            return np.array([[node.value]])
        if isinstance(node, Literal):
            return node.value
        if isinstance(node, (Cell, Names)):
            raise self.error("a cell array of names is not a number", node)
        if isinstance(node, Matrix):
            return self.matrix(node)[0]
        if isinstance(node, Name):
            return self.name(node)
        if isinstance(node, Binary):
            return self.binary(node)
        if isinstance(node, Unary):
            a = self.eval(node.arg)
            if node.op == "-":
                return -a
            if node.op == "~":
                return (a == 0).astype(float)
            return a
        if isinstance(node, Transpose):
            return self.eval(node.arg).T.copy()
        if isinstance(node, Range):
            return self.range(node)
        if isinstance(node, Apply):
            return self.apply(node)
        if isinstance(node, End):
            if not self.end_stack:
                raise self.error("'end' outside an index", node)
            return np.array([[float(self.end_stack[-1])]])
        if isinstance(node, Str):
            raise self.error(f"non-numeric value '{node.text}' (a string)", node)
        if isinstance(node, Colon):
            raise self.error("':' outside an index", node)
        raise self.error(f"unsupported expression {type(node).__name__}", node)

    def name(self, node: Name) -> Array:
        s = self.script
        if node.name in s.values:
            return s.values[node.name]
        if node.name in _CONSTANTS:
            return np.array([[_CONSTANTS[node.name]]])
        if node.name in ("Inf", "inf") and self.allow_inf:
            return np.array([[math.inf]])
        if node.name.lower() in _NON_FINITE:
            where = "" if self.allow_inf else " (MATPOWER files may give limits as Inf)"
            raise self.error(f"non-finite literal '{node.name}' is not case data{where}", node)
        if node.name in _FUNCTIONS:
            return self.call(Apply(node.line, node.name, []))
        raise self.error(f"undefined variable '{node.name}'", node)

    def matrix(self, node: Matrix) -> tuple[Array, list[int]]:
        self.deeper(node)
        try:
            return self._matrix(node)
        finally:
            self.depth -= 1

    def _matrix(self, node: Matrix) -> tuple[Array, list[int]]:
        blocks: list[Array] = []
        lines: list[int] = []
        total = 0
        for row_line, elements in node.rows:
            parts = []
            inner_lines: list[int] | None = None
            for el in elements:
                v, el_lines = self.value_and_lines(el)
                if v.size == 0:
                    continue
                parts.append(v)
                inner_lines = el_lines if len(elements) == 1 else None
            if not parts:
                continue
            total += sum(p.size for p in parts)
            try:
                _check_size(total)
            except ValueError as exc:
                raise CaseFormatError(str(exc), self.file, row_line) from None
            height = parts[0].shape[0]
            for p in parts[1:]:
                if p.shape[0] != height:
                    raise CaseFormatError(
                        f"elements with {height} and {p.shape[0]} rows side by side",
                        self.file, row_line)
            block = np.hstack(parts)
            if blocks and block.shape[1] != blocks[0].shape[1]:
                raise CaseFormatError(
                    f"ragged matrix: this row has {block.shape[1]} columns, the row at line "
                    f"{lines[0]} has {blocks[0].shape[1]}", self.file, row_line)
            blocks.append(block)
            lines.extend(inner_lines if inner_lines else [row_line] * height)
        if not blocks:
            return np.zeros((0, 0)), []
        return np.vstack(blocks).astype(float), lines

    def binary(self, node: Binary) -> Array:
        op = node.op
        if op in ("&&", "||"):
            a = self.eval(node.left)
            left = bool(a.size and np.all(a != 0))
            if op == "&&" and not left or op == "||" and left:
                return np.array([[float(left)]])
            b = self.eval(node.right)
            return np.array([[float(bool(b.size and np.all(b != 0)))]])
        a, b = self.eval(node.left), self.eval(node.right)
        scalar = a.size == 1 or b.size == 1
        if op == "*" and not scalar:
            if a.shape[1] != b.shape[0]:
                raise self.error(f"matrix product of {a.shape[0]}x{a.shape[1]} and "
                                 f"{b.shape[0]}x{b.shape[1]}", node)
            return a @ b
        if op == "/" and b.size != 1:
            raise self.error("division by a matrix is not supported in case data", node)
        if op == "^" and not (a.size == 1 and b.size == 1):
            raise self.error("matrix power is not supported in case data (use .^)", node)
        if not scalar and not all(x == y or 1 in (x, y) for x, y in zip(a.shape, b.shape)):
            raise self.error(f"'{op}' on {a.shape[0]}x{a.shape[1]} and "
                             f"{b.shape[0]}x{b.shape[1]} values", node)
        fn = _ELEMENTWISE[op]
        return np.asarray(fn(a, b), dtype=float)

    def range(self, node: Range) -> Array:
        start = self.eval(node.start)
        stop = self.eval(node.stop)
        step = self.eval(node.step) if node.step is not None else np.array([[1.0]])
        if start.size != 1 or stop.size != 1 or step.size != 1:
            raise self.error("range limits must be scalars", node)
        a, b, s = start.flat[0], stop.flat[0], step.flat[0]
        if not all(map(math.isfinite, (a, b, s))):
            raise self.error("range limits must be finite", node)
        if s == 0 or (b - a) / s < 0:
            return np.zeros((1, 0))
        count = math.floor((b - a) / s + 1e-10) + 1
        try:
            _check_size(count)
        except ValueError as exc:
            raise self.error(str(exc), node) from None
        return (a + s * np.arange(count)).reshape(1, -1)

    def apply(self, node: Apply) -> Array:
        s = self.script
        if node.name in s.values:
            target = s.values[node.name]
            idx = self.indices(node.args, target, node, store=False)
            if len(idx) == 1:
                flat = target.ravel(order="F")[idx[0]]
                column = isinstance(node.args[0], Colon) or (
                    target.shape[1] == 1 and target.shape[0] > 1)
                return flat.reshape(-1, 1) if column else flat.reshape(1, -1)
            return target[np.ix_(idx[0], idx[1])]
        return self.call(node)

    def call(self, node: Apply) -> Array:
        if node.name not in _FUNCTIONS:
            raise self.error(f"calls function '{node.name}': {NOT_DATA}", node)
        least, most, fn = _FUNCTIONS[node.name]
        if not least <= len(node.args) <= most:
            raise self.error(f"{node.name} takes {least} to {most} arguments", node)
        args = [self.eval(a) for a in node.args]
        try:
            return np.asarray(fn(args), dtype=float)
        except ValueError as exc:
            raise self.error(f"{node.name}: {exc}", node) from None

    def indices(self, args: list[Node], target: Array, node: Node, store: bool) -> list[Array]:
        """0-based integer index arrays for ``target(args)`` (one or two of them)."""
        if len(args) not in (1, 2):
            raise self.error(f"'{getattr(node, 'name', '?')}' takes one or two indices", node)
        dims = [target.size] if len(args) == 1 else list(target.shape)
        out = []
        for arg, dim in zip(args, dims):
            if isinstance(arg, Colon):
                out.append(np.arange(dim))
                continue
            self.end_stack.append(dim)
            try:
                v = self.eval(arg).ravel(order="F")
            finally:
                self.end_stack.pop()
            if not np.all(np.isfinite(v)) or np.any(v < 1) or np.any(v != np.floor(v)):
                raise self.error(f"index {v[(v < 1) | (v != np.floor(v))][0]:g} is not a "
                                 "positive whole number", node)
            if v.size and v.max() > MAX_ELEMENTS:
                raise self.error(f"index {v.max():g} is larger than any case data", node)
            k = v.astype(int) - 1
            if not store and k.size and k.max() >= dim:
                raise self.error(f"index {k.max() + 1} exceeds the size {dim}", node)
            out.append(k)
        return out


def _compare(fn: Callable[[Array, Array], Array]) -> Callable[[Array, Array], Array]:
    return lambda a, b: fn(a, b).astype(float)


_ELEMENTWISE: dict[str, Callable[[Array, Array], Array]] = {
    "+": np.add, "-": np.subtract, "*": np.multiply, ".*": np.multiply,
    "/": np.divide, "./": np.divide, "^": np.power, ".^": np.power,
    "==": _compare(np.equal), "~=": _compare(np.not_equal), "<": _compare(np.less),
    "<=": _compare(np.less_equal), ">": _compare(np.greater),
    ">=": _compare(np.greater_equal),
    "&": _compare(lambda a, b: (a != 0) & (b != 0)),
    "|": _compare(lambda a, b: (a != 0) | (b != 0)),
}


def evaluate(text: str, file: str | None, matpower: bool = False) -> Script:
    """Parse and evaluate a case file's text; the variables it defines, with row lines.

    ``matpower=True`` accepts the ``function mpc = caseX`` header, ``mpc.field`` names
    and string-valued assignments (``mpc.version = '2';``).
    """
    toks = tokenize(text, file, fields=matpower, allow_inf=matpower)
    parser = Parser(toks, file, allow_function_header=matpower)
    body = parser.parse_program()
    ev = Evaluator(file, allow_strings=matpower)
    ev.run(body)
    ev.script.function_name = parser.function_name
    ev.script.function_output = parser.function_output
    ev.script.function_outputs = parser.function_outputs
    return ev.script
