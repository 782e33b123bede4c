"""Grade one notebook: static statuses, the sandbox run, and the judging of every case.

This is where a topic's questions get their points and status:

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
    the notebook is missing or unreadable (:mod:`grader.intake` says why).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from assignments.questions import Question, questions_for
from grader import check
from grader.extract import Extraction, extract
from grader.intake import TopicNotebook
from grader.sandbox import Limits, QuestionRun, Sandbox
from grader.specs import get_spec
from grader.specs.base import Outcome

STATUSES = ("passed", "partial", "failed", "not_attempted", "error", "timeout", "not_gradable")

MSG_PASSED = "all {n} cases passed"
MSG_SOME = "{passed} of {n} cases passed"
MSG_STUB = "not attempted: {name} still raises NotImplementedError (or has no body)"
MSG_MISSING_FN = "not attempted: the notebook defines no function named {name!r}.{suggest}"
MSG_ANSWER_NONE = "not attempted: {name} is still None"
MSG_ANSWER_MISSING = "not attempted: the notebook has no line {name} = ..."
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
MSG_CALLS = "; it calls {callee}, which lost points too: fix that one first"


@dataclass
class CaseGrade:
    label: str
    public: bool
    weight: float
    score: float
    message: str  #: full detail for public cases, the one-line reason for hidden ones
    detail: str = ""  #: the full message, for the teacher only (hidden cases)
    hint: str = ""
    expected: str = ""
    got: str = ""
    parts: list[dict] = field(default_factory=list)
    plot: dict | None = None
    raised: bool = False
    gate: bool = False

    @property
    def passed(self) -> bool:
        return self.score >= 1.0 - 1e-12


@dataclass
class QuestionGrade:
    qid: str
    points: float
    max_points: float
    status: str
    message: str
    cases: list[CaseGrade] = field(default_factory=list)
    output: str = ""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> QuestionGrade:
        cases = [CaseGrade(**c) for c in d.get("cases", [])]
        return cls(**{**d, "cases": cases})


@dataclass
class NotebookGrade:
    topic: str
    file: str | None
    questions: dict[str, QuestionGrade]
    notes: list[str] = field(default_factory=list)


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
    grades = []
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
        try:
            v = case.judge(outcome, expected[i])
        except Exception as exc:  # noqa: BLE001 -- a value no comparator foresaw
            v = check.fail(
                f"the result could not be checked ({type(exc).__name__}); it is "
                "probably of an unexpected type",
                "result could not be checked",
            )
        grades.append(case_grade(case, v, outcome))
    return finish(q, grades, run)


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
        message = MSG_TIMEOUT.format(limit=q.time_limit, done=done, n=n)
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
    return finish(q, [case_grade(case, case.judge(outcome, expected), outcome)], None)


def _notes_of_run(notes: list[dict]) -> list[str]:
    out = []
    for n in notes:
        if not isinstance(n, dict):
            continue
        if n.get("cell") is None:
            continue
        where = f"cell {n.get('cell')}, line {n.get('lineno')}"
        out.append(
            f"{where}: {n.get('type')}: {str(n.get('message', ''))[:300]} (this "
            "statement was skipped; what depends on it will fail)"
        )
    return out


def grade_notebook(
    tnb: TopicNotebook, qids: list[str] | None, sandbox: Sandbox | None
) -> NotebookGrade:
    """Grade the questions ``qids`` (default: all) of one topic's notebook."""
    questions = [q for q in questions_for(tnb.topic) if qids is None or q.id in qids]
    grades: dict[str, QuestionGrade] = {}
    if tnb.nb is None:
        for q in questions:
            grades[q.id] = empty(q, "not_gradable", tnb.problem or "not gradable")
        return NotebookGrade(tnb.topic, tnb.file, grades, list(tnb.notes))
    ext: Extraction = extract(tnb.nb)
    to_run: list[Question] = []
    for q in questions:
        if q.kind == "function":
            info = ext.functions.get(q.name)
            if info is None:
                grades[q.id] = empty(
                    q,
                    "not_attempted",
                    MSG_MISSING_FN.format(name=q.name, suggest=ext.suggest(q.name)),
                )
            elif info.is_stub:
                grades[q.id] = empty(q, "not_attempted", MSG_STUB.format(name=q.name))
            else:
                to_run.append(q)
        else:
            ans = ext.answers.get(q.name)
            if ans is None:
                grades[q.id] = empty(q, "not_attempted", MSG_ANSWER_MISSING.format(name=q.name))
            elif ans.static and ans.value is None:
                grades[q.id] = empty(q, "not_attempted", MSG_ANSWER_NONE.format(name=q.name))
            elif ans.static:
                grades[q.id] = _static_answer(q, ans.value)
            else:
                to_run.append(q)
    notes = list(tnb.notes) + list(ext.notes)
    if to_run:
        if sandbox is None:
            raise ValueError("a sandbox is needed to run student code")
        plans = [
            {
                "qid": q.id,
                "kind": q.kind,
                "name": q.name,
                "cases": [c.plan for c in get_spec(q.id).cases()],
            }
            for q in to_run
        ]
        statements = [
            {k: st[k] for k in ("cell", "lineno", "source", "names")} for st in ext.statements
        ]
        session = sandbox.run(statements, plans, {q.id: q.time_limit for q in to_run})
        notes += _notes_of_run(session.notes)
        for q in to_run:
            run = session.questions.get(q.id) or QuestionRun(
                q.id, ended="crash", detail="no result"
            )
            grades[q.id] = judge_question(q, run)
    _explain_knock_on(ext, questions, grades)
    ordered = {q.id: grades[q.id] for q in questions}
    return NotebookGrade(tnb.topic, tnb.file, ordered, notes)


def _explain_knock_on(
    ext: Extraction, questions: list[Question], grades: dict[str, QuestionGrade]
) -> None:
    """Say so when a failing function calls another graded function that fails too."""
    by_name = {q.name: grades[q.id] for q in questions if q.kind == "function"}
    for q in questions:
        g = grades[q.id]
        info = ext.functions.get(q.name)
        if info is None or g.status not in ("partial", "failed", "error"):
            continue
        for callee in sorted(info.calls):
            other = by_name.get(callee)
            if (
                callee != q.name
                and other is not None
                and other.status in ("partial", "failed", "error", "not_attempted", "timeout")
            ):
                g.message += MSG_CALLS.format(callee=callee)
                break
