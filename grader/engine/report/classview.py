"""The class picture as data: what the class got wrong, for the next lecture.

:func:`class_picture` turns the gradebook into a :class:`ClassPicture`:

* the students x questions grid of statuses (``summary.png``'s heatmap, the table
  of ``summary.html`` and the grid of ``summary.txt``), each status with a colour,
  a sign and a letter, so that no reader depends on the colour;
* the distribution of the totals (ten bins from 0 to the maximum);
* per question that lost points, the most common reasons (grouped: the case that
  failed and why, the status of a question that did not run), each with the number
  of students it cost points.

Students the grader failed on (``grader_error``) are in the grid, marked as ours,
and never counted as a reason a question lost points.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from grader.engine.report.model import STATUS_SIGN, STATUS_TEXT, num, one_line
from grader.engine.results import Gradebook, QuestionGrade

#: per status: colour of the heatmap, letter of the text grid (order: the legend's)
STATUS_STYLE = {
    "passed": ("#1a9641", "P"),
    "partial": ("#fdae61", "~"),
    "failed": ("#d7191c", "F"),
    "timeout": ("#7b3294", "T"),
    "error": ("#8c510a", "E"),
    "not_attempted": ("#d9d9d9", "-"),
    "not_gradable": ("#4d4d4d", "X"),
    "grader_error": ("#2c7bb6", "G"),
}
#: how many reasons a question lists, and the bins of the totals' distribution
TOP_REASONS, BINS = 3, 10
SIMILARITY_PAGE = "similarity.html"
MSG_GRADER_OURS = "not counted: the grader failed on it, not the student"


@dataclass
class Reason:
    text: str
    students: int


@dataclass
class QuestionReasons:
    qid: str
    lost_by: int  #: students who lost points on it
    reasons: list[Reason]


@dataclass
class Cell:
    status: str
    sign: str
    letter: str
    colour: str
    text: str  #: "passed, 1 / 1"


@dataclass
class StudentRow:
    student: str
    total: str
    cells: list[Cell]


@dataclass
class Bin:
    low: str
    high: str
    count: int


@dataclass
class ClassPicture:
    qids: list[str]
    max_total: str
    rows: list[StudentRow]
    bins: list[Bin]
    reasons: list[QuestionReasons]
    legend: list[Cell] = field(default_factory=list)
    similarity: str | None = None  #: the link to OUT/similarity.html, when it exists


def _reasons_of(q: QuestionGrade) -> list[str]:
    """Why one student's question lost points, grouped the same way for everyone: the
    cases that failed (their label, and the reason of a hidden one; a public case's
    hint, its message's numbers being the student's own), or the question's status."""
    if q.status not in ("partial", "failed"):
        return [STATUS_TEXT.get(q.status, q.status)]
    out = []
    for c in q.cases:
        if c.passed:
            continue
        why = c.message if not c.public else (c.hint or "")
        out.append(one_line(f"{c.label}: {why}" if why else c.label, 160))
    return out or [STATUS_TEXT[q.status]]


def question_reasons(book: Gradebook, qid: str) -> QuestionReasons:
    counts: Counter[str] = Counter()
    lost_by = 0
    for s in book.students:
        q = s.questions[qid]
        if q.status == "grader_error" or q.points >= q.max_points - 1e-9:
            continue
        lost_by += 1
        counts.update(set(_reasons_of(q)))
    top = sorted(counts.items(), key=lambda kv: (-kv[1], kv[0]))[:TOP_REASONS]
    return QuestionReasons(qid, lost_by, [Reason(t, n) for t, n in top])


def _cell(q: QuestionGrade) -> Cell:
    colour, letter = STATUS_STYLE.get(q.status, ("#ffffff", "?"))
    text = f"{STATUS_TEXT.get(q.status, q.status)}, {num(q.points)} / {num(q.max_points)}"
    return Cell(q.status, STATUS_SIGN.get(q.status, ""), letter, colour, text)


def legend() -> list[Cell]:
    return [
        Cell(st, STATUS_SIGN[st], letter, colour, STATUS_TEXT[st])
        for st, (colour, letter) in STATUS_STYLE.items()
    ]


def _bins(book: Gradebook, top: float) -> list[Bin]:
    width = (top or 1.0) / BINS
    counts = [0] * BINS
    for s in book.students:
        counts[min(BINS - 1, max(0, int(s.final / width)))] += 1
    return [Bin(num(i * width), num((i + 1) * width), counts[i]) for i in range(BINS)]


def class_picture(book: Gradebook) -> ClassPicture:
    top = max((s.max_total for s in book.students), default=0.0)
    rows = [
        StudentRow(s.student, num(s.final), [_cell(s.questions[q]) for q in book.qids])
        for s in book.students
    ]
    reasons = [question_reasons(book, q) for q in book.qids]
    similarity = SIMILARITY_PAGE if (Path(book.out) / SIMILARITY_PAGE).is_file() else None
    return ClassPicture(
        qids=list(book.qids),
        max_total=num(top),
        rows=rows,
        bins=_bins(book, top),
        reasons=[r for r in reasons if r.lost_by],
        legend=legend(),
        similarity=similarity,
    )
