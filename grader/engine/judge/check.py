"""Compare what a student's code returned with what the reference says.

Every comparator takes decoded plain data (:mod:`grader.engine.judge.codec`) and
returns a :class:`~grader.engine.judge.verdict.Verdict` (its messages and value
formatting live in :mod:`grader.engine.judge.verdict` and are re-exported here, so
a judge writes ``check.fail``, ``check.MSG_VALUE``, ``check.close_array``).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from assignments.selfcheck.compare import F32_EPS, precision_tolerance
from grader.engine.judge.codec import WrongType
from grader.engine.judge.verdict import (  # noqa: F401  (check.X is the judges' vocabulary)
    MSG_EXTRA_KEY,
    MSG_LENGTH,
    MSG_MISSING_KEY,
    MSG_MORE,
    MSG_MUTATED,
    MSG_NOT_FINITE,
    MSG_OK,
    MSG_PARTS,
    MSG_RAISED,
    MSG_RAISED_AT,
    MSG_SHAPE,
    MSG_STEP,
    MSG_TYPE,
    MSG_VALUE,
    REASON_EXACT,
    REASON_MUTATED,
    REASON_OK,
    REASON_RAISED,
    REASON_SHAPE,
    REASON_STEP,
    REASON_TYPE,
    REASON_VALUE,
    Verdict,
    _sort_key,
    _sorted_items,
    combine,
    fail,
    fmt,
    kind,
    ok,
    raised,
)


# ------------------------------------------------------------------------- numbers
def is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _close(a: float, b: float, rtol: float, atol: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= atol + rtol * abs(b)


def close_number(
    got: Any, want: float, *, rtol: float, atol: float, where: str = "result"
) -> Verdict:
    """A float (an int is accepted) within ``atol + rtol * |want|`` of ``want``."""
    if isinstance(got, np.ndarray) and got.shape == () and got.dtype.kind in "iuf":
        got = got.item()
    if not is_number(got):
        return fail(
            MSG_TYPE.format(want="a number", got=kind(got)),
            REASON_TYPE.format(want="a number", got=kind(got)),
            expected=fmt(want),
            got=fmt(got),
        )
    if not _close(_as_float(got), float(want), rtol, atol):
        return fail(
            MSG_VALUE.format(where=where, want=fmt(want), got=fmt(got)),
            REASON_VALUE,
            expected=fmt(want),
            got=fmt(got),
        )
    return ok(fmt(want), fmt(got))


def _as_float(x: int | float) -> float:
    """``float(x)``, with an integer too large for a float taken as +-inf."""
    try:
        return float(x)
    except OverflowError:
        return math.inf if x > 0 else -math.inf


def exact_int(got: Any, want: int, where: str = "result") -> Verdict:
    if isinstance(got, float) and got.is_integer():
        got = int(got)
    if not isinstance(got, int) or isinstance(got, bool):
        return fail(
            MSG_TYPE.format(want="an int", got=kind(got)),
            REASON_TYPE.format(want="an int", got=kind(got)),
            expected=fmt(want),
            got=fmt(got),
        )
    if got != want:
        return fail(
            MSG_VALUE.format(where=where, want=want, got=got),
            REASON_EXACT,
            expected=fmt(want),
            got=fmt(got),
        )
    return ok(fmt(want), fmt(got))


MSG_PRECISION = "returned {dtype}, too coarse for these values: use float64"
REASON_PRECISION = "returned less precision than float64; use float64"


def _low_precision(got: Any) -> float | None:
    """The machine epsilon of a float array below float64 precision, else None."""
    if isinstance(got, np.ndarray) and got.dtype.kind == "f" and got.dtype.itemsize < 8:
        return float(np.finfo(got.dtype).eps)
    return None


def as_float_array(got: Any) -> np.ndarray | None:
    """``got`` as a float array if it is an array or a (nested) list/tuple of numbers."""
    if isinstance(got, np.ndarray):
        if got.dtype.kind in "biuf":
            return got.astype(float)
        return None
    if isinstance(got, list | tuple):
        try:
            arr = np.array(got, dtype=float)
        except (TypeError, ValueError):
            return None
        if any(isinstance(v, bool | str | WrongType) for v in _flat(got)):
            return None
        return arr
    return None


def _flat(x: Any):
    if isinstance(x, list | tuple):
        for v in x:
            yield from _flat(v)
    else:
        yield x


def _index(idx: tuple, name: str) -> str:
    return f"{name}[{', '.join(str(i) for i in idx)}]"


def close_array(
    got: Any,
    want: Any,
    *,
    rtol: float,
    atol: float,
    name: str = "result",
    accept_lists: bool = True,
) -> Verdict:
    """An array of the expected shape, every entry within tolerance."""
    want_arr = np.asarray(want, dtype=float)
    arr = as_float_array(got) if (accept_lists or isinstance(got, np.ndarray)) else None
    want_kind = f"an array of shape {tuple(want_arr.shape)}"
    if arr is None:
        return fail(
            MSG_TYPE.format(want=want_kind, got=kind(got)),
            REASON_TYPE.format(want="an array", got=kind(got)),
            expected=fmt(want_arr),
            got=fmt(got),
        )
    if arr.shape != want_arr.shape:
        return fail(
            MSG_SHAPE.format(want=tuple(want_arr.shape), got=tuple(arr.shape)),
            REASON_SHAPE.format(want=tuple(want_arr.shape), got=tuple(arr.shape)),
            expected=fmt(want_arr),
            got=fmt(arr),
        )
    low = _low_precision(got)
    if low is not None and low > F32_EPS:
        return fail(
            MSG_PRECISION.format(dtype=got.dtype.name),
            REASON_PRECISION.format(dtype=got.dtype.name),
            expected=fmt(want_arr),
            got=fmt(arr),
        )
    # float32 within a tolerance for its precision: the self-check's rule, defined once
    rtol, atol = precision_tolerance(got, want_arr, rtol, atol)
    bad = ~_close_arrays(arr, want_arr, rtol, atol)
    if not bad.any():
        return ok(fmt(want_arr), fmt(arr))
    positions = list(zip(*np.nonzero(bad), strict=True))
    first = tuple(int(i) for i in positions[0])
    where = _index(first, name) if arr.ndim else name
    text = MSG_VALUE.format(
        where=where, want=fmt(float(want_arr[first])), got=fmt(float(arr[first]))
    )
    if not np.isfinite(arr[first]):
        text = MSG_NOT_FINITE.format(where=where, got=fmt(float(arr[first])))
    if len(positions) > 1:
        text += MSG_MORE.format(n=len(positions) - 1)
    return fail(text, REASON_VALUE, expected=fmt(want_arr), got=fmt(arr))


def _close_arrays(a: np.ndarray, b: np.ndarray, rtol: float, atol: float) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        close = np.abs(a - b) <= atol + rtol * np.abs(b)
    both_nan = np.isnan(a) & np.isnan(b)
    same_inf = np.isinf(a) & (a == b)
    return close | both_nan | same_inf


def _key_text(name: str, k: Any) -> str:
    return f"{name}[{fmt(k)}]"


def close_mapping(
    got: Any,
    want: Mapping,
    *,
    rtol: float,
    atol: float,
    name: str = "V",
    missing: float | None = 0.0,
) -> Verdict:
    """A dict whose values match ``want``'s; a missing key counts as ``missing``.

    With ``missing=None`` every expected key must be present and no other key.
    """
    if not isinstance(got, dict):
        return fail(
            MSG_TYPE.format(want="a dict", got=kind(got)),
            REASON_TYPE.format(want="a dict", got=kind(got)),
            expected=fmt(want),
            got=fmt(got),
        )
    problems: list[str] = []
    #: (where, expected, got) of the first difference: what expected/got show when the
    #: whole dicts are too large to read ("a dict with 10 entries" twice says nothing)
    first: list[tuple[str, str, str]] = []
    for k, w in _sorted_items(want):
        where = _key_text(name, k)
        if k not in got:
            if missing is None or not _close(float(missing), float(w), rtol, atol):
                problems.append(MSG_MISSING_KEY.format(where=where, want=fmt(w)))
                first.append((where, fmt(w), "missing"))
            continue
        g = got[k]
        if isinstance(g, np.ndarray) and g.shape == () and g.dtype.kind in "iuf":
            g = g.item()
        if not is_number(g):
            problems.append(MSG_VALUE.format(where=where, want=fmt(w), got=kind(g)))
            first.append((where, fmt(w), kind(g)))
        elif not _close(float(g), float(w), rtol, atol):
            problems.append(MSG_VALUE.format(where=where, want=fmt(w), got=fmt(g)))
            first.append((where, fmt(w), fmt(g)))
    for k, g in _sorted_items(got):
        if k in want:
            continue
        zero = missing is not None and is_number(g) and _close(float(g), float(missing), rtol, atol)
        if not zero:
            where = _key_text(name, k)
            problems.append(MSG_EXTRA_KEY.format(where=where, got=fmt(g)))
            first.append((where, "no such key", fmt(g)))
    if not problems:
        return ok(fmt(want), fmt(got))
    text = problems[0] + (MSG_MORE.format(n=len(problems) - 1) if len(problems) > 1 else "")
    expected, shown = fmt(want), fmt(got)
    if expected == shown or expected.startswith("a dict with"):
        where, w, g = first[0]
        expected, shown = f"{where} = {w}", f"{where} = {g}"
    return fail(text, REASON_VALUE, expected=expected, got=shown)


def close_tuple(
    got: Any,
    want: tuple,
    parts: Sequence[tuple[str, Callable[..., Verdict]]],
    *,
    accept_list: bool = True,
) -> Verdict:
    """A tuple whose items are judged by ``parts`` (``(name, comparator)`` each)."""
    n = len(parts)
    if isinstance(got, list) and accept_list:
        got = tuple(got)
    if not isinstance(got, tuple) or len(got) != n:
        return fail(
            MSG_TYPE.format(want=f"a tuple of {n}", got=kind(got)),
            REASON_TYPE.format(want=f"a tuple of {n}", got=kind(got)),
            expected=fmt(want),
            got=fmt(got),
        )
    verdicts = []
    for (label, compare), g, w in zip(parts, got, want, strict=True):
        v = compare(g, w)
        v.label = label
        verdicts.append((1.0, v))
    out = combine(verdicts)
    if out.passed:
        return ok(fmt(want), fmt(got))
    out.score = 0.0 if not all(v.passed for _, v in verdicts) else 1.0
    out.expected, out.got = fmt(want), fmt(got)
    return out


def snapshots(
    got: list,
    want: list,
    steps_text: Sequence[str],
    compare: Callable[[Any, Any], Verdict],
    error: Mapping | None,
) -> Verdict:
    """Judge a replay: every snapshot must match; the message names the first bad step.

    The score is the fraction of steps up to the first difference (so a rule that is
    right except at the end of an episode earns part of the case).
    """
    for t, w in enumerate(want):
        if t >= len(got):
            if error:
                v = raised(error)
                v.score = t / len(want)
                return v
            return fail(MSG_LENGTH.format(want=len(want), got=len(got)), REASON_VALUE)
        v = compare(got[t], w)
        if not v.passed:
            detail = v.message
            return Verdict(
                t / len(want),
                MSG_STEP.format(step=t + 1, step_input=steps_text[t], detail=detail),
                REASON_STEP.format(step=t + 1),
                hint=v.hint,
                expected=v.expected,
                got=v.got,
            )
    return ok(f"{len(want)} steps", f"{len(got)} steps", f"all {len(want)} steps correct")
