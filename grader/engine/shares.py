"""A notebook's plans split between its two workers, and their results put back together.

Guards the hidden cases: the worker whose output reaches the feedback (``P``) gets
the public cases and the first call of each gate, the other (``H``) the hidden cases
and each gate's second call (:func:`split`), so that a hidden input never exists in
a process whose text the student reads, and no memo within one process passes a
gate.  What comes back from ``H`` is kept as values only (:func:`quiet`): its
exception messages, tracebacks, printed output, notes and crash details are
replaced by fixed sentences, and an exception's type is kept only when it is one
of Python's own.  A third worker, the echo (``E``, :func:`echo`), runs some of a
gated question's hidden cases once more, some with their seeds moved
(:func:`.seeds.echo_choice`), and is kept as quietly as ``H``.  :func:`merge` puts
them back under the spec's case indexes, the echo's beside its gate.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from grader.engine.judge.specs import seeds
from grader.engine.sandbox import QuestionRun

MSG_HIDDEN_MESSAGE = "the message of an exception in a hidden case is not shown"
MSG_HIDDEN_CRASH = "the worker running the hidden cases crashed"
MSG_HIDDEN_SETUP = "the worker running the hidden cases could not run the notebook's definitions"
MSG_HIDDEN_TIMEOUT = "did not finish within {limit:g} s"
MSG_NO_RESULT = "no result"

#: exception type names reported from ``H`` as they are (any other: ``Exception``): the
#: common ones only, so that the type a hidden case raised carries a few bits at most
#: (a student's code choosing among all of Python's 70 could spell a hidden input)
KNOWN_TYPES = frozenset(
    {
        "AttributeError",
        "IndexError",
        "KeyError",
        "MemoryError",
        "NameError",
        "NotImplementedError",
        "RecursionError",
        "TypeError",
        "ValueError",
        "ZeroDivisionError",
        "ValueTooLarge",
        "TimeShareExceeded",
    }
)


@dataclass
class Split:
    """One question's cases as the two workers see them."""

    public: list[int] = field(default_factory=list)  #: P's case i is the spec's public[i]
    hidden: list[int] = field(default_factory=list)  #: H's case i is the spec's hidden[i]
    gates: set[int] = field(default_factory=set)  #: spec indexes of the gates
    #: P's case j -> the gate it calls with other seeds (:mod:`..judge.specs.seeds`)
    others: dict[int, int] = field(default_factory=dict)
    #: H's case j -> the gate it calls with the same other seeds
    again: dict[int, int] = field(default_factory=dict)
    #: E's case j -> (the spec index of the hidden case it runs again, its seeds moved?)
    echo: dict[int, tuple[int, bool]] = field(default_factory=dict)


def _once(plan: dict) -> dict:
    """A gate's plan, one call of it."""
    out = dict(plan)
    out.pop("times", None)
    out.pop(seeds.KEY, None)
    return out


def split(
    question: dict, cases: list[Any], offset: int | None = None
) -> tuple[dict, dict | None, Split]:
    """``question`` (a worker plan list with every case) for ``P`` and for ``H`` (None
    when it has no hidden case and no gate), and how their indexes map back; a gate's
    seeds move by ``offset`` (:func:`.seeds.offset_for`) in the call both make with
    other seeds, by the plan's own when None."""
    where = Split()
    p_plans, h_plans = [], []
    for i, (case, plan) in enumerate(zip(cases, question["cases"], strict=True)):
        if case.gate and int(plan.get("times", 1)) == 2:
            where.gates.add(i)
            if offset is not None and seeds.KEY in plan:
                plan = {**plan, seeds.KEY: offset}
            other = seeds.moved(plan)
            if other is not None:  # first, so that it is not "the call after the gate's"
                where.others[len(p_plans)] = i
                where.public.append(i)
                p_plans.append(other)
                where.again[len(h_plans)] = i
                where.hidden.append(i)
                h_plans.append(other)
            where.public.append(i)
            p_plans.append(_once(plan))
            where.hidden.append(i)
            h_plans.append(_once(plan))
        elif case.public:
            where.public.append(i)
            p_plans.append(plan)
        else:
            where.hidden.append(i)
            h_plans.append(plan)
    head = {k: v for k, v in question.items() if k != "cases"}
    p = {**head, "cases": p_plans}
    h = {**head, "cases": h_plans} if h_plans else None
    return p, h, where


def echo(question: dict, where: Split, offset: int, pool: list[int]) -> dict | None:
    """``question``'s share for the echo (None: it has no gate, or no hidden case in
    ``pool``, those whose reference result depends on the seed): the hidden cases
    :func:`.seeds.echo_choice` picks, each as it is or with its seeds moved by
    ``offset`` (wrapped, so a moved seed is one more hidden-looking seed).  Each is an
    ordinary hidden plan to the worker; ``where.echo`` says which is which."""
    if not where.gates:
        return None
    plans = []
    for i, is_moved in seeds.echo_choice(offset, question["qid"], pool):
        plan = question["cases"][i]
        if is_moved:
            plan = seeds.moved({**plan, seeds.KEY: offset}, wrap=True)
            if plan is None:
                continue
        where.echo[len(plans)] = (i, is_moved)
        plans.append(plan)
    head = {k: v for k, v in question.items() if k != "cases"}
    return {**head, "cases": plans} if plans else None


def _echoed(where: Split, run: QuestionRun, e: QuestionRun | None) -> list[dict]:
    """The echo's cases beside the hidden worker's, values only (:func:`.seeds.echo_verdict`)."""

    def values(frame: Any) -> dict | None:
        if not isinstance(frame, dict):
            return None
        return {"ok": frame.get("ok") is True, "value": frame.get("value")}

    got = e.cases if e is not None else {}
    return [
        {"moved": moved, "first": values(run.cases.get(i)), "again": values(quiet(got.get(j)))}
        for j, (i, moved) in sorted(where.echo.items())
    ]


def quiet(frame: Any) -> Any:
    """A case frame of ``H``: its values, and of an exception only a known type."""
    if not isinstance(frame, dict):
        return frame
    out = {k: frame[k] for k in ("t", "q", "i", "ok", "value", "extra", "secs") if k in frame}
    error = frame.get("error")
    if error is not None:
        kind = error.get("type") if isinstance(error, dict) else None
        clean = {
            "type": kind if isinstance(kind, str) and kind in KNOWN_TYPES else "Exception",
            "message": MSG_HIDDEN_MESSAGE,
            "where": "",
        }
        step = error.get("step") if isinstance(error, dict) else None
        if type(step) is int:
            clean["step"] = step
        out["error"] = clean
    return out


def _both(first: dict, second: dict, other: Any = None, again: Any = None) -> dict:
    """The two calls of a gate as one ``times=2`` frame (and the calls with other seeds,
    from ``P`` and from ``H``, in its extra)."""
    if not first.get("ok"):
        return first  # the public call's own exception: the student may read it
    if not second.get("ok"):
        return {"ok": False, "value": None, "error": second.get("error")}
    extras = [f.get("extra") if isinstance(f.get("extra"), dict) else {} for f in (first, second)]
    extra: dict = {"runs": extras}
    if isinstance(other, dict):
        if other.get("ok"):
            extra[seeds.KEY] = other.get("value")
        else:
            error = other.get("error")
            kind = error.get("type") if isinstance(error, dict) else None
            extra[seeds.RAISED] = kind[:80] if isinstance(kind, str) else "Exception"
    if isinstance(again, dict):
        if again.get("ok"):
            extra[seeds.AGAIN] = again.get("value")
        else:  # quiet already: a known type or Exception
            error = again.get("error")
            kind = error.get("type") if isinstance(error, dict) else None
            extra.setdefault(seeds.RAISED, kind if isinstance(kind, str) else "Exception")
    return {
        "ok": True,
        "value": [first.get("value"), second.get("value")],
        "extra": extra,
        "secs": 0.0,
    }


def _hidden_detail(run: QuestionRun, limit: float) -> str:
    if run.ended == "timeout":
        return MSG_HIDDEN_TIMEOUT.format(limit=limit)
    if run.ended in ("setup_timeout", "setup_crash"):
        return MSG_HIDDEN_SETUP
    return MSG_HIDDEN_CRASH


def merge(
    qid: str,
    where: Split,
    p: QuestionRun | None,
    h: QuestionRun | None,
    limit: float,
    e: QuestionRun | None = None,
) -> QuestionRun:
    """One question's run from the workers, under the spec's case indexes; the printed
    output is ``P``'s only, how it ended is ``P``'s unless ``P`` finished, and the
    echo's cases (``e``) go into the extra of the first gate that ran (:data:`.seeds.ECHO`)."""
    p = p or QuestionRun(qid, ended="crash", detail=MSG_NO_RESULT)
    if where.hidden and h is None:
        h = QuestionRun(qid, ended="crash", detail=MSG_NO_RESULT)
    run = QuestionRun(qid, ended=p.ended, detail=p.detail, output=p.output, seconds=p.seconds)
    firsts, seconds, others, again = {}, {}, {}, {}
    for j, frame in p.cases.items():
        if not (isinstance(j, int) and 0 <= j < len(where.public)):
            continue
        i = where.public[j]
        if j in where.others:
            others[i] = frame
            continue
        (firsts if i in where.gates else run.cases)[i] = frame
    for j, frame in (h.cases if h is not None else {}).items():
        if not (isinstance(j, int) and 0 <= j < len(where.hidden)):
            continue
        i = where.hidden[j]
        if j in where.again:
            again[i] = quiet(frame)
            continue
        (seconds if i in where.gates else run.cases)[i] = quiet(frame)
    for i in sorted(where.gates):
        first, second = firsts.get(i), seconds.get(i)
        if isinstance(first, dict) and not first.get("ok"):
            run.cases[i] = first
        elif isinstance(first, dict) and isinstance(second, dict):
            run.cases[i] = _both(first, second, others.get(i), again.get(i))
    ran = [i for i in sorted(where.gates) if isinstance(run.cases.get(i), dict)]
    if where.echo and ran and isinstance(run.cases[ran[0]].get("extra"), dict):
        gate = run.cases[ran[0]] = dict(run.cases[ran[0]])
        gate["extra"] = {**gate["extra"], seeds.ECHO: _echoed(where, run, e)}
    run.cases = dict(sorted(run.cases.items()))
    if h is not None:
        run.seconds = max(run.seconds, h.seconds)
        if p.ended == "done" and h.ended != "done":
            run.ended, run.detail = h.ended, _hidden_detail(h, limit)
    return run
