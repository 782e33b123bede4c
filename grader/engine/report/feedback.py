"""Each student's feedback files, in ``OUT/students/<id>/``: ``feedback.md``,
``feedback.html`` and the plots (one figure per question, ``plots/<qid>.png``).

One :class:`~grader.engine.report.model.Feedback` is built per student and laid
out by both templates, so the two files never disagree.
"""

from __future__ import annotations

from pathlib import Path

from grader.engine.outdir import student_folder
from grader.engine.report.files import write_atomic
from grader.engine.report.model import feedback
from grader.engine.report.plots import plot_question
from grader.engine.report.render import feedback_html, feedback_markdown
from grader.engine.results import StudentGrade


def write_feedback(out: Path, g: StudentGrade) -> None:
    folder = student_folder(out, g.student)
    images: dict[str, bytes] = {}
    paths: dict[str, str] = {}
    for qid, q in g.questions.items():
        png = plot_question([c.plot for c in q.cases if c.plot])
        if png:
            name = f"plots/{qid}.png"
            write_atomic(folder / name, png)
            images[qid], paths[qid] = png, name
    fb = feedback(g, set(images))
    write_atomic(folder / "feedback.md", feedback_markdown(fb, paths))
    write_atomic(folder / "feedback.html", feedback_html(fb, images))
