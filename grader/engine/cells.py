"""A code cell's text into top-level statements: IPython lines blanked, syntax errors
confined to their block, each statement's own text and first line."""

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


def strip_ipython(source: str) -> tuple[str, str | None]:
    """``source`` with IPython-only lines blanked (line numbers kept), and a skipped
    cell magic's name if the whole cell is not Python."""
    lines = source.split("\n")
    first = lines[0].strip() if lines else ""
    if first.startswith("%%"):
        magic = first[2:].split()[0] if first[2:].split() else ""
        if magic not in PYTHON_CELL_MAGICS:
            return "", magic or "?"
        lines[0] = ""
    out = []
    for line in lines:
        stripped = line.strip()
        indent = line[: len(line) - len(line.lstrip())]
        if stripped.startswith(("%", "!")) or (
            stripped.endswith("?")
            and not stripped.startswith("#")
            and "=" not in stripped
            and re.fullmatch(r"[\w.\[\]()]+\?\??", stripped)
        ):
            out.append(f"{indent}pass" if indent else "")
        else:
            out.append(line)
    return "\n".join(out), None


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
