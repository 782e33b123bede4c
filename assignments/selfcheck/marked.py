"""Show a list, an array or a table whole, with the entries that differ marked.

A failing case shows the expected value and the student's value in full, so that a
pattern is visible at a glance: ``[0.72, 0.8, 0.88, 0.96, 1.0]`` against
``[>0.8<, >0.88<, >0.96<, >1.0<, >0.0<]`` is a return shifted by one step, which one
pair of numbers (``expected 0.72, got 0.8``) does not show.

* every entry that differs is written ``>value<`` (:data:`MARK`);
* a 2-D array is a table, one line per row, ``row 3: [...]``; a tall one (more than
  :data:`MAX_ROWS` rows) shows only the rows that differ, plus a line saying how many
  equal rows were left out;
* a dict is written in its own key order; a value of some other form is written as
  :func:`~assignments.selfcheck.compare.fmt_value` would.
"""

from __future__ import annotations

from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np

from assignments.selfcheck.formatting import fmt_value

__all__ = ["MARK", "MAX_ROWS", "render"]

#: how a differing entry is written
MARK = ">{}<"
#: a table with more rows shows only the rows that differ
MAX_ROWS = 12
#: at most this many differing rows of a tall table are shown
MAX_SHOWN_ROWS = 8
#: longer flat values are cut (the differing entries are still listed in ``differs``)
MAX_ENTRIES = 60

ROW = "row {i}: {values}"
ROWS_LEFT_OUT = "({n} equal row{s} not shown)"
ROWS_MORE = "({n} more differing row{s} not shown)"
MARKED_LEGEND = "the entries marked >like this< differ"


def _leaf(x: Any) -> str:
    if isinstance(x, bool | np.bool_ | Integral | Real | str):
        return fmt_value(x)
    return fmt_value(x, 80)


def _mark(text: str, marked: bool) -> str:
    return MARK.format(text) if marked else text


def render(value: Any, keys: set[tuple], prefix: tuple = (), *, mark: bool = True) -> str:
    """``value`` in full, the entries whose key path is in ``keys`` marked.

    Args:
        value: a number, list, tuple, dict or array (nested freely).
        keys: key paths of the entries that differ (``("C",)``, ``(3, 1)``).
        prefix: the key path of ``value`` itself inside the compared whole.
        mark: ``False`` writes no mark (the expected value): ``keys`` then only
            choose the rows a tall table shows.
    """
    if not mark:
        return _render(value, keys, prefix, False)
    return _render(value, keys, prefix, True)


def _render(value: Any, keys: set[tuple], prefix: tuple, mark: bool) -> str:
    if mark and prefix in keys:
        return _mark(_leaf(value), True)
    if isinstance(value, np.ndarray):
        return _render_array(value, keys, prefix, mark)
    if isinstance(value, Mapping):
        inner = ", ".join(
            f"{k!r}: {_render(v, keys, (*prefix, k), mark)}" for k, v in value.items()
        )
        missing = [
            k[len(prefix)] for k in keys if len(k) > len(prefix) and k[: len(prefix)] == prefix
        ]
        absent = [k for k in dict.fromkeys(missing) if k not in value] if mark else []
        extra = "".join(f", {k!r}: {_mark('(missing)', True)}" for k in absent)
        return "{" + inner + extra + "}"
    if isinstance(value, list | tuple):
        items = [_render(v, keys, (*prefix, i), mark) for i, v in enumerate(value)]
        if len(items) > MAX_ENTRIES:
            items = items[:MAX_ENTRIES] + [f"... {len(value) - MAX_ENTRIES} more"]
        text = ", ".join(items)
        if isinstance(value, tuple):
            return f"({text},)" if len(value) == 1 else f"({text})"
        return f"[{text}]"
    return _leaf(value)


def _flat(row: np.ndarray, keys: set[tuple], prefix: tuple, mark: bool) -> str:
    items = [
        _mark(_leaf(row[j].item()), mark and (*prefix, j) in keys) for j in range(row.shape[0])
    ]
    if len(items) > MAX_ENTRIES:
        items = items[:MAX_ENTRIES] + [f"... {len(items) - MAX_ENTRIES} more"]
    return "[" + ", ".join(items) + "]"


def _render_array(value: np.ndarray, keys: set[tuple], prefix: tuple, mark: bool) -> str:
    if value.ndim == 0:
        return _mark(_leaf(value.item()), mark and prefix in keys)
    if value.ndim == 1:
        return "array(" + _flat(value, keys, prefix, mark) + ")"
    if value.ndim != 2:
        return fmt_value(value)
    bad_rows = sorted(
        {k[len(prefix)] for k in keys if len(k) > len(prefix) and k[: len(prefix)] == prefix}
    )
    rows = range(value.shape[0])
    shown = list(rows) if value.shape[0] <= MAX_ROWS else bad_rows[:MAX_SHOWN_ROWS]
    lines = [ROW.format(i=i, values=_flat(value[i], keys, (*prefix, i), mark)) for i in shown]
    if value.shape[0] > MAX_ROWS:
        left = value.shape[0] - len(bad_rows)
        if len(bad_rows) > MAX_SHOWN_ROWS:
            n = len(bad_rows) - MAX_SHOWN_ROWS
            lines.append(ROWS_MORE.format(n=n, s="" if n == 1 else "s"))
        if left:
            lines.append(ROWS_LEFT_OUT.format(n=left, s="" if left == 1 else "s"))
    return "\n".join(lines)
