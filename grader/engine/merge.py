"""A partial regrade merged into an existing OUT: everyone else stays byte-identical.

``grade --only QUESTION ...`` and ``grade --student ID ...`` regrade part of a
class whose OUT already holds a gradebook.  :class:`Prior` is that earlier run
(its question ids and every student's saved grade, ``.grader-state/grades/``); after
the regrade, :meth:`Prior.combine` puts the new questions into the earlier
grades of the regraded students (rewriting their feedback and state) and takes
every other student's grade as it was saved, so their rows, and their feedback
files, which are not touched, stay as they were, byte for byte.
"""

from __future__ import annotations

import contextlib
import dataclasses
from dataclasses import dataclass, field
from pathlib import Path

from assignments.questions import QUESTIONS, get_question
from grader.engine import outdir, report
from grader.engine.intake import Submission
from grader.engine.results import QuestionGrade, StudentGrade
from grader.errors import GraderError, did_you_mean

MSG_NOT_GRADED_YET = (
    "not graded yet: this student was not in OUT before this partial run; grade them without --only"
)
MSG_NOT_SELECTED = (
    "{student} ({source}) was not graded: not named by --student, and OUT holds no "
    "earlier grade for them"
)
NOTE_KEPT = "{student} is in OUT but no longer in SUBMISSIONS; their earlier grade was kept"


class UnknownStudentError(GraderError):
    """``--student`` named nobody in SUBMISSIONS."""

    def __init__(self, name: str, known: list[str]):
        super().__init__(
            f"no student {name!r} in SUBMISSIONS.{did_you_mean(name, known)} "
            "Give the id of gradebook.csv's student column, the name or the LMS user id."
        )


def select_students(subs: list[Submission], names: list[str] | None) -> list[Submission]:
    """The submissions named (by id, display name or LMS user id), or all of them."""
    if not names:
        return subs
    chosen: list[Submission] = []
    for name in names:
        hits = [s for s in subs if name in (s.student, s.display_name, s.lms_id)]
        if not hits:
            raise UnknownStudentError(name, [s.student for s in subs])
        chosen += [h for h in hits if h not in chosen]
    return [s for s in subs if s in chosen]


def forget(out: Path, subs: list[Submission]) -> None:
    """``--force``: drop the saved state of these students, so they are graded again."""
    for s in subs:
        with contextlib.suppress(OSError):
            outdir.grade_state(out, s.student).unlink()


@dataclass
class Prior:
    """The earlier run in OUT: its question ids and every student's saved grade."""

    qids: list[str]
    students: dict[str, StudentGrade] = field(default_factory=dict)

    @classmethod
    def load(cls, out: str | Path) -> Prior | None:
        book = outdir.read_json(Path(out) / "gradebook.json")
        if book is None:
            return None
        questions, students = book.get("questions"), book.get("students")
        if not isinstance(questions, dict) or not isinstance(students, dict):
            return None
        prior = cls([q for q in questions if isinstance(q, str)])
        for name in students:
            grade = outdir.load_grade(out, name) if isinstance(name, str) else None
            if grade is not None:
                prior.students[name] = grade
        return prior

    def combine(
        self,
        out: Path,
        everyone: list[Submission],
        regraded: dict[str, StudentGrade],
        qids: list[str],
    ) -> tuple[list[str], list[StudentGrade], list[str], list[str]]:
        """``(book qids, students, notes, problems)`` of the merged gradebook."""
        union = [q.id for q in QUESTIONS if q.id in self.qids or q.id in qids]
        students: list[StudentGrade] = []
        notes: list[str] = []
        problems: list[str] = []
        present = {s.student for s in everyone}
        for s in everyone:
            new = regraded.get(s.student)
            base = self.students.get(s.student)
            if new is None:
                if base is None:
                    problems.append(MSG_NOT_SELECTED.format(student=s.student, source=s.source))
                    continue
                students.append(base)
                continue
            merged = _merge(base, new, union)
            if merged is not new and merged.to_dict() != new.to_dict():
                report.write_feedback(out, merged)
                outdir.write_state(outdir.grade_state(out, merged.student), merged.to_dict())
            students.append(merged)
        for name, base in self.students.items():
            if name not in present:
                students.append(base)
                notes.append(NOTE_KEPT.format(student=name))
        students.sort(key=lambda g: g.student)
        return union, students, notes, problems


def _merge(base: StudentGrade | None, new: StudentGrade, union: list[str]) -> StudentGrade:
    """``new``'s questions over ``base``'s; a question neither has is "not graded yet"."""
    if base is None and all(q in new.questions for q in union):
        return new
    old = base.questions if base is not None else {}
    questions: dict[str, QuestionGrade] = {}
    for qid in union:
        if qid in new.questions:
            questions[qid] = new.questions[qid]
        elif qid in old:
            questions[qid] = old[qid]
        else:
            points = float(get_question(qid).points)
            questions[qid] = QuestionGrade(qid, 0.0, points, "not_gradable", MSG_NOT_GRADED_YET)
    notebooks = {**(base.notebooks if base else {}), **new.notebooks}
    notes = list(new.notes)
    if base is not None and set(new.questions) != set(union):
        notes = base.notes + [n for n in new.notes if n not in base.notes]
    merged = dataclasses.replace(new, questions=questions, notebooks=notebooks, notes=notes)
    return merged
