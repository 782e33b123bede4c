"""Each function is graded on its own: a mistake in a callee costs points only there.

A graded function that calls another graded function (``mc_evaluate`` calls
``discounted_returns``, ``td0_evaluate`` calls ``td0_update``...) is judged with the
student's own callee, since that is the code that runs.  Its cases carry ``watch``: the
worker records every call of the callee made during the case, the arguments and what
came back, as plain data (``extra.calls``, :class:`grader.engine.worker.plans._Watch`).
When such a case fails, the grader runs the reference caller **in its own process**
over that record (:func:`expectation_with`): a stand-in callee that answers each call
the reference makes with what the student's callee answered to the same arguments.
If the student's caller gives exactly that, the caller is right and the callee is the
cause: the case passes, naming the callee and its notebook, and the callee's own
question is where its mistake counts.  Nothing of the reference reaches the worker:
it only ever runs the student's code; the grader only ever runs its own, on values.

A caller that is wrong as well still fails: the reference's use of the callee's answers
is not what it did.  A caller whose calls the reference never makes (other arguments,
a record cut short) is judged as usual, against the reference.
"""

from __future__ import annotations

import contextlib
import contextvars
import importlib
import json
import numbers
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from assignments.questions import NOTEBOOKS, get_question
from grader.engine import worker
from grader.engine.judge import check
from grader.engine.judge.codec import decode

#: the case passes because the caller is right with the callee it was given
MSG_CALLEE = (
    "correct for the values your {callee} returned ({notebook}); {callee} itself is "
    "wrong here, which costs points only in its own question"
)
REASON_CALLEE = "passed with your {callee} as it is (its mistake counts in its own question)"
#: added to a question's message when one of its cases passed that way
MSG_CALLEE_QUESTION = (
    "; judged with your {callee} ({notebook}) as it is: fix it there, where its mistake "
    "costs points"
)


#: the plan's key naming the functions the worker records while the case runs
WATCH = "watch"


@dataclass(frozen=True)
class Link:
    """A graded caller, the graded callee it may call, and the reference caller written
    over any callee (the ways a correct caller may call it, tried in order)."""

    caller: str  #: question id
    callee: str  #: question id
    over: tuple[Callable[[Callable], Callable], ...]

    @property
    def name(self) -> str:
        return get_question(self.callee).name

    @property
    def notebook(self) -> str:
        return NOTEBOOKS[get_question(self.callee).topic]


@contextlib.contextmanager
def _patched(module: str, name: str, value: Callable):
    mod = importlib.import_module(module)
    saved = getattr(mod, name)
    setattr(mod, name, value)
    try:
        yield
    finally:
        setattr(mod, name, saved)


def _reference_over(module: str, caller: str, callee: str) -> Callable[[Callable], Callable]:
    """The reference ``caller`` with its own ``callee`` swapped for a given one."""

    def over(stand_in: Callable) -> Callable:
        def run(*args, **kwargs):
            with _patched(module, callee, stand_in):
                return getattr(importlib.import_module(module), caller)(*args, **kwargs)

        return run

    return over


def _reward_next_over(transition_probs: Callable) -> Callable:
    """``expected_reward_next`` through ``transition_probs`` (eq. 3.6 over eq. 3.4)."""

    def run(p, rewards):
        p = np.asarray(p, dtype=float)
        weighted = np.einsum("uvwi,i->uvw", p, np.asarray(rewards, dtype=float))
        P = np.asarray(transition_probs(p), dtype=float)
        out = np.zeros_like(weighted)
        np.divide(weighted, P, out=out, where=P > 0)
        return out

    return run


def _explore_each_over(f: Callable) -> Callable:
    """``explore_action`` calling ``f`` once per action; ties to the lowest index."""

    def run(Q, N, s, k):
        values = [float(f(Q[s][a], N[s][a], k)) for a in range(len(Q[s]))]
        return int(np.argmax(values))

    return run


def _explore_rows_over(f: Callable) -> Callable:
    """``explore_action`` calling ``f`` once on the state's rows (numpy broadcasting)."""

    def run(Q, N, s, k):
        return int(np.argmax(np.asarray(f(Q[s], N[s], k), dtype=float)))

    return run


_DE, _TD = "solutions.direct_evaluation", "solutions.td_learning"
LINKS: tuple[Link, ...] = (
    Link(
        "direct_evaluation.mc_evaluate",
        "direct_evaluation.discounted_returns",
        (_reference_over(_DE, "mc_evaluate", "discounted_returns"),),
    ),
    Link(
        "direct_evaluation.mc_evaluate_q",
        "direct_evaluation.discounted_returns",
        (_reference_over(_DE, "mc_evaluate_q", "discounted_returns"),),
    ),
    Link(
        "td_learning.td0_evaluate",
        "td_learning.td0_update",
        (_reference_over(_TD, "td0_evaluate", "td0_update"),),
    ),
    Link(
        "model_based.expected_reward_next",
        "model_based.transition_probs",
        (_reward_next_over,),
    ),
    Link(
        "exploration.explore_action",
        "exploration.exploration_function",
        (_explore_each_over, _explore_rows_over),
    ),
    # judged by their runs (specs/q_learning.py): the behaviour part asks
    # callee_runs.followed, the update rule part callee_tables.update_credit
    Link("q_learning.q_learning", "bandits.epsilon_greedy", ()),
    Link("q_learning.sarsa", "bandits.epsilon_greedy", ()),
    Link("q_learning.q_learning", "q_learning.q_learning_update", ()),
    Link("q_learning.sarsa", "q_learning.sarsa_update", ()),
    # callee_runs.explored: the run took what explore_action answered on its own tables
    Link("exploration.q_learning_exploration", "exploration.explore_action", ()),
    # callee_runs.f_credit: the update right for the optimistic values it was given
    Link("exploration.q_learning_exploration", "exploration.exploration_function", ()),
)


def links_of(caller: str) -> list[Link]:
    return [link for link in LINKS if link.caller == caller]


#: callees (names) whose function beside the caller is not the one graded in the
#: callee's own question (a paste that differs from it): set while a notebook is judged
_NOT_GRADED: contextvars.ContextVar[frozenset[str]] = contextvars.ContextVar(
    "callees_not_graded", default=frozenset()
)


@contextlib.contextmanager
def not_graded_here(names):
    """Judge with the callees ``names`` counted as the caller's own code: the function
    that ran is not the graded one, so its mistakes cost points in the caller."""
    token = _NOT_GRADED.set(frozenset(names))
    try:
        yield
    finally:
        _NOT_GRADED.reset(token)


def creditable_links(caller: str) -> list[Link]:
    """The links of ``caller`` whose callee, as it ran, is the one graded in its own
    question: only there may a caller pass for its callee's mistake."""
    skip = _NOT_GRADED.get()
    return [link for link in links_of(caller) if link.name not in skip]


def callers_of(callee: str) -> list[Link]:
    return [link for link in LINKS if link.callee == callee]


# --------------------------------------------------------------------------- the record
class _Miss(Exception):
    """The reference made a call the student's caller never made."""


class CalleeRaised(Exception):
    """The student's callee raised on this call (its exception's type name)."""


def _key(x: Any) -> Any:
    """A value as a hashable key, the same for a list, a tuple and an array of the same
    numbers, for an int and the float of the same value."""
    if isinstance(x, bool | np.bool_):
        return ("b", bool(x))
    if isinstance(x, numbers.Real | np.number):
        return ("n", float(x))
    if isinstance(x, str):
        return ("s", x)
    if isinstance(x, np.ndarray | list | tuple):
        try:
            a = np.asarray(x)
        except (ValueError, TypeError):
            a = None
        if a is not None and a.dtype.kind in "biuf":
            return ("a", a.shape, tuple(a.astype(float).ravel().tolist()))
        return ("l", tuple(_key(v) for v in (x.tolist() if isinstance(x, np.ndarray) else x)))
    if isinstance(x, dict):
        return ("d", tuple(sorted(((repr(_key(k)), _key(v)) for k, v in x.items()))))
    return ("o", type(x).__name__)


class _Table:
    """The student's callee as it answered: arguments -> its results, in order."""

    def __init__(self, log: list):
        self.answers: dict[Any, list] = {}
        for record in log:
            if not isinstance(record, list | tuple) or len(record) != 4:
                raise _Miss
            args, kwargs, result, raised = record
            if not isinstance(args, list) or not isinstance(kwargs, dict):
                raise _Miss
            key = (_key(args), _key(kwargs))
            self.answers.setdefault(key, []).append((result, raised))

    def __call__(self, *args, **kwargs):
        found = self.answers.get((_key(list(args)), _key(kwargs)))
        if not found:
            raise _Miss
        result, raised = found.pop(0) if len(found) > 1 else found[0]
        if raised is not None:
            raise CalleeRaised(str(raised))
        return _copy(result)


def _copy(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.copy()
    if isinstance(x, dict):
        return {k: _copy(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_copy(v) for v in x]
    return x


def _run(fn: Callable, plan: dict) -> dict:
    """``fn`` through ``plan`` in the grader's process, its value as the worker's is."""
    return json.loads(json.dumps(worker.run_plan(fn, plan)))


def expectation_with(link: Link, log: list, case) -> tuple[bool, Any]:
    """The case's expectation computed from the reference caller over the student's
    recorded callee, exactly as :meth:`Spec.expected` computes it from the reference:
    ``(True, value)``, ``(True, CalleeRaised(type))`` when that callee raised on a call
    the reference makes too, or the reference raised ``type`` on what it returned (an
    array of the wrong shape), or ``(False, None)`` when the record does not answer it."""
    plan = {k: v for k, v in case.plan.items() if k != WATCH}
    for over in link.over:
        try:
            fn = over(_Table(log))
            if case.expect is not None:
                return True, case.expect(fn)
            out = _run(fn, plan)
        except CalleeRaised as exc:
            return True, exc
        except Exception:  # noqa: BLE001 -- a miss, or values the reference cannot use
            continue
        if out.get("ok") is True:
            return True, decode(out.get("value"))
        error = out.get("error") or {}
        if error.get("type") == CalleeRaised.__name__:
            return True, CalleeRaised(str(error.get("message", "")))
        if error.get("type") != _Miss.__name__:
            # the reference itself fails on what the callee returned (a wrong shape...)
            return True, CalleeRaised(str(error.get("type", "")))
    return False, None


# --------------------------------------------------------------------------- the judge
def _differs(link: Link, log: list) -> bool:
    """Does the student's callee answer any recorded call otherwise than the reference?"""
    topic = get_question(link.callee).topic
    reference = getattr(importlib.import_module(f"solutions.{topic}"), link.name)
    for record in log:
        try:
            args, kwargs, result, raised = record
            want = reference(*_copy(args), **_copy(kwargs))
        except Exception:  # noqa: BLE001 -- a malformed record, or arguments it refuses
            continue
        if raised is not None or _key(want) != _key(result):
            if raised is None and _close(want, result):
                continue
            return True
    return False


def _close(want: Any, got: Any) -> bool:
    try:
        a, b = np.asarray(want, dtype=float), np.asarray(got, dtype=float)
    except (TypeError, ValueError):
        pass
    else:
        return a.shape == b.shape and bool(np.allclose(a, b, rtol=1e-9, atol=1e-12))
    if isinstance(want, dict) and isinstance(got, dict):
        keys = set(want) | set(got)
        return all(_close(want.get(k, 0.0), got.get(k, 0.0)) for k in keys)
    return False


def watching(caller: str, case) -> None:
    """Make ``case`` (of question ``caller``) ask the worker to record the callees of
    ``caller``, and judge it so that, where it fails, it passes when the student's
    callee is the cause (the caller is right for the values that callee returned)."""
    links = links_of(caller)
    if not links or case.plan.get("kind") != "call" or case.plan.get("times", 1) != 1:
        return
    judge = case.judge
    case.plan = {**case.plan, WATCH: sorted({link.name for link in links})}
    links = [link for link in links if link.over]  # the others: their spec asks followed()
    if not links:
        return

    def judged(outcome, expected):
        verdict = judge(outcome, expected)
        if verdict.passed:
            return verdict
        calls = outcome.extra.get("calls") if isinstance(outcome.extra, dict) else None
        if not isinstance(calls, dict) or not isinstance(calls.get("log"), dict):
            return verdict
        for link in links:
            if link.name in _NOT_GRADED.get():
                continue  # the callee that ran is not the graded one: the caller's code
            log = calls["log"].get(link.name)
            if not isinstance(log, list) or not log or not _differs(link, log):
                continue
            found, alt = expectation_with(link, log, case)
            if not found:
                continue
            if isinstance(alt, CalleeRaised):
                same = not outcome.ok and (outcome.error or {}).get("type") == str(alt)
            else:
                same = outcome.ok and judge(outcome, alt).passed
            if same:
                return credited(link)
        return verdict

    case.judge = judged


def credited(link: Link) -> check.Verdict:
    """A case (or part) that passes because its only fault is the callee's."""
    return check.Verdict(
        1.0,
        MSG_CALLEE.format(callee=link.name, notebook=link.notebook),
        REASON_CALLEE.format(callee=link.name),
    )


def name_callees(qid: str, grade) -> None:
    """Add to a question's message the callee one of its cases was judged with as it is."""
    for link in links_of(qid):
        marks = (
            MSG_CALLEE.format(callee=link.name, notebook=link.notebook),
            REASON_CALLEE.format(callee=link.name),
        )
        texts = [t for c in grade.cases for t in (c.message, c.detail)] + [
            p.get("message") for c in grade.cases for p in c.parts if isinstance(p, dict)
        ]
        if any(t in marks for t in texts):
            grade.message += MSG_CALLEE_QUESTION.format(callee=link.name, notebook=link.notebook)
