"""The student's feedback as data, built once from the grades, laid out four ways.

:func:`feedback` turns a :class:`~grader.engine.results.StudentGrade` into a
:class:`Feedback`: the total (after any penalty and override), "what to fix first"
(the few questions whose fix gains the most points, each with a one-line reason),
and a section per notebook with its subtotal, the questions that lost points first
and the passed ones folded away.  ``feedback.html``, ``feedback.md``, Gradescope's
``results.json`` and the LMS comment (:mod:`.render`) only lay it out, so they
all say the same thing.  Numbers are formatted here, as the gradebook prints them
(:func:`num`); nothing here is escaped (each output's template engine does that).

Notes are shown only where they explain a lost point: a notebook's notes in the
section of a notebook that lost points (under the question whose function they
name, when they name one); the notes on the submission as a whole (a late
penalty, an override) at the top.  A correct student's feedback has none.
"""

from __future__ import annotations

import statistics
from collections import Counter
from dataclasses import dataclass, field

from assignments.questions import TOPICS, get_question
from grader.engine.report.notes import notes_by_notebook
from grader.engine.results import CaseGrade, Gradebook, StudentGrade
from grader.engine.time_limits import time_limit as limit_of

STATUS_TEXT = {
    "passed": "passed",
    "partial": "partly correct",
    "failed": "failed",
    "not_attempted": "not attempted",
    "error": "error",
    "timeout": "timed out",
    "not_gradable": "not gradable",
    "grader_error": "not graded (the grader's failure)",
}
#: a symbol beside every status, so that colour is never the only sign of one
STATUS_SIGN = {
    "passed": "✓",
    "partial": "◐",
    "failed": "✗",
    "not_attempted": "○",
    "error": "⚠",
    "timeout": "⌛",
    "not_gradable": "⊘",
    "grader_error": "⚙",
}
MSG_SEE_NOTES = "not gradable: see the note on this notebook"
MSG_NOT_GRADED_HEAD = (
    "NOT GRADED OR NOT APPLIED ({n}): files in no student's grade, refused overrides"
)
MSG_NOTES_HEAD = "notes on the class:"
MSG_PRINTED = "Your code printed (first lines):"
MSG_FIGURE_FAILED = "(the figure of this question could not be drawn: {error}; nothing is lost)"
MSG_ALL_PASSED = "Every question passed: nothing to fix."
MSG_FIX_NOTEBOOK = "this notebook could not be graded: its section says why and what to do"
OUTPUT_CHARS = 1500

#: how many questions "what to fix first" names, and how long one reason may be
FIX_FIRST, REASON_CHARS = 3, 200


def num(x: float) -> str:
    """A number as the gradebook prints it: ``2``, ``1.5``, ``0.6667``."""
    text = f"{x:.4f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def one_line(text: str, limit: int = REASON_CHARS) -> str:
    s = " ".join(str(text).split())
    return s if len(s) <= limit else s[: limit - 3].rstrip() + "..."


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
    input: str = ""  #: the call, for a failed public case
    public: bool = True


@dataclass
class FigureView:
    key: str  #: the figure's file name without its folder and suffix
    alt: str  #: what it shows, in words (the image's text alternative)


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
    sign: str = ""
    lost: float = 0.0
    reason: str = ""  #: one line: why points were lost
    notes: list[str] = field(default_factory=list)
    figure: FigureView | None = None
    figure_note: str = ""


@dataclass
class NotebookView:
    topic: str
    file: str
    points: str
    max_points: str
    failing: list[QuestionView]  #: lost points, most points lost first
    passing: list[QuestionView]
    notes: list[str] = field(default_factory=list)  #: about the notebook, not one question


@dataclass
class FixView:
    qid: str  #: the question, or the notebook that could not be graded
    gain: str
    reason: str
    anchor: str = ""  #: the id of its place in feedback.html


@dataclass
class Feedback:
    student: str
    total: str
    max_total: str
    questions: list[QuestionView]
    notes: list[str] = field(default_factory=list)  #: about the submission as a whole
    notebooks: list[NotebookView] = field(default_factory=list)
    fix_first: list[FixView] = field(default_factory=list)
    penalty: str = "0"
    final: str = ""

    def __post_init__(self) -> None:
        self.final = self.final or self.total
        if not self.notebooks and self.questions:
            self.notebooks = sections(self.questions, {}, {})


# --------------------------------------------------------------------------- cases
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
        input=getattr(c, "input", "") if c.public and failed else "",
        public=c.public,
    )


def reason_of(q) -> str:
    """Why a question lost points, in one line: its first failed public case (which
    says what was expected), else its own message (a stub, a timeout, an error)."""
    if q.status in ("passed", "partial", "failed"):
        for c in q.cases:
            if not c.passed and c.public and not c.gate:
                return one_line(f"{c.label}: {c.message}")
        for c in q.cases:
            if not c.passed:
                return one_line(f"{c.label}: {c.message}")
    return one_line(q.message)


# ------------------------------------------------------------------------ sections
def sections(
    questions: list[QuestionView], files: dict[str, str], notes: dict[str, list[str]]
) -> list[NotebookView]:
    """One section per notebook, in notebook order: questions that lost points first
    (most points lost first), then the passed ones."""
    out = []
    for topic in [*TOPICS, *sorted({q.qid.split(".")[0] for q in questions} - set(TOPICS))]:
        qs = [q for q in questions if q.qid.split(".")[0] == topic]
        if not qs:
            continue
        failing = sorted((q for q in qs if q.lost > 0 or q.status != "passed"), key=_order)
        passing = [q for q in qs if q not in failing]
        pts = sum(float(q.points) for q in qs)
        top = sum(float(q.max_points) for q in qs)
        out.append(
            NotebookView(
                topic,
                files.get(topic, topic),
                num(pts),
                num(top),
                failing,
                passing,
                notes.get(topic, []) if failing else [],
            )  # fmt: skip
        )
    return out


def _order(q: QuestionView) -> tuple:
    return (-q.lost, q.qid)


def fix_first(
    questions: list[QuestionView], files: dict[str, str] | None = None, n: int = FIX_FIRST
) -> list[FixView]:
    """The ``n`` fixes that gain most: a question, or a whole notebook that could not be
    graded (one fix for all its questions); our own failures are no one's to fix."""
    files = files or {}
    fixes: list[tuple[float, str, FixView]] = []
    unreadable: dict[str, float] = {}
    for q in questions:
        if q.lost <= 0 or q.status == "grader_error":
            continue
        if q.status == "not_gradable":
            topic = q.qid.split(".")[0]
            unreadable[topic] = unreadable.get(topic, 0.0) + q.lost
            continue
        fixes.append((q.lost, q.qid, FixView(q.qid, num(q.lost), q.reason, f"q-{q.qid}")))
    for topic, lost in unreadable.items():
        file = files.get(topic, topic)
        fixes.append((lost, topic, FixView(file, num(lost), MSG_FIX_NOTEBOOK, f"nb-{topic}")))
    return [f for _, _, f in sorted(fixes, key=lambda x: (-x[0], x[1]))[:n]]


def feedback(
    g: StudentGrade,
    figures: dict[str, FigureView] | None = None,
    figure_errors: dict[str, str] | None = None,
) -> Feedback:
    """The feedback of one student; ``figures`` maps a question to its drawn figure,
    ``figure_errors`` a question to why its figure could not be drawn."""
    figures = figures or {}
    failed_figures = figure_errors or {}
    per_notebook, whole = notes_by_notebook(g)
    unreadable = {q.message for q in g.questions.values() if q.status == "not_gradable"}
    questions = []
    for qid, q in g.questions.items():
        question = get_question(qid)
        topic = qid.split(".")[0]
        lost = max(0.0, round(q.max_points - q.points, 4))
        name = question.id.split(".", 1)[1]
        own = [n for n in per_notebook.get(topic, []) if lost and f"`{name}`" in n]
        view = QuestionView(
            qid=qid,
            points=num(q.points),
            max_points=num(q.max_points),
            status=q.status,
            status_text=STATUS_TEXT.get(q.status, q.status),
            summary=question.summary,
            message=MSG_SEE_NOTES if q.message in unreadable else q.message,
            time_limit=f"{limit_of(question):g}" if question.kind == "function" else None,
            cases=[case_view(c) for c in q.cases] if q.status != "passed" else [],
            output=q.output[:OUTPUT_CHARS] if q.output and q.status != "passed" else "",
            plot=qid if qid in figures else None,
            sign=STATUS_SIGN.get(q.status, ""),
            lost=lost if q.status != "grader_error" else 0.0,
            reason=reason_of(q) if lost else "",
            notes=own,
            figure=figures.get(qid),
            figure_note=MSG_FIGURE_FAILED.format(error=failed_figures[qid])
            if qid in failed_figures
            else "",
        )
        questions.append(view)
    claimed = {n for q in questions for n in q.notes}
    rest = {t: [n for n in ns if n not in claimed] for t, ns in per_notebook.items()}
    for t in g.notebooks:  # a notebook that could not be read: why, once, in its section
        why = {q.message for qid, q in g.questions.items()
               if qid.startswith(t + ".") and q.status == "not_gradable"}  # fmt: skip
        rest[t] = sorted(why) + rest.get(t, [])
    return Feedback(
        g.student,
        num(g.total),
        num(g.max_total),
        questions,
        whole,
        notebooks=sections(questions, {t: f for t, f in g.notebooks.items() if f}, rest),
        fix_first=fix_first(questions, {t: f for t, f in g.notebooks.items() if f}),
        penalty=num(g.penalty),
        final=num(g.final),
    )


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
