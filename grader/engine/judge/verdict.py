"""A verdict on one case, and how values are described in messages.

:class:`Verdict` holds a score in [0, 1], the full message for public cases (what
was expected, what came back, where they differ), the one-line reason for hidden
cases (never the expected value), a hint and sub-verdicts (``parts``).  The
message templates are the constants below, so tests assert the rendered text;
:func:`fmt` and :func:`kind` describe values the same way in every message.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from grader.engine.judge.codec import WrongType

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

#: The one-line reasons of hidden cases: text of the grader's own, never a property of
#: the value that came back (its type's name, shape, length, dtype, the step where it
#: went wrong), which the student's code chooses and could make spell a hidden input;
#: ``got`` and ``step`` are accepted by ``format`` and left out on purpose.
REASON_OK = "passed"
REASON_VALUE = "wrong value (outside the tolerance)"
REASON_EXACT = "wrong value (an exact one is expected)"
REASON_TYPE = "wrong type: expected {want}"
REASON_SHAPE = "wrong shape: expected {want}"
REASON_RAISED = "raised {type}"
REASON_MUTATED = "modified its input"
REASON_STEP = "wrong value from one of the steps on"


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
    """A weighted combination of part verdicts (each keeps its own message).  When every
    part passed, one that passed with a reason of its own (a part credited to a wrong
    callee: :func:`.specs.callees.credited`) gives the case its message, so the case
    says what it passed with, not just "correct"."""
    total = sum(w for w, _ in parts)
    score = sum(w * v.score for w, v in parts) / total if total else 0.0
    failed = [v for _, v in parts if not v.passed]
    provisos = [v for _, v in parts if v.passed and v.reason != REASON_OK]
    if not failed and provisos:
        message = "; ".join(dict.fromkeys(v.message for v in provisos))
        reason = "; ".join(dict.fromkeys(v.reason for v in provisos))
    elif len(parts) > 1 and all(v.label for _, v in parts):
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
        return str(x) if abs(x) < 10**30 else f"an integer of {x.bit_length()} bits"
    if isinstance(x, float):
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        text = f"{x:.{digits}g}"
        return text if any(c in text for c in ".en") else text + ".0"
    if isinstance(x, str):
        return repr(x) if len(x) <= 80 else repr(x[:60]) + f" ... ({len(x)} characters)"
    if isinstance(x, tuple):
        inner = ", ".join(fmt(v, digits) for v in x[:8])
        return f"({inner}{', ...' if len(x) > 8 else ''}{',' if len(x) == 1 else ''})"
    if isinstance(x, np.ndarray) and x.ndim == 0:  # np.array(0.5): described as its value
        return fmt(x.item(), digits) if x.dtype != object else "a 0-d object array"
    if isinstance(x, np.ndarray):
        # judged by the shape, never by walking it: an empty (1000, 3000, 0) array has
        # size 0 but three million rows
        if x.size > 12 or x.ndim > 4 or any(n > 12 for n in x.shape):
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


HINT_KEY_VALUES = "a key that is missing from a V or Q dict means 0.0: use d.get(key, 0.0)"
HINT_KEY_OTHER = (
    "a key the dict does not hold was looked up: check which keys it has (only a V or Q "
    "table counts a missing key as 0.0)"
)
_SUBSCRIPTED = re.compile(r"\b([A-Za-z_][A-Za-z0-9_]*)\s*\[")


def _key_error_hint(where: str) -> str:
    """The KeyError hint that fits what was looked up: ``d.get(key, 0.0)`` only for a
    value table (a name starting with V or Q in the student's failing line), never for
    a policy, a model or counts, where 0.0 would be a wrong action or probability."""
    line = where.splitlines()[-1].split(": ", 1)[-1] if where else ""
    names = _SUBSCRIPTED.findall(line)
    if names and all(n[:1] in "VQ" for n in names):
        return HINT_KEY_VALUES
    return HINT_KEY_OTHER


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
        hint = _key_error_hint(where)
    elif etype == "ValueTooLarge":
        hint = "the result is far larger than expected"
    return fail(text, REASON_RAISED.format(type=etype), hint=hint)
