"""Each student's feedback files, in ``OUT/students/<id>/``: ``feedback.md``,
``feedback.html`` and the figures (one per question that lost points and has
something to draw, ``plots/<qid>.png``).

One :class:`~grader.engine.report.model.Feedback` is built per student and laid
out by both templates, so the two files never disagree.  Each figure is drawn
under its own guard: one that fails is left out with a note on its question, and
never touches a grade (:func:`figures`).
"""

from __future__ import annotations

from pathlib import Path

from grader.engine.outdir import student_folder
from grader.engine.report.files import write_atomic
from grader.engine.report.model import FigureView, feedback
from grader.engine.report.plots import draw
from grader.engine.report.render import feedback_html, feedback_markdown
from grader.engine.results import StudentGrade


def figures(g: StudentGrade) -> tuple[dict[str, tuple[bytes, FigureView]], dict[str, str]]:
    """The figures of the questions that lost points, and why any of them failed."""
    drawn: dict[str, tuple[bytes, FigureView]] = {}
    failed: dict[str, str] = {}
    for qid, q in g.questions.items():
        if q.points >= q.max_points - 1e-9 or q.status == "grader_error":
            continue
        try:
            figure = draw(qid, [c.plot for c in q.cases if isinstance(c.plot, dict)])
        except Exception as exc:  # noqa: BLE001 -- a figure is an extra, never a grade
            failed[qid] = type(exc).__name__
            continue
        if figure is not None:
            drawn[qid] = figure
    return drawn, failed


def write_feedback(out: Path, g: StudentGrade) -> None:
    folder = student_folder(out, g.student)
    drawn, failed = figures(g)
    for old in (folder / "plots").glob("*.png"):  # a figure of a question now passed
        if old.stem not in drawn:
            old.unlink(missing_ok=True)
    images: dict[str, bytes] = {}
    paths: dict[str, str] = {}
    for qid, (png, _view) in drawn.items():
        name = f"plots/{qid}.png"
        write_atomic(folder / name, png)
        images[qid], paths[qid] = png, name
    fb = feedback(g, {q: view for q, (_png, view) in drawn.items()}, figure_errors=failed)
    write_atomic(folder / "feedback.md", feedback_markdown(fb, paths))
    write_atomic(folder / "feedback.html", feedback_html(fb, images))
