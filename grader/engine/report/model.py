"""The student's feedback and the class summary as data, built once from the grades.

:func:`feedback` turns a :class:`~grader.engine.results.StudentGrade` into a
:class:`Feedback`; the Markdown and HTML templates (:mod:`.render`) only lay it
out, so both say the same thing.  Numbers are formatted here, as the gradebook
prints them (:func:`num`); nothing here is escaped (the HTML template's engine
does that).
"""

from __future__ import annotations

import statistics
from collections import Counter
from dataclasses import dataclass, field

from assignments.questions import get_question
from grader.engine.results import CaseGrade, Gradebook, StudentGrade

STATUS_TEXT = {
    "passed": "passed",
    "partial": "partly correct",
    "failed": "failed",
    "not_attempted": "not attempted",
    "error": "error",
    "timeout": "timed out",
    "not_gradable": "not gradable",
}
MSG_SEE_NOTES = "not gradable: see the note on this notebook at the top"
MSG_PRINTED = "Your code printed (first lines):"
MSG_NOT_GRADED_HEAD = (
    "NOT GRADED OR NOT APPLIED ({n}): files in no student's grade, refused overrides"
)
MSG_NOTES_HEAD = "notes on the class:"
OUTPUT_CHARS = 1500


def num(x: float) -> str:
    """A number as the gradebook prints it: ``2``, ``1.5``, ``0.6667``."""
    text = f"{x:.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


@dataclass
class Part:
    label: str
    ok: bool
    message: str


@dataclass
class CaseView:
    mark: str  #: PASS | PART | FAIL
    css: str  #: passed | partial | failed
    label: str
    passed: bool
    message: str
    expected: str  #: shown for public cases only
    got: str
    parts: list[Part]
    hint: str


@dataclass
class QuestionView:
    qid: str
    points: str
    max_points: str
    status: str
    status_text: str
    summary: str
    message: str
    time_limit: str | None  #: function questions only
    cases: list[CaseView]
    output: str  #: the student's printed output, when the question did not pass
    plot: str | None = None  #: the key of the question's figure, when it has one


@dataclass
class Feedback:
    student: str
    total: str
    max_total: str
    questions: list[QuestionView]
    notes: list[str] = field(default_factory=list)


def case_view(c: CaseGrade) -> CaseView:
    mark = "PASS" if c.passed else ("PART" if c.score > 0 else "FAIL")
    css = "passed" if c.passed else ("partial" if c.score > 0 else "failed")
    failed = not c.passed
    return CaseView(
        mark=mark,
        css=css,
        label=c.label,
        passed=c.passed,
        message=c.message,
        expected=c.expected if c.public and failed else "",
        got=c.got if c.public and failed else "",
        parts=[Part(p["label"], p["score"] >= 1, p["message"]) for p in c.parts]
        if len(c.parts) > 1 and failed
        else [],
        hint=c.hint if failed else "",
    )


def feedback(g: StudentGrade, plots: set[str] = frozenset()) -> Feedback:
    """The feedback of one student; ``plots`` names the questions that have a figure."""
    unreadable: list[str] = []
    for q in g.questions.values():
        if q.status == "not_gradable" and q.message not in unreadable:
            unreadable.append(q.message)  # one note per notebook, not one per question
    questions = []
    for qid, q in g.questions.items():
        question = get_question(qid)
        questions.append(
            QuestionView(
                qid=qid,
                points=num(q.points),
                max_points=num(q.max_points),
                status=q.status,
                status_text=STATUS_TEXT.get(q.status, q.status),
                summary=question.summary,
                message=MSG_SEE_NOTES if q.message in unreadable else q.message,
                time_limit=f"{question.time_limit:g}" if question.kind == "function" else None,
                cases=[case_view(c) for c in q.cases],
                output=q.output[:OUTPUT_CHARS] if q.output and q.status != "passed" else "",
                plot=qid if qid in plots else None,
            )
        )
    return Feedback(g.student, num(g.total), num(g.max_total), questions, [*unreadable, *g.notes])


# ------------------------------------------------------------------------ the class
def pass_rate(book: Gradebook, qid: str) -> float:
    n = len(book.students)
    return sum(s.questions[qid].status == "passed" for s in book.students) / n if n else 0.0


@dataclass
class QuestionRow:
    qid: str
    full_marks: str  #: percent, no decimals
    mean: str
    statuses: str


@dataclass
class ClassSummary:
    students: int
    questions: int
    points: str
    mean: str
    median: str
    min: str
    max: str
    rows: list[QuestionRow]
    problems: list[str] = field(default_factory=list)  #: files in no student's grade
    notes: list[str] = field(default_factory=list)  #: notes on the class (collisions)


def class_summary(book: Gradebook) -> ClassSummary:
    totals = [s.total for s in book.students]
    top = max((s.max_total for s in book.students), default=0)
    rows = []
    for qid in book.qids:
        qs = [s.questions[qid] for s in book.students]
        counts = Counter(q.status for q in qs)
        mean = statistics.fmean(q.points for q in qs) if qs else 0.0
        rows.append(
            QuestionRow(
                qid,
                f"{100 * pass_rate(book, qid):.0f}",
                num(mean),
                ", ".join(f"{k} {counts[k]}" for k in sorted(counts)),
            )
        )
    return ClassSummary(
        students=len(totals),
        questions=len(book.qids),
        points=num(top),
        mean=num(statistics.fmean(totals)) if totals else "-",
        median=num(statistics.median(totals)) if totals else "-",
        min=num(min(totals)) if totals else "-",
        max=num(max(totals)) if totals else "-",
        rows=rows,
        problems=list(book.problems),
        notes=list(book.notes),
    )
