"""The public cases: the self-check's own list, as the grader's cases.

The self-check (:mod:`assignments.selfcheck.cases`) and the grader show and judge the
same public inputs, defined once there; this module turns each of those entries into
a grader :class:`~grader.engine.judge.specs.base.Case` (its plan, and the judge the
question's spec attaches).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from grader.engine.judge import check
from grader.engine.judge.codec import EnvArg, RngArg
from grader.engine.judge.specs.base import (
    Case,
    Judge,
    Outcome,
    call,
    repeat,
    run_reference,
    sequence,
)


def grader_arg(x: Any, record: bool) -> Any:
    """A self-check input as the grader sends it: a named value unwrapped, a fresh
    environment or generator declared (built in the worker), any other fresh input built
    here and sent as data."""
    from assignments.selfcheck.spec import Fresh, Named

    if isinstance(x, Named):
        return x.value
    if isinstance(x, Fresh):
        if x.env is not None:
            return EnvArg.of(x.env[0], record=record, **dict(x.env[1]))
        if x.seed is not None:
            return RngArg(x.seed)
        return x.make()
    return x


def public_plan(entry: Any, *, unchanged: bool = False, record: bool = False) -> dict | None:
    """The plan of a self-check case (``None``: a property of the self-check's own)."""
    from assignments.selfcheck.spec import Expect, Property, Replay

    def args_of(args, kwargs):
        return [grader_arg(a, record) for a in args], {
            k: grader_arg(v, record) for k, v in kwargs.items()
        }

    if isinstance(entry, Expect):
        args, kwargs = args_of(entry.args, entry.kwargs)
        return call(*args, check_unchanged=unchanged, **kwargs)
    if isinstance(entry, Replay):
        if entry.threaded is None:
            raise ValueError(f"{entry.name!r}: a replay the grader cannot run (not threaded)")
        state, tail = entry.threaded
        steps = [[*item, *tail] for item in entry.items]
        return sequence([grader_arg(a, record) for a in state], steps)
    if isinstance(entry, Property) and entry.inputs is not None:
        i = entry.inputs
        args, kwargs = args_of(i.args, i.kwargs)
        if i.draws != 1:
            return repeat(i.draws, *args, times=i.times, **kwargs)
        return call(*args, times=i.times, check_unchanged=i.unchanged or unchanged, **kwargs)
    return None


def _selected(judge: Judge, select: Callable[[Any], Any]) -> Judge:
    """``judge`` on ``select(value)``: the self-check compares only part of some results
    (an answer the notebook asks by hand stays out of every stored value)."""

    def run(outcome: Outcome, expected: Any) -> check.Verdict:
        if outcome.ok:
            try:
                value = select(outcome.value)
            except Exception as error:  # noqa: BLE001 -- the result is not of the form asked
                return check.fail(
                    MSG_UNREADABLE.format(error=f"{type(error).__name__}: {error}"),
                    REASON_UNREADABLE,
                )
            selected = Outcome(True, value, outcome.extra, None, outcome.secs)
            verdict = judge(selected, expected)
            if verdict.got:  # what the function returned, not the part compared
                verdict.got = check.fmt(outcome.value)
            return verdict
        return judge(outcome, expected)

    return run


MSG_UNREADABLE = "cannot read the result: {error}"
REASON_UNREADABLE = "the result is not of the form asked"


def selfcheck_public(
    qid: str,
    judge_for: Callable[[Any, dict], Judge | Case],
    *,
    unchanged: bool = False,
    record: bool = False,
) -> list[Case]:
    """The question's public cases: the self-check's own list
    (:data:`assignments.selfcheck.cases.CASES`), defined once, so the notebook's
    self-check and the grader show and judge the same inputs.

    Every ``Expect`` and threaded ``Replay`` is a public case, and every ``Property``
    that declares its :class:`~assignments.selfcheck.spec.Inputs`; a property without
    them is the self-check's own.  ``judge_for(entry, plan)`` gives each case's judge
    (the grader's: a comparator, a binomial test, a replay of the run), or a whole
    :class:`Case` for one that needs its own expectation or is a gate.  ``unchanged``
    asks the worker to return the inputs after the call (the rule "leave your inputs
    alone"); ``record`` makes every environment a recording one.  An ``Expect`` that
    selects from the result is judged on the selection, against the reference's.
    """
    from assignments.selfcheck.cases import CASES
    from assignments.selfcheck.spec import Expect, _identity

    cases = []
    for entry in CASES[qid]:
        plan = public_plan(entry, unchanged=unchanged, record=record)
        if plan is None:
            continue
        made = judge_for(entry, plan)
        if isinstance(made, Case):
            if made.label != entry.name or not made.public:
                raise ValueError(f"{qid}: {made.label!r} is not the public {entry.name!r}")
            cases.append(made)
            continue
        case = Case(entry.name, plan, made, public=True)
        if isinstance(entry, Expect) and entry.select is not _identity:
            select = entry.select
            case.judge = _selected(made, select)

            def expect(ref, plan=plan, select=select, label=entry.name):
                out = run_reference(ref, plan)
                if not out.ok:
                    raise RuntimeError(f"the reference fails {qid} / {label}: {out.error}")
                return select(out.value)

            case.expect = expect
        cases.append(case)
    return cases
