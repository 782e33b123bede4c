"""Judge one question: its points and status from what its cases returned.

The statuses (:data:`grader.engine.results.STATUSES`):

``passed`` / ``partial`` / ``failed``
    every case ran; all, some or none of the credit earned.
``not_attempted``
    the function is still a stub or missing, or the answer is still ``None``
    (decided statically, nothing runs).
``error``
    the code raised on every case, or crashed the worker (points of cases that
    passed before a crash are kept).
``timeout``
    the question used up its time limit (cases finished before count).
``not_gradable``
    the notebook is missing or unreadable (:mod:`grader.engine.intake` says why).
"""

from __future__ import annotations

from typing import Any

from assignments.questions import Question
from grader.engine.judge import check, figures
from grader.engine.judge.inputs import with_inputs_checked
from grader.engine.judge.specs import get_spec
from grader.engine.judge.specs.base import Outcome
from grader.engine.judge.specs.seeds import REASON_IGNORED
from grader.engine.judge.specs.traces import stopped_by_grader
from grader.engine.results import CaseGrade, QuestionGrade
from grader.engine.sandbox import Limits, QuestionRun
from grader.engine.time_limits import time_limit
from grader.engine.worker import DEFAULT_LIMITS

MSG_PASSED = "all {n} cases passed"
MSG_SOME = "{passed} of {n} cases passed"
MSG_TIMEOUT = (
    "timed out: stopped after {limit:g} s, this question's time limit; {done} of {n} cases finished"
)
MSG_CRASH = "error: {detail} during case {case}; {done} of {n} cases finished"
MSG_SETUP = "error: {detail}, so no question of this notebook could run"
MSG_ALL_RAISED = "error: every case raised an exception ({first})"
MSG_MEMORY = (
    "error: ran out of memory in every case (the limit is {limit}); look for a list or "
    "array that grows without end"
)
MEMORY_LIMIT_TEXT = f"{Limits().memory_bytes / 2**30:g} GiB of address space"
#: a failed gate (reproducibility with one seed) halves a question's score
GATE_FACTOR = 0.5
#: the hidden cases all pass but a public one fails: almost full marks, not full
PUBLIC_FAILED_FACTOR = 0.9
MSG_NOT_RUN = "not run ({why})"
MSG_GATE_WAIVED = (
    "not judged: no other case passes, so whether another seed changes the result says "
    "nothing yet; fix those cases first"
)
#: the grader's recording environment stopped the run: our stop, with its likely cause
MSG_STEP_STOP = (
    "stopped by the grader after {cap} environment steps, far more than a correct run "
    "takes: do the episodes end (stop when a step returns terminated or truncated), and "
    "does the behaviour choose its actions as the docstring says?"
)
REASON_STEP_STOP = "stopped by the grader after {cap} environment steps (do episodes end?)"
MSG_UNCHECKABLE = "the result could not be checked ({error}); it is probably of an unexpected type"
REASON_UNCHECKABLE = "result could not be checked"


def empty(q: Question, status: str, message: str) -> QuestionGrade:
    return QuestionGrade(q.id, 0.0, float(q.points), status, message)


def case_grade(case, verdict: check.Verdict, outcome: Outcome | None) -> CaseGrade:
    parts = [
        {
            "label": p.label,
            "score": round(p.score, 4),
            "message": p.message if case.public else p.reason,
        }
        for p in verdict.parts
    ]
    return CaseGrade(
        label=case.label if case.public else f"hidden: {case.hidden_label or 'another input'}",
        public=case.public,
        weight=case.weight,
        score=round(verdict.score, 6),
        message=verdict.message if case.public else verdict.reason,
        detail="" if case.public else verdict.message,
        hint=verdict.hint,
        expected=verdict.expected if case.public else "",
        got=verdict.got if case.public else "",
        parts=parts,
        plot=verdict.plot if case.public else None,
        raised=bool(
            outcome is not None and not outcome.ok and outcome.error and "step" not in outcome.error
        ),
        gate=case.gate,
    )


def judge_question(q: Question, run: QuestionRun, variant: int = 0) -> QuestionGrade:
    """Points and status of one question from what its cases returned."""
    spec = get_spec(q.id)
    cases = spec.cases(variant)
    expected = spec.expected(variant)
    grades: list[CaseGrade] = []
    reasons: dict[int, str] = {}
    outcomes: dict[int, Outcome] = {}
    for i, case in enumerate(cases):
        frame = run.cases.get(i)
        if frame is None:
            why = (
                "the question timed out first"
                if run.ended == "timeout"
                else ("the worker crashed first")
            )
            v = check.fail(MSG_NOT_RUN.format(why=why), MSG_NOT_RUN.format(why=why))
            grades.append(case_grade(case, v, None))
            continue
        outcome = Outcome.from_frame(frame)
        verdict = _judge(case, outcome, expected[i])
        reasons[len(grades)] = verdict.reason
        grades.append(case_grade(case, verdict, outcome))
        outcomes[i] = outcome
        if case.public and not grades[-1].passed:
            grades[-1].input = figures.call_text(q.id, case.plan)
    _one_cause(reasons, grades)
    graded = finish(q, grades, run)
    if graded.points < graded.max_points:  # the figures' data: only where points were lost
        for i, outcome in outcomes.items():
            data = figures.figure_data(q.id, cases[i], outcome, expected[i])
            grades[i].plot = grades[i].plot or data
    return graded


def _one_cause(reasons: dict[int, str], grades: list[CaseGrade]) -> None:
    """A gate that fails only because another seed gave the same result is not charged
    when no other case passes: a result wrong everywhere (an int table of zeros) does
    not depend on the seed because it is wrong, and that is charged once, in its cases."""
    others = [g for g in grades if not g.gate]
    if not others or any(g.passed for g in others):
        return
    for i, g in enumerate(grades):
        if g.gate and not g.passed and reasons.get(i) == REASON_IGNORED:
            g.score, g.message, g.hint, g.detail = 1.0, MSG_GATE_WAIVED, "", ""


def _judge(case, outcome: Outcome, expected: Any) -> check.Verdict:
    """``case.judge``, which never raises: a value no comparator foresaw fails the case.
    A run the grader's recording environment stopped at its step cap fails as the
    grader's stop, with its reason (never as an exception of the student's)."""
    try:
        v = case.judge(with_inputs_checked(case.plan, outcome), expected)
    except Exception as exc:  # noqa: BLE001 -- the value came from the student's code
        return check.fail(MSG_UNCHECKABLE.format(error=type(exc).__name__), REASON_UNCHECKABLE)
    if not v.passed and not outcome.ok and stopped_by_grader(outcome.extra):
        cap = f"{DEFAULT_LIMITS['max_trace_steps']:,}"
        return check.fail(MSG_STEP_STOP.format(cap=cap), REASON_STEP_STOP.format(cap=cap))
    return v


def question_score(grades: list[CaseGrade]) -> float:
    """The fraction of a question's points earned by its case grades.

    Points come from the hidden cases, weighted: the public cases are the ones the
    self-checks already show, so returning their known answers earns nothing (they
    count only for a question that has no hidden case).  A gate (reproducibility
    with one seed) earns nothing itself; failing one halves the score.
    """
    graded = [g for g in grades if not g.gate]
    hidden = [g for g in graded if not g.public] or graded
    total_w = sum(g.weight for g in hidden)
    score = sum(g.weight * g.score for g in hidden) / total_w if total_w else 0.0
    if any(g.gate and not g.passed for g in grades):
        score *= GATE_FACTOR
    return score


def finish(q: Question, grades: list[CaseGrade], run: QuestionRun | None) -> QuestionGrade:
    score = question_score(grades)
    if score >= 1.0 - 1e-12 and not all(g.passed for g in grades):
        score = PUBLIC_FAILED_FACTOR  # the hidden cases pass but a public one fails
    points = round(q.points * score, 4)
    n = len(grades)
    done = len(run.cases) if run is not None else n
    passed = sum(g.passed for g in grades)
    ran = grades[:done]
    if ran and all(g.raised and "MemoryError" in (g.detail or g.message) for g in ran):
        status, message = "error", MSG_MEMORY.format(limit=MEMORY_LIMIT_TEXT)
    elif run is not None and run.ended in ("timeout", "setup_timeout"):
        status = "timeout"
        message = MSG_TIMEOUT.format(limit=time_limit(q), done=done, n=n)
        if run.ended == "setup_timeout":
            message = MSG_SETUP.format(detail=run.detail or "the definitions timed out")
    elif run is not None and run.ended in ("crash", "setup_crash"):
        status = "error"
        message = MSG_CRASH.format(detail=run.detail, case=done + 1, done=done, n=n)
        if run.ended == "setup_crash":
            message = MSG_SETUP.format(detail=run.detail or "the worker crashed")
    elif score >= 1.0 - 1e-12:
        status, message = "passed", MSG_PASSED.format(n=n)
    elif all(g.raised for g in grades):
        status = "error"
        message = MSG_ALL_RAISED.format(first=grades[0].message if grades else "")
    else:
        status = "partial" if score > 0 else "failed"
        message = MSG_SOME.format(passed=passed, n=n)
    return QuestionGrade(
        q.id,
        points,
        float(q.points),
        status,
        message,
        grades,
        output=(run.output if run is not None else "")[:2000],
    )


def _static_answer(q: Question, value: Any) -> QuestionGrade:
    spec = get_spec(q.id)
    case = spec.cases()[0]
    expected = spec.expected()[0]
    outcome = Outcome(True, value)
    return finish(q, [case_grade(case, _judge(case, outcome, expected), outcome)], None)
