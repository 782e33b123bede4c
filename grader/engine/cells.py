"""A code cell's text into top-level statements: read as IPython reads it (its own
input transformer), syntax errors confined to their block, each statement's own text
and first line."""

from __future__ import annotations

import ast
import re
from typing import Any

#: cell magics whose body is still Python
PYTHON_CELL_MAGICS = {"time", "timeit", "capture", "prun", "debug"}

NOTE_SYNTAX = "cell {cell}, line {line}: syntax error ({error}); {kept}"
NOTE_MAGIC_CELL = "cell {cell}: a %%{magic} cell is not Python; it was skipped"


def cell_source(cell: Any) -> str:
    src = cell.get("source", "") if isinstance(cell, dict) else ""
    if isinstance(src, list):
        src = "".join(s for s in src if isinstance(s, str))
    return src if isinstance(src, str) else ""


def _transformer():
    """IPython's own reader of cell input (installed with ipykernel), made once."""
    global _MANAGER
    if _MANAGER is None:
        from IPython.core.inputtransformer2 import TransformerManager

        _MANAGER = TransformerManager()
    return _MANAGER


_MANAGER = None


def as_python(source: str) -> str:
    """``source`` as IPython reads it: ``%magic`` and ``!shell`` lines, ``x = !ls``,
    ``t = %timeit -o f()``, ``obj?`` become the ``get_ipython()`` calls IPython makes of
    them (the worker's ``get_ipython`` is inert); a line inside brackets that starts with
    ``%`` or ``!=`` stays Python.  Line numbers are kept; text IPython cannot read is
    returned unchanged (the parser reports it)."""
    if not source.strip():
        return source
    try:
        out = _transformer().transform_cell(source)
    except Exception:  # noqa: BLE001 -- IPython's reader failing is a syntax error, reported later
        return source
    if out.count("\n") < source.rstrip("\n").count("\n"):
        return source  # never renumber the student's lines
    return "\n".join(_timed_line(line) for line in out.split("\n"))


_TIMED = re.compile(r"^(\s*)get_ipython\(\)\.run_line_magic\('time', ('.*')\)$")


def _timed_line(line: str) -> str:
    """``%time stmt`` runs ``stmt`` in the notebook's namespace (it binds what it
    assigns): the statement itself, on its own line."""
    m = _TIMED.match(line)
    if m is None:
        return line
    try:
        code = ast.literal_eval(m.group(2))
    except (ValueError, SyntaxError):
        return line
    return m.group(1) + code if isinstance(code, str) and "\n" not in code else line


def strip_ipython(source: str) -> tuple[str, str | None]:
    """``source`` read as IPython reads it (:func:`as_python`, line numbers kept), and a
    skipped cell magic's name if the whole cell is not Python (``%%writefile``...;
    the body of ``%%time`` and the other :data:`PYTHON_CELL_MAGICS` is kept)."""
    lines = source.split("\n")
    first = lines[0].strip() if lines else ""
    if first.startswith("%%"):
        magic = first[2:].split()[0] if first[2:].split() else ""
        if magic not in PYTHON_CELL_MAGICS:
            return "", magic or "?"
        return "\n" + as_python("\n".join(lines[1:])), None
    return as_python(source), None


def _blocks(source: str) -> list[tuple[int, str]]:
    """Top-level blocks of a cell that does not parse: ``(first line, text)`` each."""
    lines = source.split("\n")
    starts = []
    for i, line in enumerate(lines):
        if (
            line
            and not line[0].isspace()
            and not line.startswith(("#", ")", "]", "}"))
            and (not re.match(r"(else|elif|except|finally)\b", line))
        ):
            if starts and i > 0 and lines[i - 1].startswith("@"):
                continue
            starts.append(i)
    starts = starts or [0]
    blocks = []
    for k, s in enumerate(starts):
        e = starts[k + 1] if k + 1 < len(starts) else len(lines)
        blocks.append((s + 1, "\n".join(lines[s:e])))
    return blocks


def parse_cell(source: str, cell: int, notes: list[str]) -> list[tuple[ast.stmt, list[str], int]]:
    """``(node, source lines, line offset)`` of the cell's parseable top-level statements."""
    try:
        return [(n, source.split("\n"), 0) for n in ast.parse(source).body]
    except (SyntaxError, ValueError) as exc:  # ValueError: null bytes, lone surrogates
        first_error = exc
    except (RecursionError, MemoryError):
        notes.append(
            NOTE_SYNTAX.format(
                cell=cell,
                line="?",
                error="nested too deeply",
                kept="nothing in this cell could be used",
            )
        )
        return []
    out = []
    bad = 0
    for first, text in _blocks(source):
        text = as_python(text)  # IPython gives up on a whole cell that does not parse
        try:
            out += [(n, text.split("\n"), first - 1) for n in ast.parse(text).body]
        except (SyntaxError, ValueError, RecursionError, MemoryError):
            bad += 1
    kept = "its other blocks were kept" if out else "nothing in this cell could be used"
    notes.append(
        NOTE_SYNTAX.format(
            cell=cell,
            line=getattr(first_error, "lineno", None) or "?",
            error=getattr(first_error, "msg", None) or type(first_error).__name__,
            kept=kept,
        )
    )
    return out


def segment(node: ast.stmt, lines: list[str]) -> tuple[str, int]:
    """The statement's own text (decorators included) and its first line number."""
    starts = [(node.lineno, node.col_offset)] + [
        (d.lineno, d.col_offset - 1) for d in getattr(node, "decorator_list", [])
    ]
    first, col = min(starts)
    last = node.end_lineno or node.lineno
    segment = lines[first - 1 : last]
    if node.end_col_offset is not None:
        segment[-1] = segment[-1][: node.end_col_offset]
    segment[0] = segment[0][max(col, 0) :]
    return "\n".join(segment), first
