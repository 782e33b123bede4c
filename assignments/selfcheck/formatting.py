"""Short, readable renderings of values for the self-checks' messages."""

from __future__ import annotations

from collections.abc import Mapping
from numbers import Integral, Real
from typing import Any

import numpy as np

__all__ = ["fmt_value"]


def fmt_value(x: Any, limit: int = 160) -> str:
    """A short, readable rendering of a value (numbers with up to 6 significant digits)."""
    text = _fmt(x)
    return text if len(text) <= limit else text[: limit - 5] + " ...]"


def _fmt(x: Any) -> str:
    if isinstance(x, bool | np.bool_):
        return repr(bool(x))
    if isinstance(x, Integral):
        return str(int(x))
    if isinstance(x, Real):
        return _fmt_float(float(x))
    if isinstance(x, np.ndarray):
        with np.printoptions(precision=4, suppress=True, threshold=40, edgeitems=3):
            text = np.array2string(x, separator=", ", max_line_width=10_000)
        return f"array({' '.join(text.split())})"
    if isinstance(x, Mapping):
        return "{" + ", ".join(f"{k!r}: {_fmt(v)}" for k, v in x.items()) + "}"
    if isinstance(x, tuple):
        inner = ", ".join(_fmt(v) for v in x)
        return f"({inner},)" if len(x) == 1 else f"({inner})"
    if isinstance(x, list):
        return "[" + ", ".join(_fmt(v) for v in x) + "]"
    return repr(x)


def _fmt_float(x: float) -> str:
    text = f"{x:.6g}"
    return text + ".0" if text.lstrip("-").isdigit() else text
