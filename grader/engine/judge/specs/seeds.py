"""A reproducibility gate also asks: does another seed change the result?

"The same seed twice gives the same result" is passed by code that ignores its seed
altogether (a generator of its own, seeded with a constant): both calls agree, in
two workers or one.  So each gate's plan carries :data:`OFFSET` (:func:`marked`);
the public worker makes one more call with every seed of the plan moved by it
(:func:`moved`: a ``seed`` keyword, every ``RngArg``), before the gate's own call,
and the gate fails when that call returns exactly what the gate's seed did, or
raises (:func:`must_matter`).  The hidden worker makes the same call with the moved
seeds, and the two must agree: code reproducible only for the gate's own seed (the
self-check's, which a student can special-case) fails there.  How far the seeds move
is the course's secret mixed with the notebook's code (:func:`offset_for`), so no
submission can know it in advance, and the one a run shows is no use to the next.
Judged only where the reference's own results differ between the two seeds
(:func:`matters`, the case's expectation): an ``epsilon = 0`` draw without ties is
the same for every seed, and honest code is never charged.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from typing import Any

from grader.engine.judge import check
from grader.engine.judge.inputs import same

#: how far the third call's seeds are from the gate's (large and odd: not a seed
#: the student's code could tell from any other case's)
OFFSET = 7_919_113
KEY = "other_seed"  #: the plan's field, and the gate's extra holding the third value
AGAIN = "other_seed_again"  #: the gate's extra: the hidden worker's call with moved seeds
RAISED = "other_seed_raised"
MSG_IGNORED = (
    "another seed gave exactly the same result: the seed (or the rng) passed in is not "
    "what the randomness comes from"
)
MSG_RAISED = "the same call with another seed raised: {type}"
MSG_NOT_REPEATED = (
    "another seed did not give the same result twice (two fresh runs): the seed passed "
    "in must decide every random number, whatever its value"
)
REASON_IGNORED = "the result does not depend on the seed"
HINT = "build every random number from the seed or rng you were given, never a fixed one"


def offset_for(code: str) -> int:
    """How far a notebook's gate seeds move: from the course's secret and ``code`` (the
    statements it runs), between about 10^6 and 2^30, the same for the same code."""
    from grader.engine.judge import secret

    digest = hashlib.sha256(f"rlcourse-gate:{secret.course_secret():032x}:{code}".encode())
    return 1_000_003 + int.from_bytes(digest.digest()[:4], "big") % (2**30)


def _move(x: Any, offset: int, found: list) -> Any:
    if isinstance(x, list):
        return [_move(v, offset, found) for v in x]
    if not isinstance(x, dict):
        return x
    if set(x) == {"__rng__"} and type(x["__rng__"]) is int:
        found.append(1)
        return {"__rng__": x["__rng__"] + offset}
    return {k: _move(v, offset, found) for k, v in x.items()}


def moved(plan: dict) -> dict | None:
    """``plan`` once, with every seed moved by the plan's :data:`KEY` (None: no seed)."""
    offset = plan.get(KEY)
    if type(offset) is not int:
        return None
    found: list = []
    out = {k: v for k, v in plan.items() if k not in ("times", KEY)}
    out["args"] = _move(plan.get("args", []), offset, found)
    kwargs = _move(plan.get("kwargs", {}), offset, found)
    if isinstance(kwargs, dict) and type(kwargs.get("seed")) is int:
        kwargs = {**kwargs, "seed": kwargs["seed"] + offset}
        found.append(1)
    out["kwargs"] = kwargs
    return out if found else None


def marked(plan: dict) -> dict:
    """A gate's plan, asking for the call with moved seeds where it has a seed."""
    candidate = {**plan, KEY: OFFSET}
    return candidate if moved(candidate) is not None else plan


def matters(run: Callable[[dict], Any], plan: dict) -> bool:
    """Does the reference's result change with the seed?  ``run(plan)`` -> Outcome."""
    other = moved(plan)
    if other is None:
        return False
    once = {k: v for k, v in plan.items() if k not in ("times", KEY)}
    a, b = run(once), run(other)
    return bool(a.ok and b.ok and not same(a.value, b.value))


def must_matter(judge: Callable) -> Callable:
    """``judge``, and where the seed matters (``expected is True``) the third call must
    have returned something else than the gate's first call."""

    def gate(outcome, expected) -> check.Verdict:
        verdict = judge(outcome, None)
        extra = outcome.extra if isinstance(outcome.extra, dict) else {}
        if expected is not True or not verdict.passed:
            return verdict
        if extra.get(RAISED):
            kind = extra[RAISED] if isinstance(extra[RAISED], str) else "Exception"
            return check.fail(MSG_RAISED.format(type=kind[:80]), REASON_IGNORED, hint=HINT)
        runs = outcome.value
        if KEY in extra and isinstance(runs, list) and runs and same(extra[KEY], runs[0]):
            return check.fail(MSG_IGNORED, REASON_IGNORED, hint=HINT)
        if KEY in extra and AGAIN in extra and not same(extra[KEY], extra[AGAIN]):
            return check.fail(MSG_NOT_REPEATED, REASON_IGNORED, hint=HINT)
        return verdict

    return gate
