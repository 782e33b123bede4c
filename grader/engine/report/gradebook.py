"""The gradebook (CSV and JSON), the class summary and the terminal table.

* ``gradebook.csv``: ``student, name, lms_id, total, max_total, penalty, final``
  (``total`` is the raw points, ``final`` after the late penalty), the subtotal of
  every notebook (a column per topic), then the points of every question;
* ``gradebook.json``: ``{"grader": {...}, "questions": {qid: {"max_points"}},
  "intake": {"notes", "not_graded"}, "students": {student: {"name", "lms_id",
  "late", "source", "submitted_at", "total", "max_total", "penalty", "final",
  "subtotals": {topic: points},
  "questions": {qid: {"points", "max_points", "status", "message", "cases":
  [...]}}, "notes"}}}``;
* ``summary.txt``, ``summary.png`` and ``summary.html``: the statuses per question,
  the students x questions grid of statuses, the distribution of the totals and the
  most common reasons each question lost points (:mod:`.classview`).

Nothing in these files depends on timing, so the same submissions give
byte-identical gradebooks.
"""

from __future__ import annotations

import io
import sys
from pathlib import Path
from typing import Any

from assignments.questions import TOPICS, get_question
from grader.engine.judge import secret
from grader.engine.report.attention import attention_text
from grader.engine.report.classplot import summary_png
from grader.engine.report.classview import class_picture
from grader.engine.report.files import write_atomic
from grader.engine.report.model import class_summary, num
from grader.engine.report.render import render_summary, summary_html
from grader.engine.report.text import CsvWriter, json_text, plain
from grader.engine.results import (
    GRADER_VERSION,
    CaseGrade,
    Gradebook,
    QuestionGrade,
    StudentGrade,
)


def _case_json(c: CaseGrade) -> dict[str, Any]:
    d: dict[str, Any] = {
        "label": c.label,
        "public": c.public,
        "score": round(c.score, 4),
        "passed": c.passed,
        "message": c.message,
    }
    if c.hint:
        d["hint"] = c.hint
    if c.detail:
        d["teacher_detail"] = c.detail
    return d


def _question_json(q: QuestionGrade) -> dict[str, Any]:
    return {
        "points": q.points,
        "max_points": q.max_points,
        "status": q.status,
        "message": q.message,
        "cases": [_case_json(c) for c in q.cases],
    }


def book_topics(book: Gradebook) -> list[str]:
    """The topics with a selected question, in notebook order."""
    return [t for t in TOPICS if any(q.startswith(t + ".") for q in book.qids)]


def subtotals(book: Gradebook, s: StudentGrade) -> dict[str, float]:
    """Each notebook's points (the selected questions only)."""
    return {
        t: round(sum(s.questions[q].points for q in book.qids if q.startswith(t + ".")), 4)
        for t in book_topics(book)
    }


def gradebook_dict(book: Gradebook) -> dict[str, Any]:
    return {
        "grader": {
            "version": GRADER_VERSION,
            "isolation": book.isolation,
            "isolation_notes": book.isolation_notes,
            "incomplete": book.incomplete,
            "hidden_cases": secret.fingerprint(),
        },
        "questions": {qid: {"max_points": float(get_question(qid).points)} for qid in book.qids},
        "intake": {"notes": book.notes, "not_graded": book.problems},
        "students": {
            s.student: {
                "name": s.display_name or s.student,
                "lms_id": s.lms_id,
                "late": s.late,
                "source": s.source,
                "submitted_at": s.submitted_at,
                "total": s.total,
                "penalty": s.penalty,
                "final": s.final,
                "subtotals": subtotals(book, s),
                "max_total": s.max_total,
                "notes": s.notes,
                "notebooks": s.notebooks,
                "isolation": s.isolation,
                "questions": {qid: _question_json(s.questions[qid]) for qid in book.qids},
            }
            for s in book.students
        },
    }


def gradebook_csv(book: Gradebook) -> str:
    buf = io.StringIO()
    w = CsvWriter(buf, lineterminator="\n")
    topics = book_topics(book)
    head = ["student", "name", "lms_id", "total", "max_total", "penalty", "final"]
    w.writerow([*head, *topics, *book.qids])
    for s in book.students:
        sub = subtotals(book, s)
        ours = s.grader_error  # not graded (our failure): blank, never a 0 to import
        w.writerow(
            [
                s.student,
                s.display_name or s.student,
                s.lms_id,
                "" if ours else num(s.total),
                num(s.max_total),
                num(s.penalty),
                "" if ours else num(s.final),
                *("" if ours else num(sub[t]) for t in topics),
                *(
                    "" if s.questions[q].status == "grader_error" else num(s.questions[q].points)
                    for q in book.qids
                ),
            ]
        )
    return buf.getvalue()


def summary_text(book: Gradebook) -> str:
    """summary.txt: "INCOMPLETE" first when the run was stopped, the statistics, the
    class picture in words, and who needs a look (:mod:`.attention`)."""
    head, tail = attention_text(book)
    return head + render_summary(class_summary(book), class_picture(book)) + tail


def write_gradebook(book: Gradebook) -> None:
    out = Path(book.out)
    write_atomic(out / "gradebook.csv", gradebook_csv(book))
    write_atomic(
        out / "gradebook.json",
        json_text(gradebook_dict(book)),
    )
    write_atomic(out / "summary.txt", summary_text(book))
    picture = class_picture(book)
    png = summary_png(picture)
    write_atomic(out / "summary.png", png)
    write_atomic(out / "summary.html", summary_html(picture, class_summary(book), png))


#: the widest student column of the terminal table (an id keeps its LMS id at the end)
MAX_ID_WIDTH = 60


def print_gradebook(book: Gradebook, file=None) -> None:
    """The gradebook as a table on the terminal: topic subtotals (overrides applied),
    the late penalty where there is one, and the final total (what the LMS gets)."""
    f = file or sys.stdout
    topics = book_topics(book)
    ids = [plain(s.student) for s in book.students]
    width = min(MAX_ID_WIDTH, max([len("student"), *map(len, ids)])) + 1
    late = any(s.penalty for s in book.students)
    head = f"{'student':<{width}}" + "".join(f"{t[:12]:>13}" for t in topics)
    head += (f"{'penalty':>9}" if late else "") + f"{'total':>10}"  # the final total
    f.write(head + "\n" + "-" * len(head) + "\n")
    for s, sid in zip(book.students, ids, strict=True):
        shown = sid if len(sid) <= width - 1 else sid[: width - 4 - 8] + "..." + sid[-8:]
        row = f"{shown:<{width}}"
        for t in topics:
            qs = [s.questions[q] for q in book.qids if q.startswith(t + ".")]
            row += (
                f"{num(sum(q.points for q in qs)) + '/' + num(sum(q.max_points for q in qs)):>13}"
            )
        row += f"{'-' + num(s.penalty) if s.penalty else '':>9}" if late else ""
        f.write(row + f"{num(s.final):>10}\n")
