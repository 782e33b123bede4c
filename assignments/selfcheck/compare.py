"""Compare a student's result with an expected one and say *where* they differ.

:func:`compare` walks numbers, arrays, lists, tuples and dicts together and returns
``None`` when they agree (within the tolerance) or a :class:`Difference` naming the
first place they do not: ``V['C']: expected 4, got 9 (2 more differences)``.

Conventions of the kit: a dict of values treats a missing key as 0.0 (so a student
may include or leave out terminal states), and an array may be returned for a list.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Mapping
from dataclasses import dataclass
from numbers import Integral, Real
from typing import Any

import numpy as np

from assignments.selfcheck import messages as msg
from assignments.selfcheck.formatting import fmt_value
from assignments.selfcheck.marked import render

__all__ = ["Difference", "Tolerance", "compare", "fmt_value"]


@dataclass(frozen=True)
class Tolerance:
    """``|got - expected| <= atol + rtol * |expected|`` for floats; ints compare exactly."""

    atol: float = 1e-9
    rtol: float = 1e-7


EXACT = Tolerance(0.0, 0.0)


@dataclass(frozen=True)
class Difference:
    """Where a result differs: a one-line ``where`` plus what was expected and received."""

    where: str
    expected: str
    got: str
    #: the key path of the differing entry inside the compared value (``("C",)``,
    #: ``(3, 1)``); ``None`` when the value differs as a whole (type, shape, length)
    key: tuple | None = ()
    #: every differing entry's key path (set by :func:`compare` on the first difference)
    keys: tuple = ()


def _type_name(x: Any) -> str:
    if isinstance(x, np.ndarray):
        return f"an array of shape {x.shape}"
    return f"{type(x).__name__} {fmt_value(x, 60)}"


def _is_number(x: Any) -> bool:
    if isinstance(x, bool | np.bool_):
        return False
    if isinstance(x, Real):
        return True
    return isinstance(x, np.ndarray) and x.ndim == 0 and np.issubdtype(x.dtype, np.number)


def _close(expected: float, got: float, tol: Tolerance) -> bool:
    if math.isnan(expected):
        return math.isnan(got)
    if math.isinf(expected):
        return got == expected
    return abs(got - expected) <= tol.atol + tol.rtol * abs(expected)


def _plural(n: int) -> str:
    return "" if n == 1 else "s"


def _value_difference(
    path: str, expected: Any, got: Any, more: int = 0, key: tuple = ()
) -> Difference:
    where = msg.WHERE_VALUE.format(path=path, expected=fmt_value(expected), got=fmt_value(got))
    if more:
        where += msg.WHERE_MORE.format(n=more, s=_plural(more))
    return Difference(where, fmt_value(expected), fmt_value(got), key)


def _type_difference(path: str, expected: str, got: Any) -> Difference:
    where = msg.WHERE_TYPE.format(path=path, expected_type=expected, got_type=_type_name(got))
    return Difference(where, expected, _type_name(got), None)


def compare(
    expected: Any, got: Any, tol: Tolerance = Tolerance(), path: str = "result"
) -> Difference | None:
    """``None`` if ``got`` matches ``expected``, else the first :class:`Difference`.

    The difference's ``expected`` and ``got`` are the two values whole (a list, an
    array, a table), with every entry that differs marked (:mod:`.marked`), so a
    shift by one step shows as the pattern it is.

    Args:
        expected: the expected value: a number, bool, str, ``np.ndarray``, list, tuple
            or dict (nested freely).
        got: the value to check.
        tol: tolerance for floating-point numbers.
        path: how to name the value in messages (``"V"``, ``"Q"``, ``"result"``).
    """
    diffs = list(_walk(expected, got, tol, path, ()))
    if not diffs:
        return None
    first, *rest = diffs
    where = first.where
    if rest:
        where += msg.WHERE_MORE.format(n=len(rest), s=_plural(len(rest)))
    keys = tuple(d.key for d in diffs if d.key)
    if _is_leaf(expected):
        return Difference(where, first.expected, first.got, first.key, keys)
    shown = set(keys)
    return Difference(
        where, render(expected, shown, mark=False), render(got, shown), first.key, keys
    )


def _is_leaf(x: Any) -> bool:
    return not isinstance(x, Mapping | list | tuple | np.ndarray)


def _walk(expected: Any, got: Any, tol: Tolerance, path: str, key: tuple):
    """Yield a :class:`Difference` for every leaf that differs (type errors stop a branch)."""
    if isinstance(expected, bool | np.bool_):
        if not isinstance(got, bool | np.bool_) or bool(got) != bool(expected):
            yield _value_difference(path, expected, got, key=key)
        return
    if isinstance(expected, Integral) and tol == EXACT:
        try:
            value = operator.index(got)
        except TypeError:
            yield _type_difference(path, "an int", got)
            return
        if value != int(expected):
            yield _value_difference(path, expected, got, key=key)
        return
    if _is_number(expected):
        if not _is_number(got):
            yield _type_difference(path, "a number", got)
        elif not _close(float(expected), float(got), tol):
            yield _value_difference(path, expected, got, key=key)
        return
    if isinstance(expected, str):
        if got != expected:
            yield _value_difference(path, expected, got, key=key)
        return
    if isinstance(expected, np.ndarray):
        yield from _walk_array(expected, got, tol, path, key)
        return
    if isinstance(expected, Mapping):
        if not isinstance(got, Mapping):
            yield _type_difference(path, "a dict", got)
            return
        keys = list(expected) + [k for k in got if k not in expected]
        for k in keys:
            yield from _walk(
                expected.get(k, 0.0), got.get(k, 0.0), tol, f"{path}[{k!r}]", (*key, k)
            )
        return
    if isinstance(expected, tuple):
        if not isinstance(got, tuple | list) or len(got) != len(expected):
            what = f"a tuple of {len(expected)}"
            yield _type_difference(path, what, got)
            return
        for i, (e, g) in enumerate(zip(expected, got, strict=True)):
            yield from _walk(e, g, tol, f"{path}[{i}]", (*key, i))
        return
    if isinstance(expected, list):
        if isinstance(got, np.ndarray) and got.ndim == 1:
            got = got.tolist()
        if not isinstance(got, list | tuple):
            yield _type_difference(path, "a list", got)
            return
        if len(got) != len(expected):
            where = msg.WHERE_LENGTH.format(path=path, expected=len(expected), got=len(got))
            yield Difference(where, fmt_value(expected), fmt_value(got), None)
            return
        for i, (e, g) in enumerate(zip(expected, got, strict=True)):
            yield from _walk(e, g, tol, f"{path}[{i}]", (*key, i))
        return
    if got != expected:
        yield _value_difference(path, expected, got, key=key)


#: a float32 array is compared within this many units of its precision (relative, and
#: absolute on the scale of the expected values): the rounding a float32 Q-table gathers
#: stays inside 3 units over 59,000 Q-learning updates on CliffWalking (measured against
#: a float64 replay of the same steps), a wrong rule far outside
PRECISION_ULPS = 64
F32_EPS = float(np.finfo(np.float32).eps)


def precision_tolerance(got: Any, expected: np.ndarray, rtol: float, atol: float):
    """``(rtol, atol)`` widened to fit a float32 ``got``; unchanged for other dtypes."""
    if not (isinstance(got, np.ndarray) and got.dtype == np.float32):
        return rtol, atol
    scale = float(np.max(np.abs(expected), initial=1.0)) if expected.size else 1.0
    return max(rtol, PRECISION_ULPS * F32_EPS), max(atol, PRECISION_ULPS * F32_EPS * scale)


def _walk_array(expected: np.ndarray, got: Any, tol: Tolerance, path: str, key: tuple = ()):
    if isinstance(got, list | tuple):
        try:
            got = np.asarray(got, dtype=float)
        except (TypeError, ValueError):
            yield _type_difference(path, f"an array of shape {expected.shape}", got)
            return
    numeric = isinstance(got, np.ndarray) and (
        np.issubdtype(got.dtype, np.number) or got.dtype == np.bool_
    )
    if not numeric:
        yield _type_difference(path, f"a numeric array of shape {expected.shape}", got)
        return
    if got.shape != expected.shape:
        where = msg.WHERE_SHAPE.format(path=path, expected=expected.shape, got=got.shape)
        yield Difference(where, fmt_value(expected), fmt_value(got), None)
        return
    if np.issubdtype(expected.dtype, np.integer) and tol == EXACT:
        bad = expected != got
    else:
        e, g = expected.astype(float), got.astype(float)
        rtol, atol = precision_tolerance(got, e, tol.rtol, tol.atol)
        with np.errstate(invalid="ignore"):
            ok = np.abs(g - e) <= atol + rtol * np.abs(e)
        ok |= (np.isnan(e) & np.isnan(g)) | (np.isinf(e) & (e == g))
        bad = ~ok
    for index in np.argwhere(bad):
        idx = tuple(int(i) for i in index)
        label = ", ".join(map(str, idx))
        yield _value_difference(f"{path}[{label}]", expected[idx], got[idx], key=(*key, *idx))
