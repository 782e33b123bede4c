"""Each question's time limit as this run applies it.

A question states how long the grader allows for all of its cases
(``assignments.questions``, also written in its notebook).  ``RLGRADER_TIME_SCALE``
multiplies every one of them: more than 1 on a machine slower than the one the
limits were set on, less than 1 where only code that never ends meets them (the
kit's own tests of infinite loops and spinning attacks, which would otherwise spend
ten seconds of CPU each).  The limits are CPU time of the worker's cgroup where it
has one (:mod:`grader.engine.sandbox.deadlines`), so a busy machine does not need
a larger scale.  The scale is part of every student's resume key
(:func:`grader.engine.selection.fingerprint`): grades made under another scale are
made again.
"""

from __future__ import annotations

import math
import os

from grader.errors import GraderError

#: the environment variable holding the scale (unset: 1)
TIME_SCALE_ENV = "RLGRADER_TIME_SCALE"
#: the scales accepted (a limit of a few milliseconds, or of hours, is a typo)
LOWEST, HIGHEST = 0.05, 20.0
MSG_BAD_SCALE = (
    "RLGRADER_TIME_SCALE is {value!r}: it multiplies every question's time limit and "
    "must be a number from {low:g} to {high:g} (unset it for the limits as stated)"
)


class TimeScaleError(GraderError):
    """``RLGRADER_TIME_SCALE`` is not a number the grader accepts."""


def time_scale() -> float:
    """The scale of this run (1 when :data:`TIME_SCALE_ENV` is unset or empty)."""
    raw = os.environ.get(TIME_SCALE_ENV, "").strip()
    if not raw:
        return 1.0
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not (LOWEST <= value <= HIGHEST):  # nan fails too
        raise TimeScaleError(MSG_BAD_SCALE.format(value=raw, low=LOWEST, high=HIGHEST))
    return value


def time_limit(question) -> float:
    """``question``'s time limit in this run, in seconds."""
    return round(question.time_limit * time_scale(), 3)
