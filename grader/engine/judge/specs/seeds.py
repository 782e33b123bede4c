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

Every call the gate asks for must have come back: a missing frame (a worker whose
frame sender was made to drop it) fails the gate, never skips it; and results are
compared as the judges see them (:func:`normal`: a list is the array it holds), so
a change of type for some seeds does not pass for a change of values.

The calls above carry the gate's own arguments, so code that reads its worker's
request can tell them from the others and honour only their seeds.  So some of the
question's hidden cases, those whose reference result depends on the seed
(:func:`seed_dependent`), are run once more in a third worker (the echo,
:mod:`grader.engine.shares`), some as they are and some with their seeds moved,
which is which decided by the secret (:func:`echo_choice`): the same input must give
the same result there, the moved one another (:func:`echo_verdict`).  To the
student's code an echoed case is an ordinary hidden case; no request, frame or
result tells it which of them are moved.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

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
MSG_MISSING = "the call with other seeds sent no result: every call the grader makes must come back"
MSG_ECHO_NOT_REPEATED = (
    "a hidden case run again in a fresh worker gave another result: the same seed must "
    "give the same result, whatever the seed and whatever ran before"
)
MSG_ECHO_IGNORED = (
    "a hidden case run again with other seeds gave exactly the same result: the seed "
    "(or the rng) passed in is not what the randomness comes from"
)
MSG_ECHO_MISSING = "a hidden case run again in a fresh worker sent no result"
ECHO = "echo"  #: the gate's extra: ``[{"moved", "first", "again"}]`` (frames, see shares)
#: hidden cases of a question echoed at most: two, one as it is and one moved (which is
#: which, and which cases, from the secret), the least that checks both rules
ECHO_CASES = 2
REASON_IGNORED = "the result does not depend on the seed"
HINT = "build every random number from the seed or rng you were given, never a fixed one"


def offset_for(code: str) -> int:
    """How far a notebook's gate seeds move: from the course's secret and ``code`` (the
    statements it runs), between about 10^6 and 2^30, the same for the same code."""
    from grader.engine.judge import secret

    digest = hashlib.sha256(f"rlcourse-gate:{secret.course_secret():032x}:{code}".encode())
    return 1_000_003 + int.from_bytes(digest.digest()[:4], "big") % (2**30)


def _move(x: Any, shift: Callable[[int], int], found: list) -> Any:
    if isinstance(x, list):
        return [_move(v, shift, found) for v in x]
    if not isinstance(x, dict):
        return x
    if set(x) == {"__rng__"} and type(x["__rng__"]) is int:
        found.append(1)
        return {"__rng__": shift(x["__rng__"])}
    return {k: _move(v, shift, found) for k, v in x.items()}


#: the echo's moved seeds stay among the hidden seeds' values (``hidden_seed``: below
#: 2^31), so that a moved seed looks like any other
SEED_RANGE = 2**31


def moved(plan: dict, wrap: bool = False) -> dict | None:
    """``plan`` once, with every seed moved by the plan's :data:`KEY` (None: no seed);
    ``wrap``: modulo :data:`SEED_RANGE`."""
    offset = plan.get(KEY)
    if type(offset) is not int:
        return None

    def shift(seed: int) -> int:
        return (seed + offset) % SEED_RANGE if wrap else seed + offset

    found: list = []
    out = {k: v for k, v in plan.items() if k not in ("times", KEY)}
    out["args"] = _move(plan.get("args", []), shift, found)
    kwargs = _move(plan.get("kwargs", {}), shift, found)
    if isinstance(kwargs, dict) and type(kwargs.get("seed")) is int:
        kwargs = {**kwargs, "seed": shift(kwargs["seed"])}
        found.append(1)
    out["kwargs"] = kwargs
    return out if found else None


def normal(x: Any) -> Any:
    """``x`` as the judges compare it: an array, or a (nested) list or tuple of numbers,
    as one float array; a dict by its keys; anything else as it is.  So a list and
    the array it holds are the same result (the judges accept either)."""
    if isinstance(x, dict):
        return {k: normal(v) for k, v in x.items()}
    if isinstance(x, np.ndarray | list | tuple):
        arr = check.as_float_array(list(x) if isinstance(x, tuple) else x)
        if arr is not None:
            return arr
        return x if isinstance(x, np.ndarray) else [normal(v) for v in x]
    if type(x) is int or type(x) is float:
        return float(x)
    return x


def alike(a: Any, b: Any) -> bool:
    """The same result once both are :func:`normal`."""
    return same(normal(a), normal(b))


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
        if KEY not in extra or AGAIN not in extra:  # a missing frame fails, never skips
            return check.fail(MSG_MISSING, REASON_IGNORED, hint=HINT)
        runs = outcome.value
        if not (isinstance(runs, list) and runs) or alike(extra[KEY], runs[0]):
            return check.fail(MSG_IGNORED, REASON_IGNORED, hint=HINT)
        if not alike(extra[KEY], extra[AGAIN]):
            return check.fail(MSG_NOT_REPEATED, REASON_IGNORED, hint=HINT)
        return echo_verdict(extra.get(ECHO)) or verdict

    return gate


def echo_verdict(echo: Any) -> check.Verdict | None:
    """The echoed hidden cases (:data:`ECHO`, one entry per echoed case: was it moved,
    the hidden worker's frame and the echo's): a failing verdict, or None if they
    hold.  A case the hidden worker could not run proves nothing (it lost its own
    points); one the echo did not send back, or sent back raised, fails."""
    if echo is None:
        return None
    if not isinstance(echo, list):
        return check.fail(MSG_ECHO_MISSING, REASON_IGNORED, hint=HINT)
    for entry in echo:
        if not isinstance(entry, dict):
            return check.fail(MSG_ECHO_MISSING, REASON_IGNORED, hint=HINT)
        first, again = entry.get("first"), entry.get("again")
        if not isinstance(first, dict):
            return check.fail(MSG_ECHO_MISSING, REASON_IGNORED, hint=HINT)
        if first.get("ok") is not True:
            continue
        if not isinstance(again, dict):
            return check.fail(MSG_ECHO_MISSING, REASON_IGNORED, hint=HINT)
        moved = entry.get("moved") is True
        if again.get("ok") is not True:
            text = MSG_ECHO_IGNORED if moved else MSG_ECHO_NOT_REPEATED
            return check.fail(text, REASON_IGNORED, hint=HINT)
        equal = alike(first.get("value"), again.get("value"))
        if moved and equal:
            return check.fail(MSG_ECHO_IGNORED, REASON_IGNORED, hint=HINT)
        if not moved and not equal:
            return check.fail(MSG_ECHO_NOT_REPEATED, REASON_IGNORED, hint=HINT)
    return None


def echo_choice(offset: int, qid: str, pool: list[int]) -> list[tuple[int, bool]]:
    """Which hidden cases of ``pool`` (spec indexes) the echo runs, and whether each is
    moved: at most :data:`ECHO_CASES`, chosen and split from ``offset`` (the course's
    secret and the notebook's code, :func:`offset_for`), never all moved nor all not
    (two or more), so that no rule the student's code could apply to one seed at a
    time passes them all but by luck."""
    if not pool:
        return []
    digest = hashlib.sha256(f"rlcourse-echo:{offset}:{qid}".encode()).digest()
    order = sorted(pool, key=lambda i: hashlib.sha256(digest + i.to_bytes(4, "big")).digest())
    chosen = sorted(order[:ECHO_CASES])
    flags = [bool(digest[k] & 1) for k in range(len(chosen))]
    if len(chosen) > 1 and len(set(flags)) == 1:
        flags[digest[31] % len(chosen)] = not flags[0]
    return list(zip(chosen, flags, strict=True))


_SEED_DEPENDENT: dict[str, list[int]] = {}


def seed_dependent(
    spec: Any, run: Callable[[Callable, dict], Any], cache: Path | None = None
) -> list[int]:
    """The hidden (non-gate) cases of ``spec`` with a seed whose reference result changes
    when the seed moves (:func:`matters`; ``run(reference, plan)`` -> Outcome); memoised,
    and kept in the file ``cache`` if given."""
    if spec.qid in _SEED_DEPENDENT:
        return _SEED_DEPENDENT[spec.qid]
    found: list[int] | None = None
    if cache is not None and cache.is_file():
        try:
            got = json.loads(cache.read_text())
            found = [i for i in got if type(i) is int] if isinstance(got, list) else None
        except (OSError, ValueError):
            found = None
    if found is None:
        ref = spec.reference() if spec.question.kind == "function" else None
        found = [
            i
            for i, case in enumerate(spec.cases())
            if not (case.public or case.gate)
            and ref is not None
            and matters(lambda p: run(ref, p), {**case.plan, KEY: OFFSET})
        ]
        if cache is not None:
            with contextlib.suppress(OSError):
                cache.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
                tmp = cache.with_name(f"{cache.name}.{os.getpid()}.tmp")
                tmp.write_text(json.dumps(found))
                os.replace(tmp, cache)
    _SEED_DEPENDENT[spec.qid] = found
    return found
