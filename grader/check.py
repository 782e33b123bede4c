"""Compare what a student's code returned with what the reference says.

Every comparator takes decoded plain data (:mod:`grader.codec`) and returns a
:class:`Verdict`: a score in [0, 1], a full message for public cases (what was
expected, what came back, where they differ) and a one-line reason for hidden
cases that never contains the expected value.  Message templates are the
constants below, so tests assert the rendered text.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grader.codec import WrongType

MSG_OK = "correct"
MSG_TYPE = "expected {want}, got {got}"
MSG_SHAPE = "expected an array of shape {want}, got shape {got}"
MSG_LENGTH = "expected {want} values, got {got}"
MSG_VALUE = "{where}: expected {want}, got {got}"
MSG_MORE = " (and {n} more differ)"
MSG_MISSING_KEY = "{where} is missing (expected {want})"
MSG_EXTRA_KEY = "{where} should not be there (got {got}; expected no entry, or 0)"
MSG_NOT_FINITE = "{where} is {got}: the result must be finite"
MSG_RAISED = "raised {type}: {message}"
MSG_RAISED_AT = "raised {type} at step {step}: {message}"
MSG_MUTATED = "changed its input {arg}; the function must not modify the caller's data"
MSG_STEP = "first differs at step {step} ({step_input}): {detail}"
MSG_PARTS = "wrong: {names} (see below)"

REASON_OK = "passed"
REASON_VALUE = "wrong value (outside the tolerance)"
REASON_TYPE = "wrong type: got {got}, expected {want}"
REASON_SHAPE = "wrong shape: got {got}, expected {want}"
REASON_RAISED = "raised {type}"
REASON_MUTATED = "modified its input"
REASON_STEP = "wrong value from step {step} on"


@dataclass
class Verdict:
    """The judgement of one case (or one part of a case)."""

    score: float
    message: str
    reason: str
    hint: str = ""
    expected: str = ""
    got: str = ""
    label: str = ""
    parts: list[Verdict] = field(default_factory=list)
    plot: dict | None = None

    @property
    def passed(self) -> bool:
        return self.score >= 1.0 - 1e-12


def ok(expected: str = "", got: str = "", message: str = MSG_OK) -> Verdict:
    return Verdict(1.0, message, REASON_OK, expected=expected, got=got)


def fail(message: str, reason: str, **kw: Any) -> Verdict:
    return Verdict(0.0, message, reason, **kw)


def combine(parts: Sequence[tuple[float, Verdict]], label: str = "") -> Verdict:
    """A weighted combination of part verdicts (each keeps its own message)."""
    total = sum(w for w, _ in parts)
    score = sum(w * v.score for w, v in parts) / total if total else 0.0
    failed = [v for _, v in parts if not v.passed]
    if len(parts) > 1 and all(v.label for _, v in parts):
        names = ", ".join(v.label for v in failed)
        message = reason = MSG_PARTS.format(names=names) if failed else ""
    else:
        message = "; ".join(f"{v.label}: {v.message}" if v.label else v.message for v in failed)
        reason = "; ".join(f"{v.label}: {v.reason}" if v.label else v.reason for v in failed)
    hint = next((v.hint for v in failed if v.hint), "")
    plot = next((v.plot for _, v in parts if v.plot), None)
    return Verdict(
        score,
        message or MSG_OK,
        reason or REASON_OK,
        hint=hint,
        label=label,
        parts=[v for _, v in parts],
        plot=plot,
    )


# ----------------------------------------------------------------------------- text
def fmt(x: Any, digits: int = 6) -> str:
    """A short, readable rendering of a value for messages."""
    if isinstance(x, WrongType):
        return f"a {x.type_name}"
    if isinstance(x, bool) or x is None:
        return repr(x)
    if isinstance(x, int):
        return str(x)
    if isinstance(x, float):
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        text = f"{x:.{digits}g}"
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(x, str):
        return repr(x)
    if isinstance(x, tuple):
        inner = ", ".join(fmt(v, digits) for v in x[:8])
        return f"({inner}{', ...' if len(x) > 8 else ''}{',' if len(x) == 1 else ''})"
    if isinstance(x, np.ndarray):
        if x.size > 12:
            return f"array of shape {tuple(x.shape)}"
        return (
            "["
            + ", ".join(fmt(v.item() if hasattr(v, "item") else v, digits) for v in x.ravel())
            + "]"
            if x.ndim == 1
            else ("[" + ", ".join(fmt(row, digits) for row in x) + "]")
        )
    if isinstance(x, list):
        if len(x) > 12:
            return f"a list of {len(x)} values"
        return "[" + ", ".join(fmt(v, digits) for v in x) + "]"
    if isinstance(x, dict):
        if len(x) > 8:
            return f"a dict with {len(x)} entries"
        return "{" + ", ".join(f"{fmt(k)}: {fmt(v, digits)}" for k, v in _sorted_items(x)) + "}"
    return type(x).__name__


def kind(x: Any) -> str:
    """What a value is, in words: ``a float``, ``an array of shape (4,)``, ``None``."""
    if x is None:
        return "None"
    if isinstance(x, WrongType):
        return f"a {x.type_name}"
    if isinstance(x, bool):
        return "a bool"
    if isinstance(x, int):
        return "an int"
    if isinstance(x, float):
        return "a float"
    if isinstance(x, str):
        return "a str"
    if isinstance(x, np.ndarray):
        return f"an array of shape {tuple(x.shape)}"
    if isinstance(x, tuple):
        return f"a tuple of {len(x)}"
    if isinstance(x, list):
        return f"a list of {len(x)}"
    if isinstance(x, dict):
        return f"a dict with {len(x)} entries"
    return type(x).__name__


def _sort_key(k: Any) -> tuple:
    return (type(k).__name__, repr(k))


def _sorted_items(d: Mapping) -> list:
    return sorted(d.items(), key=lambda kv: _sort_key(kv[0]))


def raised(error: Mapping[str, Any]) -> Verdict:
    """The verdict for a case whose call raised."""
    etype, message = str(error.get("type", "Exception")), str(error.get("message", ""))
    where = str(error.get("where", ""))
    text = MSG_RAISED.format(type=etype, message=message)
    if "step" in error:
        text = MSG_RAISED_AT.format(type=etype, message=message, step=error["step"])
    if where:
        text += f" [{where.splitlines()[-1]}]"
    hint = ""
    if etype == "NotImplementedError":
        hint = "a function it calls is still a stub: implement that one first"
    elif etype == "KeyError":
        hint = "a key that is missing from a dict means 0.0: use d.get(key, 0.0)"
    elif etype == "ValueTooLarge":
        hint = "the result is far larger than expected"
    return fail(text, REASON_RAISED.format(type=etype), hint=hint)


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
    if not _close(float(got), float(want), rtol, atol):
        return fail(
            MSG_VALUE.format(where=where, want=fmt(want), got=fmt(got)),
            REASON_VALUE,
            expected=fmt(want),
            got=fmt(got),
        )
    return ok(fmt(want), fmt(got))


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
            REASON_VALUE,
            expected=fmt(want),
            got=fmt(got),
        )
    return ok(fmt(want), fmt(got))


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
    for k, w in _sorted_items(want):
        if k not in got:
            if missing is None or not _close(float(missing), float(w), rtol, atol):
                problems.append(MSG_MISSING_KEY.format(where=_key_text(name, k), want=fmt(w)))
            continue
        g = got[k]
        if isinstance(g, np.ndarray) and g.shape == () and g.dtype.kind in "iuf":
            g = g.item()
        if not is_number(g):
            problems.append(MSG_VALUE.format(where=_key_text(name, k), want=fmt(w), got=kind(g)))
        elif not _close(float(g), float(w), rtol, atol):
            problems.append(MSG_VALUE.format(where=_key_text(name, k), want=fmt(w), got=fmt(g)))
    for k, g in _sorted_items(got):
        if k in want:
            continue
        zero = missing is not None and is_number(g) and _close(float(g), float(missing), rtol, atol)
        if not zero:
            problems.append(MSG_EXTRA_KEY.format(where=_key_text(name, k), got=fmt(g)))
    if not problems:
        return ok(fmt(want), fmt(got))
    text = problems[0] + (MSG_MORE.format(n=len(problems) - 1) if len(problems) > 1 else "")
    return fail(text, REASON_VALUE, expected=fmt(want), got=fmt(got))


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
