"""Check a number worked by hand without giving it away.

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

__all__ = ["DECIMALS", "TOLERANCE", "digest", "digests_within"]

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
