"""One student through every notebook of theirs (the pipeline's unit of work).

:func:`grade_submission` matches the student's files to the topics, grades each
notebook (:func:`grader.engine.notebook.grade_notebook`) and puts the grades
together with what the intake knows of the student.  Each notebook is graded
under :mod:`grader.engine.guard`: a failure of ours there (any exception, or
more than our CPU budget) costs that notebook's questions a ``grader_error``,
logged, and the next notebook is graded as if nothing happened.
"""

from __future__ import annotations

import os
import time

from assignments.questions import TOPICS, questions_for
from grader.engine import guard
from grader.engine.canary import grader_error_questions
from grader.engine.intake import Submission, TopicNotebook, match_topics
from grader.engine.notebook import grade_notebook
from grader.engine.results import (
    NotebookGrade,
    QuestionGrade,
    StudentGrade,
)
from grader.engine.sandbox import Sandbox, WorkerStartError

#: the grader's own CPU seconds for reading and matching one student's files
INTAKE_SECONDS = float(os.environ.get("RLGRADER_INTAKE_CPU_SECONDS", "60"))
MSG_INTAKE_BUDGET = (
    "not gradable: reading your files took the grader more than {seconds:g} s of CPU "
    "time (the course's notebooks take well under one); hand in only the assignment's "
    "notebooks, with their outputs cleared (Edit > Clear outputs of all cells)"
)


def grade_submission(
    sub: Submission,
    qids: list[str],
    sandbox: Sandbox | None,
    key: str = "",
    out: str | os.PathLike | None = None,
) -> StudentGrade:
    """Every selected question of one student.  A failure of ours in one notebook (any
    exception, or more than :data:`guard.CPU_SECONDS` of our CPU time) makes that
    notebook's questions ``grader_error`` and is logged in ``out``; the rest is graded."""
    start = time.perf_counter()
    topics = _matched(sub)
    questions: dict[str, QuestionGrade] = {}
    notebooks: dict[str, str | None] = {}
    notes = list(sub.notes)
    wanted = set(qids)
    for topic in TOPICS:
        if not wanted & {q.id for q in questions_for(topic)}:
            continue
        try:
            with guard.cpu_budget():
                nbg = grade_notebook(topics[topic], qids, sandbox, others=topics, earlier=questions)
        except WorkerStartError:
            raise
        except guard.GUARDED as exc:  # ours, whatever it is: this notebook only
            nbg = _failed_notebook(sub, topics[topic], qids, exc, out)
        questions.update(nbg.questions)
        notebooks[topic] = nbg.file
        notes += [f"{nbg.file or topic}: {n}" for n in nbg.notes]
    ordered = {qid: questions[qid] for qid in qids if qid in questions}
    grade = StudentGrade(
        sub.student, key, ordered, notebooks, notes, round(time.perf_counter() - start, 3)
    )
    grade.display_name, grade.lms_id, grade.late = sub.display_name, sub.lms_id, sub.late
    grade.source, grade.submitted_at = sub.source, sub.submitted_at
    grade.submitted_from = sub.submitted_from
    return grade


def _matched(sub: Submission, seconds: float | None = None) -> dict[str, TopicNotebook]:
    """:func:`match_topics` under :data:`INTAKE_SECONDS` of the grader's CPU time: what
    the files hold decides how long that takes, so running out makes every topic
    ``not_gradable`` with :data:`MSG_INTAKE_BUDGET` (the student's, never ours)."""
    seconds = INTAKE_SECONDS if seconds is None else seconds
    budget = None
    try:
        with guard.cpu_budget(seconds) as budget:
            return match_topics(sub)
    except guard.BudgetExceeded as exc:
        if budget is None or exc.budget is not budget:
            raise
    why = MSG_INTAKE_BUDGET.format(seconds=seconds)
    return {t: TopicNotebook(t, None, None, why) for t in TOPICS}


def _failed_notebook(sub: Submission, tnb, qids: list[str], exc: Exception, out) -> NotebookGrade:
    """A notebook the grader failed on: its questions ``grader_error``, the failure logged."""
    what = tnb.file or f"the {tnb.topic} notebook"
    why = guard.describe(exc, what)
    if out is not None:
        guard.log_failure(out, sub.student, sub.source, what, exc)
    grades = grader_error_questions([q.id for q in questions_for(tnb.topic) if q.id in qids], why)
    return NotebookGrade(tnb.topic, tnb.file, grades, [f"grader error: {why}"])
