"""Self-checks: run the public cases of a question from the notebook and read the verdict.

In a notebook::

    from assignments.selfcheck import check, skip_if_not_implemented

    check("bandits.epsilon_greedy")   # one question
    check("bandits")                  # every question of the notebook
    check()                           # the same, the topic guessed from your functions

Each question gets one line (``PASS``, ``FAIL``, ``NOT ATTEMPTED``, ``MISSING``,
``NOT CHECKED``) and, for every failing public case, the input, what was expected and
what came back (lists, arrays and tables whole, the differing entries marked
``>like this<``), where they differ, the cause when the case recognises the mistake
("this looks like a return shifted by one step") and a hint in words, never the fix as
code.  A stub reports "not attempted" and nothing here ever stops the notebook.

Each function is judged on its own, as the grader does: a function that calls another
graded function (``mc_evaluate`` calling ``discounted_returns``, ``q_learning``
calling a pasted ``epsilon_greedy``) is checked after it, and is ``NOT CHECKED``
("fix discounted_returns first") while that one fails.  A numeric answer is checked
against salted hashes of every value the grader accepts (:mod:`.answers`), so the
check says whether it is right without the value being stored.

The public cases are the lecture's examples and properties (a probability that must
come out at ``1 - eps + eps / k``, two runs with one seed that must agree); the
grader runs more, which never ship.  The checks draw random numbers from their own
generators and leave the global random state as they found it, so running them does
not change what your own experiments do.

:func:`run_checks` returns the :class:`Report` instead of printing it, and
:func:`skip_if_not_implemented` lets an experiment cell skip quietly while the
function it needs is still a stub.
"""

from __future__ import annotations

import contextlib
import difflib
import sys
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any

from assignments.questions import NOTEBOOKS, QUESTIONS, TOPICS, Question, questions_for
from assignments.selfcheck import messages as msg
from assignments.selfcheck.answers import check_answer
from assignments.selfcheck.callees import graded_callees
from assignments.selfcheck.cases import CASES
from assignments.selfcheck.data import load_answer_digests, load_expected
from assignments.selfcheck.runner import (
    BLOCKED,
    FAILED,
    MISSING,
    NOT_ATTEMPTED,
    QuestionResult,
    run_question,
)

__all__ = ["Report", "check", "run_checks", "skip_if_not_implemented"]


@dataclass
class Report:
    """The verdicts of one :func:`check` call."""

    target: str
    results: list[QuestionResult] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        """Every question checked passed (or has an answer of the right form)."""
        return not self.problems and all(r.passed for r in self.results)

    def count(self, status: str) -> int:
        return sum(r.status == status for r in self.results)

    def result(self, qid: str) -> QuestionResult | None:
        """The verdict on question ``qid``, if it was checked."""
        return next((r for r in self.results if r.qid == qid), None)

    def text(self) -> str:
        lines = list(self.problems)
        for result in self.results:
            lines.extend(result.lines())
        if len(self.results) > 1:
            if self.passed:
                lines.append(msg.SUMMARY_ALL_PASSED.format(topic=self.target))
            else:
                lines.append(
                    msg.SUMMARY.format(
                        topic=self.target,
                        passed=sum(r.passed for r in self.results),
                        failed=self.count(FAILED) + self.count(MISSING) + self.count(BLOCKED),
                        not_attempted=self.count(NOT_ATTEMPTED),
                    )
                )
        return "\n".join(lines)

    def __str__(self) -> str:
        return self.text()


def _caller_namespace(depth: int) -> dict[str, Any]:
    return sys._getframe(depth + 1).f_globals


def _guess_topic(namespace: Mapping[str, Any]) -> str | None:
    scores = {
        topic: sum(q.name in namespace for q in questions_for(topic))
        - 0.5 * sum(q.name not in namespace for q in questions_for(topic))
        for topic in TOPICS
    }
    best = max(scores, key=scores.get)
    return best if scores[best] > 0 else None


def _resolve(target: str | None, namespace: Mapping[str, Any]) -> tuple[str, list[Question], str]:
    """``(label, questions, problem)`` for a topic, a question id or ``None``."""
    if target is None:
        topic = _guess_topic(namespace)
        if topic is None:
            return "", [], msg.NO_TOPIC
        return topic, list(questions_for(topic)), ""
    if target in NOTEBOOKS:
        return target, list(questions_for(target)), ""
    by_id = {q.id: q for q in QUESTIONS}
    if target in by_id:
        return target, [by_id[target]], ""
    # a bare function name ("epsilon_greedy") is fine when it is unambiguous
    named = [q for q in QUESTIONS if q.name == target]
    if len(named) == 1:
        return named[0].id, named, ""
    close = difflib.get_close_matches(target, list(by_id) + list(TOPICS), n=3, cutoff=0.5)
    names = ", ".join(repr(c) for c in close)
    suggestion = msg.DID_YOU_MEAN.format(names=names) if close else ""
    return target, [], msg.UNKNOWN_TARGET.format(target=target, suggestion=suggestion)


def _missing(question: Question, namespace: Mapping[str, Any]) -> QuestionResult:
    names = [n for n in namespace if not n.startswith("_")]
    close = difflib.get_close_matches(question.name, names, n=2, cutoff=0.6)
    suggestion = msg.SUGGESTION.format(names=", ".join(close)) if close else ""
    detail = msg.DETAIL_MISSING.format(what="function", name=question.name, suggestion=suggestion)
    return QuestionResult(question.id, MISSING, detail)


def run_checks(
    target: str | Iterable[str] | None = None, namespace: Mapping[str, Any] | None = None
) -> Report:
    """Run the self-checks of ``target`` and return the :class:`Report` (nothing printed).

    Args:
        target: a topic (``"bandits"``), a question id (``"bandits.epsilon_greedy"``), a
            list of those, or ``None`` to check the notebook's topic, guessed from the
            graded names defined in ``namespace``.
        namespace: where the student's functions and answers live (default: the
            globals of the caller, i.e. the notebook).
    """
    if namespace is None:
        namespace = _caller_namespace(1)
    targets = [target] if target is None or isinstance(target, str) else list(target)
    report = Report(targets[0] or "" if len(targets) == 1 else f"the {len(targets)} targets")
    done: dict[str, QuestionResult] = {}
    for t in targets:
        label, questions, problem = _resolve(t, namespace)
        if problem:
            report.problems.append(problem)
        if len(targets) == 1:
            report.target = label or report.target
        for question in questions:
            if question.kind == "answer":
                digests = load_answer_digests().get(question.id)
                report.results.append(check_answer(question, namespace, digests))
                continue
            fn = namespace.get(question.name)
            if not callable(fn):
                report.results.append(_missing(question, namespace))
                continue
            _check_function(question, fn, namespace, done, report)
    return report


def _check_function(
    question: Question,
    fn: Any,
    namespace: Mapping[str, Any],
    done: dict[str, QuestionResult],
    report: Report,
    callee: bool = False,
) -> QuestionResult:
    """Check ``fn``, after the graded functions it calls (each once per report): a
    caller whose callee fails its own checks is not judged ("fix X first"), since
    its failures would only repeat the callee's.  A callee's verdict is shown only
    when it fails (or when it was asked for)."""
    if question.id in done:
        result = done[question.id]
        if not callee and result not in report.results:
            report.results.append(result)
        return result
    done[question.id] = QuestionResult(question.id, BLOCKED)  # a cycle stops here
    failing = []
    for callee_q, callee_fn in graded_callees(fn, question):
        result = _check_function(callee_q, callee_fn, namespace, done, report, callee=True)
        if result.status in (FAILED, BLOCKED):
            failing.append(callee_q)
    if failing:
        detail = msg.DETAIL_FIX_FIRST.format(callee=failing[0].name, qid=failing[0].id)
        result = QuestionResult(question.id, BLOCKED, detail)
    else:
        result = run_question(question, fn, CASES[question.id], load_expected())
    done[question.id] = result
    if not callee or result.status in (FAILED, BLOCKED):
        report.results.append(result)
    return result


def check(
    target: str | Iterable[str] | None = None, namespace: Mapping[str, Any] | None = None
) -> None:
    """Run the self-checks of ``target`` and print the report (see :func:`run_checks`)."""
    if namespace is None:
        namespace = _caller_namespace(1)
    print(run_checks(target, namespace).text())


@contextlib.contextmanager
def skip_if_not_implemented() -> Iterator[None]:
    """Run an experiment cell's body, or skip it politely while a stub is in its way.

    ``NotImplementedError`` raised by a stub is caught and reported in one line (and
    the figures the cell had begun are closed, so no empty axes show); every other
    error goes through, so real bugs still show.
    """
    pyplot = sys.modules.get("matplotlib.pyplot")
    before = set(pyplot.get_fignums()) if pyplot is not None else set()
    try:
        yield
    except NotImplementedError as error:
        pyplot = sys.modules.get("matplotlib.pyplot")
        if pyplot is not None:
            for number in set(pyplot.get_fignums()) - before:
                pyplot.close(number)
        text = str(error)
        qid = text.split(":", 1)[0].strip() if ":" in text else "?"
        name = qid.split(".", 1)[-1] if "." in qid else "a function"
        print(msg.SKIPPED.format(name=name, qid=qid))
