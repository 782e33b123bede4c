"""The LMS comment: the feedback's short form, for Moodle's "Feedback comments".

An LMS stores a comment as one text field and shows it in a small box, so the
comment holds what a student needs first and no more: the total (after any
penalty), the subtotal of every notebook, "what to fix first" with its one-line
reasons, and where the full feedback is.  It is built from the same model as
``feedback.html`` (:func:`grader.engine.report.model.feedback`), read back from an
entry of ``gradebook.json``, and is under :data:`~.render.COMMENT_CHARS` (1,500)
characters for every student.
"""

from __future__ import annotations

from typing import Any

from grader.engine.report.model import feedback
from grader.engine.report.render import lms_comment
from grader.engine.results import CaseGrade, QuestionGrade, StudentGrade

#: where a student finds the full feedback (the folder the teacher hands back)
FEEDBACK_FILE = "students/{student}/feedback.html"


def _grade(sid: str, entry: dict[str, Any]) -> StudentGrade:
    """A gradebook entry as the grade it was written from (enough for the model)."""
    questions = {}
    for qid, q in (entry.get("questions") or {}).items():
        cases = [
            CaseGrade(
                label=str(c.get("label", "")),
                public=bool(c.get("public")),
                weight=1.0,
                score=float(c.get("score", 0.0)),
                message=str(c.get("message", "")),
                hint=str(c.get("hint", "")),
            )
            for c in q.get("cases") or []
        ]
        questions[qid] = QuestionGrade(
            qid, float(q["points"]), float(q["max_points"]), q["status"], q["message"], cases
        )
    return StudentGrade(
        sid,
        "",
        questions,
        notebooks=dict(entry.get("notebooks") or {}),
        notes=list(entry.get("notes") or []),
        penalty=float(entry.get("penalty") or 0.0),
    )


def short_comment(entry: dict[str, Any], student: str | None = None) -> str:
    """The comment of one student's gradebook entry (``student``: their folder)."""
    sid = student or str(entry.get("name") or "")
    fb = feedback(_grade(sid, entry))
    return lms_comment(fb, FEEDBACK_FILE.format(student=sid) if student else "feedback.html")
