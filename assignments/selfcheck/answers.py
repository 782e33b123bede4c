"""Check a number worked by hand without giving it away (:func:`check_answer`).

The grader accepts a numeric answer within :data:`TOLERANCE` of its own value.  The
self-check knows that value only as a set of digests: for every number with three
decimals inside the tolerance, a salted, deliberately slow hash (PBKDF2) of its text.
Your answer is rounded to three decimals and hashed the same way; if the digest is in
the set, the number is right (to within the tolerance), and nothing in the file says
which number that is.

(Trying every number until one matches would find it, slowly: the hash costs a
noticeable fraction of a second, so a search over thousands of candidates takes
minutes; working it out by hand is quicker, and is the exercise.)
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from numbers import Real
from typing import Any

from assignments.questions import Question
from assignments.selfcheck import messages as msg
from assignments.selfcheck.formatting import fmt_value
from assignments.selfcheck.runner import (
    FAILED,
    FORM_OK,
    MISSING,
    NOT_ATTEMPTED,
    PASSED,
    CaseResult,
    QuestionResult,
)
from assignments.selfcheck.spec import Failure

__all__ = ["DECIMALS", "TOLERANCE", "check_answer", "digest", "digests_within"]

#: the grader's tolerance for a number worked by hand (``ANSWER_ATOL`` in the grader)
TOLERANCE = 5e-3
#: answers are rounded to this many decimals before hashing
DECIMALS = 3
#: the work factor of the hash
ITERATIONS = 40_000
_SALT = "rlcourse-selfcheck-answers:"


def _text(value: float) -> str:
    rounded = round(float(value), DECIMALS)
    if rounded == 0:
        rounded = 0.0  # -0.0 and 0.0 are one answer
    return f"{rounded:.{DECIMALS}f}"


def digest(qid: str, value: float) -> str:
    """The salted hash of ``value`` rounded to :data:`DECIMALS` decimals."""
    raw = hashlib.pbkdf2_hmac("sha256", _text(value).encode(), (_SALT + qid).encode(), ITERATIONS)
    return raw.hex()[:32]


def digests_within(qid: str, reference: float, tolerance: float = TOLERANCE) -> list[str]:
    """The digests of every three-decimal number within ``tolerance`` of ``reference``,
    sorted (so their order says nothing about which is the centre)."""
    step = 10**-DECIMALS
    centre = round(reference / step)
    half = round(tolerance / step)
    values = [
        (centre + i) * step
        for i in range(-half - 1, half + 2)
        if abs((centre + i) * step - reference) <= tolerance + 1e-12
    ]
    return sorted({digest(qid, v) for v in values})


def check_answer(
    question: Question, namespace: Mapping[str, Any], digests: frozenset[str] | None = None
) -> QuestionResult:
    """A numeric answer: a finite int or float, and, when the answer's digests are known
    (:mod:`assignments.selfcheck.answers`), whether it lies within the grader's
    tolerance of the grader's value, without that value being stored anywhere."""
    name = question.name
    if name not in namespace:
        return QuestionResult(
            question.id,
            MISSING,
            msg.DETAIL_MISSING.format(what="variable", name=name, suggestion=""),
        )
    value = namespace[name]
    if value is None:
        return QuestionResult(question.id, NOT_ATTEMPTED, msg.DETAIL_ANSWER_NONE.format(name=name))
    problem = None
    if isinstance(value, bool) or not isinstance(value, Real):
        problem = msg.ANSWER_NOT_A_NUMBER.format(name=name, value=value, type=type(value).__name__)
    elif not math.isfinite(float(value)):
        problem = msg.ANSWER_NOT_FINITE.format(name=name, value=value)
    if problem:
        failure = Failure(
            f"{name} = {value!r}",
            "a finite number",
            repr(value),
            problem,
            msg.ANSWER_HINT.format(name=name),
        )
        return QuestionResult(
            question.id, FAILED, "", [CaseResult("the form of the answer", failure)]
        )
    shown = fmt_value(value)
    if not digests:
        return QuestionResult(
            question.id, FORM_OK, msg.DETAIL_FORM_OK.format(name=name, value=shown)
        )
    if digest(question.id, float(value)) in digests:
        detail = msg.DETAIL_ANSWER_RIGHT.format(name=name, value=shown, tol=TOLERANCE)
        return QuestionResult(question.id, PASSED, detail)
    failure = Failure(
        f"{name} = {shown}",
        msg.ANSWER_EXPECTED.format(tol=TOLERANCE),
        shown,
        msg.ANSWER_WRONG.format(name=name, tol=TOLERANCE, decimals=DECIMALS),
        msg.ANSWER_WRONG_HINT,
    )
    return QuestionResult(question.id, FAILED, "", [CaseResult("the value of the answer", failure)])
